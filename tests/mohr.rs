//! The Mohr plane of the recordings: circles of a stress state, the friction it mobilises,
//! a yield line's margin, the paper's lines and a sweep's fit; the axes' round ticks.

use dem::measure::analysis::mohr_coulomb;
use dem::measure::box_state::Tensor2;
use dem::measure::ensemble::{Fits, Group};
use dem::measure::mohr::{fitted_line, paper_line, MohrCircle, YieldLine};

/// The stress tensor with principal values s1 (at angle `theta` to x) and s2.
fn rotated(s1: f64, s2: f64, theta: f64) -> Tensor2 {
    let (c, s) = (theta.cos(), theta.sin());
    Tensor2 {
        xx: s1 * c * c + s2 * s * s,
        zz: s1 * s * s + s2 * c * c,
        xz: (s1 - s2) * s * c,
    }
}

#[test]
fn a_rotated_stress_state_has_the_circle_of_its_principal_values() {
    for k in 0..12 {
        let theta = 0.3 * k as f64;
        let c = MohrCircle::of_tensor(&rotated(250.0, 100.0, theta));
        assert!((c.centre - 175.0).abs() < 1e-9, "{theta}: {c:?}");
        assert!((c.radius - 75.0).abs() < 1e-9, "{theta}: {c:?}");
        // Every plane's traction lies on the circle: σn = C + R cos 2α, τ = R sin 2α.
        let t = rotated(250.0, 100.0, theta);
        for j in 0..8 {
            let a = 0.4 * j as f64;
            let n = [a.cos(), a.sin()];
            let tr = [t.xx * n[0] + t.xz * n[1], t.xz * n[0] + t.zz * n[1]];
            let sn = tr[0] * n[0] + tr[1] * n[1];
            let tau = -tr[0] * n[1] + tr[1] * n[0];
            let r = ((sn - c.centre).powi(2) + tau * tau).sqrt();
            assert!(
                (r - c.radius).abs() < 1e-9,
                "plane {a}: {r} vs {}",
                c.radius
            );
        }
    }
    let walls = MohrCircle::of_principal(100.0, 250.0);
    assert_eq!(walls, MohrCircle::of_principal(250.0, 100.0));
    assert_eq!((walls.centre, walls.radius), (175.0, 75.0));
}

#[test]
fn a_cohesionless_state_at_failure_mobilises_the_friction_angle_and_touches_its_line() {
    for phi in [13.0f64, 20.0, 30.5, 45.0] {
        let s = phi.to_radians().sin();
        let s3 = 100.0;
        let s1 = s3 * (1.0 + s) / (1.0 - s);
        let c = MohrCircle::of_principal(s1, s3);
        let mob = c.mobilised_angle_deg().unwrap();
        assert!((mob - phi).abs() < 1e-9, "{phi}: {mob}");
        let line = YieldLine {
            friction_angle_deg: phi,
            cohesion: 0.0,
            label: String::new(),
        };
        assert!(c.margin_to(&line).abs() < 1e-9);
        // Half the deviator: below the line by what is missing.
        let below = MohrCircle::of_principal(
            0.5 * (s1 + s3) + 0.25 * (s1 - s3),
            0.5 * (s1 + s3) - 0.25 * (s1 - s3),
        );
        assert!((below.margin_to(&line) - 0.25 * (s1 - s3)).abs() < 1e-9);
    }
    assert_eq!(
        MohrCircle::of_principal(-10.0, -20.0).mobilised_angle_deg(),
        None
    );
}

#[test]
fn a_cohesive_state_at_failure_touches_the_line_with_its_cohesion() {
    // σ1 = σ3 Kp + 2c √Kp with Kp = (1 + sin φ)/(1 − sin φ): the Rankine condition.
    let (phi, coh) = (30.0f64, 40.0);
    let kp = (1.0 + phi.to_radians().sin()) / (1.0 - phi.to_radians().sin());
    let line = YieldLine {
        friction_angle_deg: phi,
        cohesion: coh,
        label: String::new(),
    };
    for s3 in [20.0, 100.0, 500.0] {
        let s1 = s3 * kp + 2.0 * coh * kp.sqrt();
        let m = MohrCircle::of_principal(s1, s3).margin_to(&line);
        assert!(m.abs() < 1e-9, "σ3 = {s3}: margin {m}");
    }
    assert!((line.tau(0.0) - coh).abs() < 1e-12);
}

