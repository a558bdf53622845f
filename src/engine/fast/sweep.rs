//! Stages 1, 2, 4a and 4b of a step in one sweep over the particles: block by block, the first half
//! kick and the drift of the block's particles, then at once their contacts with the walls
//! ([`crate::engine::wall_contacts`]) and the block's pair loop, while its particles are still in the
//! cache.
//!
//! Run separately, the kick–drift pass and the pair loop each bring every particle's state in
//! from memory; beyond the caches (10⁵ disks and more) the pair loop then waits for lines its j
//! side touches first. Swept together, the kick streams a block's state in (sequentially, at the
//! memory's full rate) and the pair loop finds it in L2.
//!
//! # Order, and what it waits for
//! The pairs of block b have i in b and j ≥ i, so they read blocks b..=reach(b) only
//! ([`crate::engine::neighbours::PairList::block_reach`]). The blocks are cut into one range of consecutive
//! blocks per thread, of about equal work ([`ranges`]), and each thread sweeps its own range from
//! the top block down. A block, the blocks its pairs read and the particles its deferred shares go
//! into are then mostly written by one core, step after step. (Blocks claimed one at a time by
//! whichever thread came next had most of a block's lines last written by the other core: on two
//! threads at 5·10⁴ disks the kick took a third more samples for it (`perf record`), and two-thread
//! steps at 5·10⁴–10⁵ disks 8–14 % longer; none at 10⁶.) Before its top block a thread drifts the
//! bottom blocks of its range that the range below reaches, so the thread below need not wait for
//! them; a thread that has run out of its own range takes blocks from the bottom of the others' (a
//! shared machine does not give both threads the same speed), its pair loop drifting any block
//! above that no one has claimed yet.
//!
//! A block's drift is claimed once, by its owner or by a pair loop that needs it; a pair loop
//! waits only for a drift that its claimer is doing now, and drifts wait for nothing, so the
//! sweep cannot deadlock, also when fewer threads turn up than there are ranges (a thread takes
//! every range left). On one thread it is one range, swept top down: nothing waits.
//!
//! While an owner's pair loop runs on block b, it asks the kick state of b − 1, the block it
//! sweeps next, into L2 ([`crate::engine::blocks::Ahead`]), so that the kick finds it there: from
//! [`AHEAD_ON_THREADS_FROM`] particles on, on any number of threads. A thief asks for nothing:
//! its next block is not known.
//!
//! The deferred lists (the shares of pairs whose j is in a later block, [`crate::engine::forces`]) go
//! into a particle of block c after c's own pairs, from the highest source block down. So list
//! b may go in once the blocks it reaches have finished their pairs and the lists between b and
//! the last block it reaches are in; the thread that finished block b adds it as soon as that
//! holds, while other blocks are still in their pair loops. Only a few are left for after the
//! sweep: those that reach the bottom of a range above (done last by its owner).
//!
//! Each particle goes through the same operations as in the separate passes — the same kicks
//! and drift ([`crate::engine::integrate`]), the same pair loop with its fixed order of additions and the
//! same deferred shares in the same order ([`crate::engine::forces`]) — so the results are bit-identical
//! to them and to any thread count. What the sweep cannot do is rebuild the neighbour list
//! between the drift and the forces: [`crate::engine::world::World`] uses it only on steps where a bound
//! on the drift proves that no rebuild is due, and only over several blocks.

use std::sync::atomic::{AtomicBool, AtomicIsize, AtomicU64, Ordering};

pub use crate::engine::fast::schedule::Progress;
use crate::engine::fast::schedule::{ranges, wait_for};
use std::sync::{Mutex, OnceLock};

use glam::DVec2;
use rayon::prelude::*;

use crate::engine::blocks::{
    self, Ahead, Block, Deferred, PairArrays, PairPart, PairState, SweepOutcome, BLOCK,
};
use crate::engine::fast::encoding::{max_length2, Encoding};
use crate::engine::fast::Workspace;
use crate::engine::integrate::KickArgs;
use crate::engine::wall_contacts::{self, WallPart, WallSide, WallSum};
use crate::model::contact::{NormalLaw, TangentialLaw};
use crate::model::particles::Particles;

