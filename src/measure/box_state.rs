//! Macroscopic measurements of a box: wall stresses, the averaged stress tensor from contacts and
//! velocities, strains, area fraction, coordination number. Compression positive.

use glam::DVec2;

use crate::engine::world::World;
use crate::model::walls::BoxWalls;

/// A symmetric 2×2 tensor (xx, zz, xz), N/m for stresses.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tensor2 {
    /// xx component.
    pub xx: f64,
    /// zz (vertical) component.
    pub zz: f64,
    /// xz component.
    pub xz: f64,
}

impl Tensor2 {
    /// Principal values (σ1 ≥ σ2).
    pub fn principal(&self) -> (f64, f64) {
        let mean = 0.5 * (self.xx + self.zz);
        let r = (0.25 * (self.xx - self.zz).powi(2) + self.xz * self.xz).sqrt();
        (mean + r, mean - r)
    }
}

/// The measurements of one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BoxState {
    /// Box width x (right − left wall), m.
    pub width: f64,
    /// Box height z (top − bottom wall), m.
    pub height: f64,
    /// σxx = F_x(right wall)/z, N/m.
    pub wall_xx: f64,
    /// σzz = F_z(top wall)/x, N/m.
    pub wall_zz: f64,
    /// Averaged stress σ = (1/V)[Σ m v'v' + Σ_c l ⊗ f] over the box, N/m.
    pub stress: Tensor2,
    /// The kinetic part of `stress` alone, N/m.
    pub kinetic_stress: Tensor2,
    /// Σ π a² / (x z).
    pub area_fraction: f64,
    /// Mean number of contacts per particle (particle–particle contacts, 2 N_c / N).
    pub coordination: f64,
}

impl BoxState {
    /// Engineering strains (ε_xx, ε_zz, ε_v) from the reference box `x0` × `z0`, m: ε = (L − L0)/L0,
    /// ε_v = (A − A0)/A0, negative in compression.
    pub fn strains(&self, x0: f64, z0: f64) -> (f64, f64, f64) {
        (
            (self.width - x0) / x0,
            (self.height - z0) / z0,
            (self.width * self.height - x0 * z0) / (x0 * z0),
        )
    }
}

/// Measures the box of `w` whose walls are `walls` (by role).
///
/// The contact part of the stress sums, over every contact, (branch vector) ⊗ (force) with the
/// sign that makes compression positive: a pair contributes (r_i − r_j) ⊗ f_i, a wall contact
/// (r_p − c) ⊗ f_p with c the contact point on the wall line. In static equilibrium this equals
/// the wall stresses exactly (the virial theorem: only the wall contacts remain). The kinetic
/// part uses the velocity relative to the affine field the moving walls impose.
pub fn measure_box(w: &World, walls: BoxWalls) -> BoxState {
    let (left, right, bottom, top) = (
        &w.walls[walls.left],
        &w.walls[walls.right],
        &w.walls[walls.bottom],
        &w.walls[walls.top],
    );
    let x0 = left.point().x;
    let z0 = bottom.point().y;
    let width = right.point().x - x0;
    let height = top.point().y - z0;
    let area = width * height;
    let p = &w.particles;
    let mut s = Tensor2::default();
    for (k, o) in w.outcomes().iter().enumerate() {
        if o.overlap > 0.0 {
            let [i, j] = w.pairs.pairs[k];
            let l = p.pos[i as usize] - p.pos[j as usize];
            add(&mut s, l, o.force);
        }
    }
    // Wall contacts: Σ (r_p − c) ⊗ f_p, accumulated by the wall pass of the step.
    for wall in &w.walls {
        s.xx += wall.virial[0];
        s.zz += wall.virial[1];
        s.xz += wall.virial[2];
    }
    // Kinetic part, relative to the affine velocity field of the box.
    let rate = DVec2::new(right.velocity * right.normal.x, top.velocity * top.normal.y);
    let mut kin = Tensor2::default();
    for i in 0..p.len() {
        let rel = p.pos[i] - DVec2::new(x0, z0);
        let affine = DVec2::new(rate.x * rel.x / width, rate.y * rel.y / height);
        let v = p.vel[i] - affine;
        add(&mut kin, v * p.mass[i], v);
    }
    let total = Tensor2 {
        xx: (s.xx + kin.xx) / area,
        zz: (s.zz + kin.zz) / area,
        xz: (s.xz + kin.xz) / area,
    };
    BoxState {
        width,
        height,
        wall_xx: right.force.x / height,
        wall_zz: top.force.y / width,
        stress: total,
        kinetic_stress: Tensor2 {
            xx: kin.xx / area,
            zz: kin.zz / area,
            xz: kin.xz / area,
        },
        area_fraction: p.total_area() / area,
        coordination: 2.0 * w.contact_count() as f64 / p.len().max(1) as f64,
    }
}

