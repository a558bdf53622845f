//! The pair loop in the encodings beyond the baseline: the scalar loop VEX-encoded (AVX2), and
//! eight pairs at a time in AVX-512 registers. Each gives the reference loop's results
//! ([`crate::engine::forces`]) bit for bit: the same operations in the same order.

// `!(a < b)` on purpose: a NaN takes the not-touching branch, where it is flagged.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;

use crate::engine::blocks::{Ahead, Block, RunArgs, PREFETCH_FROM};
use crate::engine::fast::encoding::Encoding;
use crate::engine::forces::add_pair;
use crate::model::contact::PackedHistory;
use crate::model::contact::{NormalLaw, TangentialLaw};
#[cfg(target_arch = "x86_64")]
use crate::simd::lanes::{M8, V8};

impl Block<'_> {
    /// The block's pair loop in the machine code `encoding` (from [`Encoding::best`]);
    /// `keep_pair_forces` stores each pair's force. Returns true when a pair was flagged.
    pub(crate) fn run_encoded<N: NormalLaw, T: TangentialLaw>(
        self,
        args: RunArgs<'_, N, T>,
        encoding: Encoding,
        keep_pair_forces: bool,
    ) -> bool {
        match (encoding, keep_pair_forces) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Encoding::best` returns Avx512 only when the CPU has AVX-512 F and DQ.
            (Encoding::Avx512, true) => unsafe { self.run_avx512::<N, T, true>(args) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Encoding::Avx512, false) => unsafe { self.run_avx512::<N, T, false>(args) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Encoding::best` returns Avx2 only when the CPU has AVX2.
            (Encoding::Avx2, true) => unsafe { self.run_avx2::<N, T, true>(args) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Encoding::Avx2, false) => unsafe { self.run_avx2::<N, T, false>(args) },
            (_, true) => self.run::<N, T, true>(args),
            (_, false) => self.run::<N, T, false>(args),
        }
    }

    /// [`Block::run`] compiled with AVX2 enabled (the same code, VEX-encoded).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn run_avx2<N: NormalLaw, T: TangentialLaw, const KEEP: bool>(
        self,
        args: RunArgs<'_, N, T>,
    ) -> bool {
        self.run::<N, T, KEEP>(args)
    }

    /// The pair loop eight pairs at a time, compiled for AVX-512: the contacts of eight pairs
    /// are evaluated together, one per lane ([`crate::simd::lanes`]), with the same operations as
    /// [`Block::run`], and their forces are then added one pair after the other in pair order.
    /// So the result is [`Block::run`]'s bit for bit; what changes is that eight chains of
    /// dependent operations (square root, division, the law) run side by side instead of one
    /// after the other. The last pairs (fewer than eight) go through [`Block::run`].
    ///
    /// # Safety
    /// The CPU must support AVX-512 F and DQ.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512dq,avx2")]
    unsafe fn run_avx512<N: NormalLaw, T: TangentialLaw, const KEEP: bool>(
        self,
        args: RunArgs<'_, N, T>,
    ) -> bool {
        use std::arch::x86_64::*;
        let (normal, tangential, state, dt, overlap_limit, flag_overlap) = args;
        let (n, base, pos, vel, omega, radius) = state.slices();
        let (first, end) = (self.first, self.first + self.force.len());
        let split = self.pairs.len() / 8 * 8;
        let (pairs, pairs_rest) = self.pairs.split_at(split);
        let (history, history_rest) = self.history.split_at_mut(split);
        let (live, live_rest) = self.live.split_at_mut(split / 8);
        let (pair_force, pair_force_rest) = self.pair_force.split_at_mut(split);
        let force = &mut *self.force;
        let torque = if T::ACTIVE {
            &mut self.torque[..force.len()]
        } else {
            &mut *self.torque
        };
        let deferred = &mut *self.deferred;
        let mut flagged = false;
        let needs_a12 = normal.needs_a12();
        // The particle arrays as f64, moved back by `base` so that the pairs' own indices address
        // them (only in-bounds addresses are ever read: the indices are checked below), and the
        // pair index vectors' bound.
        let (px, vx) = (
            (pos.as_ptr() as *const f64).wrapping_sub(2 * base),
            (vel.as_ptr() as *const f64).wrapping_sub(2 * base),
        );
        let (ap, wp) = (
            radius.as_ptr().wrapping_sub(base),
            omega.as_ptr().wrapping_sub(base),
        );
        let low32 = _mm512_set1_epi64(0xffff_ffff);
        let (bound, base_v) = (_mm512_set1_epi64(n as i64), _mm512_set1_epi64(base as i64));
        // Eight histories are 16 f64 (`PackedHistory` is repr(C): signed δmax, ξ): two loads,
        // then the even and the odd f64 apart; the same permutations put them back.
        const _: () = assert!(std::mem::size_of::<PackedHistory>() == 16);
        let (even, odd) = (
            _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0),
            _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1),
        );
        let (low, high) = (
            _mm512_set_epi64(11, 3, 10, 2, 9, 1, 8, 0),
            _mm512_set_epi64(15, 7, 14, 6, 13, 5, 12, 4),
        );
        let history_kept = N::HISTORY || T::ACTIVE;
        let all_pairs = pairs;
        let prefetch = n >= PREFETCH_FROM;
        let fp = force.as_ptr() as *const f64;
        // The `ahead` lines, spread evenly over the groups: range k, next address a.
        let ahead = self.ahead.0;
        let lines: usize = ahead
            .iter()
            .map(|&(a, e)| e.saturating_sub(a).div_ceil(64))
            .sum();
        let per_group = lines.div_ceil((split / 8).max(1));
        let (mut k, mut a) = (0, ahead[0].0);
        for (c, (((pairs, h), pf), live)) in pairs
            .chunks_exact(8)
            .zip(history.chunks_exact_mut(8))
            .zip(pair_force.chunks_exact_mut(8))
            .zip(live.iter_mut())
            .enumerate()
        {
            for _ in 0..per_group {
                while k < ahead.len() && a >= ahead[k].1 {
                    k += 1;
                    a = ahead.get(k).map_or(0, |r| r.0);
                }
                if k == ahead.len() {
                    break;
                }
                // A prefetch reads nothing and cannot fault.
                _mm_prefetch::<_MM_HINT_T1>(a as *const i8);
                a += 64;
            }
            // Beyond the caches the j side's state arrives late: fetch it 64 pairs ahead.
            const AHEAD: usize = 64;
            if prefetch {
                if let Some(next) = all_pairs.get(8 * c + AHEAD..8 * c + AHEAD + 8) {
                    for &[_, j] in next {
                        let f = fp.wrapping_add(2 * (j as usize).wrapping_sub(first));
                        let j = (j as usize).clamp(base, base + n - 1);
                        // A prefetch reads nothing and cannot fault (j is in the arrays anyway).
                        _mm_prefetch::<_MM_HINT_T0>(px.wrapping_add(2 * j) as *const i8);
                        _mm_prefetch::<_MM_HINT_T0>(vx.wrapping_add(2 * j) as *const i8);
                        _mm_prefetch::<_MM_HINT_T0>(f as *const i8);
                        // Radius and spin too: the radius gather was the loop's largest stall
                        // at 10⁶ (benches/LOG.md).
                        _mm_prefetch::<_MM_HINT_T0>(ap.wrapping_add(j) as *const i8);
                        _mm_prefetch::<_MM_HINT_T0>(wp.wrapping_add(j) as *const i8);
                    }
                }
            }
            // SAFETY: the chunk holds eight [u32; 2], 64 bytes.
            let ij = unsafe { _mm512_loadu_si512(pairs.as_ptr() as *const _) };
            let (iv, jv) = (_mm512_and_si512(ij, low32), _mm512_srli_epi64::<32>(ij));
            // One bounds check for all the gathers of the chunk: every index in base..base + n
            // (one below `base` wraps to a large one).
            let (ir, jr) = (_mm512_sub_epi64(iv, base_v), _mm512_sub_epi64(jv, base_v));
            let beyond = _mm512_cmpge_epu64_mask(ir, bound) | _mm512_cmpge_epu64_mask(jr, bound);
            assert!(beyond == 0, "pair index beyond the particles");
            let (i2, j2) = (_mm512_slli_epi64::<1>(iv), _mm512_slli_epi64::<1>(jv));
            // SAFETY: every index is in base..base + n, so every address is in the four arrays
            // (of length n from `base`); DVec2 is two f64.
            let (xi, yi, xj, yj, ai, aj) = unsafe {
                (
                    V8::gather(i2, px),
                    V8::gather(i2, px.wrapping_add(1)),
                    V8::gather(j2, px),
                    V8::gather(j2, px.wrapping_add(1)),
                    V8::gather(iv, ap),
                    V8::gather(jv, ap),
                )
            };
            let (dx, dy) = (xi - xj, yi - yj);
            let reach = ai + aj;
            let dist2 = dx * dx + dy * dy;
            let touch = dist2.lt(reach * reach);
            flagged |= dist2.is_nan().any();
            let hp = h.as_mut_ptr() as *mut f64;
            // Where no pair of the group touches (most of a block's second run, see
            // `neighbours`), there is nothing to add: only histories to clear, if it has any.
            let live_before = history_kept && *live != 0;
            if !touch.any() {
                if live_before {
                    // SAFETY: the chunk holds eight 16-byte histories, 16 f64.
                    unsafe {
                        _mm512_storeu_pd(hp, _mm512_setzero_pd());
                        _mm512_storeu_pd(hp.add(8), _mm512_setzero_pd());
                    }
                    *live = 0;
                }
                if KEEP {
                    pf.fill(DVec2::ZERO);
                }
                continue;
            }
            let dist = dist2.sqrt();
            let inv = 1.0 / dist.max(dist.splat(f64::MIN_POSITIVE));
            let (nx, ny) = (dx * inv, dy * inv);
            let delta = reach - dist;
            let deep = delta
                .gt(delta.splat(flag_overlap))
                .and(delta.gt(overlap_limit * ai.min(aj)));
            flagged |= touch.and(deep).any();
            let a12 = if needs_a12 {
                2.0 * ai * aj / (ai + aj)
            } else {
                ai.splat(0.0)
            };
            let (li, lj) = (ai - 0.5 * delta, aj - 0.5 * delta);
            // SAFETY: as above.
            let (vxi, vyi, vxj, vyj) = unsafe {
                (
                    V8::gather(i2, vx),
                    V8::gather(i2, vx.wrapping_add(1)),
                    V8::gather(j2, vx),
                    V8::gather(j2, vx.wrapping_add(1)),
                )
            };
            let (vrx, vry) = (vxi - vxj, vyi - vyj);
            let vn = -(vrx * nx + vry * ny);
            // SAFETY: the chunk holds eight 16-byte histories, 16 f64. A group that is not live
            // has only zero histories: they are not read.
            let (signed, mut xi_t) = unsafe {
                if live_before {
                    let (a, b) = (_mm512_loadu_pd(hp), _mm512_loadu_pd(hp.add(8)));
                    (
                        _mm512_permutex2var_pd(a, even, b),
                        V8::from_raw(_mm512_permutex2var_pd(a, odd, b)),
                    )
                } else {
                    (_mm512_setzero_pd(), V8::from_raw(_mm512_setzero_pd()))
                }
            };
            let mut sliding = M8(_mm512_movepi64_mask(_mm512_castpd_si512(signed)));
            // SAFETY: this function runs only where AVX-512 is.
            let mut delta_max = unsafe { V8::from_raw(signed) }.abs();
            let (total, adhesion) = normal.force_v8(delta, vn, a12, &mut delta_max);
            let (fx, fy, ti, tj) = if T::ACTIVE {
                let (tx, ty) = (-ny, nx);
                // SAFETY: as above.
                let (wi, wj) = unsafe { (V8::gather(iv, wp), V8::gather(jv, wp)) };
                let vt = (vrx * tx + vry * ty) - (li * wi + lj * wj);
                let ft = tangential.force_v8((total, adhesion), vt, dt, &mut xi_t, &mut sliding);
                (
                    total * nx + ft * tx,
                    total * ny + ft * ty,
                    -li * ft,
                    -lj * ft,
                )
            } else {
                let zero = delta.splat(0.0);
                (total * nx, total * ny, zero, zero)
            };
            if history_kept {
                // The new histories; a pair that does not touch ends its contact (zero, not
                // sliding). A law without δmax (linear) or without friction passes on what it
                // was given, as the scalar loop leaves it.
                let zero = delta.splat(0.0);
                let dm = touch.select(delta_max, zero);
                let xs = touch.select(xi_t, zero);
                // Sliding sets δmax's sign bit (`PackedHistory::pack`).
                let signed = sliding.and(touch).select(dm.copysign(dm.splat(-1.0)), dm);
                let (dm, xs) = (signed.raw(), xs.raw());
                // SAFETY: as for the loads.
                unsafe {
                    _mm512_storeu_pd(hp, _mm512_permutex2var_pd(dm, low, xs));
                    _mm512_storeu_pd(hp.add(8), _mm512_permutex2var_pd(dm, high, xs));
                }
                *live = 1;
            }
            let (fx, fy, ti, tj) = (fx.to_array(), fy.to_array(), ti.to_array(), tj.to_array());
            // SAFETY: a 512-bit vector is 64 bytes, eight u64 — any bits are valid.
            let lanes = |v| unsafe { std::mem::transmute::<__m512i, [u64; 8]>(v) };
            let (i, j) = (lanes(iv), lanes(jv));
            for k in 0..8 {
                if !touch.get(k) {
                    if KEEP {
                        pf[k] = DVec2::ZERO;
                    }
                    continue;
                }
                let f = DVec2::new(fx[k], fy[k]);
                if KEEP {
                    pf[k] = f;
                }
                let pair = (i[k] as usize, j[k] as usize);
                add_pair::<T>(
                    force,
                    torque,
                    deferred,
                    (first, end),
                    pair,
                    f,
                    (ti[k], tj[k]),
                );
            }
        }
        let rest = Block {
            ahead: Ahead::default(),
            first,
            pairs: pairs_rest,
            history: history_rest,
            live: live_rest,
            pair_force: pair_force_rest,
            force,
            torque,
            deferred,
        };
        flagged | rest.run::<N, T, KEEP>(args)
    }
}
