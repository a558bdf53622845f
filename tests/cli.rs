//! The `dem` program as a user runs it: `check` and `run` on good and bad scenarios.

use std::path::PathBuf;
use std::process::{Command, Output};

use crate::support::dem;

const GOOD: &str = r#"
title = "two disks"

[simulation]
dt = "auto"
duration = 2e-3
output_interval = 1e-4

[contact]
law = "luding"
k1 = 5e4
k2 = 1e5
kc = 1e4
gamma_n = 0.05
mu = 0.5
kt = 2e4

[particles]
density = 3.0

[[particles.list]]
x = -1.1e-3
y = 0.0
vx = 0.1
radius = 1e-3

[[particles.list]]
x = 1.1e-3
y = 0.0
vx = -0.1
radius = 1e-3

[[walls]]
name = "floor"
point = [0.0, -1.5e-3]
normal = [0.0, 1.0]
"#;

/// `dem run SCENARIO --out OUT`.
fn dem_run(scenario: &std::path::Path, out: &std::path::Path) -> Command {
    let mut cmd = dem();
    cmd.arg("run").arg(scenario).arg("--out").arg(out);
    cmd
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(name: &str, text: &str) -> PathBuf {
    let path = scratch(name).join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `dem check` on the good scenario with `from` replaced by `to`, expects exit code 2 and
/// an error naming the file, each of `needles`, and a fix.
fn refused(name: &str, from: &str, to: &str, needles: &[&str]) {
    assert!(
        GOOD.contains(from),
        "test setup: `{from}` not in the scenario"
    );
    refused_text(name, &GOOD.replacen(from, to, 1), needles);
}

/// [`refused`] for a whole scenario text.
fn refused_text(name: &str, text: &str, needles: &[&str]) {
    let path = write(name, text);
    for sub in ["check", "run"] {
        let out = match sub {
            "run" => dem_run(&path, &path.with_extension("out")).output(),
            _ => dem().arg("check").arg(&path).output(),
        }
        .unwrap();
        let err = stderr(&out);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{name}/{sub}: exit code, stderr:\n{err}"
        );
        assert!(
            err.contains(&path.display().to_string()),
            "{name}: names the file:\n{err}"
        );
        assert!(err.contains("fix:"), "{name}: says how to fix it:\n{err}");
        for n in needles {
            assert!(err.contains(n), "{name}: mentions `{n}`:\n{err}");
        }
        assert!(!err.contains("panicked"), "{name}: no panic:\n{err}");
    }
}

#[test]
fn check_prints_what_a_user_needs_before_a_long_run() {
    let path = write("good", GOOD);
    let out = dem().arg("check").arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "particles     2",
        "total mass",
        "area fraction",
        "smallest",
        "largest",
        "t_c =",
        "e_n =",
        "dt = ",
        "stability bound",
        "margin",
    ] {
        assert!(
            text.contains(needle),
            "check output lacks `{needle}`:\n{text}"
        );
    }
}

#[test]
fn run_writes_the_series_and_final_csv() {
    let path = write("run", GOOD);
    let out_dir = path.with_extension("out");
    let out = dem_run(&path, &out_dir)
        .arg("--threads")
        .arg("1")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let series = std::fs::read_to_string(out_dir.join("series.csv")).unwrap();
    let header: Vec<&str> = series.lines().next().unwrap().split(',').collect();
    for col in [
        "step",
        "time",
        "kinetic_energy",
        "rotational_energy",
        "contacts",
        "wall_floor_x",
        "wall_floor_y",
        "wall_floor_fx",
        "wall_floor_fy",
    ] {
        assert!(
            header.contains(&col),
            "series.csv lacks column {col}: {header:?}"
        );
    }
    // One row per output interval, from t = 0 to the end.
    assert_eq!(series.lines().count(), 1 + 21, "{series}");
    let rows: Vec<Vec<f64>> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let dt = rows[1][1] / rows[1][0];
    assert!(
        (rows.last().unwrap()[1] - 2e-3).abs() <= 0.5 * dt,
        "last row at the end time"
    );
    let final_csv = std::fs::read_to_string(out_dir.join("final.csv")).unwrap();
    assert_eq!(
        final_csv.lines().next().unwrap(),
        "id,x,y,vx,vy,omega,radius"
    );
    assert_eq!(final_csv.lines().count(), 3);
    // The disks collided and came apart (cohesion too weak to hold them at 0.2 m/s).
    let vx0: f64 = final_csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(vx0 < 0.0, "the left disk bounced back: vx = {vx0}");
}

