//! The crew: one thread per extra core, kept awake beside a caller that steps a vector env
//! back to back (an in-process training loop, a client's batch requests), so that each step
//! hands its parts to threads that are already running; and a caller that never waits on a
//! thread for work it could do itself.
//!
//! Why not a rayon scope: a scope entered from outside the pool waits on a mutex and condvar,
//! and the worker signals them with a futex syscall at every step, on the step's critical path.
//! Here a step's parts are split into one run of consecutive parts per thread, the caller's
//! included. Each thread claims the parts of its own run one at a time (the same members on the
//! same thread from step to step, their state in its core's cache), then any part still
//! unclaimed in another's. The cores are shared with other work (a learner, other processes):
//! a thread the scheduler has put off, or one still waking, loses its parts to the others
//! rather than holding up the step; the caller waits only for parts already being run,
//! spinning for `SPIN` and then yielding its core; a worker waits for the next step spinning,
//! then yielding until `AWAKE`, then parked (at once after a step whose caller does not keep it
//! warm).
//!
//! Its `unsafe` has one purpose: a posted job's lifetime is erased to `'static` so that a worker
//! thread (which outlives any step) can hold a pointer to it. A worker calls the job only for a
//! part it claimed in the current step, and `run` returns (or unwinds) only once every part of
//! the step has been run: after that every claim fails, so the job outlives every call.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

/// How long a waiting thread spins before it yields its core: about one part's work.
const SPIN: Duration = Duration::from_micros(20);

/// How long a worker stays awake (spinning, then yielding) for the next step before it parks:
/// longer than the gap between two steps of a Python loop (a few microseconds) or a client's
/// round trip, short enough that an idle process costs nothing.
const AWAKE: Duration = Duration::from_micros(300);

/// The work of one step, called once per part index.
pub type Job<'a> = dyn Fn(usize) + Sync + 'a;

/// A step posted to a worker: the job, its lifetime erased, the step it belongs to, the worker's
/// own run of parts and how many runs the step has, and whether it stays awake after the step.
struct Posted {
    job: *const Job<'static>,
    step: u32,
    run: usize,
    runs: usize,
    warm: bool,
}

// SAFETY: the job is `Sync`, and is only called for a part claimed in its own step (see `run`).
unsafe impl Send for Posted {}

/// One thread's run of parts in a step, claimed one at a time: the step, the next part and the
/// end, in one word so that a claim is one compare-and-swap and a claim for an older step fails.
struct Run(AtomicU64);

impl Run {
    fn set(&self, step: u32, start: usize, end: usize) {
        self.0.store(
            (u64::from(step) << 32) | ((start as u64) << 16) | end as u64,
            Ordering::SeqCst,
        );
    }

    /// The next unclaimed part of this run in `step`, claimed; None when there is none.
    fn claim(&self, step: u32) -> Option<usize> {
        let mut v = self.0.load(Ordering::SeqCst);
        loop {
            let (s, next, end) = ((v >> 32) as u32, ((v >> 16) & 0xffff) as usize, (v & 0xffff) as usize);
            if s != step || next >= end {
                return None;
            }
            match self
                .0
                .compare_exchange_weak(v, v + (1 << 16), Ordering::SeqCst, Ordering::SeqCst)
            {
                Ok(_) => return Some(next),
                Err(now) => v = now,
            }
        }
    }
}

struct Worker {
    /// Steps posted so far; bumped by the caller once `slot` holds the step.
    posted: AtomicU64,
    slot: Mutex<Option<Posted>>,
    thread: OnceLock<Thread>,
}

struct Crew {
    workers: &'static [Worker],
    /// One run per thread: the caller's first, then the workers'.
    runs: &'static [Run],
    /// Parts of the current step run to their end.
    done: AtomicUsize,
    /// The current step (bumped by the caller that holds `busy`).
    step: AtomicU64,
    /// A part's panic, for the caller to raise.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    /// Taken by the caller whose step is on the crew; another caller steps without it.
    busy: AtomicBool,
}

