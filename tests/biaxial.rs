//! The biaxial test end to end: stresses from contacts equal the wall stresses in equilibrium,
//! the virial identity under gravity, a small test from preparation to summary, restart
//! mid-loading, sweep sharding.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use dem::experiments::biaxial;
use dem::io::scenario::Scenario;
use dem::measure::box_state::measure_box;
use dem::DVec2;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-biaxial-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn contact_stress_equals_wall_stress_in_a_relaxed_packing() {
    let s = Scenario::load(data("small-biaxial.toml")).unwrap();
    let w = biaxial::prepared(&s, &scratch("relaxed"), &dem::engine::diagnostics::NEVER).unwrap();
    let b = measure_box(&w, dem::model::walls::BoxWalls::default());
    // Relaxed to KE < 1e-2 E_el: the dynamic remainder is a fraction of a percent.
    assert!(
        (b.stress.xx - b.wall_xx).abs() < 0.02 * b.wall_xx,
        "σxx contacts {} vs wall {}",
        b.stress.xx,
        b.wall_xx
    );
    assert!(
        (b.stress.zz - b.wall_zz).abs() < 0.02 * b.wall_zz,
        "σzz contacts {} vs wall {}",
        b.stress.zz,
        b.wall_zz
    );
    assert!(
        (b.wall_xx - 100.0).abs() < 1.0 && (b.wall_zz - 100.0).abs() < 1.0,
        "prepared at p = 100 N/m"
    );
    assert!(
        (0.8..0.9).contains(&b.area_fraction),
        "area fraction {}",
        b.area_fraction
    );
}

#[test]
fn the_virial_of_a_packing_at_rest_under_gravity_equals_weight_times_height_of_the_centre_of_mass()
{
    // Settle the prepared packing under gravity with the lid lifted off: V·σzz = W·z_cm
    // (the floor at z = 0 carries the weight; docs/contact-model.md §5.2).
    let s = Scenario::load(data("small-biaxial.toml")).unwrap();
    let mut w =
        biaxial::prepared(&s, &scratch("virial"), &dem::engine::diagnostics::NEVER).unwrap();
    let g = 9.81 * 50.0; // a strong gravity settles it quickly
    w.settings.gravity = DVec2::new(0.0, -g);
    w.walls[3].offset -= 0.02; // lift the lid, and keep it there
    w.set_wall_control(3, dem::model::walls::WallControl::Fixed);
    w.law.normal = match w.law.normal {
        dem::model::contact::NormalModel::Luding(l) => dem::model::contact::NormalModel::Luding(
            dem::model::contact::LudingNormal::new(l.k1, l.k2, 0.0, 0.5, None),
        ),
        other => other,
    };
    for _ in 0..60 {
        w.run(5000).unwrap();
        let e = w.energies();
        if e.kinetic + e.rotational < 1e-6 * e.elastic {
            break;
        }
    }
    let b = measure_box(&w, dem::model::walls::BoxWalls::default());
    let p = &w.particles;
    let weight = p.total_mass() * g;
    let z_cm = (0..p.len()).map(|i| p.mass[i] * p.pos[i].y).sum::<f64>() / p.total_mass();
    let virial_zz = b.stress.zz * b.width * b.height;
    assert!(w.walls[3].force.y == 0.0, "the lid does not touch");
    assert!(
        (virial_zz - weight * z_cm).abs() < 2e-3 * weight * z_cm,
        "V σzz = {virial_zz}, W z_cm = {}",
        weight * z_cm
    );
    // And the floor carries the weight.
    assert!((-w.walls[2].force.y - weight).abs() < 2e-3 * weight);
}

