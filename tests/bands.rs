//! The shear-band detector against displacement fields whose bands are known: angle, width and
//! position recovered; no band in an affine deformation; two crossing bands; the answer blind to
//! the particles' ids and order; no number where the geometry makes one meaningless.

use dem::measure::bands::{detect, localisation_index, Band, Detection};
use dem::DVec2;

/// Mean diameter of the synthetic packings, m.
const D: f64 = 2e-3;

/// A deterministic stream of numbers in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n × n` disks of diameter D on a square grid jittered by ±0.3 D (a dense, disordered
/// packing of side n·D), with their radii.
fn packing(n: usize, seed: u64) -> (Vec<DVec2>, Vec<f64>) {
    let mut r = Lcg(seed);
    let mut pos = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let jitter = DVec2::new(r.next() - 0.5, r.next() - 0.5) * 0.6 * D;
            pos.push(DVec2::new((i as f64 + 0.5) * D, (j as f64 + 0.5) * D) + jitter);
        }
    }
    let radius = vec![0.5 * D; pos.len()];
    (pos, radius)
}

/// The displacement of a band at `angle` degrees through `point`, `width` wide: uniform shear
/// of `strain` inside, the two sides rigid (one slides by strain·width past the other).
fn band(p: DVec2, angle: f64, point: DVec2, width: f64, strain: f64) -> DVec2 {
    let t = angle.to_radians();
    let (dir, normal) = (DVec2::new(t.cos(), t.sin()), DVec2::new(-t.sin(), t.cos()));
    let s = (p - point).dot(normal);
    dir * strain * width * (s / width + 0.5).clamp(0.0, 1.0)
}

/// Small random displacements, `size` (m) at most: the disorder of a real increment.
fn noise(r: &mut Lcg, size: f64) -> DVec2 {
    DVec2::new(r.next() - 0.5, r.next() - 0.5) * 2.0 * size
}

fn only_band(d: &Detection) -> Band {
    match d {
        Detection::Bands { bands, .. } => bands[0],
        other => panic!("expected a band, got {other:?}"),
    }
}

/// The distance of `point` from the band's centre line, m.
fn off_line(b: &Band, point: DVec2) -> f64 {
    let t = b.angle.to_radians();
    (point - b.centre).dot(DVec2::new(-t.sin(), t.cos())).abs()
}

#[test]
fn a_band_of_uniform_shear_is_found_at_its_angle_width_and_place() {
    let (x0, radius) = packing(60, 1);
    let mut r = Lcg(7);
    let centre = DVec2::splat(30.0 * D) + DVec2::new(3.0 * D, -2.0 * D);
    for (angle, width) in [(58.0, 10.0 * D), (121.0, 8.0 * D), (30.0, 12.0 * D)] {
        let x: Vec<DVec2> = x0
            .iter()
            .map(|&p| p + band(p, angle, centre, width, 0.02) + noise(&mut r, 1e-3 * D))
            .collect();
        let d = detect(&x0, &x, &radius);
        let b = only_band(&d);
        assert_eq!(d.bands().len(), 1, "one band, not two: {d:?}");
        assert!(b.angle_to(angle) < 1.0, "angle {} against {angle}", b.angle);
        assert!(
            (b.width / width - 1.0).abs() < 0.10,
            "width {} d against {} d",
            b.width_diameters,
            width / D
        );
        assert!(
            off_line(&b, centre) < 1.0 * D,
            "the line passes the band's centre"
        );
        assert!(
            b.share > 0.8,
            "the band carries the deformation: {}",
            b.share
        );
        assert!(b.coverage > 0.9, "wall to wall: {}", b.coverage);
        assert!(d.index().unwrap() > 0.4);
    }
}

#[test]
fn a_corner_to_corner_band_and_one_that_ends_on_two_adjacent_walls_are_found() {
    let (x0, radius) = packing(60, 2);
    let side = 60.0 * D;
    // Along the diagonal, and across the top-left corner (from the left wall to the top wall).
    for (angle, point) in [
        (45.0, DVec2::splat(0.5 * side)),
        (40.0, DVec2::new(0.25 * side, 0.8 * side)),
    ] {
        let width = 8.0 * D;
        let x: Vec<DVec2> = x0
            .iter()
            .map(|&p| p + band(p, angle, point, width, 0.02))
            .collect();
        let b = only_band(&detect(&x0, &x, &radius));
        assert!(b.angle_to(angle) < 1.0, "angle {} against {angle}", b.angle);
        assert!(
            (b.width / width - 1.0).abs() < 0.10,
            "width {} d",
            b.width_diameters
        );
        assert!(off_line(&b, point) < 1.0 * D);
        // The centre line ends on the domain's sides.
        for e in b.ends {
            let on_side = [e.x, e.y, side - e.x, side - e.y]
                .iter()
                .any(|v| v.abs() < 1.0 * D);
            assert!(on_side, "end {e:?} lies on a side");
        }
    }
}