/// The crew, built on first use: no workers on one core.
fn crew() -> &'static Crew {
    static CREW: OnceLock<Crew> = OnceLock::new();
    CREW.get_or_init(|| {
        let cores = thread::available_parallelism().map_or(1, usize::from);
        let workers: &'static [Worker] = Box::leak(
            (1..cores)
                .map(|_| Worker {
                    posted: AtomicU64::new(0),
                    slot: Mutex::new(None),
                    thread: OnceLock::new(),
                })
                .collect(),
        );
        let runs: &'static [Run] = Box::leak((0..cores).map(|_| Run(AtomicU64::new(0))).collect());
        let mut started = 0;
        for (i, w) in workers.iter().enumerate() {
            match thread::Builder::new()
                .name(format!("servoarena-crew-{i}"))
                .spawn(move || w.work())
            {
                Ok(h) => {
                    let _ = w.thread.set(h.thread().clone());
                    started += 1;
                }
                Err(_) => break,
            }
        }
        Crew {
            workers: &workers[..started],
            runs: &runs[..started + 1],
            done: AtomicUsize::new(0),
            step: AtomicU64::new(0),
            panic: Mutex::new(None),
            busy: AtomicBool::new(false),
        }
    })
}

/// Waits until `ready()`: spinning for `SPIN`, then yielding the core (another thread, or the
/// one this waits for, may need it), then, past `park_after`, parked until unparked.
fn wait_until(ready: impl Fn() -> bool, park_after: Option<Duration>) {
    let start = Instant::now();
    while !ready() {
        let waited = start.elapsed();
        if waited < SPIN {
            std::hint::spin_loop();
        } else if park_after.is_some_and(|p| waited >= p) {
            // Wakes on the caller's unpark (or spuriously: the loop checks again).
            thread::park();
        } else {
            thread::yield_now();
        }
    }
}

impl Crew {
    /// Claims and runs parts of `step`: those of run `home` first, then any left in the others.
    /// `job` is called only for a part claimed here, in `step`.
    fn claim_and_run(&self, step: u32, home: usize, used: usize, job: *const Job<'static>, unwinding: bool) {
        for r in (0..used).map(|k| &self.runs[(home + k) % used]) {
            while let Some(part) = r.claim(step) {
                // SAFETY: the part was claimed in `step`, whose caller does not return before
                // `done` counts it: the job is alive.
                let job = unsafe { &*job };
                if !unwinding && let Err(e) = catch_unwind(AssertUnwindSafe(|| job(part))) {
                    *self.panic.lock().unwrap_or_else(PoisonError::into_inner) = Some(e);
                }
                self.done.fetch_add(1, Ordering::Release);
            }
        }
    }
}

impl Worker {
    fn work(&self) {
        let crew = crew();
        let mut seen = 0;
        let mut warm = true;
        loop {
            wait_until(
                || self.posted.load(Ordering::Acquire) != seen,
                Some(if warm { AWAKE } else { Duration::ZERO }),
            );
            seen = self.posted.load(Ordering::Acquire);
            let posted = self.slot.lock().unwrap_or_else(PoisonError::into_inner).take();
            if let Some(p) = posted {
                warm = p.warm;
                crew.claim_and_run(p.step, p.run, p.runs, p.job, false);
            }
        }
    }

    fn post(&self, p: Posted) {
        *self.slot.lock().unwrap_or_else(PoisonError::into_inner) = Some(p);
        self.posted.fetch_add(1, Ordering::Release);
        // An atomic swap, with a syscall only when the worker sleeps.
        if let Some(t) = self.thread.get() {
            t.unpark();
        }
    }
}

/// The threads that can take parts beside the caller (0 on one core).
pub fn workers() -> usize {
    crew().workers.len()
}

/// Runs `job(0)..job(parts - 1)` and returns when all have returned, on the calling thread and
/// up to `threads - 1` of the crew's workers at the same time: each thread claims its own run of
/// consecutive parts, then whatever is left of the others' (see the module's notes). `meanwhile`
/// runs on the calling thread once the workers have the step, before its parts. `warm` keeps
/// the workers awake for a next step soon. With the crew busy (another caller's step),
/// everything runs here, in order. A panic in any part is raised here, after every part has
/// ended.
pub fn run(parts: usize, threads: usize, warm: bool, job: &Job<'_>, meanwhile: impl FnOnce()) {
    let crew = crew();
    let claimed = parts > 1
        && threads > 1
        && !crew.workers.is_empty()
        && crew
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_ok();
    if !claimed {
        meanwhile();
        (0..parts).for_each(job);
        return;
    }
    debug_assert!(parts <= 0xffff, "a run's parts are counted in 16 bits");
    let used = crew.runs.len().min(threads).min(parts);
    let step = crew.step.fetch_add(1, Ordering::Relaxed) as u32 + 1;
    crew.done.store(0, Ordering::SeqCst);
    for (k, r) in crew.runs[..used].iter().enumerate() {
        r.set(step, k * parts / used, (k + 1) * parts / used);
    }
    // SAFETY: only the lifetime is erased; `Finish` keeps this call from returning or unwinding
    // before every part of the step has been run, after which no claim in it succeeds.
    let erased = unsafe { std::mem::transmute::<*const Job<'_>, *const Job<'static>>(job) };
    let finish = Finish {
        crew,
        step,
        used,
        parts,
        job: erased,
    };
    for (k, w) in crew.workers[..used - 1].iter().enumerate() {
        w.post(Posted {
            job: erased,
            step,
            run: k + 1,
            runs: used,
            warm,
        });
    }
    meanwhile();
    crew.claim_and_run(step, 0, used, erased, false);
    drop(finish);
}

