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

use crate::experiments::bench::{self, BenchLaw};
use crate::experiments::biaxial;
use crate::model::contact::NormalModel;
use crate::engine::diagnostics::Diagnosis;
use crate::engine::fast::Kernels;
use crate::watch::{self as monitor, Monitor};
use crate::io::output::{self, SeriesWriter};
use crate::io::error::BadInput;
use crate::io::scenario::{Scenario, ScenarioError};
use crate::model::timestep;
use crate::model::walls;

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
        /// Start afresh in an output folder that holds an earlier run's files (they are
        /// removed first); without it such a folder is refused.
        #[arg(long, conflicts_with = "resume")]
        overwrite: bool,
        /// Rerun recording (optional; the CSV outputs are written either way).
        #[command(flatten)]
        record: RecordArgs,
    },
    /// Open the interactive debugger: the Rerun viewer with a control panel, on a scenario
    /// (runs it, steerable) or on a saved recording (.rrd, for review).
    View {
        /// Scenario file (TOML) or recording (.rrd).
        target: PathBuf,
        /// Also record to this .rrd file.
        #[arg(long, value_name = "FILE.rrd")]
        save: Option<PathBuf>,
        /// Folder of cached preparations (default: out/preparations).
        #[arg(long)]
        prep_cache: Option<PathBuf>,
        /// Worker threads of the simulation (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Write a PNG of the window after --screenshot-after seconds, then close.
        #[arg(long, value_name = "FILE.png")]
        screenshot: Option<PathBuf>,
        /// Seconds after opening for --screenshot (0 to 3600).
        #[arg(long, default_value_t = 20.0, value_parser = seconds_to_wait)]
        screenshot_after: f64,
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
        #[arg(long, value_parser = crate::experiments::sweep::parse_shard)]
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
    /// Studies: `accuracy` (error against time step and run time for scenes with analytic
    /// answers) or `stability` (the limit of a contact oscillation against its bound).
    Study {
        /// Which study.
        #[arg(value_enum)]
        which: StudyKind,
        /// Output folder (tables, JSON, PNG figures).
        #[arg(long, default_value = "out/study")]
        out: PathBuf,
    },
    /// Time the step on a jammed packing; prints ns per particle-step.
    Bench {
        /// Particle counts (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "1950,50000", value_parser = at_least_one::<usize>)]
        n: Vec<usize>,
        /// Thread counts (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "1,2", value_parser = at_least_one::<usize>)]
        threads: Vec<usize>,
        /// Steps to time (per measurement; scaled down for large N to keep runs short).
        #[arg(long, default_value_t = 20_000, value_parser = at_least_one::<u64>)]
        steps: u64,
        /// Contact laws (comma separated).
        #[arg(long, value_delimiter = ',', default_value = "luding-friction")]
        law: Vec<BenchLaw>,
        /// Also time each case recording a frame every STEPS steps to a scratch .rrd, and print
        /// the cost of recording.
        #[arg(long, value_name = "STEPS", value_parser = at_least_one::<u64>)]
        record_every: Option<u64>,
        /// Time each case this many times (consecutive runs of --steps steps) and report the
        /// fastest and the median.
        #[arg(long, default_value_t = 3, value_parser = at_least_one::<usize>)]
        repeat: usize,
        /// The pair loop's machine code, at best (default: the best this CPU has; the choice
        /// changes the speed only, never a result).
        #[arg(long, value_enum)]
        pair_loop: Option<crate::engine::fast::encoding::Encoding>,
        /// Also write the packing that is timed (one --n) to FILE: `width,height`, then
        /// `x,y,radius,mass` per disk, SI (what `benches/lammps/compare.py` gives LAMMPS).
        #[arg(long, value_name = "FILE")]
        packing_out: Option<PathBuf>,
    },
}

