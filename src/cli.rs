//! The `dem` command line: `check`, `run`, `bench`.
//!
//! Exit codes: 0 done; 1 I/O or internal error; 2 bad input (scenario or arguments);
//! 3 the simulation blew up (with a diagnosis); 130 interrupted by Ctrl-C (outputs flushed).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::{Parser, Subcommand};

use crate::bench::{self, BenchLaw};
use crate::biaxial;
use crate::contact::NormalModel;
use crate::diagnostics::Diagnosis;
use crate::output::{self, SeriesWriter};
use crate::scenario::{Scenario, ScenarioError};
use crate::timestep;
use crate::walls;

/// Energy may not grow by more than this fraction of the energy scale beyond the work put in.
const ENERGY_TOLERANCE: f64 = 0.05;

/// 2D DEM for cohesive, frictional powders (Luding's contact law).
#[derive(Debug, Parser)]
#[command(name = "dem", version, about, long_about = None)]
pub struct Cli {
    /// What to do; without a command, `dem` runs the default scenario headless.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The scenario `dem` runs when given no command.
pub const DEFAULT_SCENARIO: &str = "scenarios/biaxial.toml";

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a scenario and print what matters before a long run.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Run a scenario headless and write series.csv and final.csv.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output folder (created).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Worker threads (default: all cores). Results are bit-identical for any number.
        #[arg(long)]
        threads: Option<usize>,
        /// Biaxial scenarios: resume a stopped loading from its restart file (OUT/restart.json).
        #[arg(long)]
        resume: Option<PathBuf>,
        /// Biaxial scenarios: folder of cached preparations (default: OUT/../preparations).
        #[arg(long)]
        prep_cache: Option<PathBuf>,
    },
    /// Run a sweep of biaxial tests (all cores, one folder per run), then fit Mohr circles,
    /// friction angle and cohesion (`fits.json`, PNG figures).
    Sweep {
        /// Sweep file (TOML): `base = "…"` and [[run]] tables.
        sweep: PathBuf,
        /// Output folder: OUT/<run>/, OUT/preparations/, OUT/fits.json, OUT/*.png.
        #[arg(long)]
        out: PathBuf,
        /// Run only share K of N (1-based), for batch systems; a later call without --shard
        /// (or the last shard) fits once every run is done. Runs already done are skipped.
        #[arg(long, value_parser = crate::sweep::parse_shard)]
        shard: Option<(usize, usize)>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Run the sweeps behind the paper's figures (scenarios/paper/) and write the table of
    /// agreement with the paper (OUT/agreement.md).
    Paper {
        /// Folder of the figure sweeps.
        #[arg(long, default_value = "scenarios/paper")]
        scenarios: PathBuf,
        /// Output folder.
        #[arg(long, default_value = "out/paper")]
        out: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Time the step on a jammed packing; prints ns per particle-step.
    Bench {
        /// Particle counts (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "1950,50000")]
        n: Vec<usize>,
        /// Thread counts (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
        /// Steps to time (per measurement; scaled down for large N to keep runs short).
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        /// Contact laws (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "luding-friction")]
        law: Vec<BenchLaw>,
    },
}

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Runs a parsed command line: the table of contents of the program.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let command = cli.command.unwrap_or_else(|| {
        eprintln!("no command given: running the default scenario, as `dem run {DEFAULT_SCENARIO} --out out/biaxial` (see `dem --help`)");
        Command::Run { scenario: DEFAULT_SCENARIO.into(), out: "out/biaxial".into(), threads: None, resume: None, prep_cache: None }
    });
    match command {
        Command::Check { scenario } if is_sweep(&scenario) => {
            let sweep = crate::sweep::load(&scenario)?;
            println!(
                "sweep         {} — {} runs of {}",
                scenario.display(),
                sweep.scenarios.len(),
                sweep.spec.base.display()
            );
            for (r, s) in sweep.spec.runs.iter().zip(&sweep.scenarios) {
                let b = s.spec.biaxial.as_ref().expect("sweeps vary biaxial tests");
                println!(
                    "  {:<16} p = {:>6} N/m  μ = {:<4} kc = {:<8e} T = {:.3} s  I = {:.1e}  {} steps  preparation {}",
                    r.name, b.pressure, s.law.friction.map_or(0.0, |f| f.mu_s),
                    match s.law.normal { NormalModel::Luding(l) => l.kc, NormalModel::Linear(_) => 0.0 },
                    b.period, biaxial::inertial_number(s), s.steps, biaxial::preparation_key(s)
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Check { scenario } => match Scenario::load(&scenario) {
            Ok(s) => {
                print!("{}", check_report(&s));
                Ok(ExitCode::SUCCESS)
            }
            Err(e) => Ok(bad_input(&e)),
        },
        Command::Run {
            scenario,
            out,
            threads,
            resume,
            prep_cache,
        } => {
            let scenario = match Scenario::load(&scenario) {
                Ok(s) => s,
                Err(e) => return Ok(bad_input(&e)),
            };
            let pool = thread_pool(threads)?;
            if scenario.spec.biaxial.is_some() {
                let cache = prep_cache.unwrap_or_else(|| biaxial::default_cache(&out));
                pool.install(|| run_biaxial(&scenario, &out, &cache, resume.as_deref()))
            } else {
                anyhow::ensure!(
                    resume.is_none() && prep_cache.is_none(),
                    "--resume and --prep-cache apply to [biaxial] scenarios only"
                );
                pool.install(|| run_headless(&scenario, &out))
            }
        }
        Command::Sweep {
            sweep,
            out,
            shard,
            threads,
        } => {
            let sweep = crate::sweep::load(&sweep)?;
            let stop = install_ctrlc();
            let pool = thread_pool(threads)?;
            let report = pool.install(|| crate::sweep::run(&sweep, &out, None, shard, &stop))?;
            eprintln!("ran {:?}; already done {:?}", report.ran, report.skipped);
            match report.fits {
                Some(f) => {
                    for g in &f.groups {
                        println!(
                            "μ = {:<5} kc/k2 = {:<6.3} φ = {:6.2}°  tan φ = {:.3}  sin φ = {:.3}  c = {:.3} N/m  ({} circles)",
                            g.mu, g.kc_over_k2, g.fit.friction_angle_deg, g.fit.slope_tan_phi, g.fit.sin_phi, g.fit.cohesion, g.fit.circles.len()
                        );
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
        Command::Paper {
            scenarios,
            out,
            threads,
        } => {
            let stop = install_ctrlc();
            let pool = thread_pool(threads)?;
            let table = pool.install(|| crate::paper::run(&scenarios, &out, &stop))?;
            print!("{table}");
            eprintln!(
                "wrote {}/agreement.md; figures in {}/<sweep>/*.png",
                out.display(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            n,
            threads,
            steps,
            law,
        } => {
            run_bench(&n, &threads, steps, &law)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// A sweep file has a top-level `base` key.
fn is_sweep(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("base"))
}

fn bad_input(e: &ScenarioError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

fn thread_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        anyhow::ensure!(t >= 1, "--threads must be at least 1");
        b = b.num_threads(t);
    }
    b.build().context("cannot start the worker threads")
}

/// What `dem check` prints.
pub fn check_report(s: &Scenario) -> String {
    use std::fmt::Write;
    let p = &s.particles;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "scenario      {}{}",
        s.path.display(),
        if s.spec.title.is_empty() {
            String::new()
        } else {
            format!(" — {}", s.spec.title)
        }
    );
    let _ = writeln!(r, "particles     {}", p.len());
    let _ = writeln!(r, "total mass    {:.6e} kg", p.total_mass());
    match walls::enclosed_box(&s.walls) {
        Some((lo, hi)) => {
            let area = (hi - lo).element_product();
            let _ = writeln!(
                r,
                "area fraction {:.4}  (Σπa² = {:.4e} m² in the wall box {:.4e} × {:.4e} m)",
                p.total_area() / area,
                p.total_area(),
                hi.x - lo.x,
                hi.y - lo.y
            );
        }
        None => {
            let _ = writeln!(
                r,
                "area fraction n/a (the walls do not enclose a box); Σπa² = {:.4e} m²",
                p.total_area()
            );
        }
    }
    let law = match s.law.normal {
        NormalModel::Linear(l) => format!("linear, k = {:e} N/m, γn = {} kg/s", l.k, l.gamma),
        NormalModel::Luding(l) => format!(
            "Luding, k1 = {:e}, k2 = {:e}, kc = {:e} N/m, γn = {} kg/s{}",
            l.k1,
            l.k2,
            l.kc,
            l.gamma,
            l.phi_f
                .map(|f| format!(", φf = {f} (k2 grows with δmax, capped)"))
                .unwrap_or_default()
        ),
    };
    let _ = writeln!(r, "normal law    {law}");
    match s.law.friction {
        Some(f) => {
            let _ = writeln!(
                r,
                "friction      μs = {}, μd = {}, kt = {:e} N/m, γt = {} kg/s, load {:?}",
                f.mu_s, f.mu_d, f.kt, f.gamma_t, f.load
            );
        }
        None => {
            let _ = writeln!(r, "friction      none (frictionless: no tangential work)");
        }
    }
    // Smallest and largest pair.
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p.mass[a].total_cmp(&p.mass[b]));
    let pairs: Vec<(&str, usize, usize)> = if p.len() >= 2 {
        vec![
            ("smallest", idx[0], idx[1]),
            ("largest", idx[p.len() - 1], idx[p.len() - 2]),
        ]
    } else {
        vec![("single (wall)", idx[0], idx[0])]
    };
    for (name, a, b) in pairs {
        let (m12, a12) = if a == b {
            (p.mass[a], 2.0 * p.radius[a])
        } else {
            (
                p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]),
                crate::contact::reduced_radius(p.radius[a], p.radius[b]),
            )
        };
        let text = match s.law.normal {
            NormalModel::Linear(l) => match timestep::linear_collision(l.k, l.gamma, m12) {
                Some((tc, e)) => format!("t_c = {tc:.4e} s, e_n = {e:.4}"),
                None => "overdamped: no rebound".into(),
            },
            NormalModel::Luding(_) => {
                let (tc, e) = timestep::simulate_collision(&s.law.normal, m12, a12, 0.1);
                format!("t_c = {tc:.4e} s, e_n = {e:.4} (at 0.1 m/s impact)")
            }
        };
        let _ = writeln!(r, "{name:<13} pair m12 = {m12:.4e} kg: {text}");
    }
    let _ = writeln!(
        r,
        "time step     dt = {:.4e} s{}; stability bound {:.4e} s (margin ×{:.1}); t_c(k2, smallest pair) / dt = {:.1}",
        s.dt,
        if s.dt_auto { " (auto = t_c/50)" } else { "" },
        s.dt_critical,
        s.dt_critical / s.dt,
        s.collision_time / s.dt
    );
    if let Some(b) = &s.spec.biaxial {
        let _ = writeln!(
            r,
            "biaxial       prepare at p = {} N/m (frictionless, cohesionless), then load: top wall to ε_zz = −{} on a cosine of period {} s, right wall at p",
            b.pressure, b.final_strain, b.period
        );
        let i = biaxial::inertial_number(s);
        let _ = writeln!(
            r,
            "              peak inertial number I = {i:.2e} ({}); preparation key {}",
            if i <= 1e-3 {
                "quasi-static, ≤ 1e-3"
            } else {
                "NOT quasi-static: raise biaxial.period"
            },
            biaxial::preparation_key(s)
        );
    }
    let _ = writeln!(
        r,
        "run           {} steps ({:.4e} s), a series row every {} steps",
        s.steps,
        s.steps as f64 * s.dt,
        s.output_every
    );
    r
}

/// Why a run ended.
enum End {
    Done,
    Interrupted,
    BlewUp(Diagnosis),
}

fn run_headless(s: &Scenario, out: &Path) -> anyhow::Result<ExitCode> {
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
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(s.steps),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let end = loop {
        match world.check_health(ENERGY_TOLERANCE) {
            Ok(e) => series.row(&world, &e).context("cannot write series.csv")?,
            Err(d) => break End::BlewUp(d),
        }
        if world.step >= s.steps {
            break End::Done;
        }
        if stop.load(Ordering::SeqCst) {
            break End::Interrupted;
        }
        let chunk = s.output_every.min(s.steps - world.step);
        if let Err(d) = world.run(chunk) {
            break End::BlewUp(d);
        }
        bar.set_position(world.step);
    };
    bar.finish_and_clear();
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

fn install_ctrlc() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // Ignore install errors (a handler may already exist, e.g. inside a test harness).
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    stop
}

fn run_biaxial(
    s: &Scenario,
    out: &Path,
    cache: &Path,
    resume: Option<&Path>,
) -> anyhow::Result<ExitCode> {
    let stop = install_ctrlc();
    eprintln!(
        "biaxial test: preparation cached in {} (key {})",
        cache.display(),
        biaxial::preparation_key(s)
    );
    match biaxial::run(s, out, cache, resume, &stop, true)? {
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

fn run_bench(ns: &[usize], threads: &[usize], steps: u64, laws: &[BenchLaw]) -> anyhow::Result<()> {
    println!(
        "{:<26} {:>9} {:>7} {:>8} {:>12} {:>10} {:>8}",
        "law", "N", "threads", "steps", "ns/(p·step)", "contacts/p", "rebuilds"
    );
    for &law in laws {
        for &n in ns {
            // Keep each measurement to roughly 2·10⁸ particle-steps at most.
            let steps = steps.min((2e8 / n as f64) as u64).max(100);
            for &t in threads {
                let pool = thread_pool(Some(t))?;
                let timing = pool.install(|| {
                    let mut world = bench::bench_world(n, law);
                    bench::time_steps(&mut world, steps)
                });
                println!(
                    "{:<26} {:>9} {:>7} {:>8} {:>12.1} {:>10.2} {:>8}",
                    format!("{law:?}"),
                    timing.particles,
                    timing.threads,
                    timing.steps,
                    timing.ns_per_particle_step,
                    timing.contacts_per_particle,
                    timing.neighbour_builds
                );
            }
        }
    }
    Ok(())
}
