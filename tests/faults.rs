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
    let mut stopped =
        dem::bench::bench_world(12_000, dem::bench::BenchLaw::LudingFriction).unwrap();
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
