//! Neighbour search: a Verlet list of candidate pairs built on a cell grid, O(N).
//!
//! Candidates are the pairs closer than `a_i + a_j + skin`. The list is rebuilt only when some
//! particle has moved more than half the skin since the last build (or a wall has moved enough
//! to matter), so between rebuilds no pair can come into contact unseen. Contact history lives in
//! flat arrays beside the pair list (not in a hash map) and is carried over by a merge of the two
//! sorted lists at each rebuild.
//!
//! # Contacts first
//! Some candidates do not touch: 18 % of them in the jammed packing of `dem bench` (2.3
//! candidates and 1.9 contacts per disk), more in looser or faster flows and with a larger skin.
//! Each block's pairs are therefore stored in two runs, each sorted: those touching at the build
//! first, then the others. The pair loop takes pairs eight at a time, and a group of eight that
//! touches nowhere and has no history to clear costs it only the distance test: no history read
//! or written, no law evaluated ([`PairList::live`] says which groups may hold history). Mixed
//! groups all but vanish, and the loop's touching branch predicts better. Which pairs touch
//! changes little between two builds, so most of the second run stays quiet. The order is a
//! function of the state at the build, so it is the same for any thread count; it changes the
//! order of additions against a plain sorted list (rounding, not physics).

use glam::DVec2;
use rayon::prelude::*;

use crate::engine::blocks::group_start;
use crate::model::contact::{ContactHistory, PackedHistory};

/// Candidate pairs `(i, j)` with `i < j`, block by block, and the per-pair state kept between
/// steps.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairList {
    /// Pair index → (i, j), i < j. Block by block (block b's pairs have i in b); within a block
    /// the pairs touching at the last build first, then the others, each run sorted
    /// lexicographically (module doc). Any order within a block is valid input.
    pub pairs: Vec<[u32; 2]>,
    /// Pair index → contact history (all zero while the pair does not touch).
    pub history: Vec<PackedHistory>,
    /// Pair index → force on i of the last force evaluation, N (on j it is the negative; zero
    /// while the pair does not touch). The only per-pair result the step stores: overlaps,
    /// normal and tangential forces and torques follow from it and the positions
    /// ([`crate::engine::world::World::outcomes`]).
    #[serde(default)]
    pub force: Vec<DVec2>,
    /// Block b of the pair loop ([`crate::engine::blocks::BLOCK`] particles) owns the pairs
    /// `block_start[b]..block_start[b + 1]` (those whose i is in the block).
    #[serde(default)]
    pub block_start: Vec<usize>,
    /// The last block the pairs of block b reach: the largest block of their j (b itself when
    /// none leaves it). Derived from `pairs` (not written to restart files).
    #[serde(skip)]
    pub block_reach: Vec<usize>,
    /// One byte per group of eight pairs of a block (block b's groups start at
    /// [`PairList::group_start`]`(b)`): 0 only if every history in the group is zero, so the
    /// pair loop may take them as zero without reading them; 1 where the group may hold history.
    /// The pair loop keeps it so; anything else that writes histories only ever clears them.
    /// Derived (not written to restart files).
    #[serde(skip)]
    pub live: Vec<u8>,
}

impl PairList {
    /// Number of candidate pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }
    /// True when there are no candidates.
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// Replaces the pair list by `new_pairs` (sorted) for the particles at `pos` with radii
    /// `radius`, keeping the history and last force of pairs present in both, and puts each
    /// block's touching pairs first (module doc). Block by block (a pair stays in the block of
    /// its i), each block written straight into its place in the new arrays, in parallel
    /// ([`crate::engine::fast::team::map`]): the same result for any number of threads.
    pub fn replace(&mut self, new_pairs: Vec<[u32; 2]>, pos: &[DVec2], radius: &[f64]) {
        let blocks = pos.len().div_ceil(crate::engine::blocks::BLOCK).max(1);
        let (old, new) = (
            block_ranges(&self.pairs, blocks),
            block_ranges(&new_pairs, blocks),
        );
        let len = new_pairs.len();
        let mut pairs = vec![[0u32; 2]; len];
        let mut history = vec![PackedHistory::default(); len];
        let mut force = vec![DVec2::ZERO; len];
        let mut live = vec![0u8; group_start(len, blocks)];
        let groups: Vec<usize> = (0..=blocks).map(|b| group_start(new[b], b)).collect();
        let items: Vec<_> = split_by(&mut pairs, &new)
            .into_iter()
            .zip(split_by(&mut history, &new))
            .zip(split_by(&mut force, &new))
            .zip(split_by(&mut live, &groups))
            .enumerate()
            .map(|(b, (((p, h), f), l))| {
                (
                    b,
                    Carried {
                        pairs: p,
                        history: h,
                        force: f,
                        live: l,
                    },
                )
            })
            .collect();
        let (old_pairs, old_history, old_force) = (&self.pairs, &self.history, &self.force);
        let reach = crate::engine::fast::team::map(items, |(b, out)| {
            let o = old[b]..old[b + 1];
            let own = &new_pairs[new[b]..new[b + 1]];
            carry_block(
                (
                    &old_pairs[o.clone()],
                    &old_history[o.clone()],
                    &old_force[o],
                ),
                own,
                pos,
                radius,
                out,
            );
            reach_of(own, b, blocks)
        });
        self.pairs = pairs;
        self.history = history;
        self.force = force;
        self.live = live;
        self.block_start = new;
        self.block_reach = reach;
    }

