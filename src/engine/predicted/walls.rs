//! Stage 4a of the predicted scheme: the walls' contacts, each through [`contact::advance`] with
//! both ends of the step (the wall's plane at t is its plane now less its half-step velocity
//! times Δt; its velocity at t is 2 v_w(t + Δt/2) − ṽ_w). Block by block on this thread, in the
//! order of [`crate::engine::wall_contacts`]; the switches go to the work's wall list.

use glam::DVec2;

use super::contact::{self, Ends};
use super::pairs::State;
use super::{Switch, Work};
use crate::engine::blocks::BLOCK;
use crate::engine::wall_contacts::{self, WallSide, WallSum};
use crate::model::contact::{ContactHistory, NormalLaw, TangentialLaw};
use crate::model::walls::Wall;

/// Every wall's contacts: forces and torques added into `force`/`torque`, the walls' sums
/// (force on the wall, virial, worst overlap) written to the walls, switches listed. The same
/// split by block and the same sums as the reference ([`wall_contacts::split_by_block`],
/// [`wall_contacts::finish`]).
pub fn wall_contacts(
    walls: &mut [Wall],
    s: State<'_>,
    (force, torque): (&mut [DVec2], &mut [f64]),
    work: &mut Work,
    dt: f64,
) {
    work.wall_switches.clear();
    let nw = walls.len();
    if nw == 0 {
        return;
    }
    let blocks = s.pos.len().div_ceil(BLOCK).max(1);
    // Each wall now: its side, half-step and predicted velocity.
    let sides: Vec<(WallSide, f64, f64)> = walls
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let predicted = work.wall_velocity.get(k).copied().unwrap_or(w.velocity);
            (WallSide::of(w), w.velocity, predicted)
        })
        .collect();
    let mut sums = vec![WallSum::default(); blocks * nw];
    let mut parts = wall_contacts::split_by_block(walls, blocks);
    for (part, sum) in parts.iter_mut().zip(sums.chunks_mut(nw)) {
        for p in part.iter_mut() {
            let (side, half, predicted) = &sides[p.wall];
            sum[p.wall] = crate::dispatch_law!(side.law, |nl, tl| contacts(
                nl,
                tl,
                (side, *half, *predicted, p.wall),
                (p.candidates, &mut *p.history),
                s,
                (&mut *force, &mut *torque),
                &mut work.wall_switches,
                dt
            ));
        }
    }
    drop(parts);
    wall_contacts::finish(walls, sums.chunks(nw));
}

#[allow(clippy::too_many_arguments)]
fn contacts<N: NormalLaw, T: TangentialLaw>(
    nl: &N,
    tl: &T,
    (side, half, predicted, wall): (&WallSide, f64, f64, usize),
    (candidates, history): (&[u32], &mut [ContactHistory]),
    s: State<'_>,
    (force, torque): (&mut [DVec2], &mut [f64]),
    switches: &mut Vec<Switch>,
    dt: f64,
) -> WallSum {
    let n = side.normal;
    let mut sum = WallSum::default();
    // The wall's plane and velocity at t.
    let plane0 = side.plane - half * dt;
    let v_wall = [(2.0 * half - predicted) * n, half * n, predicted * n];
    for (&ci, h) in candidates.iter().zip(history.iter_mut()) {
        let c = ci as usize;
        let a = s.radius[c];
        let dist1 = s.pos[c].dot(n) - side.plane;
        let dist0 = (s.pos[c] - s.vel[c] * dt).dot(n) - plane0;
        let (d0, d1) = (a - dist0, a - dist1);
        if d1.is_nan() {
            sum.worst = (f64::NAN, ci);
        }
        if !(d1 > 0.0) && !(d0 > 0.0) {
            *h = ContactHistory::default();
            continue;
        }
        if d1 / a > sum.worst.0 {
            sum.worst = (d1 / a, ci);
        }
        let (vh, vp) = (s.vel[c], s.pred_vel[c]);
        let (wh, wp) = (s.omega[c], s.pred_omega[c]);
        let e = Ends {
            delta: [d0, d1],
            normal: [n, n],
            v_rel: [2.0 * vh - vp - v_wall[0], vh - v_wall[1], vp - v_wall[2]],
            omega: [(2.0 * wh - wp, 0.0), (wh, 0.0), (wp, 0.0)],
            radii: (a, 0.0),
            wall: true,
            a12: 2.0 * a,
        };
        let (out, located) = contact::advance(nl, tl, &e, dt, h);
        if let Some(l) = located {
            switches.push(Switch::new(ci, Switch::WALL + wall as u32, l));
        }
        if !(d1 > 0.0) {
            *h = ContactHistory::default();
            continue;
        }
        force[c] += out.force;
        if T::ACTIVE {
            torque[c] += out.torque_i;
        }
        sum.force -= out.force;
        let l = dist1 * n;
        sum.virial[0] += l.x * out.force.x;
        sum.virial[1] += l.y * out.force.y;
        sum.virial[2] += 0.5 * (l.x * out.force.y + l.y * out.force.x);
    }
    sum
}
