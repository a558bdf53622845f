//! Particle state: disks, stored as a struct of arrays.

use glam::DVec2;

/// Moment of inertia factor of a solid disk: `I = q m a²` with `q = 1/2`.
pub const DISK_INERTIA_FACTOR: f64 = 0.5;

/// All particles of a simulation, one array per field (struct of arrays). The index of a
/// particle can change during a run (large worlds are reordered along space for cache locality,
/// [`crate::engine::neighbours::spatial_order`]); its identity is `id`, its index in the input. Everything
/// a user sees (CSV, recordings, diagnostics) is by id.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    /// The particle's id: its index in the scenario (or in the order it was pushed).
    #[serde(default)]
    pub id: Vec<u32>,
    /// Centre position, m.
    pub pos: Vec<DVec2>,
    /// Velocity, m/s. Between steps this is the full-step velocity v(t).
    pub vel: Vec<DVec2>,
    /// Rotation angle, rad (counter-clockwise), integrated from `omega`.
    pub angle: Vec<f64>,
    /// Angular velocity, rad/s (counter-clockwise).
    pub omega: Vec<f64>,
    /// Radius `a`, m.
    pub radius: Vec<f64>,
    /// Mass `m`, kg.
    pub mass: Vec<f64>,
    /// `1/m`, 1/kg.
    pub inv_mass: Vec<f64>,
    /// `1/I` with `I = m a²/2`, 1/(kg m²).
    pub inv_inertia: Vec<f64>,
    /// Total force of the last force evaluation (contacts, walls, gravity), N.
    pub force: Vec<DVec2>,
    /// Total torque of the last force evaluation, N m.
    pub torque: Vec<f64>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Adds one disk at rest-frame state `(pos, vel, omega)` with radius `a` (m) and mass `m` (kg).
    pub fn push(&mut self, pos: DVec2, vel: DVec2, omega: f64, radius: f64, mass: f64) {
        self.id.push(self.pos.len() as u32);
        self.pos.push(pos);
        self.vel.push(vel);
        self.angle.push(0.0);
        self.omega.push(omega);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia
            .push(1.0 / (DISK_INERTIA_FACTOR * mass * radius * radius));
        self.force.push(DVec2::ZERO);
        self.torque.push(0.0);
    }

    /// True when the particles are in their input order (index = id).
    pub fn in_input_order(&self) -> bool {
        self.id.iter().enumerate().all(|(k, &id)| k as u32 == id)
    }

    /// `values` (one per particle, by index) rearranged by id: entry `id` is the value of the
    /// particle with that id.
    pub fn by_id<T: Copy + Default>(&self, values: &[T]) -> Vec<T> {
        let mut out = vec![T::default(); values.len()];
        for (&id, &v) in self.id.iter().zip(values) {
            out[id as usize] = v;
        }
        out
    }

    /// Index → id map as a function (for pair lists and diagnostics).
    #[inline]
    pub fn id_of(&self, index: usize) -> u32 {
        self.id.get(index).copied().unwrap_or(index as u32)
    }

    /// Ids 0..n when they are missing (a restart file written before ids existed).
    pub fn repair_ids(&mut self) {
        if self.id.len() != self.pos.len() {
            self.id = (0..self.pos.len() as u32).collect();
        }
    }

    /// Moves the particle at index `order[k]` to index k, for every array.
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            if v.len() == order.len() {
                *v = order.iter().map(|&k| v[k as usize]).collect();
            }
        }
        apply(&mut self.id, order);
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.angle, order);
        apply(&mut self.omega, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
    }

    /// Translational kinetic energy Σ ½ m v², J. Summed in index order (bit-reproducible).
    pub fn kinetic_energy(&self) -> f64 {
        self.vel
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| 0.5 * m * v.length_squared())
            .sum()
    }

    /// Rotational kinetic energy Σ ½ I ω², J.
    pub fn rotational_energy(&self) -> f64 {
        self.omega
            .iter()
            .zip(&self.inv_inertia)
            .map(|(w, inv_i)| 0.5 * w * w / inv_i)
            .sum()
    }

    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.mass.iter().sum()
    }

    /// Total disk area Σ π a², m².
    pub fn total_area(&self) -> f64 {
        self.radius
            .iter()
            .map(|a| std::f64::consts::PI * a * a)
            .sum()
    }
}