#[test]
fn an_unknown_key_is_refused_with_its_line() {
    refused(
        "unknown",
        "kt = 2e4",
        "kt = 2e4\nmu_static = 0.3",
        &["unknown field `mu_static`", ":17", "contact.mu_static"],
    );
}

#[test]
fn a_missing_field_is_refused() {
    refused(
        "missing",
        "duration = 2e-3\n",
        "",
        &["missing field `duration`", "simulation"],
    );
}

#[test]
fn a_negative_stiffness_is_refused() {
    refused(
        "negative",
        "k2 = 1e5",
        "k2 = -1e5",
        &["contact.k2", "positive"],
    );
}

#[test]
fn a_zero_mass_is_refused() {
    refused(
        "zeromass",
        "density = 3.0",
        "density = 0.0",
        &["particles.density", "positive"],
    );
}

#[test]
fn k1_above_k2_is_refused() {
    refused("k1k2", "k1 = 5e4", "k1 = 2e5", &["contact.k1", "k1 ≤ k2"]);
}

#[test]
fn dynamic_friction_above_static_is_refused() {
    refused(
        "mud",
        "mu = 0.5",
        "mu_s = 0.3\nmu_d = 0.5",
        &["contact.mu_d", "mu_d ≤ mu_s"],
    );
}

#[test]
fn a_time_step_beyond_the_stability_bound_is_refused() {
    refused(
        "dt",
        "dt = \"auto\"",
        "dt = 2e-5",
        &["simulation.dt", "stability bound", "auto"],
    );
}

#[test]
fn a_stiff_tangential_spring_beyond_what_auto_allows_is_named() {
    // dt = "auto" follows the normal spring; kt = 1e12 N/m bounds dt far below it. The error
    // had named k = 1e5 N/m and advised dt = "auto", which was set.
    refused(
        "kt-stiff",
        "kt = 2e4",
        "kt = 1e12",
        &[
            "contact.kt",
            "tangential spring kt = 1.0000e12",
            "explicitly",
        ],
    );
}

#[test]
fn a_duration_or_output_interval_shorter_than_a_step_is_refused() {
    // Both had run silently as one step.
    refused(
        "short-run",
        "duration = 2e-3",
        "duration = 1e-9",
        &["simulation.duration", "shorter than one time step"],
    );
    refused(
        "short-rows",
        "output_interval = 1e-4",
        "output_interval = 1e-9",
        &["simulation.output_interval", "shorter than one time step"],
    );
}

#[test]
fn overlapping_particles_at_the_start_are_refused() {
    refused(
        "overlap",
        "x = 1.1e-3",
        "x = 0.5e-3",
        &["particles 0 and 1 overlap", "max_overlap"],
    );
}

#[test]
fn a_particle_behind_a_wall_is_refused() {
    refused(
        "behind",
        "point = [0.0, -1.5e-3]",
        "point = [0.0, 0.5e-3]",
        &["walls[0].point", "floor"],
    );
}

#[test]
fn an_unknown_law_is_refused() {
    refused(
        "law",
        "law = \"luding\"",
        "law = \"hertz\"",
        &["unknown variant `hertz`", "linear", "luding"],
    );
}

