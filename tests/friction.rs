//! Coulomb friction: sliding deceleration, slide-to-roll, static/dynamic limits, torques and
//! angular momentum.

use crate::support::*;
use dem::engine::world::World;
use dem::model::particles::Particles;
use dem::DVec2;

const G: f64 = 9.81;

/// A disk (a = 1 mm, ρ = 3 kg/m²) resting on a frictional floor under gravity, sliding at v0.
fn sliding_disk(mu_s: f64, mu_d: f64, v0: f64) -> World {
    let (a, rho) = (1e-3, 3.0);
    let m = rho * std::f64::consts::PI * a * a;
    let law = with_friction(luding(1e5, 1e5, 0.0, 0.05, None), 2e4, mu_s, mu_d);
    let mut p = Particles::default();
    // Start at the static overlap m g/k so the normal force is m g from the first step.
    p.push(
        DVec2::new(0.0, a - m * G / 1e5),
        DVec2::new(v0, 0.0),
        0.0,
        a,
        m,
    );
    let mut s = settings(1e-7);
    s.gravity = DVec2::new(0.0, -G);
    s.skin = 0.3 * a;
    World::new(p, vec![floor(law)], law, s)
}

#[test]
fn a_sliding_disk_decelerates_at_mu_g() {
    let (mu, v0) = (0.3, 0.05);
    let mut w = sliding_disk(mu, mu, v0);
    // Sliding lasts v0/(3 μ g) ≈ 5.7 ms; measure over 1 ms → 4 ms.
    w.run(10_000).unwrap();
    let (t1, v1) = (w.time, w.particles.vel[0].x);
    w.run(30_000).unwrap();
    let (t2, v2) = (w.time, w.particles.vel[0].x);
    let decel = (v1 - v2) / (t2 - t1);
    assert!(
        rel_err(decel, mu * G) < 1e-3,
        "deceleration {decel}, μg = {}",
        mu * G
    );
    // The friction torque spins the disk up: α = 2 μ g / a, clockwise for motion to +x.
    let alpha = (w.particles.omega[0]) / w.time;
    assert!(rel_err(-alpha, 2.0 * mu * G / 1e-3) < 2e-3, "α = {alpha}");
}

#[test]
fn a_sliding_disk_ends_rolling_at_two_thirds_of_its_speed() {
    let (mu, v0) = (0.3, 0.05);
    let mut w = sliding_disk(mu, mu, v0);
    w.run(100_000).unwrap(); // 10 ms > t* = v0/(3μg) = 5.7 ms
    let (v, omega, a) = (
        w.particles.vel[0].x,
        w.particles.omega[0],
        w.particles.radius[0],
    );
    assert!(
        rel_err(v, 2.0 * v0 / 3.0) < 2e-3,
        "rolling speed {v}, expected {}",
        2.0 * v0 / 3.0
    );
    assert!(
        rel_err(-omega * a, v) < 2e-3,
        "rolling without slip: v = −ωa ({v} vs {})",
        -omega * a
    );
}

#[test]
fn steady_sliding_with_static_above_dynamic_friction_decelerates_at_mu_d_g() {
    // The paper's switch (slide while |f0| ≥ μd N) gives μd in steady sliding, not the
    // (μs + μd)/2 sawtooth of a per-step reclassification (docs/contact-model.md §3.3).
    let (mu_s, mu_d, v0) = (0.5, 0.4, 0.1);
    let mut w = sliding_disk(mu_s, mu_d, v0);
    w.run(10_000).unwrap();
    let (t1, v1) = (w.time, w.particles.vel[0].x);
    w.run(30_000).unwrap();
    let decel = (v1 - w.particles.vel[0].x) / (w.time - t1);
    assert!(
        rel_err(decel, mu_d * G) < 1e-3,
        "deceleration {decel}, μd g = {}",
        mu_d * G
    );
}

#[test]
fn a_disk_on_a_slope_rolls_without_slip_when_friction_suffices() {
    // Gravity tilted by 10°: rolling needs a friction force m g sin θ/3 < μ m g cos θ for
    // μ = 0.3, so the tangential spring holds the contact point while the disk rolls. A small
    // tangential dashpot damps the spring's own oscillation.
    let mut w = sliding_disk(0.3, 0.3, 0.0);
    for law in [&mut w.law]
        .into_iter()
        .chain(w.walls.iter_mut().map(|w| &mut w.law))
    {
        law.friction.as_mut().unwrap().gamma_t = 0.1;
    }
    let tilt = 10f64.to_radians();
    w.settings.gravity = DVec2::new(G * tilt.sin(), -G * tilt.cos());
    w.run(50_000).unwrap();
    // A disk rolls even when friction holds its contact point; the contact point must not slip.
    let p = &w.particles;
    let slip = p.vel[0].x + p.omega[0] * p.radius[0];
    assert!(slip.abs() < 1e-6, "contact point slips at {slip} m/s");
    // Rolling down a slope without slip: a = (2/3) g sin θ for a disk.
    let acc = p.vel[0].x / w.time;
    assert!(
        rel_err(acc, 2.0 / 3.0 * G * tilt.sin()) < 5e-3,
        "rolling acceleration {acc}"
    );
}

#[test]
fn oblique_frictional_collision_conserves_linear_and_angular_momentum() {
    let law = with_friction(luding(5e4, 1e5, 1e4, 0.05, None), 2e4, 0.5, 0.5);
    let mut p = Particles::default();
    let a = 1e-3;
    p.push(
        DVec2::new(-1.05e-3, 0.6e-3),
        DVec2::new(0.5, 0.0),
        30.0,
        a,
        1e-5,
    );
    p.push(
        DVec2::new(1.05e-3, -0.6e-3),
        DVec2::new(-0.3, 0.1),
        -10.0,
        0.8e-3,
        0.6e-5,
    );
    let momentum = |p: &Particles| p.vel[0] * p.mass[0] + p.vel[1] * p.mass[1];
    let angular = |p: &Particles| {
        (0..2)
            .map(|i| p.mass[i] * p.pos[i].perp_dot(p.vel[i]) + p.omega[i] / p.inv_inertia[i])
            .sum::<f64>()
    };
    let mut s = settings(2e-8);
    s.skin = 1e-3;
    let mut w = World::new(p, Vec::new(), law, s);
    let (m0, l0) = (momentum(&w.particles), angular(&w.particles));
    let mut touched = false;
    for _ in 0..100_000 {
        w.step().unwrap();
        touched |= w
            .outcomes()
            .first()
            .is_some_and(|o| o.overlap > 0.0 && o.torque_i != 0.0);
    }
    assert!(touched, "the disks collided with friction");
    let (m1, l1) = (momentum(&w.particles), angular(&w.particles));
    assert!((m1 - m0).length() < 1e-15, "linear momentum {m0} → {m1}");
    assert!(
        (l1 - l0).abs() < 1e-12 * l0.abs().max(1e-12),
        "angular momentum {l0} → {l1}"
    );
}
