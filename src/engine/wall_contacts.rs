//! Stage 4a: the contacts of the particles with the walls, block by block.
//!
//! A wall is a body of infinite mass and radius (the contact point on the wall, a12 = 2a); its
//! candidates are the particles within reach at the last neighbour build, sorted by index, each
//! with its contact history. The contacts of a block's particles are worked out together, block
//! by block ([`forces::BLOCK`]), before the block's pairs: in the sweep ([`crate::engine::fast::sweep`])
//! by the thread that does the block's pair loop, right after the block's drift, while its
//! particles are in that core's cache; in the separate passes (a step that rebuilds the
//! neighbour list, or one [`crate::engine::world::World::step`]) in the same order on one thread. A
//! world of one block never sweeps: it adds its walls' contacts after its pairs, as every world
//! did before (so the paper's 1950-disk runs keep their trajectories bit for bit).
//!
//! Order, and what it buys. Into a particle's force (in a world of several blocks) go first its
//! wall contacts (wall by wall), then its own block's pairs, then the deferred shares, then
//! gravity ([`crate::engine::forces`] gives the rest of that order). A wall's force, virial and deepest contact are summed per block in
//! candidate order, and the blocks' sums then in block order: the same additions for any number
//! of threads and on both paths, so results stay bit-identical. Worked out in the sweep, a
//! block's wall contacts find its state in the cache, and no serial pass after the sweep keeps
//! one thread waiting for the other (measured: benches/LOG.md). A scene without walls pays
//! nothing here.

// `!(a < b)` on purpose: a NaN takes the not-touching branch, where it is flagged.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;

use crate::engine::blocks::{PairState, BLOCK};
use crate::model::contact::{self, ContactHistory, ContactLaw, NormalLaw, TangentialLaw};
use crate::model::walls::Wall;

/// What a wall's contacts with some of its candidates add up to.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WallSum {
    /// Force of the particles on the wall, N (minus the sum of the forces on the particles).
    pub force: DVec2,
    /// Σ (r_p − c) ⊗ f_p (xx, zz, xz), N m ([`Wall::virial`]).
    pub virial: [f64; 3],
    /// The deepest contact (δ/a, particle): the largest ratio, the first one on ties; NaN (the
    /// last such candidate) when a state was not finite.
    pub worst: (f64, u32),
}

impl WallSum {
    /// `self` followed by the contacts of `later` (candidates of higher index): the same
    /// result as one pass over both, up to the rounding of the sums (fixed by the block order).
    pub fn then(self, later: WallSum) -> WallSum {
        let worst = if later.worst.0.is_nan() || later.worst.0 > self.worst.0 {
            later.worst
        } else {
            self.worst
        };
        WallSum {
            force: self.force + later.force,
            virial: [
                self.virial[0] + later.virial[0],
                self.virial[1] + later.virial[1],
                self.virial[2] + later.virial[2],
            ],
            worst,
        }
    }
}

/// A wall as a step's contacts see it: after the wall has moved for the step.
#[derive(Clone, Copy, Debug)]
pub struct WallSide {
    /// Unit normal into the domain.
    pub normal: DVec2,
    /// The wall's velocity, m/s (half-step value).
    pub velocity: DVec2,
    /// The wall's line: the points x with x·normal = plane, m.
    pub plane: f64,
    /// The wall–particle law.
    pub law: ContactLaw,
}

impl WallSide {
    /// The wall `w` now.
    pub fn of(w: &Wall) -> Self {
        Self {
            normal: w.normal,
            velocity: w.velocity * w.normal,
            plane: w.origin.dot(w.normal) + w.offset,
            law: w.law,
        }
    }
}

/// The candidates of one wall in one block and their histories.
pub struct WallPart<'a> {
    /// Which wall (index into the world's walls).
    pub wall: usize,
    pub candidates: &'a [u32],
    pub history: &'a mut [ContactHistory],
}