#[test]
fn a_layer_sliding_along_a_free_surface_is_not_a_band_but_the_same_layer_inside_the_packing_is() {
    // A band is shear between two blocks of material. The top four rows sliding over the rest,
    // with nothing above them, is the material's edge moving (the last disks of a settling
    // scene): localised, with no band. The same layer twelve rows deeper is a band.
    let (x0, radius) = packing(60, 3);
    let side = 60.0 * D;
    let width = 4.0 * D;
    let mut r = Lcg(11);
    for (depth, inside) in [(2.0 * D, false), (14.0 * D, true)] {
        let point = DVec2::new(0.5 * side, side - depth);
        let x: Vec<DVec2> = x0
            .iter()
            .map(|&p| p + band(p, 0.0, point, width, 0.05) + noise(&mut r, 1e-3 * D))
            .collect();
        let d = detect(&x0, &x, &radius);
        if inside {
            let b = only_band(&d);
            assert!(b.angle_to(0.0) < 1.0, "angle {}", b.angle);
            assert!(off_line(&b, point) < 1.0 * D);
            // Twelve rows above its upper edge, the rest below its lower one.
            assert!(
                (b.side_depth / (12.0 * D) - 1.0).abs() < 0.15,
                "depth beyond the thinner side {} d",
                b.side_depth / D
            );
        } else {
            assert!(
                matches!(d, Detection::Diffuse { index } if index > 0.5),
                "the surface layer is localised, and not a band: {d:?}"
            );
        }
    }
}

#[test]
fn an_affine_deformation_has_no_band() {
    let (x0, radius) = packing(60, 3);
    let mut r = Lcg(9);
    let x: Vec<DVec2> = x0
        .iter()
        .map(|&p| p + DVec2::new(0.01 * p.x, -0.02 * p.y) + noise(&mut r, 1e-3 * D))
        .collect();
    match detect(&x0, &x, &radius) {
        Detection::Homogeneous { index } => {
            assert!((0.1..0.2).contains(&index), "index {index}")
        }
        other => panic!("expected no band, got {other:?}"),
    }
}

#[test]
fn two_crossing_bands_give_two_bands() {
    let (x0, radius) = packing(70, 4);
    let c = DVec2::splat(35.0 * D);
    let width = 8.0 * D;
    let x: Vec<DVec2> = x0
        .iter()
        .map(|&p| p + band(p, 60.0, c, width, 0.02) + band(p, 120.0, c, width, 0.02))
        .collect();
    let d = detect(&x0, &x, &radius);
    let bands = d.bands();
    assert_eq!(bands.len(), 2, "{d:?}");
    let mut angles = [bands[0].angle, bands[1].angle];
    angles.sort_by(f64::total_cmp);
    assert!(
        (angles[0] - 60.0).abs() < 1.0 && (angles[1] - 120.0).abs() < 1.0,
        "{angles:?}"
    );
    for b in bands {
        assert!(
            (b.width / width - 1.0).abs() < 0.15,
            "width {} d",
            b.width_diameters
        );
    }
}

#[test]
fn the_answer_does_not_depend_on_the_particles_ids_or_order() {
    let (x0, radius) = packing(60, 5);
    let mut r = Lcg(11);
    let centre = DVec2::splat(30.0 * D);
    let x: Vec<DVec2> = x0
        .iter()
        .map(|&p| p + band(p, 62.0, centre, 10.0 * D, 0.02) + noise(&mut r, 0.01 * D))
        .collect();
    let d = detect(&x0, &x, &radius);
    // A shuffle (a fixed permutation: reversed, then interleaved halves).
    let n = x0.len();
    let mut order: Vec<usize> = (0..n).rev().collect();
    order = order
        .iter()
        .step_by(2)
        .chain(order.iter().skip(1).step_by(2))
        .copied()
        .collect();
    let pick = |v: &[DVec2]| order.iter().map(|&k| v[k]).collect::<Vec<_>>();
    let shuffled = detect(&pick(&x0), &pick(&x), &radius);
    assert_eq!(d, shuffled);
    assert!(matches!(d, Detection::Bands { .. }), "{d:?}");
}

