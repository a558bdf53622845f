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