/// From this many particles on, every owner thread's pair loop asks its next block's kick state
/// into L2 ([`crate::engine::blocks::Ahead`]), on one thread as on several: the one-thread threshold
/// ([`crate::engine::blocks::PREFETCH_FROM`]); with it, ranges of consecutive blocks pay at
/// every size, so they are used at every size (measured: benches/LOG.md).
pub const AHEAD_ON_THREADS_FROM: usize = blocks::PREFETCH_FROM;

/// The particle arrays the sweep writes, as pointers shared by the threads. Every block's
/// range is written by the thread that claimed its drift, read by others only after its drift
/// flag is set, and its forces then written by the thread that claimed its pairs, or by the
/// adder of a deferred list once those pairs are done (module doc; the safety comments below
/// say where).
#[derive(Clone, Copy)]
struct Shared {
    pos: *mut DVec2,
    vel: *mut DVec2,
    omega: *mut f64,
    angle: *mut f64,
    force: *mut DVec2,
    torque: *mut f64,
}

// SAFETY: the pointers are used under the protocol of the module doc (disjoint writes per
// block, reads of a block only after its release-store flag is acquired).
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

/// The laws, Δt, the overlap limits (`(limit, limit × smallest radius)`), whether pair forces
/// are kept for outputs, whether the particles rotate, and the number of half kicks (2: the
/// previous step's second half kick is applied first).
pub struct SweepArgs<'a, N, T> {
    pub normal: &'a N,
    pub tangential: &'a T,
    pub dt: f64,
    pub overlap: (f64, f64),
    pub keep_pair_forces: bool,
    pub rotation: bool,
    pub kicks: u32,
    /// The machine code of the kicks and the pair loop (the world's [`crate::engine::fast::Kernels`]).
    pub encoding: Encoding,
}

/// The walls' share of a sweep: each wall as the step sees it, every block's candidates of each
/// wall ([`wall_contacts::split_by_block`]), and the blocks' sums, `sides.len()` per block
/// (written by the sweep; [`wall_contacts::finish`] takes them into the walls).
pub struct SweepWalls<'a> {
    pub sides: &'a [WallSide],
    pub parts: Vec<Vec<WallPart<'a>>>,
    pub sums: &'a mut [WallSum],
}

/// Stages 1, 2, 4a and 4b for all particles, block by block (module doc): kick and drift, the
/// walls' contacts and then the pair forces added into the forces and torques the kick cleared,
/// then the deferred shares. `reach` is the pair list's
/// [`crate::engine::neighbours::PairList::block_reach`].
pub fn sweep<N: NormalLaw, T: TangentialLaw>(
    args: SweepArgs<'_, N, T>,
    p: &mut Particles,
    arrays: PairArrays<'_>,
    reach: &[usize],
    walls: SweepWalls<'_>,
    workspace: &mut Workspace,
) -> SweepOutcome {
    let threads = rayon::current_num_threads();
    let sweep = Sweep::new(args, p, arrays, reach, walls, workspace, threads);
    let worker = || sweep.worker();
    let threads = sweep.ranges.len();
    let out = if threads <= 1 {
        worker()
    } else if let Some(out) =
        crate::engine::fast::team::run_on_team(&worker, SweepOutcome::merge, threads)
    {
        out
    } else {
        (0..threads)
            .into_par_iter()
            .map(|_| worker())
            .reduce(SweepOutcome::default, SweepOutcome::merge)
    };
    sweep.finish(out)
}

