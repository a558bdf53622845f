//! Neighbour search: a Verlet list of candidate pairs built on a cell grid, O(N).
//!
//! Candidates are the pairs closer than `a_i + a_j + skin`. The list is rebuilt only when some
//! particle has moved more than half the skin since the last build (or a wall has moved enough
//! to matter), so between rebuilds no pair can come into contact unseen. Contact history lives in
//! flat arrays beside the pair list (not in a hash map) and is carried over by a merge of the two
//! sorted lists at each rebuild.

use glam::DVec2;
use rayon::prelude::*;

use crate::contact::ContactHistory;

/// Candidate pairs `(i, j)` with `i < j`, sorted, and the per-pair state kept between steps.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairList {
    /// Pair index → (i, j), i < j, sorted lexicographically.
    pub pairs: Vec<[u32; 2]>,
    /// Pair index → contact history (all zero while the pair does not touch).
    pub history: Vec<ContactHistory>,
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

    /// Replaces the pair list by `new_pairs` (sorted), keeping the history of pairs present in
    /// both. (`n`, the number of particles, is kept for callers; forces are summed in pair
    /// order, so no per-particle index is needed.)
    pub fn replace(&mut self, new_pairs: Vec<[u32; 2]>, _n: usize) {
        self.history = carry_history(&self.pairs, &self.history, &new_pairs);
        self.pairs = new_pairs;
    }
}

/// The history of each key of `new` (sorted) taken from `old` (sorted, with `old_history`)
/// where the key was already there, zero where it is new: a merge of the two sorted lists.
pub fn carry_history<K: Ord>(
    old: &[K],
    old_history: &[ContactHistory],
    new: &[K],
) -> Vec<ContactHistory> {
    let mut history = vec![ContactHistory::default(); new.len()];
    let (mut a, mut b) = (0, 0);
    while a < old.len() && b < new.len() {
        match old[a].cmp(&new[b]) {
            std::cmp::Ordering::Less => a += 1,
            std::cmp::Ordering::Greater => b += 1,
            std::cmp::Ordering::Equal => {
                history[b] = old_history[a];
                a += 1;
                b += 1;
            }
        }
    }
    history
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
}

impl CellGrid {
    fn new(pos: &[DVec2], cell: f64) -> Self {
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
    let grid = CellGrid::new(pos, 2.0 * a_max + skin);
    const CHUNK: usize = 1024;
    let chunks: Vec<Vec<[u32; 2]>> = (0..pos.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut js: Vec<u32> = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(pos.len()) {
                js.clear();
                let (cx, cy) = grid.cell_coords(pos[i]);
                let (pi, ai) = (pos[i], radius[i]);
                for gy in cy.saturating_sub(1)..=(cy + 1).min(grid.ny - 1) {
                    for gx in cx.saturating_sub(1)..=(cx + 1).min(grid.nx - 1) {
                        let cell = gy * grid.nx + gx;
                        let members =
                            &grid.members[grid.start[cell] as usize..grid.start[cell + 1] as usize];
                        for &j in members {
                            if (j as usize) <= i {
                                continue;
                            }
                            let reach = ai + radius[j as usize] + skin;
                            if (pos[j as usize] - pi).length_squared() < reach * reach {
                                js.push(j);
                            }
                        }
                    }
                }
                js.sort_unstable();
                out.extend(js.iter().map(|&j| [i as u32, j]));
            }
            out
        })
        .collect();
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