/// Every wall's candidates cut at the block boundaries: `parts[b]` holds block b's candidates
/// of each wall that has some there, in wall order (no entries at all without walls).
pub fn split_by_block(walls: &mut [Wall], blocks: usize) -> Vec<Vec<WallPart<'_>>> {
    if walls.is_empty() {
        return Vec::new();
    }
    let mut parts: Vec<Vec<WallPart<'_>>> = (0..blocks).map(|_| Vec::new()).collect();
    for (k, w) in walls.iter_mut().enumerate() {
        let (mut candidates, mut history) = (&w.candidates[..], &mut w.history[..]);
        while let Some(&first) = candidates.first() {
            let b = (first as usize / BLOCK).min(blocks - 1);
            let end = ((b + 1) * BLOCK) as u32;
            let m = match b + 1 == blocks {
                true => candidates.len(),
                false => candidates.partition_point(|&c| c < end),
            };
            let (c, c_rest) = candidates.split_at(m);
            let (h, h_rest) = std::mem::take(&mut history).split_at_mut(m);
            parts[b].push(WallPart {
                wall: k,
                candidates: c,
                history: h,
            });
            (candidates, history) = (c_rest, h_rest);
        }
    }
    parts
}

/// The contacts of one block's particles with the walls (`parts`: the block's share of each
/// wall, in wall order; `state` from the block's first particle on): forces and torques added
/// into `force`/`torque` (the block's; torques only with friction), each wall's sums over the
/// block written to `sums[wall]` (others untouched).
pub fn block_contacts(
    sides: &[WallSide],
    parts: &mut [WallPart<'_>],
    state: PairState<'_>,
    (force, torque): (&mut [DVec2], &mut [f64]),
    dt: f64,
    sums: &mut [WallSum],
) {
    for part in parts.iter_mut() {
        let side = &sides[part.wall];
        let block = (&mut *force, &mut *torque);
        sums[part.wall] = crate::dispatch_law!(side.law, |n, t| contacts(
            n, t, side, part, state, block, dt
        ));
    }
}

/// The contacts of one wall with some of its candidates, all in `state`'s particles (and in
/// `force`/`torque`, which start at the same particle).
fn contacts<N: NormalLaw, T: TangentialLaw>(
    normal: &N,
    tangential: &T,
    side: &WallSide,
    part: &mut WallPart<'_>,
    state: PairState<'_>,
    (force, torque): (&mut [DVec2], &mut [f64]),
    dt: f64,
) -> WallSum {
    let n = side.normal;
    let mut sum = WallSum::default();
    for (&ci, h) in part.candidates.iter().zip(part.history.iter_mut()) {
        let c = ci as usize - state.base;
        let a = state.radius[c];
        let dist = state.pos[c].dot(n) - side.plane;
        let delta = a - dist;
        if !(delta > 0.0) {
            if delta.is_nan() {
                sum.worst = (f64::NAN, ci);
            }
            *h = ContactHistory::default();
            continue;
        }
        if delta / a > sum.worst.0 {
            sum.worst = (delta / a, ci);
        }
        // The wall as a body of infinite mass and radius: a12 = 2a, contact point on the wall.
        let out = contact::resolve(
            normal,
            tangential,
            delta,
            n,
            state.vel[c] - side.velocity,
            state.omega[c],
            0.0,
            dist,
            0.0,
            2.0 * a,
            dt,
            h,
        );
        force[c] += out.force;
        if T::ACTIVE {
            torque[c] += out.torque_i;
        }
        sum.force -= out.force;
        let l = dist * n; // r_p − c
        sum.virial[0] += l.x * out.force.x;
        sum.virial[1] += l.y * out.force.y;
        sum.virial[2] += 0.5 * (l.x * out.force.y + l.y * out.force.x);
    }
    sum
}

/// The walls' sums of a step, per block in block order (`sums[b][wall]`), into the walls.
pub fn finish<'a>(walls: &mut [Wall], sums: impl Iterator<Item = &'a [WallSum]>) {
    let mut total = vec![WallSum::default(); walls.len()];
    for block in sums {
        for (t, s) in total.iter_mut().zip(block) {
            *t = t.then(*s);
        }
    }
    for (w, t) in walls.iter_mut().zip(total) {
        w.force = t.force;
        w.virial = t.virial;
        w.worst_overlap = t.worst;
    }
}
