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
    let w0 = (k / m12).sqrt();
    let zeta = damping_ratio(k, gamma, m12);
    // (√(1+ζ²) − ζ) written as 1/(√(1+ζ²) + ζ): the difference had cancelled to 0 for a large ζ,
    // and a refusal had suggested dt = 0.
    2.0 / w0 / ((1.0 + zeta * zeta).sqrt() + zeta)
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
