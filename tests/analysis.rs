//! The analysis of biaxial runs on constructed data with known answers.

use dem::measure::analysis::{mohr_coulomb, summarize, Row};

/// Rows on the grid e = k·10⁻⁴, k = 0 … 1500 (15 % of compression): `at(k, e)` gives
/// (ε_v, σxx, σzz) of row k.
fn rows_on_grid(at: impl Fn(usize, f64) -> (f64, f64, f64)) -> Vec<Row> {
    (0..=1500)
        .map(|k| {
            let e = k as f64 * 1e-4;
            let (strain_v, sigma_xx_wall, sigma_zz_wall) = at(k, e);
            Row {
                time: e,
                strain_zz: -e,
                strain_v,
                sigma_xx_wall,
                sigma_zz_wall,
                ..Default::default()
            }
        })
        .collect()
}

#[test]
fn the_mohr_coulomb_fit_recovers_the_tangent_of_circles_built_on_it() {
    // Circles tangent to τ = c + σ tan φ: for confining σ3 the peak σ1 satisfies
    // (σ1 − σ3)/2 = ((σ1 + σ3)/2) sin φ + c cos φ.
    let (phi, c) = (30.5f64.to_radians(), 12.0);
    let circles: Vec<(f64, f64)> = [20.0, 50.0, 100.0, 200.0, 500.0]
        .iter()
        .map(|&s3| {
            let s1 = (s3 * (1.0 + phi.sin()) + 2.0 * c * phi.cos()) / (1.0 - phi.sin());
            (s3, s1)
        })
        .collect();
    let fit = mohr_coulomb(&circles).unwrap();
    assert!(
        (fit.friction_angle_deg - 30.5).abs() < 1e-9,
        "φ = {}",
        fit.friction_angle_deg
    );
    assert!(
        (fit.slope_tan_phi - 0.589045).abs() < 1e-6,
        "tan 30.5° = 0.589 (the paper's 0.588)"
    );
    assert!((fit.cohesion - c).abs() < 1e-9, "c = {}", fit.cohesion);
}

#[test]
fn the_summary_reads_peak_slopes_and_plateau_off_the_curves() {
    // ε_v = −0.59 e up to e = 0.01, then +0.4 per unit strain; deviator peaks at e = 0.03.
    let rows = rows_on_grid(|_, e| {
        let ev = if e < 0.01 {
            -0.59 * e
        } else {
            -0.0059 + 0.4 * (e - 0.01)
        };
        let dev = if e < 0.03 {
            100.0 * e / 0.03
        } else {
            (100.0 - 1000.0 * (e - 0.03)).max(60.0)
        };
        (ev, 100.0, 100.0 + dev)
    });
    let s = summarize(&rows);
    assert!((s.peak_deviator_raw - 100.0).abs() < 1e-9 && (s.peak_strain_raw - 0.03).abs() < 1e-9);
    // The peak of the window average: a triangle rising at a = 100/0.03 and falling at b = 1000
    // per unit strain, averaged over w = 2h, peaks where both ends of the window see the same
    // value, u = h(a − b)/(a + b) after the apex, at M = 100 − h·ab/(a + b), the ends at
    // f_end = 100 − 2h·ab/(a + b). The rows are a grid of dx = 1e-4, so the window holds
    // w/dx + 1 rows, whose plain mean is the trapezoid rule's (exact on each linear piece) plus
    // one more end value: (w·M + dx·f_end)/(w + dx).
    let (a, b, h) = (
        100.0 / 0.03,
        1000.0,
        0.5 * dem::measure::analysis::PEAK_WINDOW,
    );
    let (m, f_end, dx) = (
        100.0 - h * a * b / (a + b),
        100.0 - 2.0 * h * a * b / (a + b),
        1e-4,
    );
    let exact = (2.0 * h * m + dx * f_end) / (2.0 * h + dx);
    assert!(
        (s.peak_deviator - exact).abs() < 1e-3,
        "{} against {exact}",
        s.peak_deviator
    );
    let u = h * (a - b) / (a + b);
    assert!(
        (s.peak_strain - (0.03 + u)).abs() <= 1e-4,
        "{}",
        s.peak_strain
    );
    assert!((s.peak_sigma_zz - s.peak_sigma_xx - s.peak_deviator).abs() < 1e-9);
    assert!((s.peak_sigma_xx - 100.0).abs() < 1e-9);
    assert!(
        (s.initial_volumetric_slope + 0.59).abs() < 1e-9,
        "{}",
        s.initial_volumetric_slope
    );
    assert!((s.poisson_ratio - 0.41).abs() < 1e-9);
    assert!((s.strain_at_min_volume - 0.01).abs() < 1e-9);
    assert!(
        (s.dilatancy_slope - 0.4).abs() < 1e-9,
        "{}",
        s.dilatancy_slope
    );
    assert!((s.critical_deviator - 60.0).abs() < 1e-9 && s.critical_deviator_std < 1e-9);
    assert!((s.initial_modulus - 100.0 / 0.03).abs() < 1e-6);
}