/// One sweep in progress: what its threads share, and the steps each takes (its methods). The
/// particle arrays are raw pointers ([`Shared`]); every method that touches them says which
/// block's range it reads or writes and what makes that exclusive. The flags that order them:
/// a block's drift is claimed once (`claimed`) and published (`drifted`, release); its pairs
/// and wall contacts are taken once (`parts`, `wall_jobs`); its deferred list is published
/// when its pair loop is done (`finished`) and marked once added (`added`).
struct Sweep<'a, N, T> {
    args: SweepArgs<'a, N, T>,
    /// Particles, blocks.
    n: usize,
    blocks: usize,
    /// This sweep's number: a flag equal to it was set in this sweep.
    epoch: u64,
    drifted: &'a [AtomicU64],
    claimed: &'a [AtomicU64],
    reach: &'a [usize],
    shared: Shared,
    radius: &'a [f64],
    inv_mass: &'a [f64],
    inv_inertia: &'a [f64],
    /// Every block's share of the pair list, taken once.
    parts: Vec<Mutex<Option<PairPart<'a>>>>,
    /// The walls as the step sees them, and every block's share of their candidates with its
    /// sums, taken with its pairs (none without walls).
    sides: &'a [WallSide],
    wall_jobs: Vec<Mutex<Option<WallJob<'a>>>>,
    /// Block b's deferred list once its pair loop is done, and whether it has been added.
    finished: Vec<OnceLock<&'a [Deferred]>>,
    added: Vec<AtomicBool>,
    /// One range of consecutive blocks per thread, the blocks of each not yet taken for their
    /// pairs, and the next range to hand out (counting down).
    ranges: Vec<(usize, usize)>,
    unclaimed: Vec<Mutex<(usize, usize)>>,
    next_range: AtomicIsize,
}

/// A block's wall candidates and its sums (one per wall).
type WallJob<'a> = (Vec<WallPart<'a>>, &'a mut [WallSum]);

impl<'a, N: NormalLaw, T: TangentialLaw> Sweep<'a, N, T> {
    /// The sweep over `p` for `threads` threads (fewer ranges when there are fewer blocks).
    fn new(
        args: SweepArgs<'a, N, T>,
        p: &'a mut Particles,
        arrays: PairArrays<'a>,
        reach: &'a [usize],
        walls: SweepWalls<'a>,
        workspace: &'a mut Workspace,
        threads: usize,
    ) -> Self {
        let n = p.len();
        let blocks = arrays.block_start.len() - 1;
        assert!(
            blocks == n.div_ceil(BLOCK).max(1) && reach.len() == blocks,
            "the pair list's blocks match the particles"
        );
        let block_start = arrays.block_start;
        let (deferred, progress) = workspace.parts(blocks);
        progress.epoch += 1;
        let epoch = progress.epoch;
        let parts = blocks::split_pairs(arrays, deferred)
            .map(|part| Mutex::new(Some(part)))
            .collect();
        let nw = walls.sides.len();
        let wall_jobs = match nw {
            0 => Vec::new(),
            _ => (walls.parts.into_iter())
                .zip(walls.sums.chunks_mut(nw))
                .map(|job| Mutex::new(Some(job)))
                .collect(),
        };
        let Particles {
            pos,
            vel,
            omega,
            angle,
            force,
            torque,
            radius,
            inv_mass,
            inv_inertia,
            ..
        } = p;
        assert!(
            [
                vel.len(),
                omega.len(),
                angle.len(),
                force.len(),
                torque.len()
            ]
            .iter()
            .chain([radius.len(), inv_mass.len(), inv_inertia.len()].iter())
            .all(|&len| len == n),
            "every particle array has one entry per particle"
        );
        let shared = Shared {
            pos: pos.as_mut_ptr(),
            vel: vel.as_mut_ptr(),
            omega: omega.as_mut_ptr(),
            angle: angle.as_mut_ptr(),
            force: force.as_mut_ptr(),
            torque: torque.as_mut_ptr(),
        };
        let ranges = ranges(block_start, n, threads.min(blocks));
        Self {
            args,
            n,
            blocks,
            epoch,
            drifted: &progress.drifted[..],
            claimed: &progress.claimed[..],
            reach,
            shared,
            radius: &radius[..],
            inv_mass: &inv_mass[..],
            inv_inertia: &inv_inertia[..],
            parts,
            sides: walls.sides,
            wall_jobs,
            finished: (0..blocks).map(|_| OnceLock::new()).collect(),
            added: (0..blocks).map(|_| AtomicBool::new(false)).collect(),
            unclaimed: ranges.iter().map(|&r| Mutex::new(r)).collect(),
            next_range: AtomicIsize::new(ranges.len() as isize),
            ranges,
        }
    }

