//! Analytic collision and stability formulas (docs/contact-model.md §4.1, §4.7).

use crate::model::contact::NormalModel;
use crate::model::particles::DISK_INERTIA_FACTOR;

/// Linear spring-dashpot collision of reduced mass `m12` (kg), stiffness `k` (N/m) and dashpot
/// `gamma` (kg/s): `(t_c, e_n)`, duration (s) and normal restitution, §4.1. `None` when the
/// contact is overdamped (no rebound).
pub fn linear_collision(k: f64, gamma: f64, m12: f64) -> Option<(f64, f64)> {
    let eta = gamma / (2.0 * m12);
    let w0sq = k / m12;
    let wsq = w0sq - eta * eta;
    if wsq <= 0.0 {
        return None;
    }
    let w = wsq.sqrt();
    let tc = std::f64::consts::PI / w;
    Some((tc, (-eta * tc).exp()))
}

/// Damping ratio ζ = γ/(2√(k m12)).
pub fn damping_ratio(k: f64, gamma: f64, m12: f64) -> f64 {
    gamma / (2.0 * (k * m12).sqrt())
}

/// The stability bound of velocity Verlet with a half-step dashpot, §4.7:
/// Δt_crit = (2/ω0)(√(1 + ζ²) − ζ), ω0 = √(k/m12), s.
pub fn critical_dt(k: f64, gamma: f64, m12: f64) -> f64 {
    // (√(1+ζ²) − ζ) written as 1/(√(1+ζ²) + ζ): the difference had cancelled to 0 for a large ζ,
    // and a refusal had suggested dt = 0.
    Integrator::VelocityVerlet.critical_dt(k, gamma, m12)
}

/// The tangential mode of a contact with a spring kt: slip of the contact point involves
/// translation and rotation, effective mass m12·q/(1+q) with I = q m a² (q = ½ for disks),
/// ω_t = √(kt (1+q)/(q m12)) (§4.7).
pub fn tangential_effective_mass(m12: f64) -> f64 {
    let q = DISK_INERTIA_FACTOR;
    m12 * q / (1.0 + q)
}

/// Collision of a normal law at impact speed `v0` (m/s), by integrating the 1D two-body problem
/// finely with the law itself: `(t_c, e_n)`. For the linear law prefer [`linear_collision`]
/// (exact); for Luding's law with γn = 0 and kc = 0 the exact answers are
/// e_n = √(k1/k2) and t_c = (π/2)(1/ω1 + 1/ω2) + δ0/(e_n v0): a quarter period loading on k1,
/// a quarter period unloading on k2, then force-free flight through the plastic overlap
/// δ0 = (1 − k1/k2) δmax at the exit speed. `e_n = 0` when the pair sticks.
pub fn simulate_collision(law: &NormalModel, m12: f64, a12: f64, v0: f64) -> (f64, f64) {
    use crate::model::contact::NormalLaw;
    let k = law.stiffest();
    let w = (k / m12).sqrt();
    let dt = std::f64::consts::PI / w / 4000.0;
    let (mut delta, mut v, mut dmax) = (0.0f64, v0, 0.0f64);
    let mut f = 0.0;
    let mut t = 0.0;
    // Velocity Verlet on the overlap δ with dδ/dt = v, m12 dv/dt = −f^n.
    for _ in 0..10_000_000 {
        v -= 0.5 * dt * f / m12;
        delta += v * dt;
        t += dt;
        if delta <= 0.0 {
            return (t, (-v / v0).max(0.0));
        }
        f = match law {
            NormalModel::Linear(l) => l.force(delta, v, a12, &mut dmax).total,
            NormalModel::Luding(l) => l.force(delta, v, a12, &mut dmax).total,
        };
        v -= 0.5 * dt * f / m12;
        if v.abs() < 1e-12 * v0 && f.abs() < 1e-12 * k * a12 {
            break; // came to rest in contact
        }
    }
    (t, 0.0)
}