#[test]
fn the_packing_written_for_lammps_is_the_packing_the_bench_steps() {
    // `dem bench --packing-out` writes what `benches/lammps/compare.py` gives LAMMPS: the box and
    // every disk of the world `dem bench` times (tiled above 4000 disks), every value exact.
    let n = 12_000;
    let path = scratch("packing").join("packing.csv");
    dem::experiments::bench::write_packing(n, &path, &dem::engine::diagnostics::NEVER).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let parse = |l: &str| -> Vec<f64> { l.split(',').map(|v| v.parse().unwrap()).collect() };
    let size = parse(lines.next().unwrap());
    let mut written: Vec<[u64; 4]> = lines
        .map(|l| {
            let v = parse(l);
            [v[0], v[1], v[2], v[3]].map(f64::to_bits)
        })
        .collect();
    let w =
        dem::experiments::bench::bench_world(n, dem::experiments::bench::BenchLaw::LudingFriction)
            .expect("the benchmark world builds");
    let p = &w.particles;
    let mut stepped: Vec<[u64; 4]> = (0..p.len())
        .map(|i| [p.pos[i].x, p.pos[i].y, p.radius[i], p.mass[i]].map(f64::to_bits))
        .collect();
    written.sort_unstable();
    stepped.sort_unstable();
    assert_eq!(written.len(), p.len(), "one line per disk");
    assert!(written == stepped, "the same disks, bit for bit");
    // The box: the walls of the bench world at x = 0, width and y = 0, height.
    let right = w
        .walls
        .iter()
        .map(|wall| wall.point().x)
        .fold(0.0, f64::max);
    let top = w
        .walls
        .iter()
        .map(|wall| wall.point().y)
        .fold(0.0, f64::max);
    assert_eq!([size[0], size[1]], [right, top], "the box is the walls'");
}

