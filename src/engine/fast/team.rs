//! Helper threads that stay awake between a run's sweeps.
//!
//! Between two sweeps the main thread does the serial part of a step (walls, checks), and
//! rayon's idle worker goes to sleep after a few dozen rounds; the next sweep then wakes it
//! through the kernel, a cost of several percent of a step (benches/LOG.md). Rayon has no
//! setting for it, so for the length of [`crate::engine::world::World::run`] the sweep's other
//! workers are threads of this team, which spin (yielding the core) until the main thread
//! publishes the next sweep. The neighbour rebuild's
//! parallel passes run on the team too ([`map`]); the few other steps that do not sweep (the
//! first of a run, those that may need a rebuild) run their passes on rayon, with the helpers
//! yielding to it.
//!
//! A helper joins a sweep only while the main thread is still on its own share: once that is
//! done the sweep is closed, and only the helpers that joined are waited for; a late one (its
//! core given to another program for a time slice) skips it, and the workers that came did its
//! part (the sweep: whoever runs out of work takes the blocks left). Waiting for every helper
//! made a shared machine costly (benches/LOG.md): a helper that lost its core held the sweep.
//!
//! The team changes who runs a worker, not what it does: results are the same bit for bit
//! (the sweep is bit-identical for any thread count and any interleaving).

use std::any::Any;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::engine::blocks::SweepOutcome;

/// A sweep's worker, as the team runs it.
type Job<'a> = &'a (dyn Fn() -> SweepOutcome + Sync);
/// How the workers' outcomes combine.
type Merge = fn(SweepOutcome, SweepOutcome) -> SweepOutcome;

/// The job published for the current epoch, its lifetime erased: [`Team::run`] does not return
/// (nor unwind) before every helper that joined it has finished with it.
#[derive(Clone, Copy)]
struct Published(*const (dyn Fn() -> SweepOutcome + Sync));
// SAFETY: the pointee is Sync, and it outlives every use (see `Published`).
unsafe impl Send for Published {}

/// Helpers that run the published sweep worker once per epoch.
pub struct Team {
    helpers: usize,
    epoch: AtomicU64,
    /// Who may still join the current epoch's job: the epoch (bits 32–62), [`CLOSED`] once the
    /// publisher has finished its own share, and the number of helpers that joined (bits 0–31).
    entry: AtomicU64,
    done: AtomicUsize,
    stop: AtomicBool,
    job: Mutex<Option<Published>>,
    results: Mutex<Vec<SweepOutcome>>,
    panic: Mutex<Option<Box<dyn Any + Send>>>,
}

thread_local! {
    /// The team of the run on this thread, if any.
    static CURRENT: Cell<Option<*const Team>> = const { Cell::new(None) };
}

/// Runs `f` with `helpers` helper threads awake for the sweeps it does on this thread.
pub fn with_team<T>(helpers: usize, f: impl FnOnce() -> T) -> T {
    if helpers == 0 {
        return f();
    }
    let team = Team {
        helpers,
        epoch: AtomicU64::new(0),
        entry: AtomicU64::new(CLOSED),
        done: AtomicUsize::new(0),
        stop: AtomicBool::new(false),
        job: Mutex::new(None),
        results: Mutex::new(Vec::new()),
        panic: Mutex::new(None),
    };
    std::thread::scope(|s| {
        for _ in 0..helpers {
            s.spawn(|| team.serve());
        }
        // Stops the helpers however `f` ends (a panic included), so the scope can join them.
        struct Stop<'a>(&'a Team);
        impl Drop for Stop<'_> {
            fn drop(&mut self) {
                self.0.stop.store(true, Ordering::Release);
                CURRENT.with(|c| c.set(None));
            }
        }
        let _stop = Stop(&team);
        CURRENT.with(|c| c.set(Some(&team as *const Team)));
        f()
    })
}

/// Runs `job` on this thread and on every helper of the current team, merging the results with
/// `merge`; `None` when this thread has no team (the caller runs its workers otherwise).
pub fn run_on_team(job: Job<'_>, merge: Merge, participants: usize) -> Option<SweepOutcome> {
    let team = CURRENT.with(|c| c.get())?;
    // SAFETY: the team lives until `with_team` returns, which clears CURRENT first.
    let team = unsafe { &*team };
    if team.helpers + 1 != participants {
        return None;
    }
    Some(team.run(job, merge))
}

