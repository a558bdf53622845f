//! Luding's hysteretic law, quasi-statically: branch logic (§2.2), plastic overlap, maximum
//! attraction (§4.3), the δmax rewrite on the adhesive branch (§2.4).

use dem::model::contact::{LudingNormal, NormalLaw};

/// Quasi-static load to `dmax` then unload to zero, in `n` increments each way; returns the
/// force samples on unloading `(δ, f)`.
fn cycle(law: &LudingNormal, a12: f64, dmax: f64, n: usize) -> Vec<(f64, f64)> {
    let mut h = 0.0;
    for k in 1..=n {
        law.force(dmax * k as f64 / n as f64, 0.0, a12, &mut h);
    }
    (0..n)
        .rev()
        .map(|k| {
            let d = dmax * k as f64 / n as f64;
            (d, law.force(d, 0.0, a12, &mut h).total)
        })
        .collect()
}

#[test]
fn virgin_loading_follows_k1_and_unloading_k2_through_delta0() {
    let law = LudingNormal::new(5e4, 1e5, 0.0, 0.0, None);
    let mut h = 0.0;
    for k in 1..=100 {
        let d = 1e-6 * k as f64;
        let f = law.force(d, 0.0, 1e-3, &mut h).total;
        assert!((f - 5e4 * d).abs() < 1e-12, "virgin loading is k1·δ");
    }
    assert!(
        (h - 1e-4).abs() < 1e-18,
        "δmax follows the overlap on virgin loading"
    );
    // Unloading: slope k2, zero force at δ0 = (1 − k1/k2) δmax.
    let f1 = law.force(0.9e-4, 0.0, 1e-3, &mut h).total;
    let f2 = law.force(0.8e-4, 0.0, 1e-3, &mut h).total;
    assert!(
        ((f1 - f2) / 1e-5 - 1e5).abs() < 1e-6,
        "unloading slope is k2"
    );
    let delta0 = (1.0 - 0.5) * 1e-4;
    assert!(law.force(delta0, 0.0, 1e-3, &mut h).total.abs() < 1e-12);
    // Reloading retraces the k2 line up to δmax, then continues on k1.
    let f = law.force(1e-4, 0.0, 1e-3, &mut h).total;
    assert!((f - 5e4 * 1e-4).abs() < 1e-12);
    let f = law.force(1.1e-4, 0.0, 1e-3, &mut h).total;
    assert!((f - 5e4 * 1.1e-4).abs() < 1e-12);
}

#[test]
fn plastic_overlap_after_a_load_unload_cycle_is_one_minus_k1_over_k2_times_delta_max() {
    for (k1, k2) in [(2e4, 1e5), (5e4, 1e5), (9e4, 1e5)] {
        let law = LudingNormal::new(k1, k2, 0.0, 0.0, None);
        let dmax = 2e-5;
        let samples = cycle(&law, 1e-3, dmax, 100_000);
        // First overlap at which the unloading force vanishes.
        let (d_zero, _) = samples.iter().find(|(_, f)| *f <= 0.0).copied().unwrap();
        let expected = (1.0 - k1 / k2) * dmax;
        assert!(
            (d_zero - expected).abs() <= dmax / 100_000.0 * 1.01,
            "δ0 = {d_zero}, expected {expected}"
        );
    }
}

#[test]
fn maximum_attraction_matches_section_4_3_for_constant_k2() {
    let (k1, k2, kc) = (5e4, 1e5, 2e4);
    let law = LudingNormal::new(k1, k2, kc, 0.0, None);
    let dmax = 1e-5;
    let samples = cycle(&law, 1e-3, dmax, 200_000);
    let fmin = samples.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let expected = -kc * (k2 - k1) / (k2 + kc) * dmax;
    assert!(
        (fmin - expected).abs() < 1e-4 * expected.abs(),
        "f_min = {fmin}, expected {expected}"
    );
    // ... at δmin = (k2 − k1)/(k2 + kc) δmax.
    let (d_at_min, _) = samples
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    let dmin = (k2 - k1) / (k2 + kc) * dmax;
    assert!(
        (d_at_min - dmin).abs() < 2.0 * dmax / 200_000.0,
        "δmin = {d_at_min}, expected {dmin}"
    );
}