#[test]
fn a_packing_out_with_several_sizes_is_refused() {
    let out = dem()
        .args(["bench", "--n", "1950,50000", "--packing-out"])
        .arg(scratch("packing-two").join("p.csv"))
        .output()
        .unwrap();
    assert!(!out.status.success(), "refused");
    let err = stderr(&out);
    assert!(
        err.contains("give one --n") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn a_bench_of_no_disks_is_refused_and_a_few_disks_are_timed() {
    // `--n 0` is refused by name (once a run of two million steps, then a panic); sizes whose first placement runs out of room (8 and 33 disks
    // at area fraction 0.38, once a panic) start looser and are timed like any other.
    let out = dem()
        .args(["bench", "--n", "0", "--threads", "1", "--steps", "100"])
        .output()
        .unwrap();
    assert!(!out.status.success(), "refused");
    let err = stderr(&out);
    assert!(
        err.contains("'0' for '--n") && err.contains("give 1 or more") && !err.contains("panicked"),
        "{err}"
    );
    for n in [8, 33] {
        let (p, size) =
            dem::experiments::bench::jammed_packing(n, 1, &dem::engine::diagnostics::NEVER)
                .expect("a few disks pack");
        assert_eq!(p.len(), n);
        // Pressed against the walls at 100 N/m a disk overlaps them by about 4 µm (0.2 N on
        // k1 = 5e4 N/m), under 1 % of the smallest radius: 5 % of its radius is room enough.
        for i in 0..n {
            let (x, a) = (p.pos[i], 0.95 * p.radius[i]);
            assert!(
                x.x >= a && x.y >= a && x.x <= size.x - a && x.y <= size.y - a,
                "disk {i} of {n} inside the box"
            );
        }
    }
    let out = dem()
        .args([
            "bench",
            "--n",
            "8,33",
            "--threads",
            "1",
            "--steps",
            "100",
            "--repeat",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        table.lines().count(),
        3,
        "a header and a line per size: {table}"
    );
}

#[test]
fn a_list_longer_than_its_field_is_refused() {
    // Serde's arrays take the first values of a longer list: [0, −1.5e-3, 7] had run as a
    // floor at y = −1.5e-3, the 7 dropped without a word.
    refused(
        "point3",
        "point = [0.0, -1.5e-3]",
        "point = [0.0, -1.5e-3, 7.0]",
        &["walls[0].point", "exactly 2"],
    );
    refused(
        "gravity3",
        "output_interval = 1e-4",
        "output_interval = 1e-4\ngravity = [0.0, -9.81, 1.0]",
        &["simulation.gravity", "exactly 2"],
    );
}

#[test]
fn a_key_given_with_a_fixed_wall_is_refused() {
    refused(
        "fixed-key",
        "normal = [0.0, 1.0]",
        "normal = [0.0, 1.0]\nmotion = { type = \"fixed\", veloctiy = 1.0 }",
        &["walls[0].motion.veloctiy"],
    );
    // A key missing from an inline table is named inside it (it had been `walls[0].damping`).
    refused(
        "motion-missing",
        "normal = [0.0, 1.0]",
        "normal = [0.0, 1.0]\nmotion = { type = \"stress\", pressure = 1.0, mass = 1e-3, length = 0.01 }",
        &["walls[0].motion.damping", "add `damping"],
    );
}

/// The good scenario's two listed disks replaced by `[particles.generate]` with `generate`.
fn generated(generate: &str) -> String {
    let (head, tail) = GOOD.split_once("[[particles.list]]").unwrap();
    let walls = &tail[tail.find("[[walls]]").unwrap()..];
    let walls = walls.replace("point = [0.0, -1.5e-3]", "point = [0.0, -1.0]");
    format!("{head}[particles.generate]\n{generate}\n\n{walls}")
}

#[test]
fn a_count_beyond_what_a_world_can_hold_is_refused() {
    // Once a panic (capacity overflow) and an abort (a 160 GB allocation).
    let g = |count: &str| {
        format!(
            "count = {count}\nradius = [0.5e-3, 1.5e-3]\nseed = 1\nregion = [0.0, 0.0, 0.1, 0.1]"
        )
    };
    let cases = [
        (
            "count-max",
            "18446744073709551615",
            "particles a world can index",
        ),
        ("count-1e10", "10000000000", "particles a world can index"),
        ("count-4e9", "4000000000", "GiB"),
    ];
    for (name, count, needle) in cases {
        refused_text(
            name,
            &generated(&g(count)),
            &["particles.generate.count", needle],
        );
    }
}

#[test]
fn a_few_disks_in_a_vast_region_are_placed_without_a_vast_grid() {
    // 100 millimetre disks in a square kilometre: the placement's grid had asked for 10¹⁴
    // cells (an abort); a dilute gas is a valid scene.
    let text = generated(
        "count = 100\nradius = [0.5e-3, 1.5e-3]\nseed = 1\nregion = [0.0, 0.0, 1e3, 1e3]",
    );
    let path = write("vast", &text);
    let out = dem().arg("check").arg(&path).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
}

#[test]
fn an_energy_that_overflows_stops_the_run_with_a_diagnosis() {
    // Gravity of 1e300 m/s²: positions stay finite (−1e292 m) while v² overflows; the run had
    // ended with exit code 0 and inf/NaN energies in series.csv.
    let text = GOOD.replacen(
        "output_interval = 1e-4",
        "output_interval = 1e-4\ngravity = [0.0, -1e300]",
        1,
    );
    let text = text.split("[[walls]]").next().unwrap().to_owned();
    let path = write("overflow", &text);
    let out = dem_run(&path, &path.with_extension("out"))
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("energy is not finite") && err.contains("fix:"),
        "{err}"
    );
}

#[test]
fn recording_flags_without_a_recording_are_refused() {
    let path = write("orphan", GOOD);
    for flags in [
        &["--record-every", "5"][..],
        &["--record-dt", "1e-5"],
        &["--colour", "spin"],
    ] {
        let out = dem_run(&path, &path.with_extension("out"))
            .args(flags)
            .output()
            .unwrap();
        let err = stderr(&out);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{flags:?}: refused as bad input"
        );
        assert!(
            err.contains(flags[0]) && err.contains("--save"),
            "{flags:?}: {err}"
        );
    }
}

#[test]
fn a_sweep_without_runs_is_refused_as_bad_input() {
    let dir = scratch("empty-sweep");
    let base =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small-biaxial-fast.toml");
    std::fs::copy(&base, dir.join("base.toml")).unwrap();
    let sweep = dir.join("sweep.toml");
    std::fs::write(&sweep, "title = \"none\"\nbase = \"base.toml\"\nrun = []\n").unwrap();
    let out = dem().arg("check").arg(&sweep).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no [[run]] tables") && err.contains("fix:"),
        "{err}"
    );
    // A TOML error names its line.
    std::fs::write(
        &sweep,
        "title = \"x\"\nbase = \"base.toml\"\n\n[[run]]\nname = \"a\"\nk2 = 1.0\n",
    )
    .unwrap();
    let out = dem().arg("check").arg(&sweep).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("sweep.toml:6") && err.contains("k2"), "{err}");
}

