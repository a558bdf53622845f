//! Walls: the same contact law as a body of infinite mass, prescribed paths, stress control.

use crate::support::*;
use dem::engine::world::World;
use dem::model::particles::Particles;
use dem::model::walls::{Wall, WallControl, WallLength};
use dem::DVec2;

#[test]
fn a_wall_collision_is_a_collision_with_reduced_mass_m() {
    // Linear law: t_c = π/ω with m12 = m for a wall; restitution from the same formula.
    let (k, gamma, m) = (1e3, 0.5, 0.25);
    let law = linear(k, gamma);
    let mut p = Particles::default();
    p.push(
        DVec2::new(0.0, 1.0 + 1e-9),
        DVec2::new(0.0, -0.1),
        0.0,
        1.0,
        m,
    );
    let (tc_exact, e_exact) = dem::model::timestep::linear_collision(k, gamma, m).unwrap();
    let mut s = settings(tc_exact / 20_000.0);
    s.skin = 0.5;
    let mut w = World::new(p, vec![floor(law)], law, s);
    let mut t0 = None;
    loop {
        w.step().unwrap();
        let touching = w.wall_contact_count() > 0;
        match (t0, touching) {
            (None, true) => t0 = Some(w.time),
            (Some(t), false) => {
                let tc = w.time - t;
                let e = w.particles.vel[0].y / 0.1;
                assert!(rel_err(tc, tc_exact) < 1e-3, "t_c = {tc}, exact {tc_exact}");
                assert!(rel_err(e, e_exact) < 1e-3, "e = {e}, exact {e_exact}");
                break;
            }
            _ => {}
        }
    }
}

/// One disk under a top wall on the cosine path (travel 0.1 m, period 0.02 s), Δt = 1e-5 s:
/// the world, the travel and the period.
fn under_a_cosine_lid() -> (World, f64, f64) {
    let law = linear(1e3, 0.0);
    let mut p = Particles::default();
    p.push(DVec2::new(0.5, 0.5), DVec2::ZERO, 0.0, 0.01, 1.0);
    let (travel, period) = (0.1, 0.02);
    let top =
        Wall::new("top", DVec2::new(0.0, 1.0), -DVec2::Y, law).with_control(WallControl::Cosine {
            travel,
            period,
            start: 0.0,
        });
    (
        World::new(p, vec![top], law, settings(1e-5)),
        travel,
        period,
    )
}

#[test]
fn the_cosine_path_is_followed_exactly_with_zero_speed_at_both_ends() {
    let (mut w, travel, period) = under_a_cosine_lid();
    let mut speeds = Vec::new();
    for _ in 0..1500 {
        w.step().unwrap();
        let z = 1.0
            - travel
                * 0.5
                * (1.0
                    - (2.0 * std::f64::consts::PI * w.time / period)
                        .clamp(0.0, std::f64::consts::PI)
                        .cos());
        assert!(
            (w.walls[0].point().y - z).abs() < 1e-12,
            "t = {}: z = {}, expected {z}",
            w.time,
            w.walls[0].point().y
        );
        speeds.push(w.walls[0].velocity);
    }
    // The mean speed over the first and last step of the path is ω·Δt/2 of the peak speed
    // (the path starts and ends with zero slope).
    let omega_dt = 2.0 * std::f64::consts::PI / period * 1e-5;
    let peak = travel * std::f64::consts::PI / period;
    assert!(
        (speeds[499].abs() - peak).abs() < 1e-3 * peak,
        "peak speed at T/4"
    );
    assert!(
        speeds[0].abs() < 0.51 * omega_dt * peak,
        "smooth start: {}",
        speeds[0]
    );
    assert!(
        speeds[999].abs() < 0.51 * omega_dt * peak && speeds[1200] == 0.0,
        "smooth stop, then at rest"
    );
    assert!((w.walls[0].point().y - (1.0 - travel)).abs() < 1e-15);
}

#[test]
fn a_stress_controlled_wall_settles_where_the_contact_force_balances_p_times_l() {
    // One disk between a fixed floor and a lid pressed down by p·L.
    let (k, a, m) = (1e4, 1e-3, 1e-5);
    let law = linear(k, 0.05);
    let mut p = Particles::default();
    p.push(DVec2::new(0.0, a), DVec2::ZERO, 0.0, a, m);
    let (pressure, length) = (2.0, 0.01); // p·L = 0.02 N
    let lid = Wall::new("lid", DVec2::new(0.0, 2.0 * a), -DVec2::Y, law).with_control(
        WallControl::Stress {
            pressure,
            mass: 1e-4,
            damping: 2.0 * (1e-4 * k / 2.0f64).sqrt(), // near-critical on the two springs in series
            length: WallLength::Fixed(length),
        },
    );
    let mut s = settings(1e-7);
    s.skin = 0.3 * a;
    let mut w = World::new(p, vec![floor(law), lid], law, s);
    w.run(200_000).unwrap();
    let load = pressure * length;
    assert!(
        rel_err(w.walls[1].force.y, load) < 1e-6,
        "lid force {} vs p·L {load}",
        w.walls[1].force.y
    );
    assert!(
        rel_err(-w.walls[0].force.y, load) < 1e-6,
        "floor force {}",
        w.walls[0].force.y
    );
    // Each contact is a spring k in series: the lid sits 2·(p L/k) below 2a.
    let z = w.walls[1].point().y;
    assert!(rel_err(2.0 * a - z, 2.0 * load / k) < 1e-6, "lid at {z}");
}

#[test]
fn contact_history_is_created_at_first_touch_and_deleted_when_the_overlap_returns_to_zero() {
    let law = with_friction(luding(5e4, 1e5, 0.0, 0.0, None), 2e4, 0.5, 0.5);
    let mut w = head_on(1e-3, 1e-5, 0.1, law, 1e-8);
    w.particles.vel[0].y = 0.02; // oblique, so the tangential spring is loaded
    assert_eq!(w.pairs.history[0], Default::default());
    let mut was_touching = false;
    for _ in 0..20_000 {
        w.step().unwrap();
        let touching = w.outcomes()[0].overlap > 0.0;
        if touching {
            assert!(w.pairs.history[0].unpack().delta_max > 0.0);
            was_touching = true;
        } else if was_touching {
            assert_eq!(
                w.pairs.history[0],
                Default::default(),
                "history deleted at separation"
            );
            return;
        }
    }
    panic!("the pair did not separate");
}

#[test]
fn a_time_step_change_mid_run_keeps_the_clock_and_the_wall_path() {
    let (mut w, travel, period) = under_a_cosine_lid();
    let path = |t: f64| {
        1.0 - travel
            * 0.5
            * (1.0
                - (2.0 * std::f64::consts::PI * t / period)
                    .clamp(0.0, std::f64::consts::PI)
                    .cos())
    };
    w.run(300).unwrap();
    let t = w.time;
    w.set_dt(4e-5);
    w.run(50).unwrap();
    assert!(
        (w.time - (t + 50.0 * 4e-5)).abs() < 1e-15,
        "the clock goes on from {t} s: {}",
        w.time
    );
    assert!(
        (w.walls[0].point().y - path(w.time)).abs() < 1e-12,
        "the wall stays on its path"
    );
    assert!(
        w.walls[0].velocity.abs() < 2.0 * travel * std::f64::consts::PI / period,
        "no jump"
    );
}