    /// The particles of block b.
    #[inline]
    fn range(&self, b: usize) -> (usize, usize) {
        (b * BLOCK, ((b + 1) * BLOCK).min(self.n))
    }

    /// The last block whose particles block b's pairs reach.
    #[inline]
    fn last(&self, b: usize) -> usize {
        self.reach[b].clamp(b, self.blocks - 1)
    }

    /// 1–2. Kicks and drifts block b's particles, clearing their forces; returns their largest
    /// |v|². Only the thread that claimed b's drift calls it ([`Sweep::ensure_drifted`]).
    fn drift(&self, b: usize) -> f64 {
        let (shared, args) = (self.shared, &self.args);
        let (lo, hi) = self.range(b);
        let m = hi - lo;
        // SAFETY: block b's range lo..hi is written only here, by the one thread that claimed
        // its drift, and read by nobody before its flag is set below (pair loops wait for it);
        // every array has n entries (asserted in `new`), so the slices end before.
        let max_speed2 = unsafe {
            let (t, ii): (&mut [f64], &[f64]) = if args.rotation {
                (
                    std::slice::from_raw_parts_mut(shared.torque.add(lo), m),
                    &self.inv_inertia[lo..hi],
                )
            } else {
                (&mut [], &[])
            };
            KickArgs {
                x: std::slice::from_raw_parts_mut((shared.pos as *mut f64).add(2 * lo), 2 * m),
                v: std::slice::from_raw_parts_mut((shared.vel as *mut f64).add(2 * lo), 2 * m),
                f: std::slice::from_raw_parts_mut((shared.force as *mut f64).add(2 * lo), 2 * m),
                im: &self.inv_mass[lo..hi],
                w: std::slice::from_raw_parts_mut(shared.omega.add(lo), m),
                a: std::slice::from_raw_parts_mut(shared.angle.add(lo), m),
                t,
                ii,
                dt: args.dt,
                kicks: args.kicks,
            }
            .run(args.encoding)
        };
        self.drifted[b].store(self.epoch, Ordering::Release);
        max_speed2
    }

    /// Block b drifted in this sweep: by this thread if no one has claimed it yet (its |v|²
    /// returned), else by its claimer, who is drifting it now and waits for nothing (0 returned).
    #[inline]
    fn ensure_drifted(&self, b: usize) -> f64 {
        if self.claimed[b].swap(self.epoch, Ordering::AcqRel) != self.epoch {
            self.drift(b)
        } else {
            wait_for(&self.drifted[b], self.epoch);
            0.0
        }
    }

    /// 4b'. Adds block b's deferred list if it is due, returning the largest |F|² it left.
    ///
    /// Into a particle of block c go first c's own pairs, then the shares of the lists that
    /// reach it from the highest source block down (the fixed order of
    /// [`crate::engine::forces`]). So list b is due once the blocks it reaches (b + 1..=last(b))
    /// have finished their own pairs and the lists between (b + 1..last(b)), the only ones that
    /// can reach the same particles before it, are in. Each list is added by the thread that
    /// finished its block, as soon as that holds, or after the sweep ([`Sweep::finish`]).
    fn try_add(&self, b: usize) -> Option<f64> {
        let top = self.last(b);
        let due = (b + 1..=top).all(|c| self.finished[c].get().is_some())
            && (b + 1..top).all(|c| self.added[c].load(Ordering::Acquire));
        if !due {
            return None;
        }
        let list = self.finished[b]
            .get()
            .expect("a block's list is added after its pairs");
        // SAFETY: the list's j were indexed by its block's pair loop (so they are particles:
        // every array has n entries) and lie in blocks b + 1..=top; those blocks' pair loops
        // have finished (their threads no longer touch their forces and torques), every other
        // list that reaches them is either in (b + 1..top, acquired above) or waits for this
        // one (it is below b, and b lies between it and its top).
        let max =
            unsafe { blocks::add_list(list, self.shared.force, self.shared.torque, T::ACTIVE) };
        self.added[b].store(true, Ordering::Release);
        Some(max)
    }