#[test]
fn a_small_biaxial_test_runs_from_preparation_to_summary() {
    let s = Scenario::load(data("small-biaxial.toml")).unwrap();
    let out = scratch("small");
    let end = biaxial::run(
        &s,
        &out.join("run"),
        &out.join("prep"),
        None,
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    let biaxial::End::Done(summary) = end else {
        panic!("the run did not finish: {end:?}")
    };
    assert!(
        summary.peak_deviator.is_finite() && summary.peak_deviator > 0.0,
        "{summary:?}"
    );
    assert!(summary.peak_sigma_zz > summary.peak_sigma_xx);
    // ε_v first falls (compression), then rises (dilatancy).
    let min_strain = summary.strain_at_min_volume;
    assert!(
        min_strain > 0.0 && min_strain < 0.08,
        "ε_v minimum at e = {min_strain}"
    );
    assert!(
        summary.initial_volumetric_slope < 0.0,
        "initial slope {}",
        summary.initial_volumetric_slope
    );
    assert!(
        summary.dilatancy_slope > 0.0,
        "dilatancy slope {}",
        summary.dilatancy_slope
    );
    // Read again from its series.csv (as a sweep's fit does, so that a change in how curves are
    // read reaches earlier runs), the summary is the one the run wrote.
    let rows = dem::experiments::sweep::read_rows(&out.join("run/series.csv")).unwrap();
    assert_eq!(dem::measure::analysis::refreshed(&summary, &rows), *summary);
    // So are its shear bands, from the band columns: every row once a window of compression
    // has passed measures an increment of at least that window (300 disks, 17 diameters: a box
    // the detector looks in).
    let bands = dem::experiments::sweep::read_band_rows(&out.join("run/series.csv"))
        .unwrap()
        .expect("the series has the band columns");
    assert_eq!(bands.len(), rows.len());
    let again = dem::measure::analysis::refreshed(&summary, &rows).with_bands(&rows, &bands);
    assert_eq!(again, *summary);
    let window = dem::measure::bands::WINDOW;
    for (r, b) in rows.iter().zip(&bands) {
        if -r.strain_zz >= 1.3 * window {
            assert!(
                b.window >= window * (1.0 - 1e-9) && b.window < 1.3 * window,
                "{b:?}"
            );
            assert!(b.localisation.is_some_and(|i| i > 0.1 && i < 1.0), "{b:?}");
        } else if -r.strain_zz < 0.99 * window {
            assert_eq!(*b, dem::measure::bands::BandRow::default());
        }
    }
    // The right wall holds the side pressure through the loading (within the dynamic error of a
    // fast, small test).
    let rows =
        dem::io::plots::read_columns(&out.join("run/series.csv"), &["sigma_xx_wall"]).unwrap();
    let mean = rows[0].iter().sum::<f64>() / rows[0].len() as f64;
    assert!(
        (mean - 100.0).abs() < 10.0,
        "mean σxx during loading {mean}, p = 100"
    );
    for f in ["series.csv", "summary.json", "final.csv", "restart.json"] {
        assert!(out.join("run").join(f).exists(), "{f} written");
    }
}

#[test]
fn a_loading_stopped_and_resumed_from_its_restart_file_ends_bit_identically() {
    let s = Scenario::load(data("small-biaxial-fast.toml")).unwrap();
    let out = scratch("resume");
    let prep = out.join("prep");
    let stop = AtomicBool::new(false);
    biaxial::run(&s, &out.join("whole"), &prep, None, &stop, false).unwrap();
    // The same loading, stopped at a third of the way (a shorter duration), then resumed.
    let text = std::fs::read_to_string(data("small-biaxial-fast.toml")).unwrap();
    let short = Scenario::from_text(
        data("small-biaxial-fast.toml"),
        &text.replace(
            "output_interval = 4e-4",
            "output_interval = 4e-4\nduration = 3.2e-3",
        ),
    )
    .unwrap();
    biaxial::run(&short, &out.join("parts"), &prep, None, &stop, false).unwrap();
    biaxial::run(
        &s,
        &out.join("parts"),
        &prep,
        Some(&out.join("parts/restart.json")),
        &stop,
        false,
    )
    .unwrap();
    for f in ["final.csv", "summary.json", "series.csv"] {
        let a = std::fs::read_to_string(out.join("whole").join(f)).unwrap();
        let b = std::fs::read_to_string(out.join("parts").join(f)).unwrap();
        assert!(a == b, "{f} differs after resume");
    }
}

#[test]
fn a_restart_file_is_resumed_only_by_its_own_scenario_and_never_after_a_blow_up() {
    let text = std::fs::read_to_string(data("small-biaxial-fast.toml")).unwrap();
    let with = |from: &str, to: &str| {
        assert!(text.contains(from), "test setup: `{from}`");
        Scenario::from_text(data("small-biaxial-fast.toml"), &text.replacen(from, to, 1)).unwrap()
    };
    let short = with(
        "output_interval = 4e-4",
        "output_interval = 4e-4\nduration = 1.6e-3",
    );
    let out = scratch("resume-guard");
    let (prep, stop) = (out.join("prep"), AtomicBool::new(false));
    let part = out.join("part");
    biaxial::run(&short, &part, &prep, None, &stop, false).unwrap();
    let restart = part.join("restart.json");
    // Another friction: refused, nothing appended.
    let rows = std::fs::read_to_string(part.join("series.csv")).unwrap();
    let other = with("mu = 0.5", "mu = 0.3");
    let e = biaxial::run(&other, &part, &prep, Some(&restart), &stop, false).unwrap_err();
    assert!(
        format!("{e:#}").contains("written by another scenario"),
        "{e:#}"
    );
    assert_eq!(
        std::fs::read_to_string(part.join("series.csv")).unwrap(),
        rows
    );
    // The same scenario, longer: resumed.
    let longer = with(
        "output_interval = 4e-4",
        "output_interval = 4e-4\nduration = 2.4e-3",
    );
    biaxial::run(&longer, &part, &prep, Some(&restart), &stop, false).unwrap();
    // A state saved by a run that blew up: refused.
    let mut state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&restart).unwrap()).unwrap();
    state["experiment"]["blew_up_at"] = serde_json::json!(12345);
    std::fs::write(&restart, state.to_string()).unwrap();
    let e = biaxial::run(&longer, &part, &prep, Some(&restart), &stop, false).unwrap_err();
    assert!(format!("{e:#}").contains("blew up at step 12345"), "{e:#}");
}

