//! The crew: one thread per extra core, kept awake beside a caller that steps a vector env
//! back to back (an in-process training loop), so that each step hands its parts to threads
//! that are already running; and a caller that never waits on a thread that has not started.
//!
//! Why not a rayon scope: a scope entered from outside the pool waits on a mutex and condvar,
//! and the worker signals them with a futex syscall at every step, on the step's critical path.
//! Here a step posts each worker a part and bumps a counter it spins on; whoever runs a part
//! (the worker, or the caller) counts it done. The cores are shared with other work (a learner,
//! other processes), so nothing spins for long:
//! - the caller, its own part done, takes back every posted part no worker has started and runs
//!   it itself (a worker that the scheduler has put off is never waited for), and only then
//!   waits for the parts being run, spinning briefly and then yielding its core;
//! - a worker waits for the next step spinning for `SPIN`, then yielding until `AWAKE`, then
//!   parked (a warm step after `AWAKE` costs one wake-up), and parks at once after a step whose
//!   caller does not keep it warm.
//!
//! Its `unsafe` has one purpose: a posted job's lifetime is erased to `'static` so that a worker
//! thread (which outlives any step) can hold a pointer to it. `run` does not return, nor unwind,
//! before every posted part is done or taken back, so the job outlives every use of the pointer.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

/// How long a waiting thread spins before it yields its core: about one step of a few envs.
const SPIN: Duration = Duration::from_micros(20);

/// How long a worker stays awake (spinning, then yielding) for the next step before it parks:
/// longer than the gap between two steps of a Python loop (a few microseconds), short enough
/// that an idle process costs nothing.
const AWAKE: Duration = Duration::from_micros(300);

/// The work of one step, called once per part index.
pub type Job<'a> = dyn Fn(usize) + Sync + 'a;

/// A part posted to a worker: the job, its lifetime erased, which part to run, and whether the
/// worker stays awake after it.
struct Posted {
    job: *const Job<'static>,
    part: usize,
    warm: bool,
}

// SAFETY: the job is `Sync`, and `run` keeps it alive until the part is done or taken back.
unsafe impl Send for Posted {}

struct Worker {
    /// Parts posted so far; bumped by the caller once `slot` holds the part.
    posted: AtomicU64,
    /// Parts run to their end so far, by the worker or by the caller that took one back; the
    /// caller waits until it equals `posted`.
    done: AtomicU64,
    /// The posted part until someone takes it: the worker to run it, or the caller to run it
    /// itself. Whoever takes it counts it done.
    slot: Mutex<Option<Posted>>,
    /// A panic of the last part, for the caller to raise.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    thread: OnceLock<Thread>,
}

struct Crew {
    workers: &'static [Worker],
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
                    done: AtomicU64::new(0),
                    slot: Mutex::new(None),
                    panic: Mutex::new(None),
                    thread: OnceLock::new(),
                })
                .collect(),
        );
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

impl Worker {
    fn work(&self) {
        let mut seen = 0;
        let mut warm = true;
        loop {
            wait_until(
                || self.posted.load(Ordering::Acquire) != seen,
                Some(if warm { AWAKE } else { Duration::ZERO }),
            );
            seen = self.posted.load(Ordering::Acquire);
            // None when the caller took the part back before this thread got to it.
            if let Some(p) = self.take() {
                warm = p.warm;
                // SAFETY: `run` does not return (nor unwind past `Wait`) before `done` counts
                // this part, so the job is alive while it runs.
                let job = unsafe { &*p.job };
                self.run(|| job(p.part));
            }
        }
    }

    fn take(&self) -> Option<Posted> {
        self.slot.lock().unwrap_or_else(PoisonError::into_inner).take()
    }

    /// Runs a part taken from the slot, keeps its panic for the caller, and counts it done.
    fn run(&self, part: impl FnOnce()) {
        if let Err(e) = catch_unwind(AssertUnwindSafe(part)) {
            *self.panic.lock().unwrap_or_else(PoisonError::into_inner) = Some(e);
        }
        self.done.fetch_add(1, Ordering::Release);
    }

    fn post(&self, job: *const Job<'static>, part: usize, warm: bool) {
        *self.slot.lock().unwrap_or_else(PoisonError::into_inner) = Some(Posted { job, part, warm });
        self.posted.fetch_add(1, Ordering::Release);
        // An atomic swap, with a syscall only when the worker sleeps.
        if let Some(t) = self.thread.get() {
            t.unpark();
        }
    }
}

/// Takes back the parts no worker has started and runs them here, waits for the others, then
/// frees the crew and raises a part's panic. In a drop, so that it also runs when the caller's
/// own part panics (the parts taken back are then dropped unrun): no worker outlives the job it
/// borrows.
struct Wait {
    crew: &'static Crew,
    used: &'static [Worker],
}

impl Drop for Wait {
    fn drop(&mut self) {
        let unwinding = thread::panicking();
        for w in self.used {
            if let Some(p) = w.take() {
                // SAFETY: the job is the caller's, alive for this whole call.
                let job = unsafe { &*p.job };
                w.run(|| {
                    if !unwinding {
                        job(p.part)
                    }
                });
            }
        }
        for w in self.used {
            wait_until(
                || w.done.load(Ordering::Acquire) == w.posted.load(Ordering::Relaxed),
                None,
            );
        }
        let panic = self
            .used
            .iter()
            .find_map(|w| w.panic.lock().unwrap_or_else(PoisonError::into_inner).take());
        self.crew.busy.store(false, Ordering::Release);
        if let Some(e) = panic.filter(|_| !unwinding) {
            resume_unwind(e);
        }
    }
}

/// The threads that can take parts beside the caller (0 on one core).
pub fn workers() -> usize {
    crew().workers.len()
}

/// Runs `job(0)..job(parts - 1)` and returns when all have returned: part 0 on the calling
/// thread, parts 1.. on up to `threads - 1` of the crew's workers at the same time (a part
/// each; parts beyond them after part 0, here; a part no worker has started by then, here too).
/// `meanwhile` runs on the calling thread once the workers have their parts, before part 0.
/// `warm` keeps the workers awake for a next step soon. With the crew busy (another caller's
/// step), everything runs here, in order. A panic in any part is raised here, after every part
/// has ended.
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
    let used = &crew.workers[..(parts - 1).min(threads - 1).min(crew.workers.len())];
    // SAFETY: only the lifetime is erased; `wait` keeps this call from returning or unwinding
    // before every posted part is done or taken back.
    let erased = unsafe { std::mem::transmute::<*const Job<'_>, *const Job<'static>>(job) };
    let wait = Wait { crew, used };
    for (i, w) in used.iter().enumerate() {
        w.post(erased, i + 1, warm);
    }
    meanwhile();
    job(0);
    (used.len() + 1..parts).for_each(job);
    drop(wait);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// Every part, and `meanwhile`, runs exactly once per call, also with two callers
    /// contending for the crew.
    #[test]
    fn every_part_runs_once_with_callers_contending() {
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

    /// A worker's panic reaches the caller once every part has ended, and leaves the crew usable.
    #[test]
    fn a_part_panic_is_raised_after_every_part_ended() {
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