    /// The kick state of block b − 1, for b's pair loop to ask into L2 when `next` (b − 1 is
    /// this thread's to sweep next; so b > 0). Addresses only: a prefetch reads nothing.
    fn kick_state(&self, b: usize, next: bool) -> Ahead {
        if !next || self.n < AHEAD_ON_THREADS_FROM {
            return Ahead::default();
        }
        let shared = self.shared;
        let (lo, hi) = ((b - 1) * BLOCK, b * BLOCK);
        let of = |p: usize, bytes: usize| match p {
            0 => (0, 0), // an array this step does not use
            _ => (p + bytes * lo, p + bytes * hi),
        };
        let spin = |p: usize| if self.args.rotation { p } else { 0 };
        Ahead([
            of(shared.pos as usize, 16),
            of(shared.vel as usize, 16),
            of(shared.force as usize, 16),
            of(shared.omega as usize, 8),
            of(shared.angle as usize, 8),
            of(spin(shared.torque as usize), 8),
            of(self.inv_mass.as_ptr() as usize, 8),
            of(spin(self.inv_inertia.as_ptr() as usize), 8),
        ])
    }

    /// 4a. Block b's wall contacts, once b has drifted in this sweep (the caller has acquired
    /// its flag) and before its pairs.
    fn wall_contacts(&self, b: usize) {
        let Some(job) = self.wall_jobs.get(b) else {
            return;
        };
        let (mut walls, sums) = (job.lock().unwrap_or_else(|e| e.into_inner()))
            .take()
            .expect("every block's wall contacts are claimed once");
        if walls.is_empty() {
            return;
        }
        let shared = self.shared;
        let (lo, hi) = self.range(b);
        let m = hi - lo;
        // SAFETY: block b has drifted in this sweep, so nobody writes its positions, velocities
        // or spins again; its forces and torques are written only by this thread (which took its
        // pairs) until its list is published; the slices end at the block's end.
        let (state, block) = unsafe {
            let state = PairState {
                base: lo,
                pos: std::slice::from_raw_parts(shared.pos.add(lo), m),
                vel: std::slice::from_raw_parts(shared.vel.add(lo), m),
                omega: std::slice::from_raw_parts(shared.omega.add(lo), m),
                radius: &self.radius[lo..hi],
            };
            let force = std::slice::from_raw_parts_mut(shared.force.add(lo), m);
            let torque = std::slice::from_raw_parts_mut(shared.torque.add(lo), m);
            (state, (force, torque))
        };
        let dt = self.args.dt;
        wall_contacts::block_contacts(self.sides, &mut walls, state, block, dt, sums);
    }

    /// 4a–4b. Block b's wall contacts and pairs, once the blocks they reach have drifted (b
    /// itself has: the caller made sure); `next`: b − 1 follows on this thread. Returns whether
    /// a pair was flagged, the largest |v|² of the blocks it drifted and the block's largest
    /// |F|²; publishes b's deferred list.
    fn pair_loop(&self, b: usize, next: bool) -> (bool, f64, f64) {
        let (shared, args) = (self.shared, &self.args);
        let part: PairPart<'a> = self.parts[b]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
            .expect("every block's pairs are claimed once");
        self.wall_contacts(b);
        let (lo, hi) = self.range(b);
        let m = hi - lo;
        let top = self.last(b);
        let max_speed2 = (b + 1..=top)
            .map(|c| self.ensure_drifted(c))
            .fold(0.0, f64::max);
        let end = ((top + 1) * BLOCK).min(self.n);
        // SAFETY: particles lo..end are in blocks b..=top, all drifted in this sweep (flags
        // acquired above): nobody writes their positions, velocities or spins again before the
        // sweep ends. Forces and torques lo..hi are block b's, written only by this thread
        // until its list is published below.
        let list: &'a mut Vec<Deferred> = part.deferred;
        let flagged = unsafe {
            let state = PairState {
                base: lo,
                pos: std::slice::from_raw_parts(shared.pos.add(lo), end - lo),
                vel: std::slice::from_raw_parts(shared.vel.add(lo), end - lo),
                omega: std::slice::from_raw_parts(shared.omega.add(lo), end - lo),
                radius: &self.radius[lo..end],
            };
            let block = Block {
                ahead: self.kick_state(b, next),
                first: lo,
                pairs: part.pairs,
                history: part.history,
                live: part.live,
                pair_force: part.pair_force,
                force: std::slice::from_raw_parts_mut(shared.force.add(lo), m),
                torque: if T::ACTIVE {
                    std::slice::from_raw_parts_mut(shared.torque.add(lo), m)
                } else {
                    &mut []
                },
                deferred: &mut *list,
            };
            let (o, dt) = (args.overlap, args.dt);
            let run_args = (args.normal, args.tangential, state, dt, o.0, o.1);
            block.run_encoded(run_args, args.encoding, args.keep_pair_forces)
        };
        // The block's largest |F| so far, while its forces are in the cache.
        // SAFETY: as above, block b's forces, still this thread's.
        let own = unsafe { std::slice::from_raw_parts(shared.force.add(lo), m) };
        let own_max = max_length2(own, args.encoding);
        // Publish the block's list: its forces are not touched by this thread again.
        let published = self.finished[b].set(list).is_ok();
        debug_assert!(published, "every block is finished once");
        (flagged, max_speed2, own_max)
    }

