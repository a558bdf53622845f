//! The accuracy and stability studies' claims: observed convergence orders and the measured
//! stability limit of a contact oscillation against the bound 2(√(1+ζ²) − ζ)/ω0.

use dem::experiments::study::{accuracy, stability};

#[test]
fn the_measured_stability_limit_of_a_contact_oscillation_matches_the_bound() {
    for zeta in [0.0, 0.1, 0.5] {
        let limit = stability::measured_limit(1e5, zeta, &dem::engine::diagnostics::NEVER).unwrap();
        assert!(
            (limit - 1.0).abs() < 0.05,
            "ζ = {zeta}: unstable above {limit:.4} of the bound"
        );
    }
}

#[test]
fn undamped_collisions_converge_at_second_order_and_damped_ones_at_first() {
    // Velocity Verlet is second order for the smooth spring force; the dashpot sees the
    // half-step velocity v(t + Δt/2) (docs/contact-model.md §4.7), an O(Δt) lag: first order.
    let res = [20.0, 40.0, 80.0, 160.0];
    let [tc, e] = accuracy::linear_collision(0.0, &res);
    assert!(
        (tc.order - 2.0).abs() < 0.1,
        "undamped t_c: order {}",
        tc.order
    );
    assert!(e.order > 1.9, "undamped e_n: order {}", e.order);
    let [tc, e] = accuracy::linear_collision(0.1, &res);
    assert!(
        (tc.order - 1.0).abs() < 0.1,
        "damped t_c: order {}",
        tc.order
    );
    assert!((e.order - 1.0).abs() < 0.1, "damped e_n: order {}", e.order);
    // And the errors are what a user reads off the table: below 0.1 % at 40 steps per contact
    // undamped, about 1 % damped.
    assert!(accuracy::linear_collision(0.0, &[40.0])[0].points[0].error < 1e-3);
}

#[test]
fn every_scene_of_the_stability_suite_gives_its_expected_outcome() {
    for (file, expected) in stability::SUITE {
        let r = stability::run_scene(
            &std::path::Path::new("scenarios/stability").join(file),
            &dem::engine::diagnostics::NEVER,
        )
        .unwrap();
        assert_eq!(r.outcome.kind(), expected, "{file}: {:?}", r.outcome);
        match &r.outcome {
            stability::Outcome::Refused(m) => {
                assert!(m.contains("fix:") && m.contains(file), "{file}: {m}")
            }
            stability::Outcome::Stopped(m) => assert!(m.contains("step"), "{file}: {m}"),
            stability::Outcome::Stable => {
                assert!(r.max_overlap < 0.2, "{file}: overlap {}", r.max_overlap)
            }
        }
    }
    // No damping for 10⁶ steps: the energy drifts by less than 0.1 %.
    let gas = stability::run_scene(
        std::path::Path::new("scenarios/stability/undamped-1e6.toml"),
        &dem::engine::diagnostics::NEVER,
    )
    .unwrap();
    assert_eq!(gas.steps, 1_000_000);
    assert!(
        gas.energy_change.abs() < 1e-3,
        "drift {}",
        gas.energy_change
    );
    // The dense packing at 0.9 of the pair bound was warned about before it blew up.
    let dense = stability::run_scene(
        std::path::Path::new("scenarios/stability/dense-dt-0.9.toml"),
        &dem::engine::diagnostics::NEVER,
    )
    .unwrap();
    assert!(dense.warning.is_some() && dense.multi_contact_margin < 1.0);
}