#[test]
fn a_geometry_too_small_for_a_band_says_so_instead_of_giving_a_number() {
    // 100 disks: too few.
    let (x0, radius) = packing(10, 6);
    let x: Vec<DVec2> = x0
        .iter()
        .map(|&p| p + band(p, 60.0, DVec2::splat(5.0 * D), 3.0 * D, 0.02))
        .collect();
    assert!(matches!(
        detect(&x0, &x, &radius),
        Detection::Undetermined(_)
    ));
    // A strip 8 diameters high and 100 long: narrower than the 12 d a band needs.
    let mut r = Lcg(3);
    let strip: Vec<DVec2> = (0..800)
        .map(|k| DVec2::new((k % 100) as f64 * D, (k / 100) as f64 * D) + noise(&mut r, 0.2 * D))
        .collect();
    let moved: Vec<DVec2> = strip
        .iter()
        .map(|&p| p + band(p, 90.0, DVec2::splat(4.0 * D), 4.0 * D, 0.02))
        .collect();
    let d = detect(&strip, &moved, &vec![0.5 * D; 800]);
    assert_eq!(
        d,
        Detection::Undetermined("a domain narrower than 12 mean diameters")
    );
    // No motion at all.
    let (x0, radius) = packing(30, 7);
    assert!(matches!(
        detect(&x0, &x0, &radius),
        Detection::Undetermined(_)
    ));
}

#[test]
fn the_localisation_index_is_a_tenth_for_a_uniform_field_and_one_when_a_tenth_carries_all() {
    let area = vec![1.0; 1000];
    let uniform = vec![0.3; 1000];
    assert!((localisation_index(&uniform, &area) - 0.1).abs() < 1e-12);
    let concentrated: Vec<f64> = (0..1000)
        .map(|k| if k % 10 == 3 { 1.0 } else { 0.0 })
        .collect();
    assert!((localisation_index(&concentrated, &area) - 1.0).abs() < 1e-12);
    // Independent exponential γ: 0.1 (1 + ln 10) = 0.330 (the disorder LOCALISED sits above).
    let n = 200_000;
    let exp: Vec<f64> = (0..n)
        .map(|k| -(1.0 - (k as f64 + 0.5) / n as f64).ln())
        .collect();
    let index = localisation_index(&exp, &vec![1.0; n]);
    assert!((index - 0.1 * (1.0 + 10f64.ln())).abs() < 1e-3, "{index}");
}

#[test]
fn increments_span_at_least_their_window_and_keep_only_what_they_need() {
    use dem::measure::bands::Increments;
    let mut inc = Increments::new(0.02);
    let pos = |x: f64| vec![DVec2::splat(x)];
    let mut spans = Vec::new();
    for k in 0..=100 {
        let x = k as f64 * 0.001;
        if let Some((x0, p)) = inc.step(x, &pos(x)) {
            assert_eq!(p, &pos(x0)[..], "the positions kept at {x0}");
            spans.push(x - x0);
        }
    }
    // None before a window has passed; then every increment spans one to 1.25 windows (a
    // configuration is kept every quarter window).
    assert_eq!(spans.len(), 81);
    assert!(
        spans
            .iter()
            .all(|&s| s >= 0.02 - 1e-12 && s <= 0.025 + 1e-12),
        "{spans:?}"
    );
    let kept = serde_json::to_value(&inc).unwrap()["frames"]
        .as_array()
        .unwrap()
        .len();
    assert!(kept <= 6, "{kept} configurations kept");
}

#[test]
fn the_onset_is_where_the_index_crosses_for_good_and_the_peak_band_is_the_increment_centred_on_it()
{
    use dem::measure::bands::{summarize, BandRow, LOCALISED, WINDOW};
    // Rows every 0.1 % of compression; the index crosses at 1.5 % for a moment, then for good
    // at 3 %; a band at 50° from 2.5 % and at 60° from 10 %.
    let strain: Vec<f64> = (0..=150).map(|k| k as f64 * 0.001).collect();
    let rows: Vec<BandRow> = strain
        .iter()
        .map(|&e| {
            if e < WINDOW {
                return BandRow::default();
            }
            let index = if (e - 0.015).abs() < 1e-9 || e >= 0.03 - 1e-9 {
                LOCALISED + 0.05
            } else {
                0.2
            };
            let angle = (e >= 0.025).then_some(if e >= 0.1 { 120.0 } else { 50.0 });
            BandRow {
                window: WINDOW,
                localisation: Some(index),
                count: angle.is_some() as u32,
                angle,
                width: angle.map(|_| if e >= 0.1 { 8.0 } else { 6.0 }),
                share: angle.map(|_| 0.5),
                ..BandRow::default()
            }
        })
        .collect();
    // The peak at 2 %: the increment centred on it ends at 3 %.
    let s = summarize(&strain, &rows, 20, 0.1125);
    assert!(
        (s.onset.unwrap() - (0.03 - 0.5 * WINDOW)).abs() < 1e-9,
        "{s:?}"
    );
    assert_eq!(s.angle_peak, Some(50.0));
    assert_eq!(s.width_peak, Some(6.0));
    // Critical state (from 11.25 %): the band at 120°, 60° to the horizontal, 8 d wide.
    assert_eq!(s.angle_critical, Some(60.0));
    assert_eq!(s.width_critical, Some(8.0));
    assert_eq!(s.share_critical, Some(0.5));
}
