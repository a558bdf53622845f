//! Time integration: velocity Verlet (kick–drift–kick) for translation and rotation.
//!
//! Step n → n+1: v += F/m·Δt/2; x += v·Δt; forces at x(t+Δt) with the half-step velocity
//! v(t+Δt/2) in the dashpots; v += F/m·Δt/2. This is MercuryDPM's
//! integrateBefore/AfterForceComputation scheme, second order for smooth forces, and the scheme
//! for which the stability bound ω0·Δt < 2(√(1+ζ²) − ζ) of docs/contact-model.md §4.7 holds.

use glam::DVec2;
use rayon::prelude::*;

use crate::model::particles::Particles;

pub(crate) const MIN_LEN: usize = 4096;

/// The particles' arrays cut into chunks of [`MIN_LEN`] disks, each a [`KickArgs`] for stages
/// 1–2 (the kernels run them, [`crate::engine::fast::Kernels::kick_drift`]).
pub(crate) fn kick_chunks(
    p: &mut Particles,
    dt: f64,
    rotation: bool,
    kicks: u32,
) -> Vec<KickArgs<'_>> {
    let n = p.len();
    let Particles {
        pos,
        vel,
        force,
        inv_mass,
        omega,
        torque,
        inv_inertia,
        angle,
        ..
    } = p;
    // Split every array at the same chunk boundaries: each chunk gets its own slices.
    let (mut x, mut v, mut f) = (flat(pos), flat(vel), flat(force));
    let (mut im, mut w, mut a) = (&inv_mass[..], &mut omega[..], &mut angle[..]);
    let (mut t, mut ii): (&mut [f64], &[f64]) = if rotation {
        (&mut torque[..], &inv_inertia[..])
    } else {
        (&mut [], &[])
    };
    let mut chunks = Vec::with_capacity(n.div_ceil(MIN_LEN));
    while !im.is_empty() {
        let m = MIN_LEN.min(im.len());
        let (x0, x1) = std::mem::take(&mut x).split_at_mut(2 * m);
        let (v0, v1) = std::mem::take(&mut v).split_at_mut(2 * m);
        let (f0, f1) = std::mem::take(&mut f).split_at_mut(2 * m);
        let (im0, im1) = im.split_at(m);
        let (w0, w1) = std::mem::take(&mut w).split_at_mut(m);
        let (a0, a1) = std::mem::take(&mut a).split_at_mut(m);
        let mt = if rotation { m } else { 0 };
        let (t0, t1) = std::mem::take(&mut t).split_at_mut(mt);
        let (ii0, ii1) = ii.split_at(mt);
        chunks.push(KickArgs {
            x: x0,
            v: v0,
            f: f0,
            im: im0,
            w: w0,
            a: a0,
            t: t0,
            ii: ii0,
            dt,
            kicks,
        });
        (x, v, f, im, w, a, t, ii) = (x1, v1, f1, im1, w1, a1, t1, ii1);
    }
    chunks
}

/// One chunk of [`kick_drift`] (or one block of [`crate::engine::fast::sweep`]): x, v, F as flat (x, y)
/// arrays, 1/m, ω, θ, and τ with 1/I when the particles rotate (empty when not).
pub(crate) struct KickArgs<'a> {
    pub x: &'a mut [f64],
    pub v: &'a mut [f64],
    pub f: &'a mut [f64],
    pub im: &'a [f64],
    pub w: &'a mut [f64],
    pub a: &'a mut [f64],
    pub t: &'a mut [f64],
    pub ii: &'a [f64],
    pub dt: f64,
    pub kicks: u32,
}

/// The loops of stages 1–2 over one chunk, as the compiler vectorises them: the reference kick.
#[inline(always)]
pub(crate) fn kick_drift_chunk(args: KickArgs<'_>) -> f64 {
    kick_drift_with(args, kick_translation)
}

