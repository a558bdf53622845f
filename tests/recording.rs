//! Rerun recordings: written headless, read back, flushed on Ctrl-C, readable after a kill,
//! and absent (no thread, no snapshot) when not asked for.

use std::path::{Path, PathBuf};
use std::process::Output;

use dem::watch::record::{read_rrd, RrdSummary};

use crate::support::dem;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dem-rec-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The number in "recorded N frames" of a run's stderr.
fn frames_recorded(err: &str) -> usize {
    let tail = err
        .split("recorded ")
        .nth(1)
        .expect("the run reports its frames");
    tail.split_whitespace().next().unwrap().parse().unwrap()
}

fn temporal(r: &RrdSummary, entity: &str, component: &str) -> usize {
    r.component(entity, component)
        .unwrap_or_else(|| panic!("{entity} {component} is recorded: {:#?}", r.entities.keys()))
        .temporal
}

/// A cohesive, frictional packing of 300 disks settling in a closed box (a plain run).
const BOX: &str = r#"
title = "300 cohesive disks settling in a box"
[simulation]
dt = 2e-7
duration = 4e-3
output_interval = 1e-3
gravity = [0.0, -9.81]
[contact]
law = "luding"
k1 = 5e4
k2 = 1e5
kc = 5e4
gamma_n = 0.1
mu = 0.5
kt = 2e4
[particles]
density = 3.0
[particles.generate]
count = 300
radius = [0.5e-3, 1.5e-3]
seed = 5
region = [0.0, 0.0, 0.05, 0.05]
speed = 0.5
[[walls]]
name = "left"
point = [0.0, 0.0]
normal = [1.0, 0.0]
[[walls]]
name = "bottom"
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[walls]]
name = "right"
point = [0.05, 0.0]
normal = [-1.0, 0.0]
[[walls]]
name = "top"
point = [0.0, 0.05]
normal = [0.0, -1.0]
"#;

/// `dem run SCENARIO --out DIR/out ARGS…`, waited for.
fn run_in(dir: &Path, scenario: &Path, args: &[&std::ffi::OsStr]) -> Output {
    dem()
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(dir.join("out"))
        .args(args)
        .output()
        .unwrap()
}

fn box_scenario(dir: &Path, duration: &str) -> PathBuf {
    let path = dir.join("box.toml");
    std::fs::write(
        &path,
        BOX.replace("duration = 4e-3", &format!("duration = {duration}")),
    )
    .unwrap();
    path
}

