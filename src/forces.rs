//! Stage 4 of the step: contact forces. The pair loop runs over blocks of particles, in parallel,
//! with a summation order that does not depend on the number of threads. (The walls' contacts,
//! added before the pairs, are [`crate::wall_contacts`].)
//!
//! # The pair loop and its fixed order of additions
//! Particles are split into blocks of [`BLOCK`] consecutive indices; the pairs (sorted by i) of
//! block b are those whose i lies in it. One task per block computes its pairs in pair order and
//! adds each force to i at once, and to j at once when j is in the same block. A pair whose j is
//! in a later block (a *cross* pair) leaves its share for j in the block's deferred list, and one
//! sequential pass adds the deferred lists after the loop, from the last block's list down to
//! the first's. So every particle's force is the same sequence of additions — its wall contacts
//! in a world of several blocks ([`crate::wall_contacts`]), its own block's pairs in pair order,
//! then the deferred shares by descending source block, each list in pair order — on one thread
//! or many: results are bit-identical for any thread count. (Descending, because
//! [`crate::block_pass`] claims blocks from the last down: there a block's list can be added as
//! soon as its pairs are done and the lists above it are in, while other blocks are still in
//! their pair loops.) Blocks write disjoint slices of the force arrays, so no locks and no
//! atomics are needed; the deferred pass costs as many additions as there are cross pairs, a few
//! per cent once the particles are ordered in space ([`crate::neighbours::spatial_order`]).
//!
//! # What the loop stores
//! Per pair only the contact history, and the force on i on the steps whose results are looked
//! at; everything else a user looks at
//! (overlap, normal force, torques) follows from them and the positions
//! ([`crate::world::World::outcomes`]). A frictionless law leaves torques and the tangential
//! history alone, a law without history (linear) never writes history: each scene pays for the
//! parts it uses (the law is a type parameter, see [`crate::dispatch_law`]). A group of eight
//! pairs none of which touches reads and writes no history unless it holds some
//! ([`crate::neighbours::PairList::live`]; each block's touching pairs come first, so such
//! groups are common): its pairs end their contacts as any non-touching pair does.

// `!(a < b)` on purpose: a NaN takes the not-touching branch, where it is flagged.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec2;
use rayon::prelude::*;

use crate::contact::{self, NormalLaw, PackedHistory, TangentialLaw};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{M8, V8};

/// Particles per block of the pair loop. Fixed (never derived from the thread count), so the
/// order of additions is too. 2048 disks (≈ 130 kB of the state the loop reads) fit in L2.
pub const BLOCK: usize = 2048;

/// From this many particles on (about 8 MB of state, beyond L2) the AVX-512 pair loop
/// prefetches the j side of the pairs ahead: −6.5 % at N = 10⁶, none at 5·10⁴, +3 % at 1950
/// where everything is in L2 (`benches/ab.sh`); with the j side's radius and spin as well,
/// −1.5 % more at 10⁶.
pub(crate) const PREFETCH_FROM: usize = 20_000;

/// Address ranges (start, end in bytes) that the AVX-512 pair loop asks into L2 as it goes, a
/// few lines per group of pairs, spread over the whole block. [`crate::block_pass`] gives it the
/// kick state of the block the same thread sweeps next, so that the kick that follows finds its
/// lines there instead of waiting for them (one thread: −9 to −11 % at 10⁶ disks, −0.3 to −1.7 %
/// at 5·10⁴, `benches/ab.sh` with `--n 50000,1000000 --threads 1 --repeat 3`, 8 of 8 pairs
/// faster at 10⁶; two threads: [`crate::block_pass::AHEAD_ON_THREADS_FROM`]). Empty ranges
/// ask for nothing. A prefetch reads nothing, so the addresses need only be computed, never
/// valid.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Ahead(pub [(usize, usize); 8]);

/// The share of a cross pair for its j, added after the parallel loop.
#[derive(Clone, Copy, Debug)]
pub struct Deferred {
    /// Particle j.
    pub j: u32,
    /// Force on j (the negative of the force on i), N.
    pub force: DVec2,
    /// Torque on j, N m.
    pub torque: f64,
}

/// Scratch of the pair loop kept between steps (so no step allocates): one deferred list per
/// block.
#[derive(Clone, Debug, Default)]
pub struct Scratch {
    deferred: Vec<Vec<Deferred>>,
    progress: crate::block_pass::Progress,
}