/// `f` applied to each of `items`, the results in the items' order, on the current team's
/// threads (this one and its helpers, each taking the next item as it comes free) or, where
/// this thread has no team, on rayon's. Inside a [`crate::engine::world::World::run`] rayon's second
/// worker would compete for a core with a helper that spins for the next sweep (the rebuild
/// ran at one thread's speed; benches/LOG.md). `f` must not use rayon itself (a helper is not
/// one of rayon's threads).
pub fn map<I: Send, T: Send>(items: Vec<I>, f: impl Fn(I) -> T + Sync) -> Vec<T> {
    use rayon::prelude::*;
    let team = CURRENT.with(|c| c.get());
    let Some(team) = team else {
        return if rayon::current_num_threads() == 1 {
            items.into_iter().map(f).collect()
        } else {
            items.into_par_iter().map(&f).collect()
        };
    };
    // SAFETY: the team lives until `with_team` returns, which clears CURRENT first.
    let team = unsafe { &*team };
    let n = items.len();
    let items: Vec<Mutex<Option<I>>> = items.into_iter().map(|i| Mutex::new(Some(i))).collect();
    let out: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let worker = || {
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= n {
                break;
            }
            let item = lock(&items[k]).take().expect("each item is taken once");
            *lock(&out[k]) = Some(f(item));
        }
        SweepOutcome::default()
    };
    team.run(&worker, |a, _| a);
    out.into_iter()
        .map(|o| {
            o.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .expect("every item was done: the caller takes whatever the helpers leave")
        })
        .collect()
}

/// A lock whether or not a worker panicked holding it (the panic itself reaches the caller).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Team {
    fn run(&self, job: Job<'_>, merge: Merge) -> SweepOutcome {
        // SAFETY (the lifetime erased): this function waits below, also when `job` panics on
        // this thread (the guard), until every helper that joined has finished with the job
        // (one that has not joined by then never will: `join`).
        let erased: Published =
            Published(unsafe { std::mem::transmute::<Job<'_>, Job<'static>>(job) });
        *lock(&self.job) = Some(erased);
        self.done.store(0, Ordering::Relaxed);
        let epoch = self.epoch.load(Ordering::Relaxed) + 1;
        self.entry.store(entry_tag(epoch), Ordering::Release);
        self.epoch.store(epoch, Ordering::Release);
        // Once this thread's own share is done, the job is closed: a helper that has not
        // joined by then (the kernel gave its core to another program) skips it, and only
        // those that joined are waited for. The job does not need them: its workers take
        // whatever work is left (`block_pass`).
        struct WaitAll<'a>(&'a Team);
        impl Drop for WaitAll<'_> {
            fn drop(&mut self) {
                let joined = (self.0.entry.fetch_or(CLOSED, Ordering::AcqRel) & COUNT) as usize;
                let mut spins = 0u32;
                while self.0.done.load(Ordering::Acquire) < joined {
                    backoff(&mut spins);
                }
            }
        }
        let wait = WaitAll(self);
        let mine = job();
        drop(wait);
        if let Some(p) = lock(&self.panic).take() {
            std::panic::resume_unwind(p);
        }
        let mut results = lock(&self.results);
        results.drain(..).fold(mine, merge)
    }

    /// Joins epoch `epoch`'s job unless it has been closed (or a later one published).
    fn join(&self, epoch: u64) -> bool {
        let tag = entry_tag(epoch);
        let mut e = self.entry.load(Ordering::Acquire);
        loop {
            if e & !COUNT != tag {
                return false;
            }
            match (self.entry).compare_exchange_weak(e, e + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return true,
                Err(now) => e = now,
            }
        }
    }

    /// A helper's loop: wait for a new epoch (or the stop), join its job if still open, run
    /// it, report.
    fn serve(&self) {
        let mut seen = 0;
        loop {
            let mut spins = 0u32;
            loop {
                let e = self.epoch.load(Ordering::Acquire);
                if e != seen {
                    seen = e;
                    break;
                }
                if self.stop.load(Ordering::Acquire) {
                    return;
                }
                backoff(&mut spins);
            }
            if !self.join(seen) {
                continue;
            }
            let job = lock(&self.job).expect("a job is published before its epoch");
            // SAFETY: this helper joined, so the publisher waits for its report before the job
            // ends (`run`).
            let out =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| unsafe { (*job.0)() }));
            match out {
                Ok(o) => lock(&self.results).push(o),
                Err(p) => {
                    lock(&self.panic).get_or_insert(p);
                }
            }
            self.done.fetch_add(1, Ordering::AcqRel);
        }
    }
}

/// [`Team::entry`]: closed to late helpers.
const CLOSED: u64 = 1 << 63;
/// [`Team::entry`]: the number of helpers that joined.
const COUNT: u64 = (1 << 32) - 1;

/// [`Team::entry`] for an open `epoch` that no helper has joined yet.
fn entry_tag(epoch: u64) -> u64 {
    (epoch & 0x7fff_ffff) << 32
}

/// Spin a little, then yield the core (a helper waits through a step's serial part).
fn backoff(spins: &mut u32) {
    if *spins < 64 {
        std::hint::spin_loop();
        *spins += 1;
    } else {
        std::thread::yield_now();
    }
}