    /// Where block b's groups of eight pairs start in [`PairList::live`] ([`group_start`]).
    pub fn group_start(&self, b: usize) -> usize {
        group_start(self.block_start[b], b)
    }

    /// The pair arrays the pair loop and the sweep take, and [`PairList::block_reach`].
    pub fn arrays(&mut self) -> (crate::engine::blocks::PairArrays<'_>, &[usize]) {
        let arrays = crate::engine::blocks::PairArrays {
            pairs: &self.pairs,
            history: &mut self.history,
            force: &mut self.force,
            block_start: &self.block_start,
            live: &mut self.live,
        };
        (arrays, &self.block_reach)
    }

    /// Makes the derived parts consistent with `pairs` (after reading a restart file written
    /// before they existed): forces sized to the pairs, block starts.
    pub fn repair(&mut self, n: usize) {
        self.force.resize(self.pairs.len(), DVec2::ZERO);
        self.history
            .resize(self.pairs.len(), PackedHistory::default());
        self.index_blocks(n);
    }

    fn index_blocks(&mut self, n: usize) {
        let blocks = n.div_ceil(crate::engine::blocks::BLOCK).max(1);
        self.block_start = block_ranges(&self.pairs, blocks);
        self.block_reach = (0..blocks)
            .map(|b| {
                let own = &self.pairs[self.block_start[b]..self.block_start[b + 1]];
                reach_of(own, b, blocks)
            })
            .collect();
        self.live = vec![0; self.group_start(blocks)];
        for b in 0..blocks {
            let own = &self.history[self.block_start[b]..self.block_start[b + 1]];
            let g0 = self.group_start(b);
            mark_live(own, &mut self.live[g0..]);
        }
    }

    /// The fraction of pairs whose j lies in a later block than their i (their force on j is
    /// added in the sequential pass after the parallel pair loop): small when the particles
    /// are ordered in space.
    pub fn cross_block_fraction(&self) -> f64 {
        let b = crate::engine::blocks::BLOCK as u32;
        let cross = self.pairs.iter().filter(|p| p[0] / b != p[1] / b).count();
        cross as f64 / self.pairs.len().max(1) as f64
    }
}

/// [`PairList::block_reach`] of block `b` (of `blocks`), whose pairs are `own`: the largest
/// block of their j, b itself when none leaves it.
fn reach_of(own: &[[u32; 2]], b: usize, blocks: usize) -> usize {
    let block = crate::engine::blocks::BLOCK;
    (own.iter().map(|&[_, j]| j as usize / block))
        .fold(b, usize::max)
        .min(blocks - 1)
}

/// Where each of `blocks` blocks starts in `pairs` (grouped by the block of their i), and the
/// end: `blocks + 1` entries.
fn block_ranges(pairs: &[[u32; 2]], blocks: usize) -> Vec<usize> {
    let block = crate::engine::blocks::BLOCK;
    let mut starts: Vec<usize> = (0..blocks)
        .map(|b| pairs.partition_point(|p| (p[0] as usize) < b * block))
        .collect();
    starts.push(pairs.len());
    starts
}

/// Where [`carry_block`] writes one block: its places in the new pair list's arrays and its
/// groups' bytes of [`PairList::live`].
struct Carried<'a> {
    pairs: &'a mut [[u32; 2]],
    history: &'a mut [PackedHistory],
    force: &'a mut [DVec2],
    live: &'a mut [u8],
}

/// `v` cut at `bounds` (increasing, from 0 or later to at most `v.len()`): the slices
/// `bounds[k]..bounds[k + 1]`.
fn split_by<'a, T>(mut v: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut at = bounds[0];
    v = &mut v[at..];
    let mut parts = Vec::with_capacity(bounds.len().saturating_sub(1));
    for &end in &bounds[1..] {
        let (part, rest) = std::mem::take(&mut v).split_at_mut(end - at);
        parts.push(part);
        v = rest;
        at = end;
    }
    parts
}

