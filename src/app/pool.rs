//! The worker threads of a command (`--threads`).

use anyhow::Context;

pub(crate) fn thread_pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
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
pub(crate) fn check_threads(t: usize) -> anyhow::Result<()> {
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
