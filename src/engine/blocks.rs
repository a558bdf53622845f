//! The pair loop's blocks: particles in blocks of [`BLOCK`] consecutive indices, each with its
//! share of the pair list, and what a block hands on (its deferred shares, its sweep outcome).
//! The reference kernels ([`crate::engine::forces`]) and the fast ones ([`crate::engine::fast`])
//! both work on these.

use glam::DVec2;

use crate::model::contact::PackedHistory;

/// Particles per block of the pair loop. Fixed (never derived from the thread count), so the
/// order of additions is too. 2048 disks (≈ 130 kB of the state the loop reads) fit in L2.
pub const BLOCK: usize = 2048;

/// From this many particles on (about 8 MB of state, beyond L2) the AVX-512 pair loop
/// prefetches the j side of the pairs ahead; below it everything is in L2 and the prefetches
/// only cost (measured: benches/LOG.md, "Measurements once kept in doc comments").
pub(crate) const PREFETCH_FROM: usize = 20_000;

/// Address ranges (start, end in bytes) that the AVX-512 pair loop asks into L2 as it goes, a
/// few lines per group of pairs, spread over the whole block. [`crate::engine::fast::sweep`] gives it the
/// kick state of the block the same thread sweeps next, so that the kick that follows finds its
/// lines there instead of waiting for them (measured: benches/LOG.md; on several threads from
/// [`crate::engine::fast::sweep::AHEAD_ON_THREADS_FROM`]). Empty ranges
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

/// Particle state read by the pair loop: the arrays from particle `base` on (0 for the whole
/// world; [`crate::engine::fast::sweep`] gives each block only the particles its pairs reach).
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
    pub(crate) fn slices(&self) -> (usize, usize, &'a [DVec2], &'a [DVec2], &'a [f64], &'a [f64]) {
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
/// ([`crate::engine::neighbours::PairList`] describes each).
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
        let (g0, groups) = (group_start(lo, b), (hi - lo).div_ceil(8));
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

/// The particles' forces and torques cut at the block boundaries, block by block (the torques
/// only when `frictional`, empty slices otherwise): what each block's task of the pair loop adds
/// into. Endless (empty slices past the end): zip it with the blocks' pair parts.
pub(crate) fn split_forces<'a>(
    force: &'a mut [DVec2],
    torque: &'a mut [f64],
    frictional: bool,
) -> impl Iterator<Item = (&'a mut [DVec2], &'a mut [f64])> {
    let mut f_rest: &mut [DVec2] = force;
    let mut t_rest: &mut [f64] = if frictional { torque } else { &mut [] };
    std::iter::from_fn(move || {
        let n_f = BLOCK.min(f_rest.len());
        let (f, f_next) = std::mem::take(&mut f_rest).split_at_mut(n_f);
        f_rest = f_next;
        let n_t = BLOCK.min(t_rest.len());
        let (t, t_next) = std::mem::take(&mut t_rest).split_at_mut(n_t);
        t_rest = t_next;
        Some((f, t))
    })
}

/// Runs the pair loop's block tasks, on this thread or over rayon's (one task each): whether any
/// flagged a pair.
pub(crate) fn any_flagged<X: Send>(tasks: Vec<X>, run: impl Fn(X) -> bool + Sync + Send) -> bool {
    use rayon::prelude::*;
    if rayon::current_num_threads() == 1 || tasks.len() == 1 {
        tasks.into_iter().map(run).fold(false, |a, b| a | b)
    } else {
        tasks
            .into_par_iter()
            .map(run)
            .reduce(|| false, |a, b| a | b)
    }
}

/// The deferred shares of every block into the whole world's forces (and torques when
/// `frictional`), by descending source block, each list in pair order (the fixed order of
/// [`crate::engine::forces`]).
///
/// # Safety
/// Every share's j must index `force` and `torque` (the pair loop indexed it in its state,
/// which covers them).
pub(crate) unsafe fn add_deferred(
    lists: &[Vec<Deferred>],
    force: &mut [DVec2],
    torque: &mut [f64],
    frictional: bool,
) {
    let (f, t) = (force.as_mut_ptr(), torque.as_mut_ptr());
    for list in lists.iter().rev() {
        add_list(list, f, t, frictional);
    }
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
    /// ([`crate::engine::neighbours::PairList::live`]).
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

/// Where the groups of eight pairs of block `b`, whose pairs start at `pair_start`, start in
/// [`PairList::live`]: every block before it adds at most one partial group.
pub fn group_start(pair_start: usize, b: usize) -> usize {
    pair_start / 8 + b
}

/// What a sweep found.
#[derive(Clone, Copy, Debug, Default)]
pub struct SweepOutcome {
    /// A pair overlapped beyond the limit or had a position that is not finite.
    pub flagged: bool,
    /// The largest |v(t+Δt/2)|² after the kicks, m²/s² (as [`crate::engine::integrate::kick_drift`]).
    pub max_speed2: f64,
    /// The largest |F|² over the particles' forces after their walls' contacts, their own
    /// block's pairs and the deferred shares, N² (NaN ignored, as in `max_speed2`): gravity is
    /// still to come, so the caller takes it into its bound.
    pub max_force2: f64,
}

impl SweepOutcome {
    /// Both outcomes in one (the workers' of one sweep).
    pub fn merge(self, other: Self) -> Self {
        Self {
            flagged: self.flagged | other.flagged,
            max_speed2: self.max_speed2.max(other.max_speed2),
            max_force2: self.max_force2.max(other.max_force2),
        }
    }
}
