//! The warm crew: one thread per extra core, kept awake beside a caller that steps a vector env
//! back to back (an in-process training loop), so that each step hands its parts to threads
//! that are already running.
//!
//! Why not a rayon scope: a scope entered from outside the pool waits on a mutex and condvar,
//! and the worker signals them with a futex syscall at every step, on the step's critical path.
//! Here a step is a counter bumped by the caller and a counter bumped back by the worker, both
//! spun on; a worker only sleeps (and costs a wake-up) after `AWAKE` without work.
//!
//! Its `unsafe` has one purpose: a posted job's lifetime is erased to `'static` so that a worker thread
//! (which outlives any step) can hold a pointer to it. `run` does not return, nor unwind, before
//! every worker has counted its part finished, so the job outlives every use of the pointer.

use std::any::Any;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::thread::{self, Thread};
use std::time::{Duration, Instant};

/// How long a worker spins for the next step before it sleeps: longer than the gap between two
/// steps of a Python loop (a few microseconds), short enough that an idle process costs nothing.
const AWAKE: Duration = Duration::from_micros(300);

/// The work of one step, called once per part index.
pub type Job<'a> = dyn Fn(usize) + Sync + 'a;

/// A part posted to a worker: the job, its lifetime erased, and which part to run.
struct Posted {
    job: *const Job<'static>,
    part: usize,
}

// SAFETY: the job is `Sync`, and `run` keeps it alive until the worker has finished with it.
unsafe impl Send for Posted {}

struct Worker {
    /// Parts posted so far; bumped by the caller once `slot` holds the part.
    posted: AtomicU64,
    /// Parts finished so far; the caller waits until it equals `posted`.
    finished: AtomicU64,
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
                    finished: AtomicU64::new(0),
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

impl Worker {
    fn work(&self) {
        let mut seen = 0;
        loop {
            let mut idle = Instant::now();
            loop {
                let now = self.posted.load(Ordering::Acquire);
                if now != seen {
                    seen = now;
                    break;
                }
                if idle.elapsed() < AWAKE {
                    std::hint::spin_loop();
                } else {
                    // Wakes on the caller's unpark (or spuriously: the loop checks again).
                    thread::park();
                    idle = Instant::now();
                }
            }
            let posted = self.slot.lock().unwrap_or_else(PoisonError::into_inner).take();
            if let Some(p) = posted {
                // SAFETY: `run` does not return (nor unwind past `Wait`) before `finished`
                // says this part is done, so the job is alive while it runs.
                let job = unsafe { &*p.job };
                if let Err(e) = catch_unwind(AssertUnwindSafe(|| job(p.part))) {
                    *self.panic.lock().unwrap_or_else(PoisonError::into_inner) = Some(e);
                }
            }
            self.finished.store(seen, Ordering::Release);
        }
    }

    fn post(&self, job: *const Job<'static>, part: usize) {
        *self.slot.lock().unwrap_or_else(PoisonError::into_inner) = Some(Posted { job, part });
        self.posted.fetch_add(1, Ordering::Release);
        // An atomic swap, with a syscall only when the worker sleeps.
        if let Some(t) = self.thread.get() {
            t.unpark();
        }
    }
}

/// Waits for the posted parts, then frees the crew and raises a worker's panic. In a drop, so
/// that it also runs when the caller's own part panics: no worker outlives the job it borrows.
struct Wait {
    crew: &'static Crew,
    used: &'static [Worker],
}

impl Drop for Wait {
    fn drop(&mut self) {
        for w in self.used {
            while w.finished.load(Ordering::Acquire) != w.posted.load(Ordering::Relaxed) {
                std::hint::spin_loop();
            }
        }
        let panic = self
            .used
            .iter()
            .find_map(|w| w.panic.lock().unwrap_or_else(PoisonError::into_inner).take());
        self.crew.busy.store(false, Ordering::Release);
        if let Some(e) = panic.filter(|_| !thread::panicking()) {
            resume_unwind(e);
        }
    }
}

/// The threads that can take parts beside the caller (0 on one core).
pub fn workers() -> usize {
    crew().workers.len()
}

/// Runs `job(0)..job(parts - 1)` and returns when all have returned: part 0 on the calling
/// thread, parts 1.. on the crew's workers at the same time (a part each; parts beyond the
/// workers after part 0, here). `meanwhile` runs on the calling thread once the workers have
/// their parts, before part 0. With the crew busy (another caller's step), everything runs
/// here, in order. A panic in any part is raised here, after every part has ended.
pub fn run(parts: usize, job: &Job<'_>, meanwhile: impl FnOnce()) {
    let crew = crew();
    let claimed = parts > 1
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
    let used = &crew.workers[..(parts - 1).min(crew.workers.len())];
    // SAFETY: only the lifetime is erased; `wait` keeps this call from returning or unwinding
    // before every worker has finished its part.
    let erased = unsafe { std::mem::transmute::<*const Job<'_>, *const Job<'static>>(job) };
    let wait = Wait { crew, used };
    for (i, w) in used.iter().enumerate() {
        w.post(erased, i + 1);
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
            &|_| {
                ran.fetch_add(1, Ordering::Relaxed);
            },
            || {},
        );
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
