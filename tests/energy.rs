//! Energy: undamped elastic collisions conserve it to the order of the integrator; free flight
//! under gravity is exact.

use crate::support::*;
use dem::engine::world::World;
use dem::io::scenario::generate::Rng;
use dem::model::particles::Particles;
use dem::model::walls::Wall;
use dem::DVec2;

/// An elastic gas: 200 disks in a box of elastic walls, random velocities, linear springs
/// without damping or friction. Returns the largest relative deviation of the total energy over
/// `duration` seconds at step `dt`.
fn gas_energy_error(dt: f64, duration: f64) -> f64 {
    let law = linear(1e3, 0.0);
    let mut rng = Rng::new(7);
    let (pos, rad) = dem::io::scenario::generate::random_disks(
        200,
        0.8e-3,
        1.2e-3,
        DVec2::ZERO,
        DVec2::splat(0.04),
        3,
    )
    .unwrap();
    let mut p = Particles::default();
    for (x, a) in pos.into_iter().zip(rad) {
        let v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.05;
        p.push(x, v, 0.0, a, 3.0 * std::f64::consts::PI * a * a);
    }
    let walls = vec![
        Wall::new("left", DVec2::ZERO, DVec2::X, law),
        Wall::new("right", DVec2::new(0.04, 0.0), -DVec2::X, law),
        Wall::new("bottom", DVec2::ZERO, DVec2::Y, law),
        Wall::new("top", DVec2::new(0.0, 0.04), -DVec2::Y, law),
    ];
    let mut s = settings(dt);
    s.skin = 0.2e-3;
    let mut w = World::new(p, walls, law, s);
    let e0 = w.energies().total();
    let mut worst: f64 = 0.0;
    let steps = (duration / dt).round() as u64;
    for k in 0..steps {
        w.step().unwrap();
        if k % 50 == 0 {
            worst = worst.max(((w.energies().total() - e0) / e0).abs());
        }
    }
    assert!(w.contact_count() + w.wall_contact_count() > 0 || worst > 0.0);
    worst
}

#[test]
fn undamped_elastic_collisions_conserve_energy_to_second_order_in_the_time_step() {
    // Collision time of the smallest pair: π √(m12/k) ≈ 1.2e-4 s; run 0.2 s (hundreds of
    // collisions) at t_c/25 and t_c/50.
    let tc = std::f64::consts::PI * (0.5 * 3.0 * std::f64::consts::PI * 0.64e-6 / 1e3f64).sqrt();
    let coarse = gas_energy_error(tc / 25.0, 0.2);
    let fine = gas_energy_error(tc / 50.0, 0.2);
    assert!(coarse < 1e-2, "energy error at t_c/25: {coarse}");
    // Velocity Verlet promises an energy error of (at least) second order in Δt: halving Δt
    // must divide it by 4 or more.
    let order = (coarse / fine).log2();
    assert!(
        order > 1.8,
        "observed order {order} (errors {coarse}, {fine})"
    );
}

#[test]
fn free_fall_under_gravity_is_exact() {
    let mut p = Particles::default();
    p.push(DVec2::new(0.0, 1.0), DVec2::new(0.1, 0.0), 0.0, 1e-3, 1e-5);
    let mut s = settings(1e-4);
    s.gravity = DVec2::new(0.0, -9.81);
    let mut w = World::new(p, Vec::new(), linear(1e5, 0.0), s);
    w.run(1000).unwrap();
    let t = w.time;
    let y = 1.0 - 0.5 * 9.81 * t * t;
    assert!(
        (w.particles.pos[0].y - y).abs() < 1e-12,
        "y = {}, exact {y}",
        w.particles.pos[0].y
    );
    assert!((w.particles.pos[0].x - 0.1 * t).abs() < 1e-12);
}

#[test]
fn a_time_step_beyond_the_stability_bound_is_caught_as_energy_growth() {
    // Bypassing the scenario check: a contact pair integrated at 1.05× the critical step grows
    // exponentially; the energy check sees it long before the overlap limit.
    let (k, m) = (1e5, 1e-5);
    let m12 = 0.5 * m;
    let dt = 1.05 * dem::model::timestep::critical_dt(k, 0.0, m12);
    let mut w = head_on(1e-3, m, 1e-3, linear(k, 0.0), dt);
    let failure = (0..100_000)
        .find_map(|_| {
            if let Err(d) = w.step() {
                return Some(d);
            }
            w.check_health(0.05).err()
        })
        .expect("the unstable run is stopped");
    assert!(
        matches!(
            failure.failure,
            dem::engine::diagnostics::Failure::EnergyGrowth { .. }
        ),
        "{failure}"
    );
    assert!(failure.suggested_dt < dt);
}