/// Seconds to wait, 0 to 3600 (`--screenshot-after`): NaN, infinity or 1e30 had waited
/// forever, and −1 had been taken as 0.
fn seconds_to_wait(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..=3600.0).contains(&s) => Ok(s),
        Ok(_) => Err("give the seconds to wait, from 0 to 3600".into()),
        Err(e) => Err(format!("{e}: give the seconds to wait, from 0 to 3600")),
    }
}

/// A count of one or more (`dem bench`'s sizes, threads, steps and repeats): 0 is refused,
/// clap naming the flag.
fn at_least_one<T>(text: &str) -> Result<T, String>
where
    T: std::str::FromStr + PartialEq + From<u8>,
    T::Err: std::fmt::Display,
{
    match text.parse::<T>() {
        Ok(v) if v == T::from(0) => Err("give 1 or more".into()),
        Ok(v) => Ok(v),
        Err(e) => Err(format!("{e}: give a whole number, 1 or more")),
    }
}

/// The studies of `dem study`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum StudyKind {
    /// Error against time step and run time.
    Accuracy,
    /// Stability limits.
    Stability,
}

/// Where and how to record a run to Rerun (the same flags as `rerun::clap::RerunArgs`, but
/// nothing is recorded unless one of `--save`, `--spawn`, `--connect` is given).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RecordArgs {
    /// Record to this .rrd file (headless). Open it with `rerun FILE` or `dem view FILE`.
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Stream to a new Rerun viewer process (`rerun` on PATH: `pip install rerun-sdk==0.36.3`).
    #[arg(long)]
    pub spawn: bool,
    /// Stream to a running viewer (default URL rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect: Option<String>,
    /// Steps between frames (overrides `[recording] every_steps` / `every_time`).
    #[arg(long, value_name = "STEPS")]
    pub record_every: Option<u64>,
    /// Simulated seconds between frames (overrides the scenario's setting).
    #[arg(long, value_name = "SECONDS", conflicts_with = "record_every")]
    pub record_dt: Option<f64>,
    /// The field the disks are coloured by (overrides `[recording] colour`).
    #[arg(long, value_enum)]
    pub colour: Option<crate::io::scenario::ColourField>,
}

impl RecordArgs {
    /// True when a recording is asked for.
    pub fn wanted(&self) -> bool {
        self.save.is_some() || self.spawn || self.connect.is_some()
    }
    /// The first flag that shapes a recording, given without one asked for (it would do
    /// nothing).
    pub fn orphan(&self) -> Option<&'static str> {
        let given = [
            ("--record-every", self.record_every.is_some()),
            ("--record-dt", self.record_dt.is_some()),
            ("--colour", self.colour.is_some()),
        ];
        let first = given.iter().find(|(_, set)| *set).map(|(flag, _)| *flag);
        first.filter(|_| !self.wanted())
    }
}

/// Returns a [`BadInput`] error from the function (the message names the flag and the fix).
macro_rules! refuse {
    ($($t:tt)*) => {
        return Err(BadInput(format!($($t)*)).into())
    };
}

/// Parses the command line and runs it.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let code = match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            // Bad input (a command line that cannot run, a bad sweep file) exits 2, as clap's
            // refusals and a bad scenario (`bad_input`); a blow-up (the preparation's, say) 3,
            // as a run's.
            let is = |f: fn(&(dyn std::error::Error + 'static)) -> bool| e.chain().any(f);
            if is(|c| c.is::<BadInput>()) {
                ExitCode::from(2)
            } else if is(|c| c.is::<crate::engine::diagnostics::Interrupted>()) {
                ExitCode::from(130)
            } else if is(|c| c.is::<crate::engine::diagnostics::Diagnosis>()) {
                ExitCode::from(3)
            } else {
                ExitCode::from(1)
            }
        }
    };
    if std::env::var_os("DEM_STATS").is_some() {
        #[cfg(feature = "recording")]
        eprintln!(
            "stats: recorder threads started {}, snapshots built {}",
            crate::watch::record::logger_threads_started(),
            crate::watch::record::snapshots_built()
        );
    }
    code
}