#[test]
fn a_packing_that_compacts_to_the_end_has_the_slope_of_its_last_four_percent() {
    // ε_v = −0.1 e throughout: the least volume is the last row, and the dilatancy window is
    // the last 4 % of compression, where the slope is −0.1 (one run of fig4 had its minimum at
    // 14 % of 15 % and a slope of 2.4 from the three rows after it).
    let rows = rows_on_grid(|_, e| (-0.1 * e, 100.0, 150.0));
    let s = summarize(&rows);
    assert!((s.strain_at_min_volume - 0.15).abs() < 1e-9);
    assert!(
        (s.dilatancy_slope + 0.1).abs() < 1e-9,
        "{}",
        s.dilatancy_slope
    );
    // Nothing follows the minimum: no steepest dilatancy either (not a slope of a few rows).
    assert_eq!(s.dilatancy_slope_steepest, 0.0);
}

#[test]
fn the_steepest_dilatancy_is_the_slope_of_the_curves_steepest_percent_and_the_raw_circle_its_row() {
    // ε_v falls at −0.5 to its minimum at e = 0.01, rises at +0.1, at +0.6 between e = 0.04 and
    // 0.06 and at +0.1 again: the 4 % fit from the minimum mixes 0.1 and 0.6, the steepest 1 %
    // is 0.6. The deviator has one spike row at e = 0.08: the raw circle is that row's walls.
    let ev = |e: f64| {
        if e < 0.01 {
            -0.5 * e
        } else if e < 0.04 {
            -0.005 + 0.1 * (e - 0.01)
        } else if e < 0.06 {
            -0.002 + 0.6 * (e - 0.04)
        } else {
            0.010 + 0.1 * (e - 0.06)
        }
    };
    let rows = rows_on_grid(|k, e| match k {
        800 => (ev(e), 103.0, 240.0),
        _ => (ev(e), 100.0, 150.0),
    });
    let s = summarize(&rows);
    assert!(
        (s.dilatancy_slope_steepest - 0.6).abs() < 1e-9,
        "{}",
        s.dilatancy_slope_steepest
    );
    assert!(
        s.dilatancy_slope < 0.45,
        "the 4 % fit: {}",
        s.dilatancy_slope
    );
    assert_eq!((s.peak_sigma_xx_raw, s.peak_sigma_zz_raw), (103.0, 240.0));
    assert!((s.peak_strain_raw - 0.08).abs() < 1e-12);
    // The window's peak is not the spike: a flat curve with one row 87 N/m high moves its
    // 101-row mean by under 1 N/m.
    assert!(s.peak_deviator < 51.0, "{}", s.peak_deviator);
}

#[test]
fn the_box_averaged_circle_is_the_materials_peak_whatever_the_moving_wall_adds_to_it() {
    // The material: σxx = p and a deviator that rises to a plateau on the tangent of φ = 10°
    // (cohesionless) over e = 3–6 %. The top wall reads it plus the force that accelerates the
    // packing under the cosine drive, proportional to p at a fixed inertial number and largest
    // at the start: 0.2 p cos(π e / 0.15).
    let phi = 10f64.to_radians();
    let plateau = |p: f64| p * 2.0 * phi.sin() / (1.0 - phi.sin());
    let mut material = Vec::new();
    let mut walls = Vec::new();
    for p in [20.0, 100.0, 500.0] {
        let rows: Vec<Row> = (0..=1500)
            .map(|k| {
                let e = k as f64 * 1e-4;
                let dev = plateau(p) * (e / 0.03).min(1.0) * if e > 0.06 { 0.8 } else { 1.0 };
                let inertia = 0.2 * p * (std::f64::consts::PI * e / 0.15).cos();
                Row {
                    time: e,
                    strain_zz: -e,
                    sigma_xx: p,
                    sigma_zz: p + dev,
                    sigma_xx_wall: p,
                    sigma_zz_wall: p + dev + inertia,
                    ..Default::default()
                }
            })
            .collect();
        let s = summarize(&rows);
        material.push((s.peak_sigma_xx_box, s.peak_sigma_zz_box));
        walls.push((s.peak_sigma_xx, s.peak_sigma_zz));
    }
    let boxed = mohr_coulomb(&material).unwrap();
    assert!(
        (boxed.friction_angle_deg - 10.0).abs() < 1e-9 && boxed.cohesion.abs() < 1e-9,
        "the box-averaged stress gives the material's φ = {}°, c = {}",
        boxed.friction_angle_deg,
        boxed.cohesion
    );
    let wall = mohr_coulomb(&walls).unwrap();
    assert!(
        wall.friction_angle_deg > boxed.friction_angle_deg + 2.0,
        "the moving wall reads the packing's inertia as friction: {}°",
        wall.friction_angle_deg
    );
}