/// The time integration scheme of a world (`[simulation] integrator`).
///
/// * `velocity-verlet` (the default): kick–drift–kick with every force, the dashpots included,
///   evaluated on the half-step velocity v(t + Δt/2). Second order for smooth position-dependent
///   forces; first order as soon as a dashpot acts (an O(Δt) lag of the velocity the dashpot
///   sees), and a contact's opening and closing within a step are first order too. MercuryDPM's
///   and LAMMPS's scheme.
/// * `predicted`: the same kicks and drift, but the dissipative forces (normal and tangential
///   dashpots, the slip velocity of friction, a stress wall's damping) see the predicted
///   full-step velocity ṽ(t + Δt) = v(t + Δt/2) + F(t)/m·Δt/2 (Groot and Warren's modified
///   velocity Verlet with λ = 1), and the contacts' branch switches — a contact closing or
///   opening, Luding's loading/unloading/adhesive switches — are located inside the step by
///   linear interpolation of δ, the step's impulse integrated piecewise around them
///   ([`crate::engine::predicted`]). Second order with dashpots; its stability bound is lower
///   (see [`Integrator::critical_dt`]).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Velocity Verlet, dashpots on the half-step velocity.
    #[default]
    VelocityVerlet,
    /// Velocity Verlet with predicted velocities for the dissipative forces and located switches.
    Predicted,
}

impl Integrator {
    /// The scenario spelling of each scheme, in the order of the variants.
    pub const NAMES: [&'static str; 2] = ["velocity-verlet", "predicted"];

    /// The scheme named `name` in a scenario (`None` for an unknown name).
    pub fn from_name(name: &str) -> Option<Self> {
        [Integrator::VelocityVerlet, Integrator::Predicted]
            .into_iter()
            .find(|s| s.name() == name)
    }

    /// True for the default scheme (velocity Verlet).
    pub fn is_default(&self) -> bool {
        *self == Integrator::VelocityVerlet
    }

    /// The scenario spelling.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::VelocityVerlet => Self::NAMES[0],
            Integrator::Predicted => Self::NAMES[1],
        }
    }

    /// [`Integrator::bound`] as a formula, for messages and tables.
    pub fn bound_formula(self) -> &'static str {
        match self {
            Integrator::VelocityVerlet => "2(√(1+ζ²) − ζ)",
            Integrator::Predicted => "2(√(1+4ζ²) − 2ζ)",
        }
    }

    /// The largest stable ω0·Δt of a linear spring–dashpot of damping ratio ζ under this
    /// scheme: 2(√(1 + ζ²) − ζ) for velocity Verlet (§4.7), 2(√(1 + 4ζ²) − 2ζ) for the
    /// predicted scheme. The latter is the root of its amplification matrix: with
    /// h = ω0Δt the characteristic polynomial of the map (x, v, a) → (x', v', a') is
    /// λ³ + (h² + 3hζ − 2)λ² + (1 − 4hζ)λ + hζ, which has a root at λ = −1 exactly when
    /// h² + 8hζ − 4 = 0 (velocity Verlet's, λ² + (h² + 2hζ − 2)λ + 1 − 2hζ, when
    /// h² + 4hζ − 4 = 0); below that root all three lie inside the unit circle. Both are written
    /// as 2/(√(1+cζ²) + √c ζ), which does not cancel for a large ζ.
    pub fn bound(self, zeta: f64) -> f64 {
        2.0 / self.denominator(zeta)
    }

    /// √(1 + cζ²) + √c ζ, c = 1 or 4.
    fn denominator(self, zeta: f64) -> f64 {
        let c: f64 = match self {
            Integrator::VelocityVerlet => 1.0,
            Integrator::Predicted => 4.0,
        };
        (1.0 + c * zeta * zeta).sqrt() + c.sqrt() * zeta
    }

    /// The stability bound Δt_crit = bound(ζ)/ω0 of a spring `k` with dashpot `gamma` on the
    /// reduced mass `m12`, s.
    pub fn critical_dt(self, k: f64, gamma: f64, m12: f64) -> f64 {
        let w0 = (k / m12).sqrt();
        2.0 / w0 / self.denominator(damping_ratio(k, gamma, m12))
    }

    /// The largest stable γΔt/m of a pure dashpot on a mass m (a stress-controlled wall's own
    /// damping): 2 for velocity Verlet, 1 for the predicted scheme (its polynomial at h → 0
    /// with 2hζ = γΔt/m has the root −1 at γΔt/m = 1).
    pub fn damping_limit(self) -> f64 {
        match self {
            Integrator::VelocityVerlet => 2.0,
            Integrator::Predicted => 1.0,
        }
    }
}
