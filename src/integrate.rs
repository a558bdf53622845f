//! Time integration: velocity Verlet (kick–drift–kick) for translation and rotation.
//!
//! Step n → n+1: v += F/m·Δt/2; x += v·Δt; forces at x(t+Δt) with the half-step velocity
//! v(t+Δt/2) in the dashpots; v += F/m·Δt/2. This is MercuryDPM's
//! integrateBefore/AfterForceComputation scheme, second order for smooth forces, and the scheme
//! for which the stability bound ω0·Δt < 2(√(1+ζ²) − ζ) of contact-model.md §4.7 holds.

use glam::DVec2;
use rayon::prelude::*;

use crate::particles::Particles;

const MIN_LEN: usize = 4096;

/// Stages 1–2 in one pass over the particles: the first half kick v += F/m·Δt/2 (ω += τ/I·Δt/2
/// when `rotation`) and the drift x += v·Δt, θ += ω·Δt. The forces (torques when `rotation`)
/// are cleared in the same pass for stage 4 to add into. Returns the largest squared speed
/// |v(t+Δt/2)|² (so no particle moved more than its root times Δt). The same operations as a
/// separate kick and drift, so the result is identical; only the memory traffic is less.
/// `kicks` = 2 applies the previous step's second half kick first (the same addition, in the
/// same pass).
pub fn kick_drift(p: &mut Particles, dt: f64, rotation: bool, kicks: u32) -> f64 {
    let h = 0.5 * dt;
    let move2 = |(((x, v), f), im): Translate<'_>| {
        let dv = *f * (im * h);
        if kicks == 2 {
            *v += dv;
        }
        *v += dv;
        *f = DVec2::ZERO;
        *x += *v * dt;
        v.length_squared()
    };
    let max_speed2 = translate(p, move2);
    let angle = |(a, w): (&mut f64, &f64)| *a += w * dt;
    if rotation {
        let spin = |(((w, t), ii), a): (((&mut f64, &mut f64), &f64), &mut f64)| {
            let dw = *t * ii * h;
            if kicks == 2 {
                *w += dw;
            }
            *w += dw;
            *t = 0.0;
            *a += *w * dt;
        };
        if rayon::current_num_threads() == 1 {
            p.omega
                .iter_mut()
                .zip(p.torque.iter_mut())
                .zip(&p.inv_inertia)
                .zip(p.angle.iter_mut())
                .for_each(spin);
        } else {
            p.omega
                .par_iter_mut()
                .zip(p.torque.par_iter_mut())
                .zip(p.inv_inertia.par_iter())
                .zip(p.angle.par_iter_mut())
                .with_min_len(MIN_LEN)
                .for_each(spin);
        }
    } else if rayon::current_num_threads() == 1 {
        p.angle.iter_mut().zip(&p.omega).for_each(angle);
    } else {
        p.angle
            .par_iter_mut()
            .zip(p.omega.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(angle);
    }
    max_speed2
}

/// The largest squared distance of a particle from its position in `reference`, m² (∞ when
/// `reference` does not cover every particle). A maximum: the same for any split over threads.
pub fn max_displacement2(pos: &[DVec2], reference: &[DVec2]) -> f64 {
    if reference.len() != pos.len() {
        return f64::INFINITY;
    }
    let d2 = |(x, r): (&DVec2, &DVec2)| (*x - *r).length_squared();
    if rayon::current_num_threads() == 1 {
        pos.iter().zip(reference).map(d2).fold(0.0, f64::max)
    } else {
        pos.par_iter()
            .zip(reference.par_iter())
            .with_min_len(MIN_LEN)
            .map(d2)
            .reduce(|| 0.0, f64::max)
    }
}

type Translate<'a> = (((&'a mut DVec2, &'a mut DVec2), &'a mut DVec2), &'a f64);

/// Applies `f` to (x, v, F, 1/m) of every particle and returns the largest result (a maximum:
/// the same for any split over threads).
fn translate(p: &mut Particles, f: impl Fn(Translate<'_>) -> f64 + Sync + Send) -> f64 {
    if rayon::current_num_threads() == 1 {
        p.pos
            .iter_mut()
            .zip(p.vel.iter_mut())
            .zip(p.force.iter_mut())
            .zip(&p.inv_mass)
            .map(f)
            .fold(0.0, f64::max)
    } else {
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.force.par_iter_mut())
            .zip(p.inv_mass.par_iter())
            .with_min_len(MIN_LEN)
            .map(f)
            .reduce(|| 0.0, f64::max)
    }
}

/// Stage 5: v += F/m·Δt/2 for every particle, and ω += τ/I·Δt/2 when `rotation` (without
/// friction there are no torques and spins stay as they are).
pub fn half_kick(p: &mut Particles, dt: f64, rotation: bool) {
    let h = 0.5 * dt;
    let kick = |((v, f), im): ((&mut DVec2, &DVec2), &f64)| *v += *f * (im * h);
    let spin = |((w, t), ii): ((&mut f64, &f64), &f64)| *w += t * ii * h;
    if rayon::current_num_threads() == 1 {
        p.vel
            .iter_mut()
            .zip(&p.force)
            .zip(&p.inv_mass)
            .for_each(kick);
        if rotation {
            p.omega
                .iter_mut()
                .zip(&p.torque)
                .zip(&p.inv_inertia)
                .for_each(spin);
        }
        return;
    }
    p.vel
        .par_iter_mut()
        .zip(p.force.par_iter())
        .zip(p.inv_mass.par_iter())
        .with_min_len(MIN_LEN)
        .for_each(kick);
    if rotation {
        p.omega
            .par_iter_mut()
            .zip(p.torque.par_iter())
            .zip(p.inv_inertia.par_iter())
            .with_min_len(MIN_LEN)
            .for_each(spin);
    }
}