#[test]
fn two_shards_merged_equal_the_whole_sweep() {
    let sweep = dem::experiments::sweep::load(&data("small-sweep.toml")).unwrap();
    let stop = AtomicBool::new(false);
    let whole = scratch("sweep-whole");
    let report = dem::experiments::sweep::run(&sweep, &whole, None, None, &stop).unwrap();
    let fits_whole = report.fits.expect("fits after the whole sweep");
    let sharded = scratch("sweep-shards");
    let first = dem::experiments::sweep::run(&sweep, &sharded, None, Some((1, 2)), &stop).unwrap();
    assert!(first.fits.is_none() && first.ran.len() == 2 && first.missing.len() == 2);
    let second = dem::experiments::sweep::run(&sweep, &sharded, None, Some((2, 2)), &stop).unwrap();
    assert_eq!(second.ran.len(), 2);
    let fits_sharded = second.fits.expect("the last shard fits");
    assert_eq!(fits_whole, fits_sharded);
    for name in ["p50-mu0", "p100-mu05"] {
        let a = std::fs::read_to_string(whole.join(name).join("series.csv")).unwrap();
        let b = std::fs::read_to_string(sharded.join(name).join("series.csv")).unwrap();
        assert!(a == b, "run {name} differs between whole and sharded sweep");
    }
    // The fit groups: μ = 0 and μ = 0.5, each over two pressures.
    assert_eq!(fits_whole.groups.len(), 2);
    assert!(fits_whole.groups.iter().all(|g| g.fit.circles.len() == 2));
    for png in ["stress_strain.png", "volume_strain.png", "mohr.png"] {
        let bytes = std::fs::read(whole.join(png)).unwrap();
        assert!(
            bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"),
            "{png} is a real image"
        );
    }
}

