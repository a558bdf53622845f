//! Time integration: velocity Verlet (kick–drift–kick) for translation and rotation.
//!
//! Step n → n+1: v += F/m·Δt/2; x += v·Δt; forces at x(t+Δt) with the half-step velocity
//! v(t+Δt/2) in the dashpots; v += F/m·Δt/2. This is MercuryDPM's
//! integrateBefore/AfterForceComputation scheme, second order for smooth forces, and the scheme
//! for which the stability bound ω0·Δt < 2(√(1+ζ²) − ζ) of contact-model.md §4.7 holds.

use rayon::prelude::*;

use crate::particles::Particles;

const MIN_LEN: usize = 4096;

/// v += F/m·Δt/2 and ω += τ/I·Δt/2 for every particle.
pub fn half_kick(p: &mut Particles, dt: f64) {
    let h = 0.5 * dt;
    p.vel
        .par_iter_mut()
        .zip(p.force.par_iter())
        .zip(p.inv_mass.par_iter())
        .with_min_len(MIN_LEN)
        .for_each(|((v, f), im)| *v += *f * (im * h));
    p.omega
        .par_iter_mut()
        .zip(p.torque.par_iter())
        .zip(p.inv_inertia.par_iter())
        .with_min_len(MIN_LEN)
        .for_each(|((w, t), ii)| *w += t * ii * h);
}

/// x += v·Δt and θ += ω·Δt for every particle. Returns the largest squared distance of a
/// particle from its position in `reference` (the last neighbour build), measured in the same
/// pass.
pub fn drift(p: &mut Particles, dt: f64, reference: &[glam::DVec2]) -> f64 {
    let max_move2 = if reference.len() != p.pos.len() {
        // No reference for every particle: move them all and ask for a rebuild.
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter())
            .for_each(|(x, v)| *x += *v * dt);
        f64::INFINITY
    } else if rayon::current_num_threads() == 1 {
        let mut m: f64 = 0.0;
        for ((x, v), r) in p.pos.iter_mut().zip(&p.vel).zip(reference) {
            *x += *v * dt;
            m = m.max((*x - *r).length_squared());
        }
        m
    } else {
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter())
            .zip(reference.par_iter())
            .with_min_len(MIN_LEN)
            .map(|((x, v), r)| {
                *x += *v * dt;
                (*x - *r).length_squared()
            })
            .reduce(|| 0.0, f64::max)
    };
    p.angle
        .par_iter_mut()
        .zip(p.omega.par_iter())
        .with_min_len(MIN_LEN)
        .for_each(|(a, w)| *a += w * dt);
    max_move2
}