impl Scratch {
    /// The deferred lists (one per block) and the sweep's progress record.
    pub(crate) fn parts(
        &mut self,
        blocks: usize,
    ) -> (&mut Vec<Vec<Deferred>>, &mut crate::block_pass::Progress) {
        self.deferred.resize_with(blocks, Vec::new);
        self.progress.resize(blocks);
        (&mut self.deferred, &mut self.progress)
    }
}

/// Particle state read by the pair loop: the arrays from particle `base` on (0 for the whole
/// world; [`crate::block_pass`] gives each block only the particles its pairs reach).
#[derive(Clone, Copy)]
pub struct PairState<'a> {
    /// The particle index of the arrays' first element.
    pub base: usize,
    /// Positions, m.
    pub pos: &'a [DVec2],
    /// Velocities (half-step), m/s.
    pub vel: &'a [DVec2],
    /// Angular velocities (half-step), rad/s.
    pub omega: &'a [f64],
    /// Radii, m.
    pub radius: &'a [f64],
}

impl<'a> PairState<'a> {
    /// The arrays' length, their base and the four arrays cut to that length: slices of one
    /// length, so one bounds check per index serves all four.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn slices(&self) -> (usize, usize, &'a [DVec2], &'a [DVec2], &'a [f64], &'a [f64]) {
        let n = self.pos.len();
        (
            n,
            self.base,
            &self.pos[..n],
            &self.vel[..n],
            &self.omega[..n],
            &self.radius[..n],
        )
    }
}

/// The per-pair arrays of the pair list, with the block partition
/// ([`crate::neighbours::PairList`] describes each).
pub struct PairArrays<'a> {
    /// (i, j), block by block.
    pub pairs: &'a [[u32; 2]],
    /// Contact history per pair.
    pub history: &'a mut [PackedHistory],
    /// Force on i per pair, N.
    pub force: &'a mut [DVec2],
    /// Pair ranges of the blocks.
    pub block_start: &'a [usize],
    /// Per block, per group of eight pairs: 0 where every history of the group is zero.
    pub live: &'a mut [u8],
}

/// All pair forces added to `force`/`torque` (zero on entry; torques only with friction), the
/// deferred shares included. With `keep_pair_forces` each pair's force is also stored in the
/// pair list for outputs; [`crate::world::World::run`] asks for it only on its last step (no one
/// looks in between), which saves a store stream of 16 B per pair on every other step.
///
/// Returns true when some pair overlaps by more than the limit δ > limit·min(a_i, a_j) or has a
/// position that is not finite: the caller then looks for the worst pair. `flag_overlap` is the
/// limit times the smallest radius: a pair below it is below its own limit, so the loop
/// compares once per pair and tests the pair's own limit only beyond it.
#[allow(clippy::too_many_arguments)]
pub fn pair_forces<N: NormalLaw, T: TangentialLaw>(
    normal: &N,
    tangential: &T,
    state: PairState<'_>,
    arrays: PairArrays<'_>,
    force: &mut [DVec2],
    torque: &mut [f64],
    scratch: &mut Scratch,
    dt: f64,
    (overlap_limit, flag_overlap): (f64, f64),
    keep_pair_forces: bool,
) -> bool {
    let blocks = arrays.block_start.len() - 1;
    // The pair loop defers only shares whose j it has indexed in `state`: within the forces
    // (and torques) the deferred pass below adds to.
    assert!(
        state.base + state.pos.len() <= force.len() && (!T::ACTIVE || torque.len() == force.len()),
        "the pair state and the forces cover the same particles"
    );
    scratch.deferred.resize_with(blocks, Vec::new);
    // Split every array at the block boundaries: each task gets its own slices.
    let mut tasks = Vec::with_capacity(blocks);
    let mut f_rest: &mut [DVec2] = &mut *force;
    let mut t_rest: &mut [f64] = if T::ACTIVE { &mut *torque } else { &mut [] };
    for (b, part) in split_pairs(arrays, &mut scratch.deferred).enumerate() {
        let n_f = BLOCK.min(f_rest.len());
        let (f, f_next) = std::mem::take(&mut f_rest).split_at_mut(n_f);
        f_rest = f_next;
        let n_t = BLOCK.min(t_rest.len());
        let (t, t_next) = std::mem::take(&mut t_rest).split_at_mut(n_t);
        t_rest = t_next;
        tasks.push(Block {
            ahead: Ahead::default(),
            first: b * BLOCK,
            pairs: part.pairs,
            history: part.history,
            live: part.live,
            pair_force: part.pair_force,
            force: f,
            torque: t,
            deferred: part.deferred,
        });
    }
    let encoding = Encoding::current();
    let run = |b: Block<'_>| {
        let args = (normal, tangential, state, dt, overlap_limit, flag_overlap);
        b.run_encoded(args, encoding, keep_pair_forces)
    };
    let flagged = if rayon::current_num_threads() == 1 || tasks.len() == 1 {
        tasks.into_iter().map(run).fold(false, |a, b| a | b)
    } else {
        tasks
            .into_par_iter()
            .map(run)
            .reduce(|| false, |a, b| a | b)
    };
    // The deferred shares, by descending source block, each list in pair order.
    let (f, t) = (force.as_mut_ptr(), torque.as_mut_ptr());
    for list in scratch.deferred.iter().rev() {
        // SAFETY: every j was indexed in `state` by the pair loop, so it is within `force` and
        // `torque` (asserted above), which are borrowed mutably here: nothing else touches them.
        unsafe { add_list(list, f, t, T::ACTIVE) };
    }
    flagged
}