#[test]
fn the_fitted_flow_function_is_tangent_to_the_circles_it_was_fitted_to() {
    let (phi, coh) = (28.0f64, 15.0);
    let kp = (1.0 + phi.to_radians().sin()) / (1.0 - phi.to_radians().sin());
    let circles: Vec<(f64, f64)> = [20.0, 50.0, 100.0, 200.0, 500.0]
        .iter()
        .map(|&s3| (s3, s3 * kp + 2.0 * coh * kp.sqrt()))
        .collect();
    let fit = mohr_coulomb(&circles).unwrap();
    let fits = Fits {
        title: "synthetic".into(),
        groups: vec![
            Group {
                mu: 0.0,
                kc: 0.0,
                ..Group::default()
            },
            Group {
                mu: 0.5,
                kc: 0.0,
                fit: fit.clone(),
                ..Group::default()
            },
        ],
        ..Fits::default()
    };
    let line = fitted_line(&fits, 0.5, 0.0).unwrap();
    assert!((line.friction_angle_deg - phi).abs() < 1e-9);
    assert!((line.cohesion - coh).abs() < 1e-9);
    assert!(
        line.label.contains("synthetic") && line.label.contains("μ = 0.5"),
        "{}",
        line.label
    );
    for &(lo, hi) in &circles {
        let m = MohrCircle::of_principal(hi, lo).margin_to(&line);
        assert!(m.abs() < 1e-9, "{lo}–{hi}: {m}");
    }
    // No group of μ = 0.4: the nearest (μ = 0.5) stands in, and says which it is.
    let near = fitted_line(&fits, 0.4, 0.0).unwrap();
    assert!(near.label.contains("μ = 0.5"), "{}", near.label);
    assert!(fitted_line(&Fits::default(), 0.5, 0.0).is_none());
    // Groups of one μ and kc (a sensitivity sweep): the reference group stands for them.
    let mut sens = fits.clone();
    sens.groups = vec![
        Group {
            label: "dt/2".into(),
            mu: 0.5,
            ..Group::default()
        },
        Group {
            label: "base".into(),
            mu: 0.5,
            fit: fit.clone(),
            ..Group::default()
        },
    ];
    sens.reference = Some("base".into());
    let base = fitted_line(&sens, 0.5, 0.0).unwrap();
    assert!(base.label.contains("group base"), "{}", base.label);
    assert!((base.friction_angle_deg - phi).abs() < 1e-9);
}

#[test]
fn the_papers_lines_are_its_flow_function_slopes() {
    let l = paper_line(0.5).unwrap();
    // The paper's slope 0.588 is tan 30.5° = 0.5890 (rounded in the paper).
    assert!(
        (l.tau(100.0) / 100.0 - 0.588).abs() < 2e-3,
        "{}",
        l.tau(100.0)
    );
    assert_eq!(l.cohesion, 0.0);
    assert!((paper_line(0.0).unwrap().friction_angle_deg - 13.0).abs() < 1e-12);
    assert!(
        paper_line(0.3).is_none(),
        "the paper has no line for μ = 0.3"
    );
}

#[cfg(feature = "recording")]
#[test]
fn axis_ticks_are_round_steps_that_cover_the_range() {
    use dem::watch::record::figure::{nice_step, range_of, round_up, tick_label, ticks};
    assert_eq!(
        ticks(0.0, 15.0, 6),
        vec![0.0, 2.5, 5.0, 7.5, 10.0, 12.5, 15.0]
    );
    assert_eq!(ticks(0.0, 400.0, 5), vec![0.0, 100.0, 200.0, 300.0, 400.0]);
    assert_eq!(ticks(-1.5, 1.0, 5), vec![-1.5, -1.0, -0.5, 0.0, 0.5, 1.0]);
    for span in [0.013, 0.7, 3.0, 17.0, 240.0, 9e4] {
        let s = nice_step(span, 5);
        let m = s / 10f64.powf(s.log10().floor());
        assert!(
            [1.0, 2.0, 2.5, 5.0].iter().any(|r| (m - r).abs() < 1e-9),
            "{span}: step {s}"
        );
        assert!(span / s <= 5.0 + 1e-9 && span / s > 1.0, "{span}: {s}");
    }
    assert_eq!(tick_label(2.5, 2.5), "2.5");
    assert_eq!(tick_label(0.25, 0.25), "0.25");
    assert_eq!(tick_label(200.0, 100.0), "200");
    assert_eq!(tick_label(-0.5, 0.5), "−0.5");
    assert_eq!(tick_label(-1e-17, 0.5), "0.0");
    for (x, r) in [
        (0.9, 1.0),
        (1.2, 1.5),
        (2.1, 2.5),
        (7.0, 8.0),
        (212.0, 250.0),
        (0.031, 0.04),
    ] {
        assert!((round_up(x) - r).abs() < 1e-12, "{x}: {}", round_up(x));
    }
    assert_eq!(range_of([120.0, 212.0, 101.0], &[]), (0.0, 250.0));
    assert_eq!(range_of([-0.7, 1.2], &[]), (-0.8, 1.5));
    assert_eq!(range_of([f64::NAN], &[]), (0.0, 1.0));
}
