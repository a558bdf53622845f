//! `dem bench`: ns per particle-step of the step on a jammed packing, per law, size and thread
//! count; the cost of recording.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crate::engine::fast::{encoding::Encoding, Kernels};
use crate::experiments::bench::{self, BenchLaw};
use crate::model::timestep::Integrator;

use super::interrupt::install_ctrlc;
use super::pool::thread_pool;

/// `dem bench`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn bench(
    n: &[usize],
    threads: &[usize],
    steps: u64,
    law: (&[BenchLaw], &[Integrator]),
    record_every: Option<u64>,
    repeat: usize,
    pair_loop: Option<super::args::PairLoop>,
    packing_out: Option<PathBuf>,
) -> anyhow::Result<std::process::ExitCode> {
    if let Some(path) = &packing_out {
        let [n] = n[..] else {
            refuse!(
                "--packing-out writes one packing: give one --n (got {})",
                n.len()
            );
        };
        bench::write_packing(n, path, &install_ctrlc())?;
    }
    let kernels = Kernels::at_most(pair_loop.map_or(Encoding::Avx512, Encoding::from));
    eprintln!("pair loop: {:?}", kernels.encoding);
    run_bench(
        n,
        threads,
        steps,
        law,
        record_every,
        repeat,
        kernels,
        &install_ctrlc(),
    )?;
    Ok(std::process::ExitCode::SUCCESS)
}

#[allow(clippy::too_many_arguments)]
fn run_bench(
    ns: &[usize],
    threads: &[usize],
    steps: u64,
    (laws, schemes): (&[BenchLaw], &[Integrator]),
    record_every: Option<u64>,
    repeat: usize,
    kernels: Kernels,
    stop: &AtomicBool,
) -> anyhow::Result<()> {
    println!(
        "{:<26} {:<15} {:>9} {:>7} {:>8} {:>12} {:>8} {:>10} {:>8} {:>14} {:>8}{}",
        "law",
        "integrator",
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
    for (&law, &scheme) in laws
        .iter()
        .flat_map(|l| schemes.iter().map(move |s| (l, s)))
    {
        for &n in ns {
            // Keep each measurement to roughly 2·10⁸ particle-steps at most.
            let steps = steps.min((2e8 / n as f64) as u64).max(100);
            for &t in threads {
                let pool = thread_pool(Some(t))?;
                let (timing, bytes) = pool.install(|| -> anyhow::Result<_> {
                    let before = resident_bytes();
                    let mut world = bench::bench_world_until(n, law, stop)?;
                    world.kernels = kernels;
                    world.settings.integrator = scheme;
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
                        let (t, frames) = pool
                            .install(|| bench_recording(n, law, steps, k, repeat, kernels, stop))?;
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
                    "{:<26} {:<15} {:>9} {:>7} {:>8} {:>12.1} {:>8.1} {:>10.2} {:>8} {:>14.0} {:>8.0}{recorded}",
                    format!("{law:?}"),
                    scheme.name(),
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
            fit: None,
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