/// One block's share of the pair list: its pairs, their histories, live groups and stored
/// forces, and its (cleared) deferred list.
pub(crate) struct PairPart<'a> {
    pub pairs: &'a [[u32; 2]],
    pub history: &'a mut [PackedHistory],
    pub live: &'a mut [u8],
    pub pair_force: &'a mut [DVec2],
    pub deferred: &'a mut Vec<Deferred>,
}

/// The pair list split at the block boundaries, block by block, with one deferred list each
/// (cleared).
pub(crate) fn split_pairs<'a>(
    arrays: PairArrays<'a>,
    deferred: &'a mut [Vec<Deferred>],
) -> impl Iterator<Item = PairPart<'a>> {
    let (mut hist, mut pf) = (arrays.history, arrays.force);
    let (pairs, starts) = (arrays.pairs, arrays.block_start);
    let (mut live, mut live_at) = (arrays.live, 0);
    deferred.iter_mut().enumerate().map(move |(b, list)| {
        let (lo, hi) = (starts[b], starts[b + 1]);
        let (h, h_rest) = std::mem::take(&mut hist).split_at_mut(hi - lo);
        let (f, f_rest) = std::mem::take(&mut pf).split_at_mut(hi - lo);
        (hist, pf) = (h_rest, f_rest);
        let (g0, groups) = (crate::neighbours::group_start(lo, b), (hi - lo).div_ceil(8));
        let (_, rest) = std::mem::take(&mut live).split_at_mut(g0 - live_at);
        let (l, l_rest) = rest.split_at_mut(groups);
        (live, live_at) = (l_rest, g0 + groups);
        list.clear();
        PairPart {
            pairs: &pairs[lo..hi],
            history: h,
            live: l,
            pair_force: f,
            deferred: list,
        }
    })
}

/// Adds one deferred list's shares, in pair order, to the forces (and torques when
/// `frictional`) at `force`/`torque`; returns the largest |F|² a share left, N² (NaN ignored).
///
/// # Safety
/// Every share's j must index the arrays, and no one else may read or write the forces and
/// torques of those particles meanwhile.
#[inline]
pub(crate) unsafe fn add_list(
    list: &[Deferred],
    force: *mut DVec2,
    torque: *mut f64,
    frictional: bool,
) -> f64 {
    let mut max = 0.0f64;
    for d in list {
        let f = &mut *force.add(d.j as usize);
        *f += d.force;
        max = max.max(f.length_squared());
        if frictional {
            *torque.add(d.j as usize) += d.torque;
        }
    }
    max
}

