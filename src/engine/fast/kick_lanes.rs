//! Stages 1–2 (the half kick and the drift) compiled for AVX-512: the translation written out four
//! disks at a time, the same operations in the same order as the reference kick
//! ([`crate::engine::integrate`]), so the result is bit for bit the same.

use crate::engine::fast::encoding::Encoding;
use crate::engine::integrate::{self, KickArgs};

impl KickArgs<'_> {
    /// Kicks (`kicks` half kicks), drifts and clears the forces of the chunk, compiled for
    /// AVX-512 when `encoding` says the CPU has it; returns the largest |v|².
    pub(crate) fn run(self, encoding: Encoding) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if encoding == Encoding::Avx512 {
            // SAFETY: `Encoding::best` returns Avx512 only when the CPU has AVX-512.
            return unsafe { kick_drift_avx512(self) };
        }
        let _ = encoding;
        integrate::kick_drift_chunk(self)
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
    integrate::kick_drift_with(args, |x, v, f, im, dt, kicks| unsafe {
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
    let rest = integrate::kick_translation(
        &mut x[2 * whole..],
        &mut v[2 * whole..],
        &mut f[2 * whole..],
        &im[whole..],
        dt,
        kicks,
    );
    lanes.into_iter().fold(rest, f64::max)
}