/// One chunk with `translate` for the translation ([`kick_translation`] or its AVX-512 form)
/// and [`kick_rotation`] for the rotation.
#[inline(always)]
pub(crate) fn kick_drift_with(
    args: KickArgs<'_>,
    translate: impl FnOnce(&mut [f64], &mut [f64], &mut [f64], &[f64], f64, u32) -> f64,
) -> f64 {
    let KickArgs {
        x,
        v,
        f,
        im,
        w,
        a,
        t,
        ii,
        dt,
        kicks,
    } = args;
    let n = im.len();
    let (x, v, f) = (&mut x[..2 * n], &mut v[..2 * n], &mut f[..2 * n]);
    let max_speed2 = translate(x, v, f, im, dt, kicks);
    kick_rotation(n, w, a, t, ii, dt, kicks);
    max_speed2
}

/// The translation of one chunk — kicks, drift, forces cleared — with the operations of the
/// DVec2 form (`v += F·(h/m)`, `x += v·Δt`, |v|² = vx² + vy²) component by component; returns
/// the largest |v|².
#[inline(always)]
pub(crate) fn kick_translation(
    x: &mut [f64],
    v: &mut [f64],
    f: &mut [f64],
    im: &[f64],
    dt: f64,
    kicks: u32,
) -> f64 {
    let h = 0.5 * dt;
    let n = im.len();
    let (x, v, f) = (&mut x[..2 * n], &mut v[..2 * n], &mut f[..2 * n]);
    let mut max_speed2 = 0.0f64;
    for k in 0..n {
        let s = im[k] * h;
        let (dvx, dvy) = (f[2 * k] * s, f[2 * k + 1] * s);
        let (mut vx, mut vy) = (v[2 * k], v[2 * k + 1]);
        if kicks == 2 {
            vx += dvx;
            vy += dvy;
        }
        vx += dvx;
        vy += dvy;
        (v[2 * k], v[2 * k + 1]) = (vx, vy);
        (f[2 * k], f[2 * k + 1]) = (0.0, 0.0);
        x[2 * k] += vx * dt;
        x[2 * k + 1] += vy * dt;
        max_speed2 = max_speed2.max(vx * vx + vy * vy);
    }
    max_speed2
}

/// The rotation of the chunk's `n` disks: when `t` and `ii` hold one entry per disk, ω kicked
/// and the torques cleared; θ drifts either way.
#[inline(always)]
fn kick_rotation(
    n: usize,
    w: &mut [f64],
    a: &mut [f64],
    t: &mut [f64],
    ii: &[f64],
    dt: f64,
    kicks: u32,
) {
    let h = 0.5 * dt;
    let (w, a) = (&mut w[..n], &mut a[..n]);
    if t.len() == n && ii.len() == n {
        for k in 0..n {
            let dw = t[k] * ii[k] * h;
            if kicks == 2 {
                w[k] += dw;
            }
            w[k] += dw;
            t[k] = 0.0;
            a[k] += w[k] * dt;
        }
    } else {
        for k in 0..n {
            a[k] += w[k] * dt;
        }
    }
}

/// A slice of DVec2 as its 2n f64 (x0, y0, x1, y1, …).
pub(crate) fn flat(v: &mut [DVec2]) -> &mut [f64] {
    // SAFETY: DVec2 is `repr(C)` of two f64 (glam), so n of them are 2n f64 with the same
    // alignment, and the borrow is carried over.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut f64, 2 * v.len()) }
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

/// The largest (|F|/m)², m²/s⁴, and the largest 1/m, 1/kg, over the particles (NaN ignored;
/// maxima, so the same for any split over threads).
pub fn max_accel2_and_inv_mass(force: &[DVec2], inv_mass: &[f64]) -> (f64, f64) {
    let each = |(f, im): (&DVec2, &f64)| (f.length_squared() * (im * im), *im);
    let max = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
    if rayon::current_num_threads() == 1 {
        force.iter().zip(inv_mass).map(each).fold((0.0, 0.0), max)
    } else {
        force
            .par_iter()
            .zip(inv_mass.par_iter())
            .with_min_len(MIN_LEN)
            .map(each)
            .reduce(|| (0.0, 0.0), max)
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
