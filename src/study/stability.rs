//! Stability: the measured limit of a contact oscillation against the bound of
//! contact-model.md §4.7, ω0 Δt < 2(√(1 + ζ²) − ζ).

use glam::DVec2;

use crate::contact::{ContactLaw, LinearNormal, NormalModel};
use crate::particles::Particles;
use crate::walls::Wall;
use crate::world::{Settings, World};

/// A disk of radius 1 mm pressed between two walls (overlap δ0 on each side) and displaced by
/// δ0/100: a linear oscillator of stiffness 2k and dashpot 2γ whose contacts never open.
/// Returns the world and its stability bound (s).
pub fn pressed_disk(k: f64, zeta: f64, dt_over_bound: f64) -> (World, f64) {
    let (a, m) = (1e-3, 3.0 * std::f64::consts::PI * 1e-6);
    let gamma = zeta * (2.0 * k * m).sqrt(); // ζ = 2γ / (2√(2k m))
    let bound = crate::timestep::critical_dt(2.0 * k, 2.0 * gamma, m);
    let law = ContactLaw {
        normal: NormalModel::Linear(LinearNormal { k, gamma }),
        friction: None,
    };
    let delta0 = 1e-2 * a;
    let mut p = Particles::default();
    p.push(DVec2::new(0.01 * delta0, 0.0), DVec2::ZERO, 0.0, a, m);
    let walls = vec![
        Wall::new("left", DVec2::new(-a + delta0, 0.0), DVec2::X, law),
        Wall::new("right", DVec2::new(a - delta0, 0.0), -DVec2::X, law),
    ];
    let dt = dt_over_bound * bound;
    let settings = Settings {
        dt,
        gravity: DVec2::ZERO,
        skin: 0.5 * a,
        max_overlap: 0.9,
        suggested_dt: 0.5 * bound,
    };
    (World::new(p, walls, law, settings), bound)
}

/// True when the oscillation of [`pressed_disk`] at `dt_over_bound` grows tenfold within
/// 20 000 steps.
pub fn grows(k: f64, zeta: f64, dt_over_bound: f64) -> bool {
    let (mut w, _) = pressed_disk(k, zeta, dt_over_bound);
    let x0 = w.particles.pos[0].x.abs();
    for _ in 0..20_000 {
        if w.step().is_err() {
            return true;
        }
        let x = w.particles.pos[0].x.abs();
        if !x.is_finite() || x > 10.0 * x0 {
            return true;
        }
    }
    false
}

/// The measured stability limit Δt_max / bound of the pressed-disk oscillation, by bisection
/// to 0.1 %.
pub fn measured_limit(k: f64, zeta: f64) -> f64 {
    let (mut lo, mut hi) = (0.5, 1.5);
    assert!(!grows(k, zeta, lo) && grows(k, zeta, hi), "the limit lies in [0.5, 1.5] of the bound");
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if grows(k, zeta, mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}
