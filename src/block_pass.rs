//! Stages 1, 2 and 4a of a step in one sweep over the particles: block by block, the first half
//! kick and the drift of the block's particles, then at once the block's pair loop, while its
//! particles are still in the cache.
//!
//! Run separately, the kick–drift pass and the pair loop each bring every particle's state in
//! from memory; beyond the caches (10⁵ disks and more) the pair loop then waits for lines its j
//! side touches first. Swept together, the kick streams a block's state in (sequentially, at the
//! memory's full rate) and the pair loop finds it in L2.
//!
//! # Order, and what it waits for
//! The pairs of block b have i in b and j ≥ i, so they read blocks b..=reach(b) only
//! ([`crate::neighbours::PairList::block_reach`]). Blocks are claimed in descending order: a
//! block's pair loop needs the blocks above it drifted, and they were claimed first, so on one
//! thread nothing waits, and on several a block waits only for the few above it still drifting
//! (the highest block not yet drifted is always being drifted by its claimer, who waits for
//! nothing before drifting: the sweep cannot deadlock).
//!
//! The deferred lists (the shares of pairs whose j is in a later block, [`crate::forces`]) are
//! added from the last block's down to the first's. A block's list may go in once its own pair
//! loop is done and every list above it is in: all its targets' blocks have then finished. So
//! whoever finishes a block adds the lists whose turn has come (one thread at a time; a thread
//! that finds another adding moves on), while other blocks are still in their pair loops, and
//! only the lowest blocks' lists are left for after the sweep — on two threads the sequential
//! pass mostly disappears, on one the targets are still in the cache.
//!
//! Each particle goes through the same operations as in the separate passes — the same kicks
//! and drift ([`crate::integrate`]), the same pair loop with its fixed order of additions and the
//! same deferred shares in the same order ([`crate::forces`]) — so the results are bit-identical
//! to them and to any thread count. What the sweep cannot do is rebuild the neighbour list
//! between the drift and the forces: [`crate::world::World`] uses it only on steps where a bound
//! on the drift proves that no rebuild is due, and only over several blocks (two threads −5 to
//! −15 % at 5·10⁴–10⁶ disks; one thread about −5 %).

use std::sync::atomic::{AtomicIsize, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

use glam::DVec2;
use rayon::prelude::*;

use crate::contact::{NormalLaw, TangentialLaw};
use crate::forces::{self, Block, Deferred, Encoding, PairArrays, PairPart, PairState, BLOCK};
use crate::integrate::KickArgs;
use crate::particles::Particles;

/// What a sweep found.
#[derive(Clone, Copy, Debug, Default)]
pub struct SweepOutcome {
    /// A pair overlapped beyond the limit or had a position that is not finite.
    pub flagged: bool,
    /// The largest |v(t+Δt/2)|² after the kicks, m²/s² (as [`crate::integrate::kick_drift`]).
    pub max_speed2: f64,
    /// The largest |F|² over the particles' forces after their own block's pairs and the
    /// deferred shares, N² (NaN ignored, as in `max_speed2`): wall forces and gravity are still
    /// to come, so the caller takes those into its bound.
    pub max_force2: f64,
}

impl SweepOutcome {
    fn merge(self, other: Self) -> Self {
        Self {
            flagged: self.flagged | other.flagged,
            max_speed2: self.max_speed2.max(other.max_speed2),
            max_force2: self.max_force2.max(other.max_force2),
        }
    }
}

/// The largest |f|² of `forces`, N² (NaN ignored), in eight lanes the compiler vectorises: a
/// maximum does not depend on the order it is taken in.
pub fn max_length2(forces: &[DVec2]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = forces.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (m, f) in lanes.iter_mut().zip(chunk) {
            let x = f.length_squared();
            *m = if x > *m { x } else { *m };
        }
    }
    let tail = rest.iter().map(|f| f.length_squared());
    lanes.into_iter().chain(tail).fold(0.0, f64::max)
}