fn add(t: &mut Tensor2, l: DVec2, f: DVec2) {
    t.xx += l.x * f.x;
    t.zz += l.y * f.y;
    t.xz += 0.5 * (l.x * f.y + l.y * f.x);
}

/// Mean diameters of wall band left out of [`bulk_area_fraction`].
pub const BULK_MARGIN: f64 = 3.0;

/// The area fraction of the bulk: the share of the box, minus a band of `margin` mean diameters
/// along each of its four walls, that disks cover (each disk's part inside the inner rectangle,
/// less the lens of every touching pair whose contact point lies inside, so that overlaps are
/// not counted twice). A wall orders the first layers of disks against it and leaves gaps that
/// the bulk does not have: the box average Σπa²/(xz) of a 1950-disk packing lies about 0.007
/// below its bulk value. 0 when the band leaves no inner rectangle.
pub fn bulk_area_fraction(w: &World, walls: BoxWalls, margin: f64) -> f64 {
    let p = &w.particles;
    if p.is_empty() {
        return 0.0;
    }
    let mean_diameter = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let band = margin * mean_diameter;
    let lo = DVec2::new(
        w.walls[walls.left].point().x + band,
        w.walls[walls.bottom].point().y + band,
    );
    let hi = DVec2::new(
        w.walls[walls.right].point().x - band,
        w.walls[walls.top].point().y - band,
    );
    if hi.x <= lo.x || hi.y <= lo.y {
        return 0.0;
    }
    let inside = |c: DVec2| c.x >= lo.x && c.x <= hi.x && c.y >= lo.y && c.y <= hi.y;
    let mut covered: f64 = (0..p.len())
        .map(|i| disk_in_rectangle(p.pos[i], p.radius[i], lo, hi))
        .sum();
    for (k, o) in w.outcomes().iter().enumerate() {
        if o.overlap > 0.0 {
            let [i, j] = w.pairs.pairs[k].map(|x| x as usize);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            let d = (p.pos[i] - p.pos[j]).length();
            // The contact point, halfway through the overlap.
            let n = (p.pos[i] - p.pos[j]) / d;
            if inside(p.pos[j] + n * (rj - 0.5 * o.overlap)) {
                covered -= lens_area(ri, rj, d);
            }
        }
    }
    covered / ((hi.x - lo.x) * (hi.y - lo.y))
}

/// The area of the disk (centre `c`, radius `a`) inside the rectangle `lo`–`hi`: πa² when it
/// lies inside, else the clipped chord lengths integrated over x (midpoint rule on 512 strips
/// in the substitution x = c.x − a cos θ, which removes the square root's end singularity:
/// relative error below 1e-5 of the disk).
fn disk_in_rectangle(c: DVec2, a: f64, lo: DVec2, hi: DVec2) -> f64 {
    if c.x - a >= lo.x && c.x + a <= hi.x && c.y - a >= lo.y && c.y + a <= hi.y {
        return std::f64::consts::PI * a * a;
    }
    if c.x + a <= lo.x || c.x - a >= hi.x || c.y + a <= lo.y || c.y - a >= hi.y {
        return 0.0;
    }
    const STRIPS: usize = 512;
    let dtheta = std::f64::consts::PI / STRIPS as f64;
    let mut area = 0.0;
    for k in 0..STRIPS {
        let theta = (k as f64 + 0.5) * dtheta;
        let x = c.x - a * theta.cos();
        if x < lo.x || x > hi.x {
            continue;
        }
        let s = a * theta.sin();
        let chord = ((c.y + s).min(hi.y) - (c.y - s).max(lo.y)).max(0.0);
        // dx = a sin θ dθ.
        area += chord * s * dtheta;
    }
    area
}

/// The area two circles of radii `r1`, `r2` at distance `d` share (0 apart, the smaller disk
/// when one holds the other).
pub fn lens_area(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    if d <= (r1 - r2).abs() {
        return std::f64::consts::PI * r1.min(r2).powi(2);
    }
    let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1))
        .clamp(-1.0, 1.0)
        .acos();
    let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2))
        .clamp(-1.0, 1.0)
        .acos();
    let k = ((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2)).max(0.0);
    r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * k.sqrt()
}
