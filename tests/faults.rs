//! Faults a user meets: a run stopped by Ctrl-C or SIGTERM in any of its loops, output folders
//! shared or left over, input that is degenerate, damaged or huge.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::support::{dem, interrupt, state_bits};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-faults-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

/// Waits for `child` at most `limit`; its exit code, or None (killed) if it did not end.
fn wait_at_most(child: &mut Child, limit: Duration) -> Option<i32> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// Starts `cmd`, lets it work for `after`, sends SIGINT, and returns its exit code if it ended
/// within `limit` of the signal (a stop is seen at the next step boundary: well under a second
/// here; the limit only tells a stop from a run that ignores it, which took 27 s to minutes).
fn interrupted(cmd: &mut Command, after: Duration, limit: Duration) -> Option<i32> {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(after);
    assert!(
        child.try_wait().unwrap().is_none(),
        "still running when interrupted"
    );
    interrupt(&child);
    wait_at_most(&mut child, limit)
}

#[test]
fn a_stop_ends_a_run_at_the_next_step_in_the_state_of_that_many_single_steps() {
    // 12 000 disks: six blocks, so the steps inside the run sweep (kicks fused across steps).
    let mut stopped = dem::experiments::bench::bench_world(
        12_000,
        dem::experiments::bench::BenchLaw::LudingFriction,
    )
    .unwrap();
    let mut single = stopped.clone();
    let stop = AtomicBool::new(false);
    let ran = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(300));
            stop.store(true, Ordering::Relaxed);
        });
        stopped.run_until(1_000_000, &stop).unwrap()
    });
    assert!(ran > 0 && ran < 1_000_000, "stopped after {ran} steps");
    for _ in 0..ran {
        single.step().unwrap();
    }
    assert!(
        state_bits(&stopped) == state_bits(&single),
        "the stopped state is that of {ran} single steps"
    );
}

#[test]
fn ctrl_c_during_a_biaxial_preparation_exits_130_at_once() {
    // The paper's 1950-disk preparation takes about a minute: interrupted two seconds in.
    let dir = scratch("prep");
    let code = interrupted(
        dem()
            .arg("run")
            .arg(data("scenarios/biaxial.toml"))
            .arg("--out")
            .arg(dir.join("run"))
            .arg("--prep-cache")
            .arg(dir.join("prep")),
        Duration::from_secs(2),
        Duration::from_secs(5),
    );
    assert_eq!(code, Some(130), "exit 130 soon after the signal");
    assert!(
        !dir.join("prep").exists()
            || std::fs::read_dir(dir.join("prep"))
                .unwrap()
                .next()
                .is_none(),
        "no preparation cached"
    );
}

#[test]
fn ctrl_c_on_a_run_with_one_output_row_exits_130_at_once() {
    // One row for the whole run (output_interval = duration): the stop had waited for it.
    let dir = scratch("one-row");
    let text = std::fs::read_to_string(data("scenarios/collision.toml")).unwrap();
    let text = with_value(&text, "duration", "50.0");
    let text = with_value(&text, "output_interval", "50.0");
    let path = dir.join("long.toml");
    std::fs::write(&path, text).unwrap();
    let code = interrupted(
        dem()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out")),
        Duration::from_secs(1),
        Duration::from_secs(5),
    );
    assert_eq!(code, Some(130));
}

#[test]
fn ctrl_c_stops_a_sweep_a_study_and_a_bench_with_exit_130() {
    let dir = scratch("sweep");
    let sweep = dir.join("sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = \"{}\"\n[[run]]\nname = \"a\"\npressure = 50.0\n[[run]]\nname = \"b\"\npressure = 100.0\n",
            data("scenarios/paper/biaxial-mu05.toml").display()
        ),
    )
    .unwrap();
    let mut sweep_cmd = dem();
    sweep_cmd
        .arg("sweep")
        .arg(&sweep)
        .arg("--out")
        .arg(dir.join("out"));
    let mut study = dem();
    study
        .arg("study")
        .arg("accuracy")
        .arg("--out")
        .arg(dir.join("study"));
    let mut bench = dem();
    bench.args([
        "bench",
        "--n",
        "50000",
        "--threads",
        "1",
        "--steps",
        "1000000",
    ]);
    for (what, cmd) in [
        ("sweep", &mut sweep_cmd),
        ("study", &mut study),
        ("bench", &mut bench),
    ] {
        let code = interrupted(cmd, Duration::from_secs(2), Duration::from_secs(5));
        assert_eq!(code, Some(130), "{what}: exit 130 soon after the signal");
    }
}