/// Runs (or, unwinding, drops unrun) the parts no thread has claimed, waits for the ones being
/// run, then frees the crew and raises a part's panic. In a drop, so that it also runs when
/// `meanwhile` or a part of the caller's panics: no worker outlives the job it borrows.
struct Finish {
    crew: &'static Crew,
    step: u32,
    used: usize,
    parts: usize,
    job: *const Job<'static>,
}

impl Drop for Finish {
    fn drop(&mut self) {
        let unwinding = thread::panicking();
        let crew = self.crew;
        crew.claim_and_run(self.step, 0, self.used, self.job, unwinding);
        wait_until(|| crew.done.load(Ordering::Acquire) == self.parts, None);
        let panic = crew.panic.lock().unwrap_or_else(PoisonError::into_inner).take();
        crew.busy.store(false, Ordering::Release);
        if let Some(e) = panic.filter(|_| !unwinding) {
            resume_unwind(e);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// The crew is the process's: a test that needs it to itself (the others step serially
    /// while one holds it) takes this first.
    static ALONE: Mutex<()> = Mutex::new(());

    /// Every part, and `meanwhile`, runs exactly once per call, also with two callers
    /// contending for the crew.
    #[test]
    fn every_part_runs_once_with_callers_contending() {
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        let callers: Vec<_> = (0..2)
            .map(|_| {
                thread::spawn(|| {
                    for parts in (1..6).cycle().take(2_000) {
                        let counts: Vec<AtomicUsize> = (0..parts).map(|_| AtomicUsize::new(0)).collect();
                        let meanwhile = AtomicUsize::new(0);
                        run(
                            parts,
                            parts,
                            true,
                            &|k| {
                                counts[k].fetch_add(1, Ordering::Relaxed);
                            },
                            || {
                                meanwhile.fetch_add(1, Ordering::Relaxed);
                            },
                        );
                        assert!(counts.iter().all(|c| c.load(Ordering::Relaxed) == 1), "{parts} parts");
                        assert_eq!(meanwhile.load(Ordering::Relaxed), 1);
                    }
                })
            })
            .collect();
        for c in callers {
            c.join().unwrap();
        }
    }

    /// A part that holds up its thread does not hold up the parts after it: the other thread
    /// claims them meanwhile, whether the slow part fell to the worker or to the caller.
    #[test]
    fn the_parts_behind_a_slow_part_go_to_the_other_thread() {
        if workers() == 0 {
            return;
        }
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        let slow = Duration::from_millis(200);
        let started: Vec<Mutex<Option<Instant>>> = (0..8).map(|_| Mutex::new(None)).collect();
        let start = Instant::now();
        run(
            8,
            2,
            true,
            &|k| {
                *started[k].lock().unwrap() = Some(Instant::now());
                if k == 4 {
                    thread::sleep(slow);
                }
            },
            || {},
        );
        let at = |k: usize| started[k].lock().unwrap().unwrap().duration_since(start);
        for k in 5..8 {
            assert!(at(k) < at(4) + slow, "part {k} waited for part 4");
        }
    }

    /// A worker's panic reaches the caller once every part has ended, and leaves the crew usable.
    #[test]
    fn a_part_panic_is_raised_after_every_part_ended() {
        let _alone = ALONE.lock().unwrap_or_else(PoisonError::into_inner);
        let ended = AtomicUsize::new(0);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            run(
                2,
                2,
                true,
                &|k| {
                    if k == 1 && workers() > 0 {
                        panic!("part one fails");
                    }
                    thread::sleep(Duration::from_millis(5));
                    ended.fetch_add(1, Ordering::Relaxed);
                },
                || {},
            )
        }));
        if workers() > 0 {
            let message = outcome.expect_err("the worker's panic is raised");
            assert_eq!(message.downcast_ref::<&str>(), Some(&"part one fails"));
            assert_eq!(ended.load(Ordering::Relaxed), 1, "part 0 ran to its end first");
        }
        let ran = AtomicUsize::new(0);
        run(
            2,
            2,
            false,
            &|_| {
                ran.fetch_add(1, Ordering::Relaxed);
            },
            || {},
        );
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
