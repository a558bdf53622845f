//! The command line: every command, flag and value `dem` takes (clap).

use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};

use crate::experiments::bench::BenchLaw;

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
        /// A sweep's fits (its `fits.json`, or its output folder) for the Mohr plane.
        #[arg(long, value_name = "FITS")]
        fit: Option<PathBuf>,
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
        /// Realisations (seeds of the placement) of every run, over the file's `seeds`.
        #[arg(long, value_parser = at_least_one::<u32>)]
        seeds: Option<u32>,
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
        /// Realisations of every run, over the sweep files' `seeds`.
        #[arg(long, value_parser = at_least_one::<u32>)]
        seeds: Option<u32>,
        /// Only the five figure sweeps: the agreement table without the sensitivity, cohesion
        /// and size studies that explain its differences (about 1.8 h against 4.9 h on 2 cores).
        #[arg(long)]
        figures: bool,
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
        /// Integration schemes (comma separated): each case is timed under each.
        #[arg(long, value_delimiter = ',', default_value = "velocity-verlet")]
        integrator: Vec<crate::model::timestep::Integrator>,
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
        pair_loop: Option<PairLoop>,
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
    /// A sweep's fits (its `fits.json`, or its output folder): the Mohr plane draws the flow
    /// function fitted for the scenario's μ and kc beside the paper's line.
    #[arg(long, value_name = "FITS")]
    pub fit: Option<PathBuf>,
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
            ("--fit", self.fit.is_some()),
        ];
        let first = given.iter().find(|(_, set)| *set).map(|(flag, _)| *flag);
        first.filter(|_| !self.wanted())
    }
}

/// Without a command: the debugger on the default scenario when a window can open, else the
/// same scenario recorded headless to an .rrd (and how to open it).
pub(crate) fn default_command() -> Command {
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
            fit: None,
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
pub(crate) fn is_sweep(path: &Path) -> bool {
    crate::io::output::read_input(path, "scenario file")
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("base"))
}

/// `dem bench --pair-loop`: the machine code of the pair loop and the kicks, at best.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PairLoop {
    /// The scalar loop for baseline x86-64 (the reference kernels).
    Baseline,
    /// The scalar loop VEX-encoded.
    Avx2,
    /// Eight pairs at a time in AVX-512 registers.
    Avx512,
}

impl From<PairLoop> for crate::engine::fast::encoding::Encoding {
    fn from(p: PairLoop) -> Self {
        use crate::engine::fast::encoding::Encoding;
        match p {
            PairLoop::Baseline => Encoding::Baseline,
            PairLoop::Avx2 => Encoding::Avx2,
            PairLoop::Avx512 => Encoding::Avx512,
        }
    }
}
