//! Stage 4b of the predicted scheme: the pair loop, block by block with the reference loop's
//! fixed order of additions ([`crate::engine::forces`]), each pair through [`contact::advance`]
//! with both ends of the step. The switches found are listed per block, in pair order, and
//! applied after the loop in block order, so the result is the same for any thread count.

// `!(a < b)` on purpose: a NaN takes the not-touching branch, where it is flagged.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;

use super::contact::{self, Ends};
use super::{Switch, Work};
use crate::engine::blocks::{self, PairArrays, BLOCK};
use crate::engine::forces::{add_pair, fast_max, fast_min};
use crate::model::contact::{reduced_radius, NormalLaw, PackedHistory, TangentialLaw};

/// The particle state the predicted pair loop reads.
#[derive(Clone, Copy)]
pub struct State<'a> {
    /// Positions at t + Δt, m.
    pub pos: &'a [DVec2],
    /// Half-step velocities, m/s.
    pub vel: &'a [DVec2],
    /// Predicted velocities at t + Δt, m/s.
    pub pred_vel: &'a [DVec2],
    /// Half-step spins, rad/s.
    pub omega: &'a [f64],
    /// Predicted spins at t + Δt, rad/s.
    pub pred_omega: &'a [f64],
    /// Radii, m.
    pub radius: &'a [f64],
}

/// The kinematics of pair (i, j) at both ends of the step, from the state at t + Δt and the
/// separations `d1` = x_i − x_j at t + Δt and `d0` at t.
#[inline(always)]
fn ends(s: &State<'_>, (i, j): (usize, usize), (d0, d1): (DVec2, DVec2), a12: f64) -> (Ends, f64) {
    let vh = s.vel[i] - s.vel[j];
    let vp = s.pred_vel[i] - s.pred_vel[j];
    let (ai, aj) = (s.radius[i], s.radius[j]);
    let reach = ai + aj;
    let (r0, r1) = (d0.length(), d1.length());
    let wh = (s.omega[i], s.omega[j]);
    let wp = (s.pred_omega[i], s.pred_omega[j]);
    let e = Ends {
        delta: [reach - r0, reach - r1],
        normal: [
            d0 * (1.0 / fast_max(r0, f64::MIN_POSITIVE)),
            d1 * (1.0 / fast_max(r1, f64::MIN_POSITIVE)),
        ],
        // v(t) = 2 v(t + Δt/2) − ṽ(t + Δt).
        v_rel: [2.0 * vh - vp, vh, vp],
        omega: [(2.0 * wh.0 - wp.0, 2.0 * wh.1 - wp.1), wh, wp],
        radii: (ai, aj),
        wall: false,
        a12,
    };
    (e, r1)
}

/// One block's pairs: forces added (the reference order), switches listed. Returns whether a
/// pair was flagged (overlap beyond the limit, or not finite).
#[allow(clippy::too_many_arguments)]
fn run_block<N: NormalLaw, T: TangentialLaw>(
    nl: &N,
    tl: &T,
    s: State<'_>,
    part: blocks::PairPart<'_>,
    (first, force, torque): (usize, &mut [DVec2], &mut [f64]),
    switches: &mut Vec<Switch>,
    dt: f64,
    (overlap_limit, flag_overlap): (f64, f64),
    keep: bool,
) -> bool {
    let end = first + force.len();
    let mut flagged = false;
    let blocks::PairPart {
        pairs,
        history,
        live,
        pair_force,
        deferred,
    } = part;
    switches.clear();
    for (k, ((&[i, j], h), pf)) in pairs
        .iter()
        .zip(history.iter_mut())
        .zip(pair_force.iter_mut())
        .enumerate()
    {
        let (i, j) = (i as usize, j as usize);
        let (ai, aj) = (s.radius[i], s.radius[j]);
        let reach = ai + aj;
        let d1 = s.pos[i] - s.pos[j];
        let dist2 = d1.length_squared();
        let d0 = d1 - (s.vel[i] - s.vel[j]) * dt;
        // Apart at both ends: nothing (the common case, one more length than the reference).
        if !(dist2 < reach * reach) && !(d0.length_squared() < reach * reach) {
            flagged |= dist2.is_nan();
            if N::HISTORY || T::ACTIVE {
                *h = PackedHistory::default();
            }
            if keep {
                *pf = DVec2::ZERO;
            }
            continue;
        }
        let a12 = match nl.needs_a12() {
            true => reduced_radius(ai, aj),
            false => 0.0,
        };
        let (e, dist) = ends(&s, (i, j), (d0, d1), a12);
        let delta = reach - dist;
        if delta > flag_overlap {
            flagged |= delta > overlap_limit * fast_min(ai, aj);
        }
        let mut history = h.unpack();
        let (c, located) = contact::advance(nl, tl, &e, dt, &mut history);
        if let Some(l) = located {
            switches.push(Switch::new(i as u32, j as u32, l));
        }
        let touching = delta > 0.0;
        if N::HISTORY || T::ACTIVE {
            *h = match touching {
                true => PackedHistory::pack(history),
                false => PackedHistory::default(),
            };
            live[k / 8] = 1;
        }
        if keep {
            *pf = c.force;
        }
        if touching {
            add_pair::<T>(
                force,
                torque,
                deferred,
                (first, end),
                (i, j),
                c.force,
                (c.torque_i, c.torque_j),
            );
        }
    }
    flagged
}

/// All pair forces of the predicted scheme added into `force`/`torque` (cleared on entry), the
/// deferred shares included; the switches are in `work.switches[..blocks]`.
#[allow(clippy::too_many_arguments)]
pub fn pair_forces<N: NormalLaw, T: TangentialLaw>(
    nl: &N,
    tl: &T,
    s: State<'_>,
    arrays: PairArrays<'_>,
    force: &mut [DVec2],
    torque: &mut [f64],
    work: &mut Work,
    dt: f64,
    limits: (f64, f64),
    keep: bool,
) -> bool {
    let blocks = arrays.block_start.len() - 1;
    assert!(
        s.pos.len() <= force.len() && (!T::ACTIVE || torque.len() == force.len()),
        "the pair state and the forces cover the same particles"
    );
    work.deferred.resize_with(blocks, Vec::new);
    work.switches.resize_with(blocks, Vec::new);
    let mut tasks = Vec::with_capacity(blocks);
    let parts = blocks::split_pairs(arrays, &mut work.deferred);
    let slices = blocks::split_forces(&mut *force, &mut *torque, T::ACTIVE);
    for ((b, (part, (f, t))), list) in parts.zip(slices).enumerate().zip(work.switches.iter_mut()) {
        tasks.push((b * BLOCK, part, f, t, list));
    }
    let run =
        |(first, part, f, t, list): (usize, _, &mut [DVec2], &mut [f64], &mut Vec<Switch>)| {
            run_block(nl, tl, s, part, (first, f, t), list, dt, limits, keep)
        };
    let flagged = blocks::any_flagged(tasks, run);
    // SAFETY: every j indexes the whole world's state, which the forces and torques cover
    // (asserted above), borrowed mutably here.
    unsafe { blocks::add_deferred(&work.deferred, force, torque, T::ACTIVE) };
    flagged
}