/// Runs a parsed command line: the table of contents of the program.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    let command = cli.command.unwrap_or_else(default_command);
    match command {
        Command::Check { scenario } if is_sweep(&scenario) => {
            let sweep = crate::experiments::sweep::load(&scenario)?;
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
            overwrite,
            record,
        } => {
            let scenario = match Scenario::load(&scenario) {
                Ok(s) => s,
                Err(e) => return Ok(bad_input(&e)),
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
            let _claim = output::claim(&out, start)?;
            let cache = prep_cache.unwrap_or_else(|| biaxial::default_cache(&out));
            if scenario.spec.biaxial.is_some() {
                output::check_writable_dir(&cache, "--prep-cache")?;
            }
            let mut recorder = recorder::start(&record, &scenario)?;
            let code = if scenario.spec.biaxial.is_some() {
                pool.install(|| {
                    run_biaxial(&scenario, &out, &cache, resume.as_deref(), recorder.watch())
                })
            } else {
                pool.install(|| run_headless(&scenario, &out, recorder.watch()))
            };
            recorder.finish(&record)?;
            code
        }
        Command::View {
            target,
            save,
            prep_cache,
            threads,
            screenshot,
            screenshot_after,
        } => view(
            &target,
            save,
            prep_cache,
            threads,
            screenshot.map(|p| (p, screenshot_after)),
        ),
        Command::Sweep {
            sweep,
            out,
            shard,
            threads,
        } => {
            let sweep = crate::experiments::sweep::load(&sweep)?;
            let stop = install_ctrlc();
            let pool = thread_pool(threads)?;
            let report = pool.install(|| crate::experiments::sweep::run(&sweep, &out, None, shard, &stop))?;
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
            let table = pool.install(|| crate::experiments::paper::run(&scenarios, &out, &stop))?;
            print!("{table}");
            eprintln!(
                "wrote {}/agreement.md; figures in {}/<sweep>/*.png",
                out.display(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Study { which, out } => {
            match which {
                StudyKind::Accuracy => {
                    let table = crate::experiments::study::run_accuracy(&out, &install_ctrlc())?;
                    print!("{table}");
                    eprintln!(
                        "wrote {0}/accuracy.md, accuracy.json, accuracy.png, work_precision.png",
                        out.display()
                    );
                }
                StudyKind::Stability => {
                    let table = crate::experiments::study::run_stability(&out, &install_ctrlc())?;
                    print!("{table}");
                    eprintln!("wrote {}/stability.md", out.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Bench {
            n,
            threads,
            steps,
            law,
            record_every,
            repeat,
            pair_loop,
            packing_out,
        } => {
            use crate::engine::fast::encoding::Encoding;
            if let Some(path) = &packing_out {
                let [n] = n[..] else {
                    refuse!(
                        "--packing-out writes one packing: give one --n (got {})",
                        n.len()
                    );
                };
                crate::experiments::bench::write_packing(n, path, &install_ctrlc())?;
            }
            let kernels = Kernels::at_most(pair_loop.unwrap_or(Encoding::Avx512));
            eprintln!("pair loop: {:?}", kernels.encoding);
            let stop = install_ctrlc();
            run_bench(&n, &threads, steps, &law, record_every, repeat, kernels, &stop)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// Without a command: the debugger on the default scenario when a window can open, else the
/// same scenario recorded headless to an .rrd (and how to open it).
fn default_command() -> Command {
    #[cfg(feature = "viewer")]
    if crate::viewer::window::has_display() {
        eprintln!("no command given: opening the debugger on {DEFAULT_SCENARIO} (`dem view {DEFAULT_SCENARIO}`; see `dem --help`)");
        return Command::View {
            target: DEFAULT_SCENARIO.into(),
            save: None,
            prep_cache: None,
            threads: None,
            screenshot: None,
            screenshot_after: 20.0,
        };
    }
    let rrd = PathBuf::from(DEFAULT_RECORDING);
    if cfg!(feature = "viewer") {
        eprintln!(
            "no display: recording {DEFAULT_SCENARIO} headless to {} instead of opening a window",
            rrd.display()
        );
    } else {
        eprintln!(
            "this dem has no viewer built in: recording {DEFAULT_SCENARIO} headless to {}",
            rrd.display()
        );
    }
    eprintln!("  open it afterwards with `dem view {0}` on a machine with a display, or `rerun {0}` (pip install rerun-sdk==0.36.3)", rrd.display());
    Command::Run {
        scenario: DEFAULT_SCENARIO.into(),
        out: "out/biaxial".into(),
        threads: None,
        resume: None,
        prep_cache: None,
        // The main job is run again and again: each run replaces the last one's files.
        overwrite: true,
        record: RecordArgs {
            save: cfg!(feature = "recording").then_some(rrd),
            ..RecordArgs::default()
        },
    }
}

/// Where the main command records when there is no display.
pub const DEFAULT_RECORDING: &str = "out/biaxial/biaxial.rrd";

/// A sweep file has a top-level `base` key.
fn is_sweep(path: &Path) -> bool {
    output::read_input(path, "scenario file")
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
        check_threads(t)?;
        b = b.num_threads(t);
    }
    b.build().context("cannot start the worker threads")
}

/// Refuses a `--threads` of 0 or far beyond the cores. Results are the same for any count, but
/// the sweeps' helpers spin between steps: far more threads than cores only wait for each
/// other (10 000 on two cores took minutes for what one thread does in 0.1 s).
fn check_threads(t: usize) -> anyhow::Result<()> {
    if t == 0 {
        refuse!("--threads 0\n  fix: give 1 or more (the number of free cores)");
    }
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    let most = (8 * cores).max(64);
    if t > most {
        refuse!("--threads {t}: this machine has {cores} cores, and more threads than cores only wait for each other\n  fix: give --threads {cores} (at most {most})");
    }
    Ok(())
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
                crate::model::contact::reduced_radius(p.radius[a], p.radius[b]),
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

fn view(
    target: &Path,
    save: Option<PathBuf>,
    prep_cache: Option<PathBuf>,
    threads: Option<usize>,
    screenshot: Option<(PathBuf, f64)>,
) -> anyhow::Result<ExitCode> {
    #[cfg(not(feature = "viewer"))]
    {
        let _ = (target, save, prep_cache, threads, screenshot);
        anyhow::bail!("this `dem` was built without the viewer: rebuild with default features (`cargo build --release`), or record with `dem run SCENARIO --save FILE.rrd` and open it in `rerun`")
    }
    #[cfg(feature = "viewer")]
    {
        use crate::viewer::window::{self as ui, Screenshot, Source};
        anyhow::ensure!(
            ui::has_display(),
            "no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset)\n  fix: record headless with `dem run {} --save out/run.rrd`, then open the file where there is a display",
            target.display()
        );
        let is_rrd = target.extension().is_some_and(|e| e == "rrd");
        if let Some((path, _)) = &screenshot {
            writable(path, "--screenshot")?;
        }
        let source = if is_rrd {
            ui::check_recording(target).map_err(|e| BadInput(format!("{e:#}")))?;
            if save.is_some() || prep_cache.is_some() {
                refuse!("--save and --prep-cache apply to scenarios, not to a recording\n  fix: drop them: a recording is replayed as it was saved");
            }
            Source::Recording(target.to_owned())
        } else {
            let scenario = match Scenario::load(target) {
                Ok(s) => s,
                Err(e) => return Ok(bad_input(&e)),
            };
            if let Some(p) = &save {
                writable(p, "--save")?;
            }
            Source::Scenario {
                scenario: Box::new(scenario),
                cache: prep_cache.unwrap_or_else(|| PathBuf::from("out/preparations")),
                save,
            }
        };
        if let Some(t) = threads {
            check_threads(t)?;
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build_global()
                .ok();
        }
        let interrupted = ui::view(
            source,
            screenshot.map(|(path, after)| Screenshot { path, after }),
            install_ctrlc(),
        )?;
        if interrupted {
            eprintln!("interrupted (Ctrl-C): the window closed, the recording (if any) flushed");
            return Ok(ExitCode::from(130));
        }
        Ok(ExitCode::SUCCESS)
    }
}

/// Checks before a long wait that `path` can be written (its folder made, the file created and
/// removed again), naming `flag` if not.
#[cfg(feature = "recording")]
fn writable(path: &Path, flag: &str) -> anyhow::Result<()> {
    let fail = |e: std::io::Error| {
        BadInput(format!(
            "{flag} {}: cannot write there: {e}\n  fix: give {flag} a file path in a folder that can be written",
            path.display()
        ))
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // "File exists" is what the system says of a folder asked for inside a file.
        if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
            let e = format!("{} is a file, not a folder", file.display());
            return Err(fail(std::io::Error::other(e)).into());
        }
        std::fs::create_dir_all(dir).map_err(fail)?;
    }
    let existed = path.exists();
    std::fs::OpenOptions::new()
        .append(true)
        .create(true)
        .open(path)
        .map_err(fail)?;
    if !existed {
        let _ = std::fs::remove_file(path);
    }
    Ok(())
}

/// Why a run ended.
enum End {
    Done,
    Interrupted,
    BlewUp(Diagnosis),
}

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
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(s.steps),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let context = monitor::Context {
        phase: monitor::Phase::Run,
        reference: None,
    };
    watch.event(
        &world,
        monitor::Level::Info,
        &format!("run: {} steps of {:e} s", s.steps, s.dt),
    );
    watch.frame(&world, &context);
    let mut warned = false;
    let end = loop {
        match world.check_health(ENERGY_TOLERANCE) {
            Ok(e) => series.row(&world, &e).context("cannot write series.csv")?,
            Err(d) => break End::BlewUp(d),
        }
        if !warned {
            if let Some(w) = crate::engine::health::multi_contact_warning(&world, s.dt_critical) {
                bar.suspend(|| eprintln!("warning: {w}"));
                watch.event(&world, monitor::Level::Warning, &w);
                warned = true;
            }
        }
        if world.step >= s.steps {
            break End::Done;
        }
        if stop.load(Ordering::SeqCst) {
            break End::Interrupted;
        }
        let chunk = s.output_every.min(s.steps - world.step);
        match monitor::run(&mut world, chunk, watch, &context, &stop) {
            Ok(true) => {}
            Ok(false) => break End::Interrupted,
            Err(d) => break End::BlewUp(d),
        }
        bar.set_position(world.step);
    };
    bar.finish_and_clear();
    watch.frame(&world, &context);
    match &end {
        End::Done => watch.event(&world, monitor::Level::Info, "run: done"),
        End::Interrupted => watch.event(&world, monitor::Level::Warning, "interrupted (Ctrl-C)"),
        End::BlewUp(d) => watch.event(&world, monitor::Level::Error, &format!("blew up: {d}")),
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

/// The process's stop flag, set by the first Ctrl-C or SIGTERM (the handler is installed on the
/// first call; every call returns the same flag).
pub(crate) fn install_ctrlc() -> Arc<AtomicBool> {
    static STOP: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    STOP.get_or_init(install_handler).clone()
}

fn install_handler() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // Ignore install errors (a handler may already exist, e.g. inside a test harness). The first
    // Ctrl-C (or SIGTERM) sets the flag — a run stops at the next step boundary, the debugger's
    // window closes, every output flushed; a second one exits at once, for whatever still waits
    // after it (a viewer that takes no frames).
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("interrupted twice: exiting now (outputs already written are complete; the last ones may not be)");
            std::process::exit(130);
        }
    });
    stop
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

fn run_bench(
    ns: &[usize],
    threads: &[usize],
    steps: u64,
    laws: &[BenchLaw],
    record_every: Option<u64>,
    repeat: usize,
    kernels: Kernels,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    println!(
        "{:<26} {:>9} {:>7} {:>8} {:>12} {:>8} {:>10} {:>8} {:>14} {:>8}{}",
        "law",
        "N",
        "threads",
        "steps",
        "ns/(p·step)",
        "median",
        "contacts/p",
        "rebuilds",
        "rebuild ns/p",
        "B/p",
        if record_every.is_some() {
            "  recording: ns/(p·step)  cost  frames (dropped)"
        } else {
            ""
        }
    );
    for &law in laws {
        for &n in ns {
            // Keep each measurement to roughly 2·10⁸ particle-steps at most.
            let steps = steps.min((2e8 / n as f64) as u64).max(100);
            for &t in threads {
                let pool = thread_pool(Some(t))?;
                let (timing, bytes) = pool.install(|| -> anyhow::Result<_> {
                    let before = resident_bytes();
                    let mut world = bench::bench_world_until(n, law, stop)?;
                    world.kernels = kernels;
                    let timing = bench::time_steps_repeated(
                        &mut world,
                        steps,
                        repeat,
                        &mut crate::watch::Unwatched,
                        stop,
                    )?;
                    // The world's memory: resident set now less before it was built.
                    Ok((timing, resident_bytes().saturating_sub(before)))
                })?;
                let recorded = match record_every {
                    Some(k) => {
                        let (t, frames) =
                            pool.install(|| bench_recording(n, law, steps, k, repeat, kernels, stop))?;
                        format!(
                            "  {:>12.1} {:>+6.1} %  {} ({})",
                            t.ns_per_particle_step,
                            100.0 * (t.ns_per_particle_step / timing.ns_per_particle_step - 1.0),
                            frames.0,
                            frames.1
                        )
                    }
                    None => String::new(),
                };
                println!(
                    "{:<26} {:>9} {:>7} {:>8} {:>12.1} {:>8.1} {:>10.2} {:>8} {:>14.0} {:>8.0}{recorded}",
                    format!("{law:?}"),
                    timing.particles,
                    timing.threads,
                    timing.steps,
                    timing.ns_per_particle_step,
                    timing.ns_median,
                    timing.contacts_per_particle,
                    timing.neighbour_builds,
                    timing.ns_per_particle_rebuild,
                    bytes as f64 / timing.particles as f64
                );
            }
        }
    }
    Ok(())
}

/// The process's resident memory, bytes (Linux `/proc/self/status`; 0 elsewhere).
fn resident_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(0, |kib| kib * 1024)
}

/// Times the bench scene recorded every `k` steps to a scratch .rrd: (timing, (sent, dropped)).
fn bench_recording(
    n: usize,
    law: BenchLaw,
    steps: u64,
    k: u64,
    repeat: usize,
    kernels: Kernels,
    stop: &AtomicBool,
) -> anyhow::Result<(bench::Timing, (u64, u64))> {
    #[cfg(feature = "recording")]
    {
        use crate::io::scenario::{Cadence, Display};
        use crate::watch::record::{Options, Recorder, Sink};
        let mut world = bench::bench_world_until(n, law, stop)?;
        world.kernels = kernels;
        let path = std::env::temp_dir().join(format!("dem-bench-{}-{n}.rrd", std::process::id()));
        let options = Options {
            sinks: vec![Sink::Save(path.clone())],
            cadence: Cadence::Steps(k),
            display: Display {
                colour: crate::io::scenario::ColourField::NonAffine,
                contacts: true,
                contact_force_min: 0.0,
                strain_radius: 3.0,
            },
            queue: crate::io::scenario::RecordingSpec::default().queue,
        };
        let mut rec = Recorder::start_named(&options, "bench", "`dem bench` scene", &world)?;
        let t = bench::time_steps_repeated(&mut world, steps, repeat, &mut rec, stop);
        let report = rec.finish()?;
        let t = t?;
        let _ = std::fs::remove_file(&path);
        Ok((t, (report.frames_sent, report.frames_dropped)))
    }
    #[cfg(not(feature = "recording"))]
    {
        let _ = (n, law, steps, k, repeat, kernels, stop);
        anyhow::bail!("this `dem` was built without recording (default features include it)")
    }
}

/// The recorder of a `dem run`, when one is asked for (and built in).
mod recorder {
    use super::RecordArgs;
    use crate::watch::{Monitor, Unwatched};
    use crate::io::scenario::Scenario;

    /// A recording in progress, or none.
    pub struct Maybe {
        #[cfg(feature = "recording")]
        inner: Option<crate::watch::record::Recorder>,
        unwatched: Unwatched,
    }

    impl Maybe {
        /// The monitor the run loops see.
        pub fn watch(&mut self) -> &mut dyn Monitor {
            #[cfg(feature = "recording")]
            if let Some(r) = self.inner.as_mut() {
                return r;
            }
            &mut self.unwatched
        }

        /// Flushes the recording and says where it is.
        pub fn finish(self, args: &RecordArgs) -> anyhow::Result<()> {
            #[cfg(feature = "recording")]
            if let Some(r) = self.inner {
                let report = r.finish().with_context(|| match &args.save {
                    Some(p) => format!(
                        "the recording {} is incomplete: writing it failed (a full disk?)\n  fix: free space on its disk or give --save a file on another one; the run's CSV files are complete",
                        p.display()
                    ),
                    None => "the recording could not be handed to the viewer in full\n  fix: record with --save FILE.rrd and open it afterwards; the run's CSV files are complete".into(),
                })?;
                let to = match &args.save {
                    Some(p) => format!("{} (open it with `rerun {}`)", p.display(), p.display()),
                    None => "the viewer".into(),
                };
                eprintln!(
                    "recorded {} frames to {to}{}",
                    report.frames_sent,
                    if report.frames_dropped > 0 {
                        format!("; {} frames dropped because the recorder fell behind (record less often with --record-every)", report.frames_dropped)
                    } else {
                        String::new()
                    }
                );
            }
            let _ = args;
            Ok(())
        }
    }

    /// Starts the recorder `args` ask for.
    pub fn start(args: &RecordArgs, s: &Scenario) -> anyhow::Result<Maybe> {
        if !args.wanted() {
            return Ok(Maybe {
                #[cfg(feature = "recording")]
                inner: None,
                unwatched: Unwatched,
            });
        }
        #[cfg(not(feature = "recording"))]
        {
            let _ = s;
            anyhow::bail!("this `dem` was built without recording: rebuild with `cargo build --release --features recording` (on by default)")
        }
        #[cfg(feature = "recording")]
        {
            use crate::io::scenario::Cadence;
            use crate::watch::record::{Options, Recorder, Sink};
            let mut sinks = Vec::new();
            if let Some(p) = &args.save {
                super::writable(p, "--save")?;
                sinks.push(Sink::Save(p.clone()));
            }
            if let Some(url) = &args.connect {
                crate::watch::record::check_viewer(url).map_err(|e| super::BadInput(format!("{e:#}")))?;
            }
            if args.spawn {
                sinks.push(Sink::Spawn);
            }
            if let Some(url) = &args.connect {
                sinks.push(Sink::Connect(url.clone()));
            }
            let mut options = Options::from_scenario(s, sinks);
            if let Some(k) = args.record_every {
                options.cadence = Cadence::Steps(k);
            }
            if let Some(t) = args.record_dt {
                options.cadence = Cadence::Time(t);
            }
            if let Some(c) = args.colour {
                options.display.colour = c;
            }
            let world = s.world();
            Ok(Maybe {
                inner: Some(Recorder::start(&options, s, &world)?),
                unwatched: Unwatched,
            })
        }
    }
}