#[test]
fn maximum_attraction_with_phi_f_matches_the_table_of_section_4_3() {
    // (k1, k̂2, kc) = (500, 1000, 200), δ* = 0.02: with a12 = 1, φf = δ*(k̂2 − k1)/k̂2 = 0.01.
    let law = LudingNormal::new(500.0, 1000.0, 200.0, 0.0, Some(0.01));
    assert!((law.delta_star(1.0) - 0.02).abs() < 1e-15);
    for (dmax, expected) in [
        (0.005, -0.151515),
        (0.01, -0.526316),
        (0.02, -1.666667),
        (0.03, -1.666667),
    ] {
        let samples = cycle(&law, 1.0, dmax, 200_000);
        let fmin = samples.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        assert!(
            (fmin - expected).abs() < 2e-6 + 1e-5 * expected.abs(),
            "δmax = {dmax}: f_min = {fmin}, table {expected}"
        );
        // The closed form of §4.3 agrees with the table.
        let formula = if dmax >= 0.02 {
            -200.0 * 0.01 / (1.0 + 0.2)
        } else {
            -200.0 * 500.0 * dmax * dmax / (0.02 * 700.0 + 500.0 * dmax)
        };
        assert!((formula - expected).abs() < 1e-6);
    }
}

#[test]
fn above_the_plastic_limit_the_capped_law_is_elastic_on_k2_hat() {
    let law = LudingNormal::new(500.0, 1000.0, 0.0, 0.0, Some(0.01));
    let (mut h, a12) = (0.0, 1.0);
    let f = law.force(0.03, 0.0, a12, &mut h).total;
    assert!((h - 0.02).abs() < 1e-15, "δmax is capped at δ*max");
    assert!(
        (f - 1000.0 * (0.03 - 0.01)).abs() < 1e-9,
        "f = k̂2(δ − φf a12) above δ*max"
    );
    // Unloading and reloading above δ* follow the same line: no further plastic overlap.
    let back = law.force(0.025, 0.0, a12, &mut h).total;
    assert!((back - 1000.0 * 0.015).abs() < 1e-9);
    assert!((law.force(0.03, 0.0, a12, &mut h).total - f).abs() < 1e-9);
}

#[test]
fn the_adhesive_branch_rewrites_delta_max_so_reloading_starts_from_the_current_point() {
    for phi in [None, Some(0.01)] {
        let law = LudingNormal::new(500.0, 1000.0, 200.0, 0.0, phi);
        let (mut h, a12) = (0.0, 1.0);
        law.force(0.012, 0.0, a12, &mut h);
        // Unload deep into the adhesive branch.
        let d = 0.002;
        let f = law.force(d, 0.0, a12, &mut h).total;
        assert!(
            (f + 200.0 * d).abs() < 1e-12,
            "on the adhesive branch f = −kc δ"
        );
        // The new k2 line passes exactly through (δ, −kc δ): a tiny reload is continuous.
        let f_reload = law.force(d * (1.0 + 1e-9), 0.0, a12, &mut h).total;
        assert!(
            (f_reload - f).abs() < 1e-6 * f.abs(),
            "{phi:?}: reload jumps from {f} to {f_reload}"
        );
        // And it is steeper than −kc (un-/reloading stiffness k2(δmax')).
        let f_up = law.force(d * 1.5, 0.0, a12, &mut h).total;
        assert!(
            f_up > f + 0.5 * d * 500.0,
            "reloading goes up a k2 ≥ k1 line"
        );
    }
}

#[test]
fn dashpot_adds_gamma_times_the_approach_speed() {
    let law = LudingNormal::new(5e4, 1e5, 0.0, 0.3, None);
    let mut h = 0.0;
    let f = law.force(1e-6, 0.2, 1e-3, &mut h).total;
    assert!((f - (5e4 * 1e-6 + 0.3 * 0.2)).abs() < 1e-12);
}
