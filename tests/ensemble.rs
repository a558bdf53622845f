//! Statistics over realisations (mean, interval, bootstrap of the Mohr–Coulomb fit) and the
//! bulk area fraction, on constructed data with known answers.

use dem::measure::box_state::{bulk_area_fraction, lens_area};
use dem::measure::ensemble::{fit_interval, one_realisation, Group, SplitMix, Stat};
use dem::measure::sensitivity::sensitivity;
use dem::model::particles::Particles;
use dem::model::walls::box_walls;
use glam::DVec2;

use crate::support::{linear, settings};

#[test]
fn the_mean_and_interval_of_realisations_follow_students_t() {
    let s = Stat::of(&[1.0, 2.0, 3.0, 4.0]);
    assert_eq!((s.mean, s.n), (2.5, 4));
    // s² = (2.25 + 0.25 + 0.25 + 2.25)/3 = 5/3.
    assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    assert!((s.se - s.sd / 2.0).abs() < 1e-15);
    // t_{0.975, 3} = 3.182.
    assert!((s.half_width_95().unwrap() - 3.182 * s.se).abs() < 1e-12);
    assert_eq!(Stat::of(&[7.0]).half_width_95(), None);
}

#[test]
fn the_bootstrap_interval_of_circles_on_one_tangent_is_that_tangent() {
    // Realisations scattered about circles tangent to τ = c + σ tan φ, the scatter symmetric
    // about each circle: the fit to all lies on the tangent, and the interval holds it and
    // narrows as the scatter does.
    let (phi, c) = (30.0f64.to_radians(), 5.0);
    let circle = |s3: f64, dq: f64| {
        let s1 = (s3 * (1.0 + phi.sin()) + 2.0 * c * phi.cos()) / (1.0 - phi.sin());
        (s3 - dq, s1 + dq)
    };
    let points = |spread: f64| -> Vec<Vec<(f64, f64)>> {
        [20.0, 50.0, 100.0, 200.0, 500.0]
            .iter()
            .map(|&s3| {
                [-1.5, -0.5, 0.5, 1.5]
                    .iter()
                    .map(|k| circle(s3, k * spread * s3 / 100.0))
                    .collect()
            })
            .collect()
    };
    let wide = fit_interval(&points(4.0));
    let narrow = fit_interval(&points(1.0));
    let [lo, hi] = wide.friction_angle_deg_95.unwrap();
    assert!(lo < 30.0 && 30.0 < hi, "[{lo}, {hi}] holds 30°");
    let [nlo, nhi] = narrow.friction_angle_deg_95.unwrap();
    assert!(nlo < 30.0 && 30.0 < nhi, "[{nlo}, {nhi}] holds 30°");
    assert!(
        nhi - nlo < 0.5 * (hi - lo),
        "a quarter of the scatter, a narrower interval"
    );
    let [clo, chi] = wide.cohesion_95.unwrap();
    assert!(clo < c && c < chi, "[{clo}, {chi}] holds c = {c}");
    // Without scatter the bootstrap has nothing to resample: a zero-width interval at the tangent.
    let exact = fit_interval(&points(0.0));
    let [elo, ehi] = exact.friction_angle_deg_95.unwrap();
    assert!((elo - 30.0).abs() < 1e-9 && (ehi - 30.0).abs() < 1e-9);
    assert!(exact.friction_angle_deg_regression_se.unwrap() < 1e-9);
}

/// A small normal generator (Box–Muller on the crate's SplitMix64), seeded, for the coverage
/// tests.
struct Normal(SplitMix);

