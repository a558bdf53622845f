//! `dem run`, `dem sweep`, `dem paper` and `dem study`: the experiments, with every output path
//! checked before anything runs.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;

use crate::engine::world::{Energies, World};
use crate::experiments::biaxial;
use crate::experiments::runner::{End, Rows, Runner};
use crate::io::output::{self, SeriesWriter};
use crate::io::scenario::Scenario;
use crate::watch::{self, Monitor};

use super::args::{RecordArgs, StudyKind};
use super::interrupt::install_ctrlc;
use super::pool::thread_pool;
use super::recorder;

/// `dem run`: a plain scenario, or a biaxial test (its preparation cached), headless.
pub(crate) fn run(
    scenario: &Path,
    out: &Path,
    threads: Option<usize>,
    resume: Option<PathBuf>,
    prep_cache: Option<PathBuf>,
    overwrite: bool,
    record: &RecordArgs,
) -> anyhow::Result<ExitCode> {
    let scenario = match Scenario::load(scenario) {
        Ok(s) => s,
        Err(e) => return Ok(super::check::bad_input(&e)),
    };
    if let Some(dt) = record.record_dt.filter(|dt| !(*dt > 0.0 && dt.is_finite())) {
        refuse!("--record-dt {dt}\n  fix: give the simulated seconds between frames, > 0");
    }
    if record.record_every == Some(0) {
        refuse!("--record-every 0\n  fix: give the steps between frames, at least 1");
    }
    if let Some(flag) = record.orphan() {
        refuse!("{flag} shapes a recording, but none is asked for\n  fix: add --save FILE.rrd, --spawn or --connect (or drop {flag})");
    }
    if scenario.spec.biaxial.is_none() && (resume.is_some() || prep_cache.is_some()) {
        refuse!("--resume and --prep-cache apply to [biaxial] scenarios only\n  fix: drop them, or run a scenario with a [biaxial] table");
    }
    let pool = thread_pool(threads)?;
    // Every output path is checked before anything runs: the folder (one run at a time,
    // no earlier run's files unless resumed or overwritten), the preparation cache, the
    // recording (in `recorder::start`).
    let start = match (resume.is_some(), overwrite) {
        (true, _) => output::Start::Resume,
        (false, true) => output::Start::Overwrite,
        (false, false) => output::Start::Fresh,
    };
    let _claim = output::claim(out, start)?;
    let cache = prep_cache.unwrap_or_else(|| biaxial::default_cache(out));
    if scenario.spec.biaxial.is_some() {
        output::check_writable_dir(&cache, "--prep-cache")?;
    }
    let mut recorder = recorder::start(record, &scenario)?;
    let code = if scenario.spec.biaxial.is_some() {
        pool.install(|| run_biaxial(&scenario, out, &cache, resume.as_deref(), recorder.watch()))
    } else {
        pool.install(|| run_headless(&scenario, out, recorder.watch()))
    };
    recorder.finish(record)?;
    code
}

/// `dem sweep`.
pub(crate) fn sweep(
    sweep: &Path,
    out: &Path,
    shard: Option<(usize, usize)>,
    seeds: Option<u32>,
    threads: Option<usize>,
) -> anyhow::Result<ExitCode> {
    let sweep = crate::experiments::sweep::load_with_seeds(sweep, seeds)?;
    let stop = install_ctrlc();
    let pool = thread_pool(threads)?;
    let report =
        pool.install(|| crate::experiments::sweep::run(&sweep, out, None, shard, &stop))?;
    eprintln!("ran {:?}; already done {:?}", report.ran, report.skipped);
    match report.fits {
        Some(f) => {
            for g in &f.groups {
                let ci = |v: Option<[f64; 2]>| {
                    v.map_or(String::new(), |[a, b]| format!(" [{a:.2}, {b:.2}]"))
                };
                println!(
                    "μ = {:<5} kc/k2 = {:<6.3} φ = {:6.2}°{}  tan φ = {:.3}  c = {:.3} N/m{}  ({} circles)",
                    g.mu, g.kc_over_k2, g.fit.friction_angle_deg, ci(g.interval.friction_angle_deg_95),
                    g.fit.slope_tan_phi, g.fit.cohesion, ci(g.interval.cohesion_95), g.fit.circles.len()
                );
                if let Some(one) = g.interval.friction_angle_deg_one_95 {
                    println!(
                        "    one realisation per point: φ in{}  c in{} N/m (95 % prediction)",
                        ci(Some(one)),
                        ci(g.interval.cohesion_one_95)
                    );
                }
                for (name, reading) in [
                    ("at the raw maxima", &g.raw),
                    ("box-averaged stress", &g.box_averaged),
                ] {
                    if let Some(r) = reading {
                        println!(
                            "    {name}: φ = {:6.2}°{}  c = {:.3} N/m{}  (against the walls' window peaks: Δφ{}, Δc{})",
                            r.fit.friction_angle_deg,
                            ci(r.interval.friction_angle_deg_95),
                            r.fit.cohesion,
                            ci(r.interval.cohesion_95),
                            ci(r.minus_main_phi_95),
                            ci(r.minus_main_c_95)
                        );
                    }
                }
            }
            eprintln!("wrote {}/fits.json and the figures", out.display());
        }
        None => eprintln!(
            "waiting for runs {:?} (other shards); run again without --shard to fit",
            report.missing
        ),
    }
    Ok(ExitCode::SUCCESS)
}

