//! Which machine code the kernels run: chosen per world ([`crate::engine::fast::Kernels`]), the
//! best the CPU has unless a world asks for less. Every encoding performs the same operations in
//! the same order, so the choice changes the speed, never a result.

use glam::DVec2;

/// Which machine code runs the pair loop. The same operations in the same order whichever
/// runs — no fused multiply-adds, which would round differently — so results are bit-identical
/// on every x86-64 machine whichever is chosen (tested). The best one the CPU has is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Encoding {
    /// The scalar loop for baseline x86-64 (SSE2), or the target's default elsewhere.
    Baseline,
    /// The scalar loop VEX-encoded (AVX2): three-operand instructions, fewer register copies.
    Avx2,
    /// Eight pairs at a time in AVX-512 registers (the `lanes` module).
    Avx512,
}

impl Encoding {
    /// The best encoding this CPU runs (std caches the detection).
    pub fn best() -> Encoding {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                return Encoding::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Encoding::Avx2;
            }
        }
        Encoding::Baseline
    }

    /// The best encoding this CPU runs, at most `limit`.
    pub fn at_most(limit: Encoding) -> Encoding {
        Encoding::best().min(limit)
    }
}

/// The largest |f|² of `forces`, N² (NaN ignored), in eight lanes the compiler vectorises: a
/// maximum does not depend on the order it is taken in, so every `encoding` gives the same
/// number. Compiled for AVX-512 where `encoding` says the CPU has it: the baseline build's
/// two-lane loop took 1.3 % of one thread's samples at 5·10⁴ disks (`perf record`).
pub fn max_length2(forces: &[DVec2], encoding: Encoding) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if encoding == Encoding::Avx512 {
        // SAFETY: `Encoding::best` returns Avx512 only when the CPU has AVX-512 F and DQ.
        return unsafe { max_length2_avx512(forces) };
    }
    let _ = encoding;
    max_length2_lanes(forces)
}

/// [`max_length2`] for AVX-512.
///
/// # Safety
/// The CPU must support AVX-512 F and DQ.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx2")]
unsafe fn max_length2_avx512(forces: &[DVec2]) -> f64 {
    max_length2_lanes(forces)
}

#[inline(always)]
fn max_length2_lanes(forces: &[DVec2]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = forces.chunks_exact(8);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (m, f) in lanes.iter_mut().zip(chunk) {
            let x = f.length_squared();
            *m = if x > *m { x } else { *m };
        }
    }
    let tail = rest.iter().map(|f| f.length_squared());
    lanes.into_iter().chain(tail).fold(0.0, f64::max)
}