#[test]
fn a_sweep_or_study_that_cannot_write_its_folder_stops_at_once_naming_it() {
    // A folder inside a file cannot be made. The sweep had run its preparations first (38 s)
    // and then said only "No such file or directory".
    let file = scratch("not-a-folder").join("file");
    std::fs::write(&file, "").unwrap();
    let out = file.join("out");
    let sweep =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small-sweep.toml");
    let runs: [&[&std::ffi::OsStr]; 2] = [
        &[
            "sweep".as_ref(),
            sweep.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
        &[
            "study".as_ref(),
            "accuracy".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ],
    ];
    for args in runs {
        let o = dem().args(args).output().unwrap();
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            err.contains(&out.display().to_string()) && err.contains("fix:"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn far_more_threads_than_cores_are_refused() {
    let path = write("threads", GOOD);
    let o = dem_run(&path, &path.with_extension("out"))
        .args(["--threads", "100000"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(
        o.status.code() == Some(2) && err.contains("--threads 100000") && err.contains("fix:"),
        "{err}"
    );
}

/// The small biaxial test of tests/data with `from` replaced by `to`, checked: exit code 2 and
/// an error naming the file, `field` and a fix.
fn biaxial_refused(name: &str, from: &str, to: &str, field: &str) {
    let base =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/small-biaxial-fast.toml");
    let text = std::fs::read_to_string(base).unwrap();
    assert!(text.contains(from), "test setup: `{from}`");
    let path = write(name, &text.replacen(from, to, 1));
    let out = dem().arg("check").arg(&path).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert!(err.contains(field) && err.contains("fix:"), "{name}: {err}");
}

#[test]
fn an_unstable_or_impossible_biaxial_wall_setting_is_refused_at_check() {
    // All three had passed `check`: the first two stopped the run with exit code 1 (an infinite
    // or negative damping), the third blew up in the loading (damping·dt/mass = 1e4).
    let p = "pressure = 100.0";
    biaxial_refused(
        "prep-speed-0",
        p,
        "pressure = 100.0\npreparation_speed = 0.0",
        "biaxial.preparation_speed",
    );
    biaxial_refused(
        "prep-speed-neg",
        p,
        "pressure = 100.0\npreparation_speed = -0.1",
        "biaxial.preparation_speed",
    );
    biaxial_refused(
        "wall-damping",
        p,
        "pressure = 100.0\nwall_damping = 1e6",
        "biaxial.wall_damping",
    );
    biaxial_refused(
        "wall-mass",
        p,
        "pressure = 100.0\nwall_mass = 1e-12",
        "biaxial.",
    );
}

#[test]
fn a_recording_queue_of_no_frames_is_refused() {
    refused(
        "queue",
        "[particles]\ndensity = 3.0",
        "[recording]\nqueue = 0\n\n[particles]\ndensity = 3.0",
        &["recording.queue", "frames held for the logger"],
    );
}

#[test]
fn a_run_that_blows_up_stops_with_a_diagnosis() {
    // 30 m/s into a soft spring: the overlap passes the limit within a few steps of contact.
    let text = GOOD
        .replace("vx = 0.1", "vx = 30.0")
        .replace("vx = -0.1", "vx = -30.0")
        .replace("k1 = 5e4", "k1 = 5e3")
        .replace("k2 = 1e5", "k2 = 1e4");
    let path = write("blowup", &text);
    let out_dir = path.with_extension("out");
    let out = dem_run(&path, &out_dir).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(3), "{err}");
    for needle in [
        "stopped at step",
        "particles 0 and 1 overlap",
        "of the smaller radius",
        "approach at",
        "the impact is too fast",
        "fix:",
    ] {
        assert!(err.contains(needle), "diagnosis lacks `{needle}`:\n{err}");
    }
    // Nothing is lost: the series up to the stop and the final state are on disk.
    assert!(
        std::fs::read_to_string(out_dir.join("series.csv"))
            .unwrap()
            .lines()
            .count()
            >= 2
    );
    assert_eq!(
        std::fs::read_to_string(out_dir.join("final.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );
}

#[test]
fn every_shipped_scenario_passes_check() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let out = dem().arg("check").arg(&path).output().unwrap();
            assert!(out.status.success(), "{}: {}", path.display(), stderr(&out));
            checked += 1;
        }
    }
    assert!(checked >= 2, "scenarios/ holds the example scenarios");
}

#[test]
fn ctrl_c_stops_a_run_with_complete_outputs() {
    let text = GOOD.replace("duration = 2e-3", "duration = 100.0");
    let path = write("ctrlc", &text);
    let out_dir = path.with_extension("out");
    let child = dem_run(&path, &out_dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the run is under way (a few series rows on disk), then interrupt it.
    let series = out_dir.join("series.csv");
    for _ in 0..200 {
        if std::fs::read_to_string(&series)
            .map(|s| s.lines().count())
            .unwrap_or(0)
            > 3
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    crate::support::interrupt(&child);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", stderr(&out));
    assert!(stderr(&out).contains("interrupted at step"));
    let rows = std::fs::read_to_string(&series).unwrap();
    assert!(
        rows.lines().count() > 3 && rows.ends_with('\n'),
        "series.csv complete up to the stop"
    );
    assert_eq!(
        std::fs::read_to_string(out_dir.join("final.csv"))
            .unwrap()
            .lines()
            .count(),
        3
    );
}

/// The `dem …` lines of the shell blocks of README.md and docs/*.md (comments cut,
/// `[optional parts]` kept).
fn readme_commands() -> Vec<Vec<String>> {
    let mut files = vec![std::path::PathBuf::from("README.md")];
    let mut docs: Vec<_> = std::fs::read_dir("docs")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    let text: String = files
        .iter()
        .map(|f| std::fs::read_to_string(f).unwrap() + "\n")
        .collect();
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in text.lines() {
        if line.starts_with("```") {
            in_sh = line.trim() == "```sh";
            continue;
        }
        let cmd = line.split(" #").next().unwrap().trim();
        if in_sh && cmd.starts_with("dem ") {
            out.push(
                cmd.replace(['[', ']'], "")
                    .split_whitespace()
                    .map(str::to_owned)
                    .collect(),
            );
        }
    }
    out
}

#[test]
fn every_dem_command_in_the_readme_and_the_docs_parses_and_names_files_that_exist() {
    use clap::Parser;
    let cmds = readme_commands();
    assert!(
        cmds.len() >= 25,
        "the README shows the commands ({})",
        cmds.len()
    );
    for words in &cmds {
        if let Err(e) = dem::app::Cli::try_parse_from(words) {
            panic!("README: `{}` does not parse:\n{e}", words.join(" "));
        }
        for w in words.iter().filter(|w| w.starts_with("scenarios/")) {
            assert!(
                std::path::Path::new(w).exists(),
                "README: `{}` names {w}, which is missing",
                words.join(" ")
            );
        }
    }
    // The checks run as shown.
    for words in cmds.iter().filter(|w| w[1] == "check") {
        let out = dem().args(&words[1..]).output().unwrap();
        assert!(
            out.status.success(),
            "README: `{}` fails:\n{}",
            words.join(" "),
            stderr(&out)
        );
    }
}

#[test]
fn every_link_in_the_readme_and_the_docs_names_a_file_inside_the_repository() {
    let mut files = vec![std::path::PathBuf::from("README.md")];
    files.extend(
        std::fs::read_dir("docs")
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "md")),
    );
    let root = std::fs::canonicalize(".").unwrap();
    let mut links = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        assert!(
            !text.contains("../shared"),
            "{} cites ../shared, which a clone does not have",
            f.display()
        );
        // Markdown links and images: ](target) with a relative target.
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap();
            let target = target.split('#').next().unwrap();
            if target.is_empty() || target.contains("://") {
                continue;
            }
            let path = f.parent().unwrap().join(target);
            let found = std::fs::canonicalize(&path)
                .unwrap_or_else(|_| panic!("{}: the link {target} names no file", f.display()));
            assert!(
                found.starts_with(&root),
                "{}: the link {target} leaves the repository",
                f.display()
            );
            links += 1;
        }
    }
    assert!(links >= 20, "the documents link each other ({links} links)");
}

#[test]
fn a_runs_set_changes_that_scenario_field_and_a_wrong_one_is_refused_naming_it() {
    // The tiny sensitivity sweep: kt = k2 by a dotted key and by a [run.set] table.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/paper-tiny/sensitivity.toml");
    let sweep = dem::experiments::sweep::load(&path).unwrap();
    let kt = |k: usize| sweep.scenarios[k].law.friction.unwrap().kt;
    let names: Vec<&str> = sweep.spec.runs.iter().map(|r| r.name.as_str()).collect();
    for (k, name) in names.iter().enumerate() {
        let want = if name.starts_with("kt1") { 1e5 } else { 2e4 };
        assert_eq!(kt(k), want, "{name}");
        assert_eq!(
            sweep.groups[k],
            if name.starts_with("kt1") {
                "kt/k2=1"
            } else {
                "base"
            }
        );
    }
    // The change is kt alone: the same preparation as the base's run of that pressure and seed.
    let key = |k: usize| dem::experiments::biaxial::preparation_key(&sweep.scenarios[k]);
    let base = names.iter().position(|n| *n == "base-p500-s02").unwrap();
    let changed = names.iter().position(|n| *n == "kt1-p500-s02").unwrap();
    assert_eq!(key(base), key(changed));
    // A field the scenario has not, a run key set through `set`, a negative value, an unknown
    // reference: exit 2, naming the run's `set` (or `reference`) and the field.
    let dir = scratch("bad-set");
    std::fs::copy(
        path.with_file_name("biaxial-mu05.toml"),
        dir.join("biaxial-mu05.toml"),
    )
    .unwrap();
    for (set, names) in [
        (
            "set = { \"contact.kt_typo\" = 1e5 }",
            vec!["run[0].set", "kt_typo"],
        ),
        ("set = { \"contact.mu\" = 0.3 }", vec!["run[0].set", "`mu`"]),
        (
            "set = { \"contact.k2\" = -3.0 }",
            vec!["run[0].set", "contact.k2", "> 0"],
        ),
        (
            "group = \"a\"\n[run.set]\nbiaxial.wall_mass = 0.0",
            vec!["run[0].set", "biaxial.wall_mass"],
        ),
        (
            "group = \"x\"",
            vec!["reference", "\"none\" is no run's group"],
        ),
    ] {
        let sweep = dir.join("sweep.toml");
        std::fs::write(
            &sweep,
            format!("base = \"biaxial-mu05.toml\"\nreference = \"none\"\n[[run]]\nname = \"a\"\n{set}\n"),
        )
        .unwrap();
        let out = dem().arg("check").arg(&sweep).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{set}: {err}");
        for n in names {
            assert!(
                err.contains(n) && err.contains("fix:"),
                "{set}: `{n}` in {err}"
            );
        }
    }
}
