//! The `dem` program: the command line ([`args`]) and what each command does. `main` parses and
//! calls [`run`], the table of contents; each command lives in a file of its own.
//!
//! Exit codes: 0 done; 1 I/O or internal error; 2 bad input (a scenario, sweep or restart file,
//! a flag's value, a path that cannot be used: each refusal names the file or flag and the fix);
//! 3 the simulation blew up (with a diagnosis); 130 interrupted by Ctrl-C or SIGTERM (outputs
//! complete up to the stop).

use std::process::ExitCode;

use clap::Parser;

use crate::engine::diagnostics::{Diagnosis, Interrupted};
use crate::io::error::BadInput;

/// Returns a [`BadInput`] error from the function (the message names the flag and the fix).
macro_rules! refuse {
    ($($t:tt)*) => {
        return Err(crate::io::error::BadInput(format!($($t)*)).into())
    };
}

pub mod args;
mod bench;
mod check;
mod interrupt;
mod pool;
mod recorder;
mod run;
mod view;

pub use args::{Cli, Command, RecordArgs, StudyKind, DEFAULT_RECORDING, DEFAULT_SCENARIO};
pub use check::check_report;
pub use interrupt::install_ctrlc;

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
            } else if is(|c| c.is::<Interrupted>()) {
                ExitCode::from(130)
            } else if is(|c| c.is::<Diagnosis>()) {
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
    match cli.command.unwrap_or_else(args::default_command) {
        Command::Check { scenario } => check::check(&scenario),
        Command::Run {
            scenario,
            out,
            threads,
            resume,
            prep_cache,
            overwrite,
            record,
        } => run::run(
            &scenario, &out, threads, resume, prep_cache, overwrite, &record,
        ),
        Command::View {
            target,
            save,
            prep_cache,
            threads,
            screenshot,
            screenshot_after,
            fit,
        } => view::view(
            &target,
            save,
            prep_cache,
            threads,
            screenshot.map(|p| (p, screenshot_after)),
            fit,
        ),
        Command::Sweep {
            sweep,
            out,
            shard,
            seeds,
            threads,
        } => run::sweep(&sweep, &out, shard, seeds, threads),
        Command::Paper {
            scenarios,
            out,
            seeds,
            figures,
            threads,
        } => run::paper(&scenarios, &out, seeds, figures, threads),
        Command::Study { which, out } => run::study(which, &out),
        Command::Bench {
            n,
            threads,
            steps,
            law,
            integrator,
            record_every,
            repeat,
            pair_loop,
            packing_out,
        } => bench::bench(
            &n,
            &threads,
            steps,
            (&law, &integrator),
            record_every,
            repeat,
            pair_loop,
            packing_out,
        ),
    }
}