#[test]
fn the_paper_pipeline_on_a_tiny_box_gives_every_quantity_with_an_interval() {
    // The same pipeline as `dem paper` (five figure sweeps and five studies, two seeds each,
    // fits with bootstrap intervals, the agreement table, the figures), on 120 disks (480 in
    // the system-size studies) and 10 % of strain.
    let out = scratch("paper-tiny");
    let stop = AtomicBool::new(false);
    let table =
        dem::experiments::paper::run(&data("paper-tiny"), &out, None, false, &stop).unwrap();
    assert_eq!(
        std::fs::read_to_string(out.join("agreement.md")).unwrap(),
        table
    );
    for (row, interval) in [
        ("area fraction after preparation (bulk), p = 20 N/m", "±"),
        ("area fraction after preparation (bulk), p = 500 N/m", "±"),
        ("friction angle, μ = 0.5", "["),
        ("flow-function slope tan φ, μ = 0.5", "["),
        ("macroscopic cohesion, μ = 0.5, kc = 0", "["),
        ("friction angle, μ = 0 ", "["),
        (
            "friction angle, μ = 0.5, circles at each run's raw maximum",
            "[",
        ),
        (
            "friction angle, μ = 0, circles at each run's raw maximum",
            "[",
        ),
        (
            "friction angle, μ = 0.5, circles of the box-averaged stress",
            "[",
        ),
        (
            "friction angle, μ = 0, circles of the box-averaged stress",
            "[",
        ),
        ("steepest dilatancy over 1 % of strain, μ = 0, p = 100", "±"),
        ("initial slope", "±"),
        ("dilatancy slope, μ = 0, p = 100", "±"),
        ("dilatancy slope, μ = 0, p = 500", "±"),
        ("dilatancy slope, μ = 1, p = 200", "±"),
        ("macroscopic cohesion against kc/k2", "["),
        ("peak σzz − σxx against kc", "±"),
        ("peak σzz − σxx against μ", "±"),
        ("kt/k2=1", "["),
        ("pre-load 500, kc/k2 = 0 ", "["),
        ("cohesive prep, kc/k2 = 1 ", "["),
        // The system size at μ = 0.5 and at μ = 0: two tables, each with its row; the
        // frictionless sensitivity.
        ("480 disks", "["),
        ("period /2", "["),
    ] {
        let line = table
            .lines()
            .find(|l| l.starts_with(&format!("| {row}")))
            .unwrap_or_else(|| panic!("the table has no row `{row}`:\n{table}"));
        assert!(
            line.contains(interval),
            "`{row}` without its interval: {line}"
        );
        assert!(!line.contains("NaN") && !line.contains("inf"), "{line}");
        // Beside the mean's interval, where one realisation (the paper's one run) falls.
        if !row.contains("disks")
            && !row.contains("period")
            && !row.contains("kc/k2 = ")
            && !row.starts_with("kt")
        {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            assert!(
                cells.len() == 7 && cells[4].contains('['),
                "`{row}` without one realisation's interval: {line}"
            );
        }
    }
    assert_eq!(
        table
            .lines()
            .filter(|l| l.starts_with("| 480 disks"))
            .count(),
        2,
        "{table}"
    );
    // Every sweep writes its band table, a row per point.
    let bands = std::fs::read_to_string(out.join("sensitivity-size").join("bands.md")).unwrap();
    for point in ["base-p100", "base-p500", "n480-p100", "n480-p500"] {
        assert!(bands.contains(&format!("| {point} |")), "{bands}");
    }
    // Every point has its two realisations, with different packings.
    let fits: dem::measure::ensemble::Fits = serde_json::from_str(
        &std::fs::read_to_string(out.join("fig6-7-pressure-mu05").join("fits.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(fits.points.len(), 2);
    for p in &fits.points {
        assert_eq!(
            p.runs,
            [format!("{}-s01", p.name), format!("{}-s02", p.name)]
        );
        assert!(p.peak_deviator.n == 2 && p.peak_deviator.sd > 0.0, "{p:?}");
        assert!(
            p.area_fraction_bulk.mean > p.area_fraction_prepared.mean,
            "{p:?}"
        );
    }
    let g = &fits.groups[0];
    assert_eq!(g.fit.circles.len(), 4);
    let [lo, hi] = g.interval.friction_angle_deg_95.unwrap();
    assert!(lo <= g.fit.friction_angle_deg && g.fit.friction_angle_deg <= hi);
    for png in ["peaks.png", "peak_definition.png", "mohr.png"] {
        let bytes = std::fs::read(out.join("fig6-7-pressure-mu05").join(png)).unwrap();
        assert!(
            bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"),
            "{png}"
        );
    }
    let bytes = std::fs::read(out.join("fig5-mohr-cohesion").join("cohesion.png")).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"));
    // `dem paper --figures` on the same folder: the five figure sweeps' runs are done, and its
    // table is the full one's up to the studies.
    let figures =
        dem::experiments::paper::run(&data("paper-tiny"), &out, None, true, &stop).unwrap();
    assert!(
        table.starts_with(&figures) && !figures.contains("\n## "),
        "{figures}"
    );
    assert!(table.len() > figures.len() + 200);
    // A friction sweep at one pressure has no tangent to fit: its realisations scatter about one
    // circle per μ.
    let friction: dem::measure::ensemble::Fits = serde_json::from_str(
        &std::fs::read_to_string(out.join("fig8-friction-p200").join("fits.json")).unwrap(),
    )
    .unwrap();
    assert!(friction.groups.is_empty(), "{:?}", friction.groups);
    // The sensitivity: the kt group against the base, on the same packings (kt is not read by
    // the frictionless preparation), with the tornado chart.
    let sens: dem::measure::ensemble::Fits = serde_json::from_str(
        &std::fs::read_to_string(out.join("sensitivity").join("fits.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(sens.reference.as_deref(), Some("base"));
    assert_eq!(sens.sensitivity.len(), 1);
    let d = &sens.sensitivity[0];
    assert_eq!(d.label, "kt/k2=1");
    assert_eq!(d.pressures, [100.0, 500.0]);
    let (b, k) = (&sens.groups[0], &sens.groups[1]);
    assert_eq!(
        d.friction_angle_deg,
        k.fit.friction_angle_deg - b.fit.friction_angle_deg
    );
    let prepared = |name: &str| {
        let s = &sens.runs.iter().find(|(n, _)| n == name).unwrap().1;
        (s.area_fraction_prepared, s.area_fraction_bulk)
    };
    assert_eq!(prepared("base-p500-s02"), prepared("kt1-p500-s02"));
    let bytes = std::fs::read(out.join("sensitivity").join("tornado.png")).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"));
    // Runs two sweeps share are run once: fig4's are fig5's p = 500 runs, and the protocols'
    // own pre-load at 500 N/m is the same run as the pre-load of 500 N/m at 500 N/m.
    for (at, to) in [
        (
            "fig4-cohesion-p500/kc000000-s01",
            "../fig5-mohr-cohesion/kc0-p500-s01",
        ),
        (
            "fig4-cohesion-p500/kc100000-s02",
            "../fig5-mohr-cohesion/kc1-p500-s02",
        ),
        (
            "cohesion-protocols/own-kc0-p500-s01",
            "../fig5-mohr-cohesion/kc0-p500-s01",
        ),
        (
            "cohesion-protocols/pre500-kc0-p500-s02",
            "../fig5-mohr-cohesion/kc0-p500-s02",
        ),
    ] {
        assert_eq!(
            std::fs::read_link(out.join(at)).unwrap(),
            Path::new(to),
            "{at}"
        );
    }
    assert!(
        std::fs::symlink_metadata(out.join("cohesion-protocols/pre500-kc0-p020-s01"))
            .unwrap()
            .is_dir()
    );
}

/// The folder [`prepared_with`] used for `name` (not emptied).
fn scratch_kept(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("dem-biaxial-test-{}-{name}", std::process::id()))
}

/// The tiny μ = 0 base with `extra` added to its [biaxial] section (and kc = kc), prepared into a
/// fresh cache: the relaxed packing and its box state.
fn prepared_with(name: &str, kc: f64, extra: &str) -> (dem::engine::world::World, f64) {
    let base = std::fs::read_to_string(data("paper-tiny/biaxial-mu0.toml")).unwrap();
    let text = base
        .replace("kc = 0.0", &format!("kc = {kc:?}"))
        .replace("period = 0.02\n", &format!("period = 0.02\n{extra}\n"));
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scenario.toml");
    std::fs::write(&path, &text).unwrap();
    let s = Scenario::load(&path).unwrap();
    let w = biaxial::prepared(&s, &dir.join("cache"), &dem::engine::diagnostics::NEVER).unwrap();
    let walls = dem::model::walls::BoxWalls::default();
    let phi = w.particles.total_area() / walls.area(&w.walls);
    (w, phi)
}

#[test]
fn a_packing_preloaded_at_500_and_brought_to_100_n_per_m_is_relaxed_at_100_and_denser() {
    // Luding's law keeps the plastic overlap of the pre-load (δ0 = (1 − k1/k2) δmax): unloaded
    // to 100 N/m, the packing stays denser than one prepared at 100 N/m, and it is relaxed at
    // the run's pressure (both wall stresses and the contact stresses within 1 % of it).
    let (own, phi_own) = prepared_with("own-preload", 0.0, "");
    let (pre, phi_pre) = prepared_with("common-preload", 0.0, "preparation_pressure = 500.0");
    for (w, label) in [(&own, "own"), (&pre, "pre-loaded")] {
        let b = measure_box(w, dem::model::walls::BoxWalls::default());
        for (v, what) in [
            (b.wall_xx, "σxx wall"),
            (b.wall_zz, "σzz wall"),
            (b.stress.xx, "σxx contacts"),
            (b.stress.zz, "σzz contacts"),
        ] {
            assert!((v - 100.0).abs() < 1.0, "{label}: {what} = {v} N/m");
        }
    }
    assert!(
        phi_pre > phi_own + 1e-3,
        "pre-loaded {phi_pre} against {phi_own}"
    );
    // The pre-load's packing is cached as a preparation of its own (the p = 500 run's), which
    // every run pre-loaded at 500 N/m starts from.
    let cached = std::fs::read_dir(scratch_kept("common-preload").join("cache"))
        .unwrap()
        .count();
    assert_eq!(cached, 2);
}

#[test]
fn with_cohesion_in_the_preparation_some_contacts_of_the_relaxed_packing_pull_and_without_none_do()
{
    let pulling = |w: &mut dem::engine::world::World| {
        w.step().unwrap();
        w.outcomes()
            .iter()
            .filter(|o| o.overlap > 0.0 && o.normal < 0.0)
            .count()
    };
    let (mut cohesive, _) = prepared_with("cohesive-prep", 1e5, "preparation_cohesion = true");
    let (mut plain, _) = prepared_with("cohesionless-prep", 1e5, "");
    assert!(
        pulling(&mut cohesive) > 0,
        "no contact pulls after a cohesive preparation"
    );
    assert_eq!(pulling(&mut plain), 0, "a cohesionless preparation pulls");
}

#[test]
fn a_packing_prepared_under_gravity_relaxes_with_its_box_stress_above_p_by_the_weight_it_carries() {
    // Under gravity the box-averaged σzz exceeds the top wall's p by −Σ m_i (z_i − z0) g_z / A
    // (half the weight per width for a uniform column), while the stress walls sit at p. With
    // 20 g the weight per width is about 10 % of p: a preparation that asked σ̄zz = p within
    // 1 % never relaxed (fig5's kc = 0 runs under 9.81 m/s² stopped at 5.4 % off at 20 N/m).
    let g = 20.0 * 9.81;
    let base = std::fs::read_to_string(data("paper-tiny/biaxial-mu0.toml")).unwrap();
    let text = base.replace(
        "max_overlap = 0.4\n",
        &format!("max_overlap = 0.4\ngravity = [0.0, {:?}]\n", -g),
    );
    assert_ne!(text, base);
    let dir = scratch("gravity-prep");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scenario.toml");
    std::fs::write(&path, &text).unwrap();
    let s = Scenario::load(&path).unwrap();
    let p = s.spec.biaxial.as_ref().unwrap().pressure;
    let w = biaxial::prepared(&s, &dir.join("cache"), &dem::engine::diagnostics::NEVER).unwrap();
    let b = measure_box(&w, dem::model::walls::BoxWalls::default());
    let parts = &w.particles;
    let z0 = w.walls[2].point().y;
    let moment: f64 = (0..parts.len())
        .map(|i| parts.mass[i] * (parts.pos[i].y - z0))
        .sum();
    let overburden = moment * g / (b.width * b.height);
    assert!(
        overburden > 0.04 * p,
        "the weight matters here: {overburden} N/m on p = {p} N/m"
    );
    assert!((b.wall_zz - p).abs() < 0.01 * p && (b.wall_xx - p).abs() < 0.01 * p);
    assert!(
        (b.stress.zz - p - overburden).abs() < 0.01 * p,
        "σ̄zz = {}, p + overburden = {}",
        b.stress.zz,
        p + overburden
    );
    assert!((b.stress.xx - p).abs() < 0.01 * p, "σ̄xx = {}", b.stress.xx);
}