/// One block of [`PairList::replace`]: the block's new pairs (sorted) with the history and last
/// force of those the old block (`pairs`, `history`, `force`, in any order) had, touching pairs
/// first, written to `out` with a live byte per group of eight.
#[allow(clippy::type_complexity)]
fn carry_block(
    (pairs, history, force): (&[[u32; 2]], &[PackedHistory], &[DVec2]),
    new_pairs: &[[u32; 2]],
    pos: &[DVec2],
    radius: &[f64],
    out: Carried<'_>,
) {
    // The old pairs sorted (a stable sort, which merges the block's two runs in one pass), to
    // find the pairs present in both by a merge.
    let mut old_order: Vec<u32> = (0..pairs.len() as u32).collect();
    old_order.sort_by_key(|&k| pairs[k as usize]);
    let old_sorted: Vec<[u32; 2]> = old_order.iter().map(|&k| pairs[k as usize]).collect();
    let from_sorted = carried(&old_sorted, new_pairs);
    // The new order: touching pairs first (a stable partition of the sorted pairs).
    let touching = |&[i, j]: &[u32; 2]| {
        let (i, j) = (i as usize, j as usize);
        let reach = radius[i] + radius[j];
        (pos[i] - pos[j]).length_squared() < reach * reach
    };
    let (near, apart): (Vec<u32>, Vec<u32>) =
        (0..new_pairs.len() as u32).partition(|&m| touching(&new_pairs[m as usize]));
    for (k, m) in near.into_iter().chain(apart).enumerate() {
        out.pairs[k] = new_pairs[m as usize];
        let a = from_sorted[m as usize];
        if a != u32::MAX {
            let old = old_order[a as usize] as usize;
            out.history[k] = history[old];
            out.force[k] = force[old];
        }
    }
    mark_live(out.history, out.live);
}

/// One block's [`PairList::live`] bytes from its histories (`live` from the block's first
/// group): a group is live where some history in it is not zero.
fn mark_live(history: &[PackedHistory], live: &mut [u8]) {
    for (l, group) in live.iter_mut().zip(history.chunks(8)) {
        *l = group.iter().any(|h| !h.is_zero()) as u8;
    }
}

/// For each key of `new` (sorted), its index in `old` (sorted) or `u32::MAX` where it is new:
/// a merge of the two sorted lists.
pub fn carried<K: Ord>(old: &[K], new: &[K]) -> Vec<u32> {
    let mut from = vec![u32::MAX; new.len()];
    let (mut a, mut b) = (0, 0);
    while a < old.len() && b < new.len() {
        match old[a].cmp(&new[b]) {
            std::cmp::Ordering::Less => a += 1,
            std::cmp::Ordering::Greater => b += 1,
            std::cmp::Ordering::Equal => {
                from[b] = a as u32;
                a += 1;
                b += 1;
            }
        }
    }
    from
}

/// `values` taken at the indices `from` (see [`carried`]); default where there is none.
pub fn take<V: Copy + Default>(from: &[u32], values: &[V]) -> Vec<V> {
    from.iter()
        .map(|&a| values.get(a as usize).copied().unwrap_or_default())
        .collect()
}

/// The history of each key of `new` (sorted) taken from `old` (sorted, with `old_history`)
/// where the key was already there, zero where it is new.
pub fn carry_history<K: Ord>(
    old: &[K],
    old_history: &[ContactHistory],
    new: &[K],
) -> Vec<ContactHistory> {
    take(&carried(old, new), old_history)
}

/// A uniform grid of square cells over the particles' bounding box.
struct CellGrid {
    origin: DVec2,
    inv_size: f64,
    nx: usize,
    ny: usize,
    /// Cell → start in `members` (nx·ny + 1 entries).
    start: Vec<u32>,
    /// Particle indices sorted by cell, increasing index within a cell.
    members: Vec<u32>,
    /// The members' positions and radii, in the members' order: the search reads the cells of
    /// a row as one contiguous run.
    member_pos: Vec<DVec2>,
    member_radius: Vec<f64>,
}

