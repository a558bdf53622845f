//! Two-body normal collisions against the analytic solutions of docs/contact-model.md §4.1 / §2.

use crate::support::*;
use dem::model::timestep;

/// §4.1 table: m12 = 0.5, k = 1000, for γ0 = 0, 5, 20: (t_c, e_n).
const TABLE: [(f64, f64, f64); 3] = [
    (0.0, 7.024815e-2, 1.0),
    (5.0, 7.069136e-2, 0.702256),
    (20.0, 7.853982e-2, 0.207880),
];

#[test]
fn linear_spring_dashpot_collision_matches_the_analytic_duration_and_restitution() {
    for (gamma, tc_table, e_table) in TABLE {
        // Two unit masses: m12 = 0.5. Radius 1 m, approach 0.1 m/s: overlaps stay ≪ a.
        let (tc_exact, e_exact) = timestep::linear_collision(1000.0, gamma, 0.5).unwrap();
        assert!(
            rel_err(tc_exact, tc_table) < 1e-6,
            "formula t_c {tc_exact} vs table {tc_table}"
        );
        assert!(
            (e_exact - e_table).abs() < 1e-6,
            "formula e {e_exact} vs table {e_table}"
        );
        let dt = tc_exact / 20_000.0;
        let mut w = head_on(1.0, 1.0, 0.1, linear(1000.0, gamma), dt);
        let (tc, e, _) = collide(&mut w);
        assert!(
            rel_err(tc, tc_exact) < 1e-3,
            "γ = {gamma}: t_c = {tc}, exact {tc_exact}"
        );
        assert!(
            rel_err(e, e_exact) < 1e-3,
            "γ = {gamma}: e = {e}, exact {e_exact}"
        );
    }
}

#[test]
fn linear_collision_maximum_overlap_matches_the_analytic_value() {
    let (k, gamma, m12, v0): (f64, f64, f64, f64) = (1000.0, 5.0, 0.5, 0.1);
    let eta = gamma / (2.0 * m12);
    let w = ((k / m12) - eta * eta).sqrt();
    let tm = (w / eta).atan() / w;
    let exact = v0 / w * (-eta * tm).exp() * (w * tm).sin();
    let mut world = head_on(1.0, 1.0, v0, linear(k, gamma), 1e-6);
    let (_, _, max_overlap) = collide(&mut world);
    assert!(
        rel_err(max_overlap, exact) < 1e-3,
        "δmax = {max_overlap}, exact {exact}"
    );
}

#[test]
fn luding_collision_without_cohesion_or_damping_has_restitution_sqrt_k1_over_k2() {
    for ratio in [0.25, 0.5, 0.8] {
        let (k2, m12): (f64, f64) = (1e5, 0.5e-5);
        let k1 = ratio * k2;
        let dt = std::f64::consts::PI * (m12 / k2).sqrt() / 5000.0;
        // Radius 1 mm, 0.1 m/s: δmax = v/ω1 ≈ 1 µm ≪ a.
        let mut w = head_on(1e-3, 1e-5, 0.1, luding(k1, k2, 0.0, 0.0, None), dt);
        let (tc, e, dmax) = collide(&mut w);
        assert!(
            rel_err(e, ratio.sqrt()) < 1e-3,
            "k1/k2 = {ratio}: e = {e}, expected {}",
            ratio.sqrt()
        );
        // Loading quarter period on k1, unloading quarter period on k2, then free flight through
        // the plastic overlap δ0 = (1 − k1/k2) δmax at the exit speed.
        let (w1, w2) = ((k1 / m12).sqrt(), (k2 / m12).sqrt());
        let v_out = e * 0.1;
        let exact =
            std::f64::consts::FRAC_PI_2 * (1.0 / w1 + 1.0 / w2) + (1.0 - ratio) * dmax / v_out;
        assert!(
            rel_err(tc, exact) < 1e-3,
            "k1/k2 = {ratio}: t_c = {tc}, expected {exact}"
        );
    }
}

#[test]
fn luding_elastic_limit_k1_equal_k2_is_the_linear_spring() {
    let (k, m12): (f64, f64) = (1e5, 0.5e-5);
    let dt = std::f64::consts::PI * (m12 / k).sqrt() / 5000.0;
    let mut a = head_on(1e-3, 1e-5, 0.1, luding(k, k, 0.0, 0.02, None), dt);
    let mut b = head_on(1e-3, 1e-5, 0.1, linear(k, 0.02), dt);
    let (ta, ea, _) = collide(&mut a);
    let (tb, eb, _) = collide(&mut b);
    assert_eq!(
        (ta, ea),
        (tb, eb),
        "k1 = k2 must reproduce the linear law exactly"
    );
}

#[test]
fn check_report_collision_values_agree_with_the_analytic_formulas() {
    // The 1D collision integrator used by `dem check` against the exact linear result.
    let law = linear(1000.0, 5.0).normal;
    let (tc, e) = timestep::simulate_collision(&law, 0.5, 1.0, 0.1);
    assert!(
        rel_err(tc, 7.069136e-2) < 1e-3 && rel_err(e, 0.702256) < 1e-3,
        "{tc} {e}"
    );
}
