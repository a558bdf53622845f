//! Stage 4 of the step: contact forces. The pair loop runs over blocks of particles, in parallel,
//! with a summation order that does not depend on the number of threads. (The walls' contacts,
//! added before the pairs, are [`crate::engine::wall_contacts`].)
//!
//! # The pair loop and its fixed order of additions
//! Particles are split into blocks of [`BLOCK`] consecutive indices; the pairs (sorted by i) of
//! block b are those whose i lies in it. One task per block computes its pairs in pair order and
//! adds each force to i at once, and to j at once when j is in the same block. A pair whose j is
//! in a later block (a *cross* pair) leaves its share for j in the block's deferred list, and one
//! sequential pass adds the deferred lists after the loop, from the last block's list down to
//! the first's. So every particle's force is the same sequence of additions — its wall contacts
//! in a world of several blocks ([`crate::engine::wall_contacts`]), its own block's pairs in pair order,
//! then the deferred shares by descending source block, each list in pair order — on one thread
//! or many: results are bit-identical for any thread count. (Descending, because
//! [`crate::engine::fast::sweep`] claims blocks from the last down: there a block's list can be added as
//! soon as its pairs are done and the lists above it are in, while other blocks are still in
//! their pair loops.) Blocks write disjoint slices of the force arrays, so no locks and no
//! atomics are needed; the deferred pass costs as many additions as there are cross pairs, a few
//! per cent once the particles are ordered in space ([`crate::engine::neighbours::spatial_order`]).
//!
//! # What the loop stores
//! Per pair only the contact history, and the force on i on the steps whose results are looked
//! at; everything else a user looks at
//! (overlap, normal force, torques) follows from them and the positions
//! ([`crate::engine::world::World::outcomes`]). A frictionless law leaves torques and the tangential
//! history alone, a law without history (linear) never writes history: each scene pays for the
//! parts it uses (the law is a type parameter, see [`crate::dispatch_law`]). A group of eight
//! pairs none of which touches reads and writes no history unless it holds some
//! ([`crate::engine::neighbours::PairList::live`]; each block's touching pairs come first, so such
//! groups are common): its pairs end their contacts as any non-touching pair does.

// `!(a < b)` on purpose: a NaN takes the not-touching branch, where it is flagged.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;

use crate::engine::blocks::{Block, Deferred, RunArgs};
use crate::model::contact::{self, NormalLaw, PackedHistory, TangentialLaw};

impl Block<'_> {
    #[inline(always)]
    pub(crate) fn run<N: NormalLaw, T: TangentialLaw, const KEEP: bool>(
        self,
        (normal, tangential, state, dt, overlap_limit, flag_overlap): RunArgs<'_, N, T>,
    ) -> bool {
        let (_, base, pos, vel, omega, radius) = state.slices();
        let (first, end) = (self.first, self.first + self.force.len());
        let force = self.force;
        // With friction the torques have the forces' length (one bounds check for both).
        let torque = if T::ACTIVE {
            &mut self.torque[..force.len()]
        } else {
            self.torque
        };
        let mut flagged = false;
        let live = self.live;
        for (k, ((&[i, j], h), pf)) in self
            .pairs
            .iter()
            .zip(self.history.iter_mut())
            .zip(self.pair_force.iter_mut())
            .enumerate()
        {
            let (i, j) = (i as usize, j as usize);
            // Indices into the state arrays (a pair below `base` wraps and fails the check).
            let (si, sj) = (i.wrapping_sub(base), j.wrapping_sub(base));
            let d = pos[si] - pos[sj];
            let (ai, aj) = (radius[si], radius[sj]);
            let reach = ai + aj;
            let dist2 = d.length_squared();
            if !(dist2 < reach * reach) {
                // Not touching (or NaN): the contact and its history end here.
                flagged |= dist2.is_nan();
                if N::HISTORY || T::ACTIVE {
                    *h = PackedHistory::default();
                }
                if KEEP {
                    *pf = DVec2::ZERO;
                }
                continue;
            }
            let dist = dist2.sqrt();
            // Coincident centres (dist = 0) get n = 0, no force: their overlap a_i + a_j is
            // beyond any allowed limit (max_overlap ≤ 1), so the step is flagged and stops.
            let normal_dir = d * (1.0 / fast_max(dist, f64::MIN_POSITIVE));
            let delta = reach - dist;
            // One comparison per pair; the exact test only for the rare deep ones.
            if delta > flag_overlap {
                flagged |= delta > overlap_limit * fast_min(ai, aj);
            }
            let a12 = if normal.needs_a12() {
                contact::reduced_radius(ai, aj)
            } else {
                0.0
            };
            // Lever arms to the middle of the overlap: one contact point for both bodies.
            let (li, lj) = (ai - 0.5 * delta, aj - 0.5 * delta);
            let mut history = h.unpack();
            let c = contact::resolve(
                normal,
                tangential,
                delta,
                normal_dir,
                vel[si] - vel[sj],
                omega[si],
                omega[sj],
                li,
                lj,
                a12,
                dt,
                &mut history,
            );
            if N::HISTORY || T::ACTIVE {
                *h = PackedHistory::pack(history);
                // The group may hold history now (the vector loop reads it then).
                live[k / 8] = 1;
            }
            if KEEP {
                *pf = c.force;
            }
            let torques = (c.torque_i, c.torque_j);
            add_pair::<T>(
                force,
                torque,
                self.deferred,
                (first, end),
                (i, j),
                c.force,
                torques,
            );
        }
        flagged
    }
}

/// Adds a touching pair's force and torques (block `first..end`): to i at once, to j at once
/// when j is in the block, else to j's deferred share — the fixed order of the module doc, the
/// same for the scalar and the vector loop.
#[inline(always)]
pub(crate) fn add_pair<T: TangentialLaw>(
    force: &mut [DVec2],
    torque: &mut [f64],
    deferred: &mut Vec<Deferred>,
    (first, end): (usize, usize),
    (i, j): (usize, usize),
    f: DVec2,
    (torque_i, torque_j): (f64, f64),
) {
    force[i - first] += f;
    if T::ACTIVE {
        torque[i - first] += torque_i;
    }
    if j < end {
        force[j - first] -= f;
        if T::ACTIVE {
            torque[j - first] += torque_j;
        }
    } else {
        deferred.push(Deferred {
            j: j as u32,
            force: -f,
            torque: torque_j,
        });
    }
}

/// min without NaN handling (one instruction; the operands here are finite radii).
#[inline(always)]
pub(crate) fn fast_min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// max without NaN handling (one instruction).
#[inline(always)]
pub(crate) fn fast_max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The deepest pair overlap `(δ/min(a_i, a_j), pair)`: NaN first, then the largest ratio, ties
/// to the lower pair index. O(pairs): called only when the pair loop flagged something.
pub fn worst_pair_overlap(pos: &[DVec2], radius: &[f64], pairs: &[[u32; 2]]) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (k, &[i, j]) in pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let reach = radius[i] + radius[j];
        let dist2 = (pos[i] - pos[j]).length_squared();
        if dist2.is_nan() {
            return (f64::NAN, k);
        }
        if dist2 < reach * reach {
            let ratio = (reach - dist2.sqrt()) / radius[i].min(radius[j]);
            if ratio > worst.0 {
                worst = (ratio, k);
            }
        }
    }
    worst
}