impl CellGrid {
    fn new(pos: &[DVec2], radius: &[f64], cell: f64) -> Self {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        // Never more cells than ~4 per particle, whatever the spread (a sparse or exploding
        // scene must not allocate a huge grid).
        let extent = (hi - lo).max(DVec2::splat(cell));
        let max_cells = (4 * pos.len()).max(16) as f64;
        let mut size = cell;
        while (extent.x / size).ceil() * (extent.y / size).ceil() > max_cells {
            size *= 1.5;
        }
        let nx = ((extent.x / size).floor() as usize + 1).max(1);
        let ny = ((extent.y / size).floor() as usize + 1).max(1);
        let inv_size = 1.0 / size;
        let cell_of = |p: DVec2| -> usize {
            let cx = (((p.x - lo.x) * inv_size) as usize).min(nx - 1);
            let cy = (((p.y - lo.y) * inv_size) as usize).min(ny - 1);
            cy * nx + cx
        };
        let mut start = vec![0u32; nx * ny + 1];
        let cells: Vec<u32> = pos.iter().map(|p| cell_of(*p) as u32).collect();
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; pos.len()];
        for (i, &c) in cells.iter().enumerate() {
            members[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        Self {
            origin: lo,
            inv_size,
            nx,
            ny,
            start,
            member_pos: members.iter().map(|&i| pos[i as usize]).collect(),
            member_radius: members.iter().map(|&i| radius[i as usize]).collect(),
            members,
        }
    }

    fn cell_coords(&self, p: DVec2) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) * self.inv_size) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) * self.inv_size) as usize).min(self.ny - 1);
        (cx, cy)
    }
}

/// All pairs `i < j` with `|r_i − r_j| < a_i + a_j + skin`, sorted, found on a cell grid.
/// Deterministic for any number of threads.
pub fn candidate_pairs(pos: &[DVec2], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
    if pos.len() < 2 {
        return Vec::new();
    }
    let a_max = radius.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::new(pos, radius, 2.0 * a_max + skin);
    const CHUNK: usize = 1024;
    let chunks: Vec<Vec<[u32; 2]>> =
        crate::engine::fast::team::map((0..pos.len().div_ceil(CHUNK)).collect(), |c| {
            let mut out = Vec::new();
            let mut js: Vec<u32> = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(pos.len()) {
                js.clear();
                let (cx, cy) = grid.cell_coords(pos[i]);
                let (pi, ai) = (pos[i], radius[i]);
                let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(grid.nx - 1));
                for gy in cy.saturating_sub(1)..=(cy + 1).min(grid.ny - 1) {
                    // The three cells of this row are one run of members.
                    let row = gy * grid.nx;
                    let run = grid.start[row + x0] as usize..grid.start[row + x1 + 1] as usize;
                    let members = &grid.members[run.clone()];
                    let near = grid.member_pos[run.clone()].iter();
                    for ((&j, &pj), &aj) in members.iter().zip(near).zip(&grid.member_radius[run]) {
                        if (j as usize) <= i {
                            continue;
                        }
                        let reach = ai + aj + skin;
                        if (pj - pi).length_squared() < reach * reach {
                            js.push(j);
                        }
                    }
                }
                js.sort_unstable();
                out.extend(js.iter().map(|&j| [i as u32, j]));
            }
            out
        });
    chunks.concat()
}

/// The same pairs as [`candidate_pairs`] by checking all N²/2 pairs (for tests).
pub fn candidate_pairs_brute_force(pos: &[DVec2], radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let reach = radius[i] + radius[j] + skin;
            if (pos[j] - pos[i]).length_squared() < reach * reach {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

/// An order of the particles along space, for cache locality: by cell of a grid of side `cell`
/// (m) in Morton (Z-curve) order, by index within a cell. Returned as `order[k]` = the index of
/// the particle that goes to index k. Deterministic (a sort on unique keys).
pub fn spatial_order(pos: &[DVec2], cell: f64) -> Vec<u32> {
    let mut lo = DVec2::splat(f64::INFINITY);
    for p in pos {
        lo = lo.min(*p);
    }
    let inv = 1.0 / cell;
    // `as u32` saturates (and maps NaN to 0), so any position gets a key.
    let key = |p: DVec2| -> u64 {
        let cx = ((p.x - lo.x) * inv) as u32;
        let cy = ((p.y - lo.y) * inv) as u32;
        spread_bits(cx) | (spread_bits(cy) << 1)
    };
    let mut keyed: Vec<(u64, u32)> = pos
        .iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i as u32))
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The bits of `x` moved to the even bit positions of a u64 (for Morton keys).
fn spread_bits(x: u32) -> u64 {
    let mut v = x as u64;
    v = (v | (v << 16)) & 0x0000_FFFF_0000_FFFF;
    v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
    v = (v | (v << 2)) & 0x3333_3333_3333_3333;
    v = (v | (v << 1)) & 0x5555_5555_5555_5555;
    v
}