/// `dem paper`.
pub(crate) fn paper(
    scenarios: &Path,
    out: &Path,
    seeds: Option<u32>,
    figures: bool,
    threads: Option<usize>,
) -> anyhow::Result<ExitCode> {
    let stop = install_ctrlc();
    let pool = thread_pool(threads)?;
    let started = std::time::Instant::now();
    let table =
        pool.install(|| crate::experiments::paper::run(scenarios, out, seeds, figures, &stop))?;
    print!("{table}");
    eprintln!(
        "wrote {}/agreement.md; figures in {}/<sweep>/*.png ({:.0} s)",
        out.display(),
        out.display(),
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// `dem study`.
pub(crate) fn study(which: StudyKind, out: &Path) -> anyhow::Result<ExitCode> {
    match which {
        StudyKind::Accuracy => {
            let table = crate::experiments::study::run_accuracy(out, &install_ctrlc())?;
            print!("{table}");
            eprintln!(
                "wrote {0}/accuracy.md, accuracy.json, accuracy.png, work_precision.png",
                out.display()
            );
        }
        StudyKind::Stability => {
            let table = crate::experiments::study::run_stability(out, &install_ctrlc())?;
            print!("{table}");
            eprintln!("wrote {}/stability.md", out.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A plain (non-biaxial) run through the one run loop: `series.csv` every output interval,
/// `final.csv` at the end.
fn run_headless(s: &Scenario, out: &Path, watch: &mut dyn Monitor) -> anyhow::Result<ExitCode> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output folder {}", out.display()))?;
    if s.dt_auto {
        eprintln!(
            "dt = \"auto\": {:.4e} s (collision time {:.4e} s / 50)",
            s.dt, s.collision_time
        );
    }
    let stop = install_ctrlc();
    let mut world = s.world();
    let series_path = out.join("series.csv");
    let mut series = SeriesWriter::create(&series_path, &world)
        .with_context(|| format!("cannot write {}", series_path.display()))?;
    let context = watch::Context {
        phase: watch::Phase::Run,
        reference: None,
    };
    watch.event(
        &world,
        watch::Level::Info,
        &format!("run: {} steps of {:e} s", s.steps, s.dt),
    );
    watch.frame(&world, &context);
    let mut rows = Rows {
        every: s.output_every,
        steps: s.steps,
        context,
        write: |w: &World, e: &Energies| series.row(w, e).context("cannot write series.csv"),
    };
    let mut runner = Runner::new(s.dt_critical).with_progress(s.steps, 0);
    let end = runner.run(&mut world, &mut rows, watch, &stop)?;
    watch.frame(&world, &context);
    match &end {
        End::Done => watch.event(&world, watch::Level::Info, "run: done"),
        End::Interrupted => watch.event(&world, watch::Level::Warning, "interrupted (Ctrl-C)"),
        End::BlewUp(d) => watch.event(&world, watch::Level::Error, &format!("blew up: {d}")),
    }
    let final_path = out.join("final.csv");
    output::write_final(&final_path, &world)
        .with_context(|| format!("cannot write {}", final_path.display()))?;
    match end {
        End::Done => {
            eprintln!(
                "done: {} steps, {:.4e} s simulated; wrote {} and {}",
                world.step,
                world.time,
                series_path.display(),
                final_path.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        End::Interrupted => {
            eprintln!(
                "interrupted at step {}: {} and {} are complete up to here",
                world.step,
                series_path.display(),
                final_path.display()
            );
            Ok(ExitCode::from(130))
        }
        End::BlewUp(d) => {
            eprintln!(
                "error: {d}\n  the state at the stop is in {}",
                final_path.display()
            );
            Ok(ExitCode::from(3))
        }
    }
}

fn run_biaxial(
    s: &Scenario,
    out: &Path,
    cache: &Path,
    resume: Option<&Path>,
    watch: &mut dyn Monitor,
) -> anyhow::Result<ExitCode> {
    let stop = install_ctrlc();
    eprintln!(
        "biaxial test: preparation cached in {} (key {})",
        cache.display(),
        biaxial::preparation_key(s)
    );
    match biaxial::run_watched(s, out, cache, resume, &stop, true, watch)? {
        biaxial::End::Done(summary) => {
            eprintln!(
                "done: peak σzz − σxx = {:.4} N/m at ε_zz = −{:.4}; wrote {}/series.csv, summary.json, final.csv, restart.json",
                summary.peak_deviator, summary.peak_strain, out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        biaxial::End::Interrupted => {
            eprintln!("interrupted: outputs complete up to here; resume with `dem run {} --out {} --resume {}/restart.json`", s.path.display(), out.display(), out.display());
            Ok(ExitCode::from(130))
        }
        biaxial::End::BlewUp(d) => {
            eprintln!(
                "error: {d}\n  the state at the stop is in {}/final.csv and restart.json",
                out.display()
            );
            Ok(ExitCode::from(3))
        }
    }
}