#[test]
fn a_headless_recording_holds_every_entity_with_one_batch_per_frame() {
    let dir = scratch("plain");
    let path = box_scenario(&dir, "4e-3");
    // Room for all 21 frames, so a busy machine cannot make the logger drop one (dropping is
    // the next test's subject).
    let toml = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{toml}\n[recording]\nqueue = 32\n")).unwrap();
    let rrd = dir.join("run.rrd");
    let out = dem()
        .args(["run"])
        .arg(&path)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--save")
        .arg(&rrd)
        .args(["--record-every", "1000", "--colour", "shear-strain"])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    // 20 000 steps: frames at 0, 1000, …, 20 000.
    let frames = 21;
    assert_eq!(frames_recorded(&err), frames, "{err}");
    assert!(
        dir.join("out/series.csv").exists(),
        "the CSV is written too"
    );
    let r = read_rrd(&rrd).unwrap();
    assert!(!r.truncated);
    assert!(
        r.has_blueprint,
        "the default layout comes with the recording"
    );
    assert!(r.timelines.contains(&"step".into()) && r.timelines.contains(&"sim_time".into()));
    let positions = r
        .component("world/particles", "Points2D:positions")
        .unwrap();
    assert_eq!(positions.temporal, frames);
    assert_eq!(
        (positions.min_instances, positions.max_instances),
        (300, 300),
        "one batch of all disks"
    );
    let radii = r.component("world/particles", "Points2D:radii").unwrap();
    assert_eq!(
        (radii.static_, radii.temporal, radii.max_instances),
        (1, 0, 300),
        "radii logged once"
    );
    assert_eq!(temporal(&r, "world/particles", "Points2D:colors"), frames);
    assert_eq!(
        temporal(&r, "world/contacts/compressive", "LineStrips2D:strips"),
        frames
    );
    // At the series.csv rows (every 5000 steps) the frame shows every touching pair.
    let csv = std::fs::read_to_string(dir.join("out/series.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let (step_col, contacts_col) = (
        header.iter().position(|h| *h == "step").unwrap(),
        header.iter().position(|h| *h == "contacts").unwrap(),
    );
    let compressive = &r
        .component("world/contacts/compressive", "LineStrips2D:strips")
        .unwrap()
        .by_step;
    let tensile = &r
        .component("world/contacts/tensile", "LineStrips2D:strips")
        .unwrap()
        .by_step;
    let mut compared = 0;
    for line in csv.lines().skip(1) {
        let v: Vec<&str> = line.split(',').collect();
        let step: i64 = v[step_col].parse().unwrap();
        let contacts: usize = v[contacts_col].parse().unwrap();
        if let (Some(c), Some(t)) = (compressive.get(&step), tensile.get(&step)) {
            assert_eq!(
                c + t,
                contacts,
                "step {step}: strips drawn = touching pairs"
            );
            compared += 1;
        }
    }
    assert!(compared >= 4, "frames at the CSV rows: {compared}");
    assert!(compressive.values().any(|&n| n > 0), "contacts are drawn");
    assert_eq!(
        temporal(&r, "world/contacts/tensile", "LineStrips2D:strips"),
        frames
    );
    assert_eq!(
        temporal(&r, "world/contacts/sliding", "Points2D:positions"),
        frames
    );
    let walls = r.component("world/walls", "LineStrips2D:strips").unwrap();
    assert_eq!((walls.temporal, walls.max_instances), (frames, 4));
    assert_eq!(
        temporal(&r, "world/walls/forces", "Arrows2D:vectors"),
        frames
    );
    for plot in [
        "plots/energy/kinetic",
        "plots/contacts/coordination",
        "plots/recorder/dropped",
    ] {
        assert_eq!(temporal(&r, plot, "Scalars:scalars"), frames, "{plot}");
    }
    assert_eq!(
        r.component("scenario", "TextDocument:text")
            .unwrap()
            .static_,
        1
    );
    assert!(
        r.log.iter().any(|l| l.starts_with("run:")) && r.log.iter().any(|l| l == "run: done"),
        "{:?}",
        r.log
    );
}

#[test]
fn a_biaxial_recording_shows_preparation_loading_and_the_curves_against_strain() {
    let dir = scratch("biaxial");
    let rrd = dir.join("biaxial.rrd");
    let out = dem()
        .args(["run", "tests/data/small-biaxial-fast.toml", "--out"])
        .arg(dir.join("out"))
        .arg("--prep-cache")
        .arg(dir.join("prep"))
        .arg("--save")
        .arg(&rrd)
        .args(["--record-every", "2000"])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let r = read_rrd(&rrd).unwrap();
    let frames = frames_recorded(&err);
    assert_eq!(
        temporal(&r, "world/particles", "Points2D:positions"),
        frames
    );
    // Loading: 50 000 steps at 2000 per frame, plus its first frame.
    let loading = temporal(&r, "plots/strain/volumetric", "Scalars:scalars");
    assert_eq!(loading, 26, "loading frames");
    assert!(
        frames > loading,
        "the preparation is recorded too ({frames} frames in all)"
    );
    for s in ["sigma_xx_wall", "sigma_zz_wall", "sigma_xx", "sigma_zz"] {
        assert_eq!(
            temporal(&r, &format!("plots/stress/{s}"), "Scalars:scalars"),
            frames,
            "{s}"
        );
    }
    assert_eq!(
        temporal(&r, "plots/strain/axial", "Scalars:scalars"),
        loading
    );
    // The paper's figures with their axes: one batch per loading frame, each on the strain
    // timeline, whose compression only grows (to 10 %, 1000 in units of 10⁻⁴).
    for entity in [
        "figures/stress/sigma_zz",
        "figures/stress/sigma_xx",
        "figures/stress/deviator",
        "figures/volume/volumetric",
        "figures/mohr/circles",
        "figures/mohr/lines",
    ] {
        let c = r
            .component(entity, "LineStrips2D:strips")
            .unwrap_or_else(|| panic!("{entity} is recorded"));
        assert_eq!(c.temporal, loading, "{entity}");
        let on = &c.times["compression_1e-4"];
        assert_eq!(on.len(), loading, "{entity} is on the strain timeline");
        assert!(on.windows(2).all(|w| w[0] <= w[1]), "{entity}: {on:?}");
        assert!(
            (990..=1010).contains(on.last().unwrap()),
            "{entity}: {on:?}"
        );
    }
    // The axes are logged when their ranges change (in round steps): on the first frame, a few
    // times more, with their tick labels, on the strain timeline too.
    let axes = r
        .component("figures/stress/axes", "LineStrips2D:strips")
        .unwrap();
    let ticks = r
        .component("figures/stress/ticks", "Boxes2D:labels")
        .unwrap();
    assert!(
        axes.temporal >= 2 && axes.temporal < loading / 2,
        "axes logged {} times in {loading} frames",
        axes.temporal
    );
    assert_eq!(ticks.temporal, axes.temporal);
    assert_eq!(
        axes.times["compression_1e-4"][0],
        r.component("figures/stress/deviator", "LineStrips2D:strips")
            .unwrap()
            .times["compression_1e-4"][0],
        "the first axes come with the first curve"
    );
    // The Mohr plane: walls and contacts now, and the peak once found; the mobilised line and
    // the paper's line for μ = 0.5 (no fit was given).
    let circles = r
        .component("figures/mohr/circles", "LineStrips2D:strips")
        .unwrap();
    assert_eq!((circles.min_instances, circles.max_instances), (2, 3));
    let lines = r
        .component("figures/mohr/lines", "LineStrips2D:strips")
        .unwrap();
    assert_eq!(lines.max_instances, 2);
    // The peak is marked once the compression is a window (1 %) past it, not on the first
    // frame: the peak of a loading to 10 % comes within it.
    let peak = r
        .component("figures/stress/peak", "Boxes2D:labels")
        .unwrap();
    assert_eq!((peak.min_instances, peak.max_instances), (0, 1), "{peak:?}");
    let found = peak.by_step.values().filter(|&&n| n == 1).count();
    assert!(
        found > 0 && found < loading,
        "peak marked on {found} of {loading} frames"
    );
    // The packing is drawn with z up: Rerun's 2D views point y down.
    assert_eq!(
        r.component("world", "Transform3D:scale").map(|c| c.static_),
        Some(1)
    );
    // The loading's frames are on the strain timeline too. The band layer draws in the
    // preparation (over 10 frames) and, in the loading, from the first frame a window of
    // compression (2 %) after its start.
    assert!(
        r.timelines.iter().any(|t| t == "compression_1e-4"),
        "{:?}",
        r.timelines
    );
    let bands = &r
        .component("world/bands", "LineStrips2D:strips")
        .unwrap()
        .by_step;
    let loading_steps = &r
        .component("plots/strain/volumetric", "Scalars:scalars")
        .unwrap()
        .by_step;
    let in_loading = loading_steps
        .keys()
        .filter(|k| bands.contains_key(k))
        .count();
    let first = *loading_steps.keys().next().unwrap();
    assert!(
        in_loading > 0 && in_loading < loading && !bands.contains_key(&first),
        "band frames {in_loading} of the loading's {loading}"
    );
    assert!(
        bands.keys().any(|k| k < &first),
        "the band layer draws in the preparation too"
    );
    let log = r.log.join("\n");
    for needle in [
        "preparation: frictionless",
        "preparation: relaxed",
        "loading: μ = 0.5",
        "loading: done",
    ] {
        assert!(log.contains(needle), "the log says `{needle}`:\n{log}");
    }
}

/// A sweep's fits with one group, μ = 0.5 and kc = 0, as `dem sweep` writes them.
const FITS: &str = r#"{"title": "a sweep", "runs": [], "groups": [{"mu": 0.5, "kc": 0.0,
 "kc_over_k2": 0.0, "fit": {"friction_angle_deg": 28.7, "slope_tan_phi": 0.5476,
 "sin_phi": 0.4802, "cohesion": 2.0, "circles": [[100.0, 250.0], [200.0, 500.0]]}}]}"#;