    /// The next block of range r to take for its pairs: its owner from the top down, a thread
    /// that has run out of ranges from the bottom up. For the owner, also whether the block
    /// below is still its own to take.
    fn take(&self, r: usize, from_top: bool) -> Option<(usize, bool)> {
        let mut left = self.unclaimed[r].lock().unwrap_or_else(|e| e.into_inner());
        if left.0 >= left.1 {
            return None;
        }
        Some(if from_top {
            left.1 -= 1;
            (left.1, left.0 < left.1)
        } else {
            left.0 += 1;
            (left.0 - 1, false)
        })
    }

    /// Block b: drift (unless done), pairs, then the lists due now, from the highest block
    /// down (a list may be due only once those above it are in).
    fn run_block(
        &self,
        (b, next): (usize, bool),
        out: &mut SweepOutcome,
        pending: &mut Vec<usize>,
    ) {
        let own_speed2 = self.ensure_drifted(b);
        let (flagged, speed2, force2) = self.pair_loop(b, next);
        *out = out.merge(SweepOutcome {
            flagged,
            max_speed2: own_speed2.max(speed2),
            max_force2: force2,
        });
        pending.push(b);
        pending.sort_unstable_by(|x, y| y.cmp(x));
        pending.retain(|&p| match self.try_add(p) {
            Some(max) => {
                out.max_force2 = out.max_force2.max(max);
                false
            }
            None => true,
        });
    }

    /// What one thread does: its own ranges from the top one down (first the blocks the ranges
    /// below reach, so that their pair loops need not wait, then every block from the top
    /// down), then the bottoms of the others' ranges.
    fn worker(&self) -> SweepOutcome {
        let mut out = SweepOutcome::default();
        let mut pending: Vec<usize> = Vec::new();
        loop {
            let r = self.next_range.fetch_sub(1, Ordering::Relaxed) - 1;
            if r < 0 {
                break;
            }
            let (lo, hi) = self.ranges[r as usize];
            let reached = (0..lo).map(|b| self.last(b)).max().unwrap_or(0);
            for c in lo..=reached.min(hi - 1) {
                out.max_speed2 = out.max_speed2.max(self.ensure_drifted(c));
            }
            while let Some(block) = self.take(r as usize, true) {
                self.run_block(block, &mut out, &mut pending);
            }
        }
        for r in (0..self.ranges.len()).rev() {
            while let Some(block) = self.take(r, false) {
                self.run_block(block, &mut out, &mut pending);
            }
        }
        out
    }

    /// 4b'. After the workers: the lists still due (those that reach the bottom of a range
    /// above their own), in the fixed order, from the highest block down.
    fn finish(self, out: SweepOutcome) -> SweepOutcome {
        let mut deferred_max = 0.0f64;
        for b in (0..self.blocks).rev() {
            if !self.added[b].load(Ordering::Relaxed) {
                let max = self
                    .try_add(b)
                    .expect("every block has finished: every list is due");
                deferred_max = deferred_max.max(max);
            }
        }
        SweepOutcome {
            max_force2: out.max_force2.max(deferred_max),
            ..out
        }
    }
}