impl Normal {
    fn new(seed: u64) -> Normal {
        Normal(SplitMix(seed))
    }
    fn next(&mut self) -> f64 {
        let (u, v) = (self.0.uniform().max(1e-300), self.0.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

#[test]
fn one_further_realisation_falls_in_the_prediction_interval_95_times_in_100() {
    // Four realisations of a normal quantity, then a fifth: over 20 000 trials the fifth lies
    // in the four's prediction interval 95 % of the time (binomial sd 0.15 %), where the
    // interval of the mean holds it far less often.
    let mut g = Normal::new(7);
    let (mut inside, mut inside_mean, trials) = (0, 0, 20_000);
    for _ in 0..trials {
        let s = Stat::of(&[g.next(), g.next(), g.next(), g.next()]);
        let next = g.next();
        inside += ((next - s.mean).abs() <= s.prediction_95().unwrap()) as usize;
        inside_mean += ((next - s.mean).abs() <= s.half_width_95().unwrap()) as usize;
    }
    let share = inside as f64 / trials as f64;
    assert!((share - 0.95).abs() < 0.006, "coverage {share}");
    assert!((inside_mean as f64 / trials as f64) < 0.85);
    assert_eq!(Stat::of(&[1.0]).prediction_95(), None);
}

#[test]
fn a_fit_to_one_realisation_per_pressure_falls_in_its_prediction_interval_95_times_in_100() {
    // Circles on τ = σ tan 25° at five pressures, each realisation's σ1 scattered by 5 % of its
    // deviator: from four realisations per pressure, the one-per-pressure prediction interval of
    // φ must hold the fit to a fresh set of five single realisations 95 % of the time (within
    // the 400 trials' binomial ±2.2 %; pooled degrees of freedom had covered 90 %, as the
    // p = 500 N/m point, the largest absolute scatter, dominates). The fit to all four does not
    // hold as often: its interval is for the mean.
    let phi = 25f64.to_radians();
    let ideal = |s3: f64| s3 * (1.0 + phi.sin()) / (1.0 - phi.sin());
    let mut g = Normal::new(11);
    let mut draw = |s3: f64| {
        let s1 = ideal(s3);
        (s3, s1 + 0.05 * (s1 - s3) * g.next())
    };
    let pressures = [20.0, 50.0, 100.0, 200.0, 500.0];
    let (mut inside, mut inside_mean, trials) = (0, 0, 400);
    for _ in 0..trials {
        let points: Vec<Vec<(f64, f64)>> = pressures
            .iter()
            .map(|&p| (0..4).map(|_| draw(p)).collect())
            .collect();
        let fresh: Vec<(f64, f64)> = pressures.iter().map(|&p| draw(p)).collect();
        let one = dem::measure::analysis::mohr_coulomb(&fresh).unwrap();
        let iv = fit_interval(&points);
        let [lo, hi] = iv.friction_angle_deg_one_95.unwrap();
        inside += (lo <= one.friction_angle_deg && one.friction_angle_deg <= hi) as usize;
        let [mlo, mhi] = iv.friction_angle_deg_95.unwrap();
        inside_mean += (mlo <= one.friction_angle_deg && one.friction_angle_deg <= mhi) as usize;
    }
    let share = inside as f64 / trials as f64;
    assert!((0.92..=0.985).contains(&share), "coverage {share}");
    assert!((inside_mean as f64 / trials as f64) < 0.8, "{inside_mean}");
    // One realisation per point has nothing to draw from.
    assert!(one_realisation(&[vec![(1.0, 2.0)], vec![(2.0, 4.0)]]).is_none());
}

#[test]
fn the_lens_of_two_unit_circles_a_radius_apart_is_two_thirds_pi_less_half_root_three() {
    let exact = 2.0 * std::f64::consts::PI / 3.0 - 3.0f64.sqrt() / 2.0;
    assert!((lens_area(1.0, 1.0, 1.0) - exact).abs() < 1e-14);
    assert_eq!(lens_area(1.0, 2.0, 3.0), 0.0);
    assert!((lens_area(1.0, 3.0, 0.5) - std::f64::consts::PI).abs() < 1e-14);
}

/// Disks of radius `a` on a lattice of spacings `sx`, `sy` filling [0, nx·sx] × [0, ny·sy].
fn lattice(a: f64, (sx, sy): (f64, f64), nx: usize, ny: usize) -> dem::engine::world::World {
    let mut p = Particles::default();
    for i in 0..nx {
        for j in 0..ny {
            let c = DVec2::new((i as f64 + 0.5) * sx, (j as f64 + 0.5) * sy);
            p.push(c, DVec2::ZERO, 0.0, a, 1e-3);
        }
    }
    let law = linear(1e5, 0.0);
    let hi = DVec2::new(nx as f64 * sx, ny as f64 * sy);
    let (walls, _) = box_walls(DVec2::ZERO, hi, law);
    // One step of 1e-12 s builds the pair list (the overlaps) and moves nothing measurable.
    let mut w = dem::engine::world::World::new(p, walls, law, settings(1e-12));
    w.step().unwrap();
    w
}

#[test]
fn the_bulk_of_a_square_lattice_of_touching_disks_is_covered_by_a_quarter_pi() {
    // Every disk lies in its own square cell. A band of 3 diameters ends on cell boundaries
    // (whole cells inside), one of 3.5 diameters through the centres of the disks along it
    // (half disks): π/4 either way.
    let a = 1e-3;
    let w = lattice(a, (2.0 * a, 2.0 * a), 40, 40);
    let walls = dem::model::walls::BoxWalls::of(&w.walls).unwrap();
    for band in [3.0, 3.5] {
        let f = bulk_area_fraction(&w, walls, band);
        assert!(
            (f - std::f64::consts::FRAC_PI_4).abs() < 1e-9,
            "band {band}: {f}"
        );
    }
}

#[test]
fn overlapping_disks_are_not_counted_twice_in_the_bulk() {
    // Columns of disks apart in x (spacing 2.2a) and overlapping in y (spacing 6.6a/3.5 =
    // 1.886a). A band of 6.6a (3.3 diameters) ends on column boundaries in x and through disk
    // centres in y, two equivalent phases of the columns' period: each period of a column,
    // sx × sy, is covered by one disk less one lens.
    let a = 1e-3;
    let (sx, sy) = (2.2 * a, 6.6 * a / 3.5);
    let w = lattice(a, (sx, sy), 24, 28);
    let walls = dem::model::walls::BoxWalls::of(&w.walls).unwrap();
    let f = bulk_area_fraction(&w, walls, 3.3);
    let exact = (std::f64::consts::PI * a * a - lens_area(a, a, sy)) / (sx * sy);
    assert!((f - exact).abs() < 1e-9, "{f} against {exact}");
    // Counting every disk whole would be off by the lenses' share.
    let whole = std::f64::consts::PI * a * a / (sx * sy);
    assert!(
        whole - exact > 0.01,
        "the lenses matter here: {whole} against {exact}"
    );
}

/// Circles (σ3, σ1) on the Mohr–Coulomb tangent of angle `phi_deg` and cohesion `c`, at five
/// pressures, each with four realisations scattered by ±`spread` % of σ3 about it.
fn tangent_points(phi_deg: f64, c: f64, spread: f64) -> Vec<Vec<(f64, f64)>> {
    let phi = phi_deg.to_radians();
    [20.0, 50.0, 100.0, 200.0, 500.0]
        .iter()
        .map(|&s3: &f64| {
            let s1 = (s3 * (1.0 + phi.sin()) + 2.0 * c * phi.cos()) / (1.0 - phi.sin());
            [-1.5, -0.5, 0.5, 1.5]
                .iter()
                .map(|k| {
                    let dq = k * spread * s3 / 100.0;
                    (s3 - dq, s1 + dq)
                })
                .collect()
        })
        .collect()
}

fn group_of(label: &str, points: &[Vec<(f64, f64)>], dilatancy: f64) -> Group {
    let all: Vec<(f64, f64)> = points.iter().flatten().copied().collect();
    Group {
        label: label.into(),
        fit: dem::measure::analysis::mohr_coulomb(&all).unwrap(),
        interval: fit_interval(points),
        pressures: vec![20.0, 50.0, 100.0, 200.0, 500.0],
        dilatancy_slope: points
            .iter()
            .map(|_| {
                Stat::of(&[
                    dilatancy - 0.03,
                    dilatancy - 0.01,
                    dilatancy + 0.01,
                    dilatancy + 0.03,
                ])
            })
            .collect(),
        ..Group::default()
    }
}

#[test]
fn a_change_that_raises_the_friction_angle_by_five_degrees_is_measured_as_five_within_its_interval()
{
    // The reference on the 25° tangent, the changed group on the 30° one (the same cohesion),
    // both scattered: Δφ = 5° lies in the bootstrap's interval and 0 does not; Δc holds 0; the
    // dilatancy, 0.1 higher at every pressure, differs by 0.1.
    let base = tangent_points(25.0, 2.0, 2.0);
    let changed = tangent_points(30.0, 2.0, 2.0);
    let groups = [
        group_of("base", &base, 0.3),
        group_of("stiffer", &changed, 0.4),
    ];
    let d = sensitivity("base", &groups, &[base.clone(), changed.clone()], &[]);
    assert_eq!(d.len(), 1);
    let d = &d[0];
    assert_eq!(d.label, "stiffer");
    assert!(
        (d.friction_angle_deg - 5.0).abs() < 0.05,
        "Δφ = {}",
        d.friction_angle_deg
    );
    let [lo, hi] = d.friction_angle_deg_95.unwrap();
    assert!(lo < 5.0 && 5.0 < hi && lo > 0.0, "[{lo}, {hi}]");
    let [clo, chi] = d.cohesion_95.unwrap();
    assert!(clo < 0.0 && 0.0 < chi, "Δc in [{clo}, {chi}]");
    assert!(
        (d.dilatancy - 0.1).abs() < 1e-12,
        "Δ dilatancy = {}",
        d.dilatancy
    );
    assert_eq!(d.pressures, vec![20.0, 50.0, 100.0, 200.0, 500.0]);
    // t(30 df) · √(5 · 2 · se²) / 5, se = sd/2 of the four slopes.
    let se = Stat::of(&[-0.03, -0.01, 0.01, 0.03]).se;
    let h = d.dilatancy_95.unwrap();
    assert!(
        (h - 2.042 * (10.0f64).sqrt() * se / 5.0).abs() < 1e-12,
        "{h}"
    );
}

#[test]
fn a_group_identical_to_the_reference_differs_from_it_by_nothing() {
    let base = tangent_points(28.0, -4.0, 3.0);
    let groups = [group_of("base", &base, 0.5), group_of("same", &base, 0.5)];
    let d = &sensitivity("base", &groups, &[base.clone(), base.clone()], &[])[0];
    assert_eq!(d.friction_angle_deg, 0.0);
    assert_eq!(d.cohesion, 0.0);
    assert_eq!(d.dilatancy, 0.0);
    // Paired by seed, every resample of the one is the resample of the other: no difference.
    let [lo, hi] = d.friction_angle_deg_95.unwrap();
    assert!(lo.abs() < 1e-12 && hi.abs() < 1e-12, "[{lo}, {hi}]");
    // Without a reference of that name there is nothing to compare with.
    assert!(sensitivity("other", &groups, &[base.clone(), base], &[]).is_empty());
}

#[test]
fn a_change_that_shifts_every_seed_alike_is_resolved_far_below_the_scatter_between_seeds() {
    // Each seed's circles scattered by ±3 % about the 28° tangent; the changed group's circles
    // are the same seeds' on the 29° tangent with the same scatter. Paired by seed, Δφ = 1° is
    // resolved (the interval excludes 0 and is less than half as wide as the group's own).
    let base = tangent_points(28.0, 0.0, 3.0);
    let changed = tangent_points(29.0, 0.0, 3.0);
    let groups = [group_of("base", &base, 0.3), group_of("up", &changed, 0.3)];
    let d = &sensitivity("base", &groups, &[base.clone(), changed.clone()], &[])[0];
    let [lo, hi] = d.friction_angle_deg_95.unwrap();
    assert!(lo > 0.5 && hi < 1.5, "Δφ in [{lo}, {hi}]");
    let [glo, ghi] = groups[0].interval.friction_angle_deg_95.unwrap();
    assert!(
        hi - lo < 0.5 * (ghi - glo),
        "[{lo}, {hi}] against the group's [{glo}, {ghi}]"
    );
}