/// `key = …` set to `value` in a scenario's text (the key's first line).
fn with_value(text: &str, key: &str, value: &str) -> String {
    let mut done = false;
    text.lines()
        .map(|l| match l.split('=').next().map(str::trim) {
            Some(k) if k == key && !done => {
                done = true;
                format!("{key} = {value}")
            }
            _ => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A short collision scenario (two disks, a few hundred steps) at `dir/name.toml`.
fn short_run(dir: &Path, name: &str, duration: &str) -> PathBuf {
    let text = std::fs::read_to_string(data("scenarios/collision.toml")).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, with_value(&text, "duration", duration)).unwrap();
    path
}

fn run_in(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    dem()
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_second_run_into_a_folder_in_use_is_refused_and_a_killed_run_leaves_no_lock() {
    let dir = scratch("in-use");
    let long = short_run(&dir, "long", "50.0");
    let out = dir.join("out");
    let mut first = dem()
        .arg("run")
        .arg(&long)
        .arg("--out")
        .arg(&out)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the first run to hold the folder (its series is there).
    for _ in 0..500 {
        if out.join("series.csv").exists() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let second = run_in(&long, &out, &["--overwrite"]);
    assert_eq!(second.status.code(), Some(2), "{}", stderr_of(&second));
    assert!(
        stderr_of(&second).contains("in use by another dem run"),
        "{}",
        stderr_of(&second)
    );
    // Killed outright: the lock goes with the process.
    first.kill().unwrap();
    first.wait().unwrap();
    let third = run_in(&short_run(&dir, "short", "2e-5"), &out, &["--overwrite"]);
    assert_eq!(third.status.code(), Some(0), "{}", stderr_of(&third));
}

#[test]
fn a_new_run_into_a_folder_with_an_earlier_runs_files_is_refused_unless_overwritten() {
    let dir = scratch("earlier");
    let scenario = short_run(&dir, "short", "2e-5");
    let out = dir.join("out");
    assert_eq!(run_in(&scenario, &out, &[]).status.code(), Some(0));
    let again = run_in(&scenario, &out, &[]);
    assert_eq!(again.status.code(), Some(2));
    let err = stderr_of(&again);
    assert!(
        err.contains("earlier run's files (series.csv, final.csv)") && err.contains("--overwrite"),
        "{err}"
    );
    // An earlier run's files that this run does not write are removed too.
    std::fs::write(out.join("summary.json"), "{}").unwrap();
    assert_eq!(
        run_in(&scenario, &out, &["--overwrite"]).status.code(),
        Some(0)
    );
    assert!(
        !out.join("summary.json").exists(),
        "the earlier run's summary is gone"
    );
}

#[test]
fn a_resume_refuses_a_restart_that_its_series_does_not_belong_with() {
    let dir = scratch("stale-restart");
    let base = std::fs::read_to_string(data("tests/data/small-biaxial-fast.toml")).unwrap();
    let short = dir.join("short.toml");
    std::fs::write(
        &short,
        base.replace(
            "output_interval = 4e-4",
            "output_interval = 4e-4\nduration = 1.6e-3",
        ),
    )
    .unwrap();
    let whole = dir.join("whole.toml");
    std::fs::write(&whole, &base).unwrap();
    let out = dir.join("out");
    let prep = dir.join("prep");
    let prep_arg = ["--prep-cache", prep.to_str().unwrap()];
    assert_eq!(run_in(&short, &out, &prep_arg).status.code(), Some(0));
    let restart = out.join("restart.json");
    // A series that is not the restart's (one row dropped): refused, nothing appended.
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let shorter: String = series
        .lines()
        .take(series.lines().count() - 1)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(out.join("series.csv"), &shorter).unwrap();
    let resumed = run_in(
        &whole,
        &out,
        &[
            "--prep-cache",
            prep.to_str().unwrap(),
            "--resume",
            restart.to_str().unwrap(),
        ],
    );
    assert_eq!(resumed.status.code(), Some(2), "{}", stderr_of(&resumed));
    assert!(
        stderr_of(&resumed).contains("are not of the same run"),
        "{}",
        stderr_of(&resumed)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("series.csv")).unwrap(),
        shorter
    );
    // A new run into the folder starts from a clean set: the old restart is gone, so a resume
    // after that run is killed has nothing stale to take. It is killed as soon as the old
    // restart is gone (the claim of the folder removes it), while the run prepares its packing
    // afresh (a new cache: about a second), before it can write a restart of its own. (A kill
    // after a fixed 300 ms had let a fast machine write one, which the resume then rightly took.)
    assert!(restart.exists());
    let fresh_prep = dir.join("prep-fresh");
    let mut second = dem()
        .arg("run")
        .arg(&whole)
        .arg("--out")
        .arg(&out)
        .args(["--prep-cache", fresh_prep.to_str().unwrap()])
        .arg("--overwrite")
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while restart.exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(1));
    }
    second.kill().unwrap();
    assert!(
        !restart.exists(),
        "the new run removed the old restart before anything else"
    );
    second.wait().unwrap();
    let resumed = run_in(
        &whole,
        &out,
        &[
            "--prep-cache",
            prep.to_str().unwrap(),
            "--resume",
            restart.to_str().unwrap(),
        ],
    );
    assert_eq!(resumed.status.code(), Some(2), "{}", stderr_of(&resumed));
}

#[test]
fn an_out_folder_that_cannot_be_written_and_an_input_that_is_no_file_exit_2() {
    let dir = scratch("paths");
    let scenario = short_run(&dir, "short", "2e-5");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    for out in [
        file.clone(),
        file.join("below"),
        PathBuf::from("/proc/dem-cannot-be-here"),
    ] {
        let o = run_in(&scenario, &out, &[]);
        assert_eq!(
            o.status.code(),
            Some(2),
            "--out {}: {}",
            out.display(),
            stderr_of(&o)
        );
        assert!(stderr_of(&o).contains("fix:"));
    }
    // Not regular files, or too large: refused before they are read.
    let big = dir.join("big.toml");
    std::fs::write(
        &big,
        " ".repeat((dem::io::output::MAX_TOML_BYTES + 1) as usize),
    )
    .unwrap();
    for input in [PathBuf::from("/dev/zero"), dir.clone(), big] {
        let o = dem().arg("check").arg(&input).output().unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "check {}: {}",
            input.display(),
            stderr_of(&o)
        );
    }
    // An unwritable preparation cache is found before the preparation.
    let biaxial = data("tests/data/small-biaxial-fast.toml");
    let o = run_in(
        &biaxial,
        &dir.join("b"),
        &["--prep-cache", file.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr_of(&o));
    assert!(stderr_of(&o).contains("--prep-cache"), "{}", stderr_of(&o));
}

/// The restart.json of a short biaxial run, as JSON, and what resumes it.
fn restart_of_a_short_run(dir: &Path) -> (serde_json::Value, PathBuf, PathBuf, PathBuf) {
    let base = std::fs::read_to_string(data("tests/data/small-biaxial-fast.toml")).unwrap();
    let short = dir.join("short.toml");
    std::fs::write(
        &short,
        base.replace(
            "output_interval = 4e-4",
            "output_interval = 4e-4\nduration = 1.6e-3",
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let prep = dir.join("prep");
    let o = run_in(&short, &out, &["--prep-cache", prep.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr_of(&o));
    let value =
        serde_json::from_str(&std::fs::read_to_string(out.join("restart.json")).unwrap()).unwrap();
    (value, short, out, prep)
}

#[test]
fn a_damaged_restart_file_is_refused_with_exit_2_naming_the_field() {
    let dir = scratch("damaged-restart");
    let (good, scenario, out, prep) = restart_of_a_short_run(&dir);
    type Damage = fn(&mut serde_json::Value);
    let damages: [(&str, Damage, &str); 6] = [
        (
            "a position short",
            |v| {
                v["world"]["particles"]["pos"].as_array_mut().unwrap().pop();
            },
            "particles",
        ),
        (
            "a pair index beyond the particles",
            |v| {
                v["world"]["pairs"]["pairs"][0] = serde_json::json!([0, 100000]);
            },
            "pairs.pairs",
        ),
        (
            "the walls removed",
            |v| {
                v["world"]["walls"] = serde_json::json!([]);
            },
            "path_origins",
        ),
        (
            "a zero reference width",
            |v| {
                v["experiment"]["x0"] = serde_json::json!(0.0);
            },
            "experiment",
        ),
        (
            "a negative radius",
            |v| {
                v["world"]["particles"]["radius"][3] = serde_json::json!(-1e-3);
            },
            "radius",
        ),
        (
            "no world",
            |v| {
                v.as_object_mut().unwrap().remove("world");
            },
            "not a dem restart file",
        ),
    ];
    for (what, damage, field) in damages {
        let mut v = good.clone();
        damage(&mut v);
        let path = dir.join("damaged.json");
        std::fs::write(&path, v.to_string()).unwrap();
        let o = run_in(
            &scenario,
            &out,
            &[
                "--prep-cache",
                prep.to_str().unwrap(),
                "--resume",
                path.to_str().unwrap(),
            ],
        );
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(
            err.contains(field) && err.contains("fix:") && !err.contains("panicked"),
            "{what}: {err}"
        );
    }
}

/// `dem check`'s refusal of the paper's base scenario with `from` replaced by `to`: the field it
/// names and the message. Every degenerate number is refused (exit 2), naming the field, with a
/// fix that is a usable number (never dt = 0) and no number of hundreds of digits.
fn refusal(from: &str, to: &str) -> (String, String) {
    let base = std::fs::read_to_string(data("scenarios/paper/biaxial-mu05.toml")).unwrap();
    let line = base
        .lines()
        .find(|l| l.starts_with(from))
        .unwrap_or_else(|| panic!("test setup: `{from}`"));
    let text = base.replace(line, to);
    match dem::io::scenario::Scenario::from_text("degenerate.toml", &text) {
        Ok(s) => panic!(
            "`{to}` was accepted; check prints:\n{}",
            dem::app::check_report(&s)
        ),
        Err(e) => {
            let message = e.to_string();
            assert!(
                !message.contains("NaN")
                    && !message.contains("inf ")
                    && !message.contains("0.0000e0"),
                "{message}"
            );
            assert!(
                !message
                    .chars()
                    .collect::<Vec<_>>()
                    .windows(20)
                    .any(|w| w.iter().all(|c| c.is_ascii_digit())),
                "a long number: {message}"
            );
            (e.field, message)
        }
    }
}

#[test]
fn degenerate_numbers_are_refused_naming_the_field_that_causes_them() {
    for (from, to, field) in [
        ("density", "density = 1e-300", "particles.density"),
        ("density", "density = 1e308", "particles.density"),
        (
            "radius",
            "radius = [1e-320, 1e-300]",
            "particles.generate.radius",
        ),
        ("pressure", "pressure = 1e-320", "biaxial.pressure"),
        ("gamma_n", "gamma_n = 1e308", "contact.gamma_n"),
        ("dt", "dt = 1e-320", "simulation.dt"),
        ("period", "period = 1e308", "biaxial.period"),
    ] {
        let (named, message) = refusal(from, to);
        assert_eq!(named, field, "`{to}`: {message}");
    }
    // A heavy dashpot: the bound is tiny but real, and the fix says what sets it.
    let (field, message) = refusal("gamma_n", "gamma_n = 1e10");
    assert_eq!(field, "simulation.dt");
    assert!(message.contains("lowering gamma_n"), "{message}");
}

#[test]
fn a_message_prints_a_number_short() {
    for (v, s) in [
        (1e-300, "1e-300"),
        (0.2, "0.2"),
        (100.0, "100"),
        (2.5e-7, "2.5e-7"),
        (123456.7, "123457"),
        (-3.0, "-3"),
    ] {
        assert_eq!(dem::model::units::short(v), s);
    }
}

#[test]
fn sweep_run_names_that_are_not_plain_folder_names_are_refused_before_anything_runs() {
    let dir = scratch("names");
    let base = data("scenarios/paper/biaxial-mu05.toml");
    for name in [
        "..",
        ".",
        ".hidden",
        "a/b",
        "fits.json",
        "preparations",
        &"x".repeat(300),
        "",
    ] {
        let sweep = dir.join("sweep.toml");
        std::fs::write(
            &sweep,
            format!(
                "base = \"{}\"\n\n[[run]]\nname = \"{name}\"\npressure = 50.0\n",
                base.display()
            ),
        )
        .unwrap();
        let o = dem()
            .arg("sweep")
            .arg(&sweep)
            .arg("--out")
            .arg(dir.join("out"))
            .output()
            .unwrap();
        let err = stderr_of(&o);
        assert_eq!(o.status.code(), Some(2), "name {name:?}: {err}");
        assert!(
            err.contains("sweep.toml:4: field `run[0].name`") && err.contains("fix:"),
            "name {name:?}: {err}"
        );
        assert!(
            !dir.join("out").join("preparations").exists(),
            "name {name:?}: nothing ran"
        );
    }
    // A run's bad value is named at its line in the sweep file.
    let sweep = dir.join("bad-value.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = \"{}\"\n\n[[run]]\nname = \"p\"\npressure = -5.0\n",
            base.display()
        ),
    )
    .unwrap();
    let o = dem().arg("check").arg(&sweep).output().unwrap();
    assert!(
        stderr_of(&o).contains("bad-value.toml:5: field `run[0].pressure`"),
        "{}",
        stderr_of(&o)
    );
}

#[test]
fn an_output_that_cannot_be_written_is_named_and_a_damaged_sweep_summary_is_redone() {
    // The loading's last write fails (final.csv is the full disk): the error names the file.
    let dir = scratch("full-disk");
    let (_, short, out, prep) = restart_of_a_short_run(&dir);
    let whole = dir.join("whole.toml");
    std::fs::write(
        &whole,
        std::fs::read_to_string(data("tests/data/small-biaxial-fast.toml")).unwrap(),
    )
    .unwrap();
    std::fs::remove_file(out.join("final.csv")).unwrap();
    std::os::unix::fs::symlink("/dev/full", out.join("final.csv")).unwrap();
    let restart = out.join("restart.json");
    let o = run_in(
        &whole,
        &out,
        &[
            "--prep-cache",
            prep.to_str().unwrap(),
            "--resume",
            restart.to_str().unwrap(),
        ],
    );
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("final.csv") && err.contains("fix:"), "{err}");
    let _ = short;
    // A sweep run whose summary is cut short is not done: the next call runs it again.
    let sweep = dem::experiments::sweep::load(&data("tests/data/small-sweep.toml")).unwrap();
    let stop = AtomicBool::new(false);
    let sweep_out = dir.join("sweep");
    dem::experiments::sweep::run(&sweep, &sweep_out, None, None, &stop).unwrap();
    let name = &sweep.spec.runs[0].name;
    let summary = sweep_out.join(name).join("summary.json");
    let text = std::fs::read_to_string(&summary).unwrap();
    std::fs::write(&summary, &text[..text.len() / 2]).unwrap();
    let report = dem::experiments::sweep::run(&sweep, &sweep_out, None, None, &stop).unwrap();
    assert_eq!(report.ran, vec![name.clone()]);
    assert_eq!(std::fs::read_to_string(&summary).unwrap(), text);
}

#[test]
fn an_unknown_integrator_and_a_dt_beyond_the_predicted_schemes_bound_are_refused_with_the_fix() {
    let path = "scenarios/stability/dt-0.5.toml";
    let text = std::fs::read_to_string(path).unwrap();
    let with = |line: &str, gamma: &str| {
        let t = text.replacen("[simulation]", &format!("[simulation]\n{line}"), 1);
        let t = t.replacen("gamma_n = 0.0", &format!("gamma_n = {gamma}"), 1);
        dem::io::scenario::Scenario::from_text(path, &t)
    };
    let e = with("integrator = \"leapfrog\"", "0.0")
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains(path) && e.contains("simulation.integrator") && e.contains("\"predicted\""),
        "{e}"
    );
    // Δt = 1/ω0 with ζ = 0.7: within velocity Verlet's bound 2(√(1+ζ²) − ζ) = 1.04/ω0, beyond
    // the predicted scheme's 2(√(1+4ζ²) − 2ζ) = 0.64/ω0.
    let zeta_07 = "0.961";
    assert!(with("integrator = \"velocity-verlet\"", zeta_07).is_ok());
    let e = with("integrator = \"predicted\"", zeta_07)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("simulation.dt") && e.contains("2(√(1+4ζ²) − 2ζ)") && e.contains("fix"),
        "{e}"
    );
}
