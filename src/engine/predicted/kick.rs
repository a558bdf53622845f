//! Stages 1–2 of the predicted scheme: the first half kick (two when the previous step's second
//! is pending), the predicted velocities ṽ(t + Δt) = v(t + Δt/2) + F(t)/m·Δt/2 and
//! ω̃ = ω(t + Δt/2) + τ(t)/I·Δt/2, the drift, and the forces cleared for stage 4.

use glam::DVec2;
use rayon::prelude::*;

use super::Work;
use crate::engine::integrate::MIN_LEN;
use crate::model::particles::Particles;

/// Returns the largest |v(t + Δt/2)|², m²/s².
pub fn kick_drift(p: &mut Particles, work: &mut Work, dt: f64, rotation: bool, kicks: u32) -> f64 {
    let n = p.len();
    debug_assert!(p.torque.len() == n && p.inv_inertia.len() == n);
    let h = 0.5 * dt;
    work.vel.resize(n, DVec2::ZERO);
    work.omega.resize(n, 0.0);
    let translate =
        |((((x, v), f), im), pv): ((((&mut DVec2, &mut DVec2), &mut DVec2), &f64), &mut DVec2)| {
            let dv = *f * (im * h);
            if kicks == 2 {
                *v += dv;
            }
            *v += dv;
            *pv = *v + dv;
            *f = DVec2::ZERO;
            *x += *v * dt;
            v.length_squared()
        };
    let max_speed2 = if rayon::current_num_threads() == 1 {
        p.pos
            .iter_mut()
            .zip(p.vel.iter_mut())
            .zip(p.force.iter_mut())
            .zip(&p.inv_mass)
            .zip(work.vel.iter_mut())
            .map(translate)
            .fold(0.0, f64::max)
    } else {
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.force.par_iter_mut())
            .zip(p.inv_mass.par_iter())
            .zip(work.vel.par_iter_mut())
            .with_min_len(MIN_LEN)
            .map(translate)
            .reduce(|| 0.0, f64::max)
    };
    // Rotation: without friction there are no torques, ω̃ = ω.
    let spin = |((((w, a), t), ii), pw): ((((&mut f64, &mut f64), &mut f64), &f64), &mut f64)| {
        if rotation {
            let dw = *t * ii * h;
            if kicks == 2 {
                *w += dw;
            }
            *w += dw;
            *pw = *w + dw;
            *t = 0.0;
        } else {
            *pw = *w;
        }
        *a += *w * dt;
    };
    if rayon::current_num_threads() == 1 {
        p.omega
            .iter_mut()
            .zip(p.angle.iter_mut())
            .zip(p.torque.iter_mut())
            .zip(&p.inv_inertia)
            .zip(work.omega.iter_mut())
            .for_each(spin);
    } else {
        p.omega
            .par_iter_mut()
            .zip(p.angle.par_iter_mut())
            .zip(p.torque.par_iter_mut())
            .zip(p.inv_inertia.par_iter())
            .zip(work.omega.par_iter_mut())
            .with_min_len(MIN_LEN)
            .for_each(spin);
    }
    max_speed2
}
