//! Random particle placement without overlap, and the random generator behind it.

use glam::DVec2;

/// SplitMix64: a small, well-mixed generator whose output is fixed forever by its seed, on
/// every platform and for every version of this program's dependencies.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
}

/// Places `count` disks with radii uniform in `[r_min, r_max]` at random in the rectangle
/// `lo..hi`, wholly inside and without overlap (random sequential addition on a cell grid).
/// Returns `(centres, radii)`, or the number placed when the region is too full.
pub fn random_disks(
    count: usize,
    r_min: f64,
    r_max: f64,
    lo: DVec2,
    hi: DVec2,
    seed: u64,
) -> Result<(Vec<DVec2>, Vec<f64>), usize> {
    let mut rng = Rng::new(seed);
    // Cells of at least 2 r_max (a disk's overlaps lie in its cell's 3 × 3), and large enough
    // that there are about as many cells as disks in a region far larger than they need (a
    // square kilometre for a hundred millimetre disks had asked for 10¹⁴ cells). The cell size
    // changes only the search, never the placement.
    let size = hi - lo;
    let cells = 4.0 * count.max(1) as f64;
    let cell = (2.0 * r_max)
        .max((size.x * size.y / cells).sqrt())
        .max(size.x / cells)
        .max(size.y / cells);
    let nx = ((size.x / cell).ceil() as usize).max(1);
    let ny = ((size.y / cell).ceil() as usize).max(1);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
    let mut pos: Vec<DVec2> = Vec::with_capacity(count);
    let mut rad: Vec<f64> = Vec::with_capacity(count);
    const ATTEMPTS: usize = 2000;
    for _ in 0..count {
        let a = rng.range(r_min, r_max);
        if hi.x - lo.x < 2.0 * a || hi.y - lo.y < 2.0 * a {
            return Err(pos.len());
        }
        let mut placed = false;
        for _ in 0..ATTEMPTS {
            let p = DVec2::new(rng.range(lo.x + a, hi.x - a), rng.range(lo.y + a, hi.y - a));
            let cx = (((p.x - lo.x) / cell) as usize).min(nx - 1);
            let cy = (((p.y - lo.y) / cell) as usize).min(ny - 1);
            let mut free = true;
            'scan: for gy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                for gx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                    for &j in &grid[gy * nx + gx] {
                        let r = a + rad[j as usize];
                        if (pos[j as usize] - p).length_squared() < r * r {
                            free = false;
                            break 'scan;
                        }
                    }
                }
            }
            if free {
                grid[cy * nx + cx].push(pos.len() as u32);
                pos.push(p);
                rad.push(a);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(pos.len());
        }
    }
    Ok((pos, rad))
}
