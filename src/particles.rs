//! Particle state: disks, stored as a struct of arrays.

use glam::DVec2;

/// Moment of inertia factor of a solid disk: `I = q m a²` with `q = 1/2`.
pub const DISK_INERTIA_FACTOR: f64 = 0.5;

/// All particles of a simulation, one array per field (struct of arrays). Index `i` is the
/// particle's id, stable for the whole run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particles {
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
