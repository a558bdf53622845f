//! The accuracy and stability studies' claims: observed convergence orders and the measured
//! stability limit of a contact oscillation against the bound 2(√(1+ζ²) − ζ)/ω0.

use dem::experiments::study::{accuracy, stability};
use dem::model::timestep::Integrator;

const VV: Integrator = Integrator::VelocityVerlet;
const PR: Integrator = Integrator::Predicted;

#[test]
fn the_measured_stability_limit_of_a_contact_oscillation_matches_the_bound() {
    for zeta in [0.0, 0.1, 0.5] {
        let limit =
            stability::measured_limit(1e5, zeta, VV, &dem::engine::diagnostics::NEVER).unwrap();
        assert!(
            (limit - 1.0).abs() < 0.05,
            "ζ = {zeta}: unstable above {limit:.4} of the bound"
        );
    }
}

#[test]
fn the_predicted_scheme_is_stable_up_to_its_own_lower_bound() {
    // 2(√(1+4ζ²) − 2ζ): the root at λ = −1 of its amplification matrix's polynomial. At ζ = 0.5
    // that is 0.83, a third below velocity Verlet's 1.24, so matching it cannot be luck.
    assert!((PR.bound(0.5) - 0.8284).abs() < 1e-4 && (VV.bound(0.5) - 1.2361).abs() < 1e-4);
    for zeta in [0.0, 0.1, 0.5, 1.0] {
        let limit =
            stability::measured_limit(1e5, zeta, PR, &dem::engine::diagnostics::NEVER).unwrap();
        assert!(
            (limit - 1.0).abs() < 0.05,
            "ζ = {zeta}: the predicted scheme is unstable above {limit:.4} of its bound"
        );
    }
}

#[test]
fn with_the_predicted_scheme_damped_cohesive_and_viscous_contacts_converge_at_second_order() {
    let res = [20.0, 40.0, 80.0, 160.0];
    let [tc, e] = accuracy::linear_collision(0.1, &res, PR);
    assert!(tc.order > 1.8, "damped t_c: order {}", tc.order);
    assert!(e.order > 1.8, "damped e_n: order {}", e.order);
    let [e, f_min] = accuracy::luding_collision(&res, PR);
    assert!(e.order > 1.8, "Luding e_n: order {}", e.order);
    assert!(f_min.order > 1.8, "Luding f_min: order {}", f_min.order);
    // Friction's dependence on the slip velocity: a viscous slip decays at second order, where
    // velocity Verlet's half-step slip is first order.
    let res = [10.0, 20.0, 40.0, 80.0];
    let slip = accuracy::viscous_slip(&res, PR);
    assert!(
        slip.order > 1.8,
        "viscous slip, predicted: order {}",
        slip.order
    );
    let slip = accuracy::viscous_slip(&res, VV);
    assert!(
        (slip.order - 1.0).abs() < 0.1,
        "viscous slip, velocity Verlet: order {}",
        slip.order
    );
    // At the 40 steps per contact users run, the damped restitution is 13× closer than
    // velocity Verlet's (1.3 % off there).
    let vv = accuracy::linear_collision(0.1, &[40.0], VV)[1].points[0].error;
    let pr = accuracy::linear_collision(0.1, &[40.0], PR)[1].points[0].error;
    assert!(
        pr < 1e-3 && pr < vv / 10.0,
        "e_n error at 40 steps: {pr:.2e} against {vv:.2e}"
    );
}

#[test]
fn undamped_collisions_converge_at_second_order_and_damped_ones_at_first() {
    // Velocity Verlet is second order for the smooth spring force; the dashpot sees the
    // half-step velocity v(t + Δt/2) (docs/contact-model.md §4.7), an O(Δt) lag: first order.
    let res = [20.0, 40.0, 80.0, 160.0];
    let [tc, e] = accuracy::linear_collision(0.0, &res, VV);
    assert!(
        (tc.order - 2.0).abs() < 0.1,
        "undamped t_c: order {}",
        tc.order
    );
    assert!(e.order > 1.9, "undamped e_n: order {}", e.order);
    let [tc, e] = accuracy::linear_collision(0.1, &res, VV);
    assert!(
        (tc.order - 1.0).abs() < 0.1,
        "damped t_c: order {}",
        tc.order
    );
    assert!((e.order - 1.0).abs() < 0.1, "damped e_n: order {}", e.order);
    // And the errors are what a user reads off the table: below 0.1 % at 40 steps per contact
    // undamped, about 1 % damped.
    assert!(accuracy::linear_collision(0.0, &[40.0], VV)[0].points[0].error < 1e-3);
}

#[test]
fn every_scene_of_the_stability_suite_gives_its_expected_outcome() {
    let runs = stability::SUITE
        .iter()
        .flat_map(|&(file, vv, pr)| [(file, VV, vv), (file, PR, pr)]);
    for (file, scheme, expected) in runs {
        let r = stability::run_scene_with(
            &std::path::Path::new("scenarios/stability").join(file),
            Some(scheme),
            &dem::engine::diagnostics::NEVER,
        )
        .unwrap();
        assert_eq!(
            r.outcome.kind(),
            expected,
            "{file}, {scheme:?}: {:?}",
            r.outcome
        );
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