/// One block's share of the pair loop: its pairs with their histories and stored forces, the
/// forces and torques of its particles (from `first` on), and its deferred list.
pub(crate) struct Block<'a> {
    pub first: usize,
    pub pairs: &'a [[u32; 2]],
    pub history: &'a mut [PackedHistory],
    /// Per group of eight pairs, 0 where all its histories are zero
    /// ([`crate::neighbours::PairList::live`]).
    pub live: &'a mut [u8],
    pub pair_force: &'a mut [DVec2],
    pub force: &'a mut [DVec2],
    pub torque: &'a mut [f64],
    pub deferred: &'a mut Vec<Deferred>,
    /// What to ask into L2 while the loop runs (AVX-512 loop only).
    pub ahead: Ahead,
}

/// The arguments of [`Block::run`] besides the block: the laws, the particle state, Δt and the
/// overlap limits.
pub(crate) type RunArgs<'a, N, T> = (&'a N, &'a T, PairState<'a>, f64, f64, f64);

/// Which machine code runs the pair loop. The same operations in the same order whichever
/// runs — no fused multiply-adds, which would round differently — so results are bit-identical
/// on every x86-64 machine whichever is chosen (tested). The best one the CPU has is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum Encoding {
    /// The scalar loop for baseline x86-64 (SSE2), or the target's default elsewhere.
    Baseline,
    /// The scalar loop VEX-encoded (AVX2): three-operand instructions, fewer register copies;
    /// about 5 % faster than the baseline at N = 1950 (`benches/ab.sh`).
    Avx2,
    /// Eight pairs at a time in AVX-512 registers (the `lanes` module): about 22 % faster than
    /// the AVX2 loop at N = 1950.
    Avx512,
}

/// Set by [`Encoding::limit`]: the best encoding allowed, as a u8 (`Encoding as u8`).
static LIMIT: std::sync::atomic::AtomicU8 =
    std::sync::atomic::AtomicU8::new(Encoding::Avx512 as u8);

impl Encoding {
    /// The encoding the pair loop uses: the best the CPU has (std caches the detection), up to
    /// the limit set by [`Encoding::limit`].
    pub fn current() -> Encoding {
        let limit = LIMIT.load(std::sync::atomic::Ordering::Relaxed);
        #[cfg(target_arch = "x86_64")]
        {
            if limit >= Encoding::Avx512 as u8
                && std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
            {
                return Encoding::Avx512;
            }
            if limit >= Encoding::Avx2 as u8 && std::arch::is_x86_feature_detected!("avx2") {
                return Encoding::Avx2;
            }
        }
        let _ = limit;
        Encoding::Baseline
    }

    /// Use at best `best` from now on (`Encoding::Avx512`: the best the CPU has). For tests and
    /// benchmarks that compare the encodings.
    pub fn limit(best: Encoding) {
        LIMIT.store(best as u8, std::sync::atomic::Ordering::Relaxed);
    }
}