#[test]
fn a_sweeps_fit_is_drawn_in_the_mohr_plane_and_a_file_that_is_no_fit_is_refused() {
    let dir = scratch("fit");
    let fits = dir.join("fits.json");
    std::fs::write(&fits, FITS).unwrap();
    let rrd = dir.join("fit.rrd");
    let run = |fit: &Path, out: &str| {
        dem()
            .args(["run", "tests/data/small-biaxial-fast.toml", "--out"])
            .arg(dir.join(out))
            .arg("--prep-cache")
            .arg(dir.join("prep"))
            .arg("--save")
            .arg(&rrd)
            .args(["--record-every", "10000", "--fit"])
            .arg(fit)
            .output()
            .unwrap()
    };
    // The sweep's folder stands for its fits.json.
    let out = run(&dir, "out");
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let r = read_rrd(&rrd).unwrap();
    let log = r.log.join("\n");
    assert!(
        log.contains("Mohr plane: fit (a sweep; μ = 0.5") && log.contains("φ = 28.7°"),
        "{log}"
    );
    // Mobilised, the paper's and the fit's lines.
    let lines = r
        .component("figures/mohr/lines", "LineStrips2D:strips")
        .unwrap();
    assert_eq!(lines.max_instances, 3);

    // Refused before the run, naming the file and the fix: a file that is not there, one that
    // is no fits.json, one without a fitted group.
    for (name, text, says) in [
        ("nothing.json", None, "nothing.json"),
        (
            "not-fits.json",
            Some(r#"{"title": 3}"#),
            "not a sweep's fits.json",
        ),
        (
            "empty.json",
            Some(r#"{"title": "", "runs": [], "groups": []}"#),
            "no fitted group",
        ),
    ] {
        let file = dir.join(name);
        if let Some(t) = text {
            std::fs::write(&file, t).unwrap();
        }
        let out = run(&file, &format!("out-{name}"));
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(says) && err.contains("fix:"), "{name}: {err}");
    }
}

#[test]
fn without_a_recording_no_recorder_thread_runs_and_no_snapshot_is_built() {
    let dir = scratch("none");
    let path = box_scenario(&dir, "1e-3");
    let stats = |extra: &[&str]| {
        let out = dem()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out"))
            .arg("--overwrite")
            .args(extra)
            .env("DEM_STATS", "1")
            .output()
            .unwrap();
        let err = stderr(&out);
        assert!(out.status.success(), "{err}");
        let line = err
            .lines()
            .find(|l| l.starts_with("stats:"))
            .expect("DEM_STATS prints the counters")
            .to_owned();
        let n: Vec<u64> = line
            .split(|c: char| !c.is_ascii_digit())
            .filter_map(|w| w.parse().ok())
            .collect();
        (n[0], n[1])
    };
    assert_eq!(
        stats(&[]),
        (0, 0),
        "no recorder thread, no snapshot without a recording"
    );
    let rrd = dir.join("r.rrd").display().to_string();
    assert_eq!(
        stats(&["--save", &rrd, "--record-every", "1000"]),
        (1, 6),
        "one recorder thread; frames at 0, 1000, …, 5000"
    );
}

/// Starts a long recorded run and waits until the recording has data on disk.
fn long_recorded_run(dir: &Path) -> (std::process::Child, PathBuf) {
    let path = box_scenario(dir, "10.0");
    let rrd = dir.join("long.rrd");
    let child = dem()
        .arg("run")
        .arg(&path)
        .arg("--out")
        .arg(dir.join("out"))
        .arg("--save")
        .arg(&rrd)
        .args(["--record-every", "200"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the file holds some frames of particles (the SDK writes in batches, so the
    // size alone can be reached by the static data and the first plots under load).
    for _ in 0..400 {
        let big = std::fs::metadata(&rrd).map(|m| m.len()).unwrap_or(0) > 200_000;
        let framed = big
            && read_rrd(&rrd).is_ok_and(|r| {
                r.component("world/particles", "Points2D:positions")
                    .is_some_and(|c| c.temporal >= 1)
            });
        if framed {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    (child, rrd)
}

#[test]
fn ctrl_c_flushes_a_complete_recording() {
    let dir = scratch("ctrlc");
    let (child, rrd) = long_recorded_run(&dir);
    crate::support::interrupt(&child);
    let out = child.wait_with_output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(130), "{err}");
    let r = read_rrd(&rrd).unwrap();
    assert!(!r.truncated, "the recording ends cleanly");
    assert_eq!(
        temporal(&r, "world/particles", "Points2D:positions"),
        frames_recorded(&err),
        "every frame sent is in the file"
    );
    assert!(
        r.log.iter().any(|l| l.starts_with("interrupted")),
        "{:?}",
        r.log
    );
}

#[test]
fn a_killed_run_leaves_a_recording_that_still_opens() {
    let dir = scratch("kill");
    let (mut child, rrd) = long_recorded_run(&dir);
    child.kill().unwrap(); // SIGKILL: no handler runs
    child.wait().unwrap();
    let r = read_rrd(&rrd).unwrap();
    assert!(r.messages > 10, "{} messages", r.messages);
    assert!(
        temporal(&r, "world/particles", "Points2D:positions") >= 1,
        "frames up to the kill are readable"
    );
}

#[test]
fn a_logger_that_falls_behind_drops_frames_and_says_so() {
    // A frame every step: the logger cannot keep up with 300 disks at 2e-7 s a step, so frames
    // are dropped; the simulation is never slowed and the file holds exactly the frames sent.
    let dir = scratch("drop");
    let path = box_scenario(&dir, "2e-3");
    let rrd = dir.join("drop.rrd");
    let every = ["--record-every".as_ref(), "1".as_ref()];
    let out = run_in(
        &dir,
        &path,
        &["--save".as_ref(), rrd.as_os_str(), every[0], every[1]],
    );
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("frames dropped because the recorder fell behind"),
        "{err}"
    );
    let sent = frames_recorded(&err);
    let before = err.split(" frames dropped").next().unwrap();
    let dropped: usize = before.split_whitespace().last().unwrap().parse().unwrap();
    assert_eq!(sent + dropped, 10_001, "every step was offered once");
    let r = read_rrd(&rrd).unwrap();
    assert_eq!(temporal(&r, "world/particles", "Points2D:positions"), sent);
}

#[test]
fn a_viewer_that_is_not_there_is_refused_before_the_run() {
    // Nothing listens on port 1: the run had gone to its end, then waited forever to hand its
    // frames over (and ignored Ctrl-C).
    let dir = scratch("no-viewer");
    let path = box_scenario(&dir, "1e-3");
    let url = "rerun+http://127.0.0.1:1/proxy";
    let out = run_in(&dir, &path, &["--connect".as_ref(), url.as_ref()]);
    let err = stderr(&out);
    assert!(!out.status.success(), "{err}");
    assert!(
        err.contains("no viewer answers at 127.0.0.1:1") && err.contains("--save"),
        "{err}"
    );
    assert!(
        !dir.join("out/series.csv").exists(),
        "refused before the run"
    );
}

#[test]
fn a_viewer_that_never_answers_ends_the_run_after_a_bounded_wait() {
    // A listener that accepts and never speaks: the run ends, its files complete, and the
    // last flush gives up after its 10 s instead of hanging.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let held = std::thread::spawn(move || {
        let conns: Vec<_> = listener.incoming().take(4).collect();
        std::thread::sleep(std::time::Duration::from_secs(60));
        drop(conns);
    });
    let dir = scratch("mute-viewer");
    let path = box_scenario(&dir, "1e-3");
    let start = std::time::Instant::now();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let out = run_in(&dir, &path, &["--connect".as_ref(), url.as_ref()]);
    let err = stderr(&out);
    assert!(
        start.elapsed().as_secs() < 50,
        "bounded: {:?}\n{err}",
        start.elapsed()
    );
    assert!(
        err.contains("did not take the last frames") && err.contains("--save"),
        "{err}"
    );
    let rows = std::fs::read_to_string(dir.join("out/series.csv")).unwrap();
    assert!(
        rows.lines().count() > 2 && rows.ends_with('\n'),
        "the run's files complete"
    );
    drop(held);
}

#[test]
fn a_recording_corrupted_in_the_middle_is_read_up_to_the_damage_without_a_panic() {
    let dir = scratch("corrupt");
    // 4 ms of frames: a 1 ms recording's messages had all ended before the middle of the file
    // (the rest was the stream's end), so a cut there lost nothing.
    let path = box_scenario(&dir, "4e-3");
    let rrd = dir.join("r.rrd");
    let o = run_in(&dir, &path, &["--save".as_ref(), rrd.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = read_rrd(&rrd).unwrap();
    let mut bytes = std::fs::read(&rrd).unwrap();
    // Garbage over a stretch in the middle, and the file cut at odd places.
    let n = bytes.len();
    for b in &mut bytes[n / 2..n / 2 + 64.min(n / 4)] {
        *b = 0xA5;
    }
    let corrupt = dir.join("corrupt.rrd");
    std::fs::write(&corrupt, &bytes).unwrap();
    for cut in [n / 3, n / 2 + 7, n - 1] {
        let part = dir.join(format!("cut-{cut}.rrd"));
        std::fs::write(&part, &bytes[..cut]).unwrap();
        let r = std::panic::catch_unwind(|| read_rrd(&part)).expect("no panic");
        let r = r.unwrap();
        assert!(
            r.messages < whole.messages,
            "read up to the damage: {} of {} (cut {cut} of {n}, truncated {})",
            r.messages,
            whole.messages,
            r.truncated
        );
    }
    let r = std::panic::catch_unwind(|| read_rrd(&corrupt))
        .expect("no panic")
        .unwrap();
    assert!(
        r.truncated && r.messages > 0 && r.messages < whole.messages,
        "{} of {} messages",
        r.messages,
        whole.messages
    );
}

#[test]
fn a_recording_onto_a_full_disk_is_refused_before_the_run_naming_the_file() {
    // The file's header is written when it is opened, before the first step: a disk without
    // room (/dev/full) is found then, and nothing runs.
    let dir = scratch("full");
    let path = box_scenario(&dir, "1e-3");
    let o = run_in(&dir, &path, &["--save".as_ref(), "/dev/full".as_ref()]);
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("/dev/full") && err.contains("No space left") && err.contains("fix:"),
        "{err}"
    );
    assert_eq!(
        err.matches("No space left").count(),
        1,
        "the cause once, not its chain: {err}"
    );
    assert!(!dir.join("out/series.csv").exists(), "nothing ran");
}

#[cfg(feature = "viewer")]
#[test]
fn a_file_that_is_not_a_recording_is_refused_before_a_window_opens() {
    let dir = scratch("not-rrd");
    let empty = dir.join("empty.rrd");
    std::fs::write(&empty, "").unwrap();
    let toml = dir.join("scenario.rrd");
    std::fs::write(&toml, "title = \"x\"\n").unwrap();
    let e = dem::viewer::window::check_recording(&empty).unwrap_err();
    assert!(format!("{e:#}").contains("is empty"), "{e:#}");
    let e = dem::viewer::window::check_recording(&toml).unwrap_err();
    assert!(format!("{e:#}").contains("not a Rerun recording"), "{e:#}");
    // A real recording cut short (as by a kill) still opens.
    let path = box_scenario(&dir, "1e-3");
    let rrd = dir.join("r.rrd");
    let o = run_in(&dir, &path, &["--save".as_ref(), rrd.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&rrd).unwrap();
    let cut = dir.join("cut.rrd");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    dem::viewer::window::check_recording(&cut).unwrap();
}