/// Per block, the sweep in which its particles drifted (`epoch`: sweeps so far). Kept between
/// sweeps so that no sweep allocates or clears flags.
#[derive(Debug, Default)]
pub struct Progress {
    epoch: u64,
    drifted: Vec<AtomicU64>,
}

impl Progress {
    /// Flags for `blocks` blocks (new ones have drifted in no sweep).
    pub(crate) fn resize(&mut self, blocks: usize) {
        self.drifted.resize_with(blocks, AtomicU64::default);
    }
}

impl Clone for Progress {
    /// A fresh record (the flags belong to the sweeps of the world they were made for).
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// The particle arrays the sweep writes, as pointers shared by the threads. Every block's
/// range is written by the thread that claimed the block and read by others only after its
/// drift flag is set (module doc; the safety comments below say where).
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
}

/// Stages 1, 2 and 4a for all particles, block by block (module doc): kick and drift, then the
/// pair forces added into the forces and torques the kick cleared, then the deferred shares.
/// `reach` is the pair list's [`crate::neighbours::PairList::block_reach`].
pub fn sweep<N: NormalLaw, T: TangentialLaw>(
    args: SweepArgs<'_, N, T>,
    p: &mut Particles,
    arrays: PairArrays<'_>,
    reach: &[usize],
    scratch: &mut forces::Scratch,
) -> SweepOutcome {
    let n = p.len();
    let blocks = arrays.block_start.len() - 1;
    assert!(
        blocks == n.div_ceil(BLOCK).max(1) && reach.len() == blocks,
        "the pair list's blocks match the particles"
    );
    let (deferred, progress) = scratch.parts(blocks);
    progress.epoch += 1;
    let epoch = progress.epoch;
    let drifted = &progress.drifted[..];
    // Every block's share of the pair list, claimed once.
    let parts: Vec<_> = forces::split_pairs(arrays, deferred)
        .map(|part| Mutex::new(Some(part)))
        .collect();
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
    let (radius, inv_mass, inv_inertia) = (&radius[..], &inv_mass[..], &inv_inertia[..]);
    let encoding = Encoding::current();
    // 4a'. The deferred lists, from the last block's down (the fixed order of
    // [`crate::forces`]): each block publishes its list once its own pairs are done, and
    // whoever finishes a block adds the lists whose turn has come, one adder at a time.
    let finished: Vec<OnceLock<&[Deferred]>> = (0..blocks).map(|_| OnceLock::new()).collect();
    let next_list = Mutex::new(blocks as isize - 1);
    let add_lists = |next: &mut isize| -> f64 {
        let shared: Shared = shared;
        let mut max = 0.0f64;
        while *next >= 0 {
            let Some(list) = finished[*next as usize].get() else {
                break;
            };
            // SAFETY: a list's j were indexed by its block's pair loop (so they are particles:
            // every array has n entries, asserted above) and lie in blocks above its own; every
            // list above this one was added, each after its block had finished (published):
            // those blocks' threads no longer touch their forces and torques, and the adders
            // take turns (the mutex).
            max =
                max.max(unsafe { forces::add_list(list, shared.force, shared.torque, T::ACTIVE) });
            *next -= 1;
        }
        max
    };
    let block = |b: usize| -> SweepOutcome {
        let shared: Shared = shared; // the whole struct (Sync), not its fields
        let part: PairPart<'_> = parts[b]
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take()
            .expect("every block is claimed once");
        let (lo, hi) = (b * BLOCK, ((b + 1) * BLOCK).min(n));
        let m = hi - lo;
        // 1–2. Kick and drift the block's particles, clearing their forces.
        // SAFETY: block b's range lo..hi is written only here, by its one claimer, and read by
        // nobody before its flag is set below (pair loops wait for it); the slices end before.
        let max_speed2 = unsafe {
            let (t, ii): (&mut [f64], &[f64]) = if args.rotation {
                (
                    std::slice::from_raw_parts_mut(shared.torque.add(lo), m),
                    &inv_inertia[lo..hi],
                )
            } else {
                (&mut [], &[])
            };
            KickArgs {
                x: std::slice::from_raw_parts_mut((shared.pos as *mut f64).add(2 * lo), 2 * m),
                v: std::slice::from_raw_parts_mut((shared.vel as *mut f64).add(2 * lo), 2 * m),
                f: std::slice::from_raw_parts_mut((shared.force as *mut f64).add(2 * lo), 2 * m),
                im: &inv_mass[lo..hi],
                w: std::slice::from_raw_parts_mut(shared.omega.add(lo), m),
                a: std::slice::from_raw_parts_mut(shared.angle.add(lo), m),
                t,
                ii,
                dt: args.dt,
                kicks: args.kicks,
            }
            .run(encoding)
        };
        drifted[b].store(epoch, Ordering::Release);
        // 4a. The block's pairs, once the blocks they reach have drifted.
        let last = reach[b].clamp(b, blocks - 1);
        for flag in &drifted[b + 1..=last] {
            wait_for(flag, epoch);
        }
        let end = ((last + 1) * BLOCK).min(n);
        // SAFETY: particles lo..end are in blocks b..=last, all drifted in this sweep (flags
        // acquired above): nobody writes their positions, velocities or spins again before the
        // sweep ends. Forces and torques lo..hi are block b's, written only by this thread.
        let list: &mut Vec<Deferred> = part.deferred;
        let flagged = unsafe {
            let state = PairState {
                base: lo,
                pos: std::slice::from_raw_parts(shared.pos.add(lo), end - lo),
                vel: std::slice::from_raw_parts(shared.vel.add(lo), end - lo),
                omega: std::slice::from_raw_parts(shared.omega.add(lo), end - lo),
                radius: &radius[lo..end],
            };
            let block = Block {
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
            block.run_encoded(run_args, encoding, args.keep_pair_forces)
        };
        // The block's largest |F| so far, while its forces are in the cache.
        // SAFETY: as above, block b's forces.
        let own_max = max_length2(unsafe { std::slice::from_raw_parts(shared.force.add(lo), m) });
        // Publish the block's list (its forces are not touched by this thread again) and add
        // the lists that are due, unless another thread is adding them now.
        let published = finished[b].set(list).is_ok();
        debug_assert!(published, "every block is finished once");
        let added = match next_list.try_lock() {
            Ok(mut next) => add_lists(&mut next),
            Err(_) => 0.0,
        };
        SweepOutcome {
            flagged,
            max_speed2,
            max_force2: own_max.max(added),
        }
    };
    let next = AtomicIsize::new(blocks as isize);
    let claim_all = || {
        let mut out = SweepOutcome::default();
        loop {
            let b = next.fetch_sub(1, Ordering::Relaxed) - 1;
            if b < 0 {
                return out;
            }
            out = out.merge(block(b as usize));
        }
    };
    let threads = rayon::current_num_threads().min(blocks);
    let out = if threads <= 1 {
        claim_all()
    } else {
        (0..threads)
            .into_par_iter()
            .map(|_| claim_all())
            .reduce(SweepOutcome::default, SweepOutcome::merge)
    };
    drop(parts);
    // 4a'. The lists still due (the lowest blocks', or all of them when the adder was busy).
    let mut next = next_list.into_inner().unwrap_or_else(|e| e.into_inner());
    let deferred_max = add_lists(&mut next);
    assert!(next < 0, "every block's deferred list was added");
    SweepOutcome {
        max_force2: out.max_force2.max(deferred_max),
        ..out
    }
}

/// Waits until block `flag` has drifted in sweep `epoch` (its claimer is drifting it now).
fn wait_for(flag: &AtomicU64, epoch: u64) {
    let mut spins = 0u32;
    while flag.load(Ordering::Acquire) != epoch {
        if spins < 128 {
            std::hint::spin_loop();
            spins += 1;
        } else {
            std::thread::yield_now();
        }
    }
}