impl Block<'_> {
    /// The block's pair loop in the machine code `encoding` (from [`Encoding::current`]);
    /// `keep_pair_forces` stores each pair's force. Returns true when a pair was flagged.
    pub(crate) fn run_encoded<N: NormalLaw, T: TangentialLaw>(
        self,
        args: RunArgs<'_, N, T>,
        encoding: Encoding,
        keep_pair_forces: bool,
    ) -> bool {
        match (encoding, keep_pair_forces) {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Encoding::current` returns Avx512 only when the CPU has AVX-512 F and DQ.
            (Encoding::Avx512, true) => unsafe { self.run_avx512::<N, T, true>(args) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Encoding::Avx512, false) => unsafe { self.run_avx512::<N, T, false>(args) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Encoding::current` returns Avx2 only when the CPU has AVX2.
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
    /// are evaluated together, one per lane ([`crate::lanes`]), with the same operations as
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
                        // at 10⁶ by perf samples; −1.5 % there, 11 of 12 pairs faster.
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

    #[inline(always)]
    fn run<N: NormalLaw, T: TangentialLaw, const KEEP: bool>(
        self,
        (normal, tangential, state, dt, overlap_limit, flag_overlap): RunArgs<'_, N, T>,
    ) -> bool {
        let (_, base, pos, vel, omega, radius) = state.slices();
        let (first, end) = (self.first, self.first + self.force.len());
        let force = self.force;
        // With friction the torques have the forces' length (one bounds check for both).
        let torque = if T::ACTIVE {
            &mut self.torque[..force.len()]
        } else {
            self.torque
        };
        let mut flagged = false;
        let live = self.live;
        for (k, ((&[i, j], h), pf)) in self
            .pairs
            .iter()
            .zip(self.history.iter_mut())
            .zip(self.pair_force.iter_mut())
            .enumerate()
        {
            let (i, j) = (i as usize, j as usize);
            // Indices into the state arrays (a pair below `base` wraps and fails the check).
            let (si, sj) = (i.wrapping_sub(base), j.wrapping_sub(base));
            let d = pos[si] - pos[sj];
            let (ai, aj) = (radius[si], radius[sj]);
            let reach = ai + aj;
            let dist2 = d.length_squared();
            if !(dist2 < reach * reach) {
                // Not touching (or NaN): the contact and its history end here.
                flagged |= dist2.is_nan();
                if N::HISTORY || T::ACTIVE {
                    *h = PackedHistory::default();
                }
                if KEEP {
                    *pf = DVec2::ZERO;
                }
                continue;
            }
            let dist = dist2.sqrt();
            // Coincident centres (dist = 0) get n = 0, no force: their overlap a_i + a_j is
            // beyond any allowed limit (max_overlap ≤ 1), so the step is flagged and stops.
            let normal_dir = d * (1.0 / fast_max(dist, f64::MIN_POSITIVE));
            let delta = reach - dist;
            // One comparison per pair; the exact test only for the rare deep ones.
            if delta > flag_overlap {
                flagged |= delta > overlap_limit * fast_min(ai, aj);
            }
            let a12 = if normal.needs_a12() {
                contact::reduced_radius(ai, aj)
            } else {
                0.0
            };
            // Lever arms to the middle of the overlap: one contact point for both bodies.
            let (li, lj) = (ai - 0.5 * delta, aj - 0.5 * delta);
            let mut history = h.unpack();
            let c = contact::resolve(
                normal,
                tangential,
                delta,
                normal_dir,
                vel[si] - vel[sj],
                omega[si],
                omega[sj],
                li,
                lj,
                a12,
                dt,
                &mut history,
            );
            if N::HISTORY || T::ACTIVE {
                *h = PackedHistory::pack(history);
                // The group may hold history now (the vector loop reads it then).
                live[k / 8] = 1;
            }
            if KEEP {
                *pf = c.force;
            }
            let torques = (c.torque_i, c.torque_j);
            add_pair::<T>(
                force,
                torque,
                self.deferred,
                (first, end),
                (i, j),
                c.force,
                torques,
            );
        }
        flagged
    }
}

/// Adds a touching pair's force and torques (block `first..end`): to i at once, to j at once
/// when j is in the block, else to j's deferred share — the fixed order of the module doc, the
/// same for the scalar and the vector loop.
#[inline(always)]
fn add_pair<T: TangentialLaw>(
    force: &mut [DVec2],
    torque: &mut [f64],
    deferred: &mut Vec<Deferred>,
    (first, end): (usize, usize),
    (i, j): (usize, usize),
    f: DVec2,
    (torque_i, torque_j): (f64, f64),
) {
    force[i - first] += f;
    if T::ACTIVE {
        torque[i - first] += torque_i;
    }
    if j < end {
        force[j - first] -= f;
        if T::ACTIVE {
            torque[j - first] += torque_j;
        }
    } else {
        deferred.push(Deferred {
            j: j as u32,
            force: -f,
            torque: torque_j,
        });
    }
}

/// min without NaN handling (one instruction; the operands here are finite radii).
#[inline(always)]
fn fast_min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// max without NaN handling (one instruction).
#[inline(always)]
fn fast_max(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// The deepest pair overlap `(δ/min(a_i, a_j), pair)`: NaN first, then the largest ratio, ties
/// to the lower pair index. O(pairs): called only when the pair loop flagged something.
pub fn worst_pair_overlap(pos: &[DVec2], radius: &[f64], pairs: &[[u32; 2]]) -> (f64, usize) {
    let mut worst = (0.0, 0);
    for (k, &[i, j]) in pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let reach = radius[i] + radius[j];
        let dist2 = (pos[i] - pos[j]).length_squared();
        if dist2.is_nan() {
            return (f64::NAN, k);
        }
        if dist2 < reach * reach {
            let ratio = (reach - dist2.sqrt()) / radius[i].min(radius[j]);
            if ratio > worst.0 {
                worst = (ratio, k);
            }
        }
    }
    worst
}
