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
///
/// The particles go in chunks of [`MIN_LEN`] (over the threads when there are several), each
/// through loops over plain f64 arrays — with AVX-512 when the CPU has it and
/// [`crate::forces::Encoding`] allows it (the translation written out four disks at a time:
/// median −4.5 % per particle-step at 1950 disks, −1.6 % at 10⁵, `benches/ab.sh`), the same
/// operations either way (a maximum does not depend on the order it is taken in), so the result
/// is too.
pub fn kick_drift(p: &mut Particles, dt: f64, rotation: bool, kicks: u32) -> f64 {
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
    let encoding = crate::forces::Encoding::current();
    let run = |args: KickArgs<'_>| args.run(encoding);
    if rayon::current_num_threads() == 1 || chunks.len() == 1 {
        chunks.into_iter().map(run).fold(0.0, f64::max)
    } else {
        chunks.into_par_iter().map(run).reduce(|| 0.0, f64::max)
    }
}

/// One chunk of [`kick_drift`] (or one block of [`crate::block_pass`]): x, v, F as flat (x, y)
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

impl KickArgs<'_> {
    /// Kicks (`kicks` half kicks), drifts and clears the forces of the chunk, compiled for
    /// AVX-512 when `encoding` says the CPU has it; returns the largest |v|².
    pub(crate) fn run(self, encoding: crate::forces::Encoding) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if encoding == crate::forces::Encoding::Avx512 {
            // SAFETY: `Encoding::current` returns Avx512 only when the CPU has AVX-512.
            return unsafe { kick_drift_avx512(self) };
        }
        let _ = encoding;
        kick_drift_chunk(self)
    }
}

/// [`kick_drift_chunk`] for AVX-512: the translation four disks (eight f64) per instruction,
/// written out ([`kick_translation_avx512`]: the compiler leaves that loop scalar), the
/// rotation as the compiler vectorises it.
///
/// # Safety
/// The CPU must support AVX-512 F and DQ.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx2")]
unsafe fn kick_drift_avx512(args: KickArgs<'_>) -> f64 {
    // SAFETY: this function's own condition (the CPU has AVX-512 F and DQ).
    kick_drift_with(args, |x, v, f, im, dt, kicks| unsafe {
        kick_translation_avx512(x, v, f, im, dt, kicks)
    })
}

/// [`kick_translation`] in AVX-512 registers, four disks at a time, the rest as there: per
/// component the same IEEE operations in the same order (`s = (1/m)·h`, `dv = F·s`, `v += dv`
/// once or twice, `x += v·Δt`, `|v|² = vx·vx + vy·vy` — the sum of the squares commutes, so
/// both lanes of a disk hold it exactly), and the maximum kept per lane with `>` (NaN never
/// wins, as with `f64::max`), so the result is bit for bit that of the scalar loop.
///
/// # Safety
/// The CPU must support AVX-512 F and DQ.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx2")]
unsafe fn kick_translation_avx512(
    x: &mut [f64],
    v: &mut [f64],
    f: &mut [f64],
    im: &[f64],
    dt: f64,
    kicks: u32,
) -> f64 {
    use std::arch::x86_64::*;
    let n = im.len();
    assert!(x.len() == 2 * n && v.len() == 2 * n && f.len() == 2 * n);
    let whole = n / 4 * 4;
    // (1/m) of disks 0..4 spread to the (x, y) lanes 0, 0, 1, 1, 2, 2, 3, 3.
    let spread = _mm512_set_epi64(3, 3, 2, 2, 1, 1, 0, 0);
    let (h, step) = (_mm512_set1_pd(0.5 * dt), _mm512_set1_pd(dt));
    let mut max = _mm512_setzero_pd();
    for k in (0..whole).step_by(4) {
        // SAFETY: k + 4 ≤ n, so disks k..k+4 are in `im` and their 8 f64 in x, v, f (asserted).
        unsafe {
            let im4 = _mm256_loadu_pd(im.as_ptr().add(k));
            let s = _mm512_mul_pd(
                _mm512_permutexvar_pd(spread, _mm512_castpd256_pd512(im4)),
                h,
            );
            let (fp, vp, xp) = (
                f.as_mut_ptr().add(2 * k),
                v.as_mut_ptr().add(2 * k),
                x.as_mut_ptr().add(2 * k),
            );
            let dv = _mm512_mul_pd(_mm512_loadu_pd(fp), s);
            let mut vel = _mm512_loadu_pd(vp);
            if kicks == 2 {
                vel = _mm512_add_pd(vel, dv);
            }
            vel = _mm512_add_pd(vel, dv);
            _mm512_storeu_pd(vp, vel);
            _mm512_storeu_pd(fp, _mm512_setzero_pd());
            _mm512_storeu_pd(
                xp,
                _mm512_add_pd(_mm512_loadu_pd(xp), _mm512_mul_pd(vel, step)),
            );
            let sq = _mm512_mul_pd(vel, vel);
            let speed2 = _mm512_add_pd(sq, _mm512_permute_pd::<0b0101_0101>(sq));
            let wins = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(speed2, max);
            max = _mm512_mask_blend_pd(wins, max, speed2);
        }
    }
    let mut lanes = [0.0f64; 8];
    // SAFETY: eight f64 into an array of eight.
    unsafe { _mm512_storeu_pd(lanes.as_mut_ptr(), max) };
    let rest = kick_translation(
        &mut x[2 * whole..],
        &mut v[2 * whole..],
        &mut f[2 * whole..],
        &im[whole..],
        dt,
        kicks,
    );
    lanes.into_iter().fold(rest, f64::max)
}

/// The loops of [`kick_drift`] over one chunk, as the compiler vectorises them.
#[inline(always)]
fn kick_drift_chunk(args: KickArgs<'_>) -> f64 {
    kick_drift_with(args, kick_translation)
}

/// One chunk with `translate` for the translation ([`kick_translation`] or its AVX-512 form)
/// and [`kick_rotation`] for the rotation.
#[inline(always)]
fn kick_drift_with(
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
fn kick_translation(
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
