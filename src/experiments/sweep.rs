//! Sweeps: many biaxial runs that differ in p, μ, kc (or the loading period), run in parallel
//! (rayon across runs), optionally one share at a time (`--shard K/N`) for batch systems, then
//! fitted: Mohr circles at peak, the flow function, macroscopic friction angle and cohesion.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use anyhow::Context;
use rayon::prelude::*;
use serde::Deserialize;

use crate::experiments::biaxial;
use crate::experiments::sweep_runs::{apply, bad_run_name, overridden, RUN_KEYS};
pub use crate::experiments::sweep_runs::{
    flat_set, read_band_rows, read_rows, RunSpec, SWEEP_OUTPUTS,
};
use crate::io::error::BadInput;
use crate::io::scenario::{Scenario, ScenarioSpec};
use crate::measure::analysis::{self, Summary};
use crate::measure::ensemble::{Fits, Group};
use crate::model::contact::NormalModel;
use crate::model::units::short_numbers;

/// A sweep file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// Free text.
    #[serde(default)]
    pub title: String,
    /// The biaxial scenario the runs modify, relative to the sweep file.
    pub base: PathBuf,
    /// Realisations of every run: each [[run]] becomes `seeds` runs named `<name>-s01` … that
    /// differ only in the seed of the particle placement (the run's `seed`, or the base's, then
    /// the next ones). Default 1: the run as written. `--seeds` overrides it.
    pub seeds: Option<u32>,
    /// A sensitivity study: the `group` every other group is compared with. The sweep then also
    /// writes `sensitivity.md` and `tornado.png`: Δφ, Δc (bootstrap over seeds of both groups)
    /// and Δ dilatancy (matched pressures) of each group against this one.
    pub reference: Option<String>,
    /// The runs.
    #[serde(rename = "run")]
    pub runs: Vec<RunSpec>,
}

/// A loaded sweep: its runs as checked scenarios.
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// Parsed file.
    pub spec: SweepSpec,
    /// One scenario per run, in file order.
    pub scenarios: Vec<Scenario>,
    /// Per run (of `spec.runs`, after the expansion into seeds), the name of the [[run]] it
    /// realises: the point of the sweep whose statistics it enters.
    pub points: Vec<String>,
    /// Per run, the `group` of its [[run]] ("" when none: grouped by μ and kc).
    pub groups: Vec<String>,
}

/// The most realisations a sweep's point may have.
pub const MAX_SEEDS: u32 = 1000;

/// Reads a sweep file and checks every run's scenario.
pub fn load(path: &Path) -> anyhow::Result<Sweep> {
    load_with_seeds(path, None)
}

/// [`load`], with `seeds` realisations of every run when given (`--seeds`, over the file's).
pub fn load_with_seeds(path: &Path, seeds: Option<u32>) -> anyhow::Result<Sweep> {
    // Every error here is the sweep file's (or its base's): bad input.
    read(path, seeds).map_err(|e| BadInput(format!("{e:#}")).into())
}

/// `path:line: message` of a TOML error (the line of its span, when it has one).
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!("{}:{line}: {}", path.display(), short_numbers(e.message()))
        }
        None => format!("{}: {}", path.display(), short_numbers(e.message())),
    }
}

fn read(path: &Path, seeds_flag: Option<u32>) -> anyhow::Result<Sweep> {
    let text = crate::io::output::read_input(path, "sweep file")?;
    let mut spec: SweepSpec = toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}\n  fix: a sweep file has `base = \"biaxial.toml\"` and [[run]] tables with name and any of pressure, mu, kc, period, final_strain, seed, group, set (docs/cli.md, \"Sweep files\")", toml_error(path, &text, &e)))?;
    anyhow::ensure!(
        !spec.runs.is_empty(),
        "{}: no [[run]] tables: nothing to sweep\n  fix: add [[run]] tables, each with a name and any of pressure, mu, kc, period, final_strain, seed",
        path.display()
    );
    let base = path.parent().unwrap_or(Path::new(".")).join(&spec.base);
    let base_text = crate::io::output::read_input(&base, "scenario file")
        .with_context(|| format!("{}: field `base`", path.display()))?;
    let base_spec: ScenarioSpec = toml::from_str(&base_text)
        .map_err(|e| anyhow::anyhow!("{}", toml_error(&base, &base_text, &e)))?;
    let base_table: toml::Table = toml::from_str(&base_text)
        .map_err(|e| anyhow::anyhow!("{}", toml_error(&base, &base_text, &e)))?;
    anyhow::ensure!(
        base_spec.biaxial.is_some(),
        "{}: base {} has no [biaxial] section\n  fix: a sweep varies a biaxial test",
        path.display(),
        base.display()
    );
    let err = |field: &str, problem: String, fix: &str| {
        let line =
            crate::io::scenario::line_of(&text, field).map_or(String::new(), |l| format!(":{l}"));
        anyhow::anyhow!(
            "{}{line}: field `{field}`: {problem}\n  fix: {fix}",
            path.display()
        )
    };
    let seeds = seeds_flag.or(spec.seeds).unwrap_or(1);
    if !(1..=MAX_SEEDS).contains(&seeds) {
        let problem = format!("seeds = {seeds}: a point needs 1 to {MAX_SEEDS} realisations");
        let fix = "give seeds (or --seeds) between 1 and 1000; 4 give φ to about ±1° at 1950 disks";
        return Err(match seeds_flag {
            Some(_) => anyhow::anyhow!("--seeds {seeds}: {problem}\n  fix: {fix}"),
            None => err("seeds", problem, fix),
        });
    }
    let base_seed = base_spec.particles.generate.as_ref().map_or(0, |g| g.seed);
    let mut scenarios = Vec::new();
    let mut points = Vec::new();
    let mut groups = Vec::new();
    let mut expanded = Vec::new();
    for (k, run) in spec.runs.iter().enumerate() {
        let field = format!("run[{k}].name");
        if let Some(problem) = bad_run_name(&run.name) {
            return Err(err(&field, format!("name = \"{}\" {problem}", run.name), "name each run with a plain folder name: letters, digits, - _ . (e.g. \"p100\"), at most 64 characters"));
        }
        if spec.runs[..k].iter().any(|o| o.name == run.name) {
            return Err(err(
                &field,
                format!("two runs are named \"{}\"", run.name),
                "give each run its own name (it is the run's folder)",
            ));
        }
        for r in 0..seeds {
            let mut run = run.clone();
            if seeds > 1 {
                run.name = format!("{}-s{:02}", run.name, r + 1);
                run.seed = Some(run.seed.unwrap_or(base_seed).wrapping_add(r as u64));
                if let Some(problem) = bad_run_name(&run.name) {
                    return Err(err(
                        &field,
                        format!("the realisation's name \"{}\" {problem}", run.name),
                        "shorten the run's name (a realisation appends -s01 …)",
                    ));
                }
                if expanded
                    .iter()
                    .chain(spec.runs.iter())
                    .any(|o: &RunSpec| o.name == run.name)
                {
                    return Err(err(
                        &field,
                        format!(
                            "the realisation \"{}\" has the name of another run",
                            run.name
                        ),
                        "rename the run that ends in -sNN",
                    ));
                }
            }
            let mut s = match &run.set {
                None => base_spec.clone(),
                Some(set) => overridden(&base_table, set).map_err(|(key, problem)| {
                    err(
                        &format!("run[{k}].set"),
                        format!("`{key}`: {problem}"),
                        "name scenario fields by their section, e.g. \"contact.kt\" = 1e5 or \"biaxial.wall_mass\" = 2e-4 (docs/cli.md, \"Sweep files\"); pressure, mu, kc, period, final_strain and seed are the run's own keys",
                    )
                })?,
            };
            apply(&mut s, &run);
            let scenario = Scenario::from_spec(&base, &base_text, s).map_err(|e| {
                // A value the run sets is the run's: its line in the sweep file.
                let key = RUN_KEYS
                    .iter()
                    .find(|(_, f)| *f == e.field)
                    .map(|(k, _)| *k);
                let in_set = (run.set.iter().flat_map(flat_set)).any(|(f, _)| f == e.field);
                match key.filter(|key| {
                    crate::io::scenario::line_of(&text, &format!("run[{k}].{key}")).is_some()
                }) {
                    Some(key) => err(&format!("run[{k}].{key}"), e.problem.clone(), &e.fix),
                    None if in_set => err(
                        &format!("run[{k}].set"),
                        format!("`{}`: {}", e.field, e.problem),
                        &e.fix,
                    ),
                    None => anyhow::anyhow!("run \"{}\" of {}: {e}", run.name, path.display()),
                }
            })?;
            scenarios.push(scenario);
            points.push(spec.runs[k].name.clone());
            groups.push(run.group.clone().unwrap_or_default());
            expanded.push(run);
        }
    }
    if let Some(r) = &spec.reference {
        if !groups.contains(r) {
            return Err(err(
                "reference",
                format!("reference = \"{r}\" is no run's group"),
                "name the group the others are compared with, e.g. reference = \"base\" and group = \"base\" in its [[run]] tables",
            ));
        }
    }
    spec.runs = expanded;
    spec.seeds = Some(seeds);
    Ok(Sweep {
        path: path.to_path_buf(),
        spec,
        scenarios,
        points,
        groups,
    })
}

/// Which runs a shard `k/n` (1-based k) takes: every n-th, starting at k − 1.
pub fn shard_members(count: usize, shard: Option<(usize, usize)>) -> Vec<usize> {
    match shard {
        None => (0..count).collect(),
        Some((k, n)) => (0..count).filter(|i| i % n == k - 1).collect(),
    }
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (k, n) = s.split_once('/').ok_or("--shard takes K/N, e.g. 1/4")?;
    let (k, n): (usize, usize) = (
        k.parse().map_err(|_| "K is not a number")?,
        n.parse().map_err(|_| "N is not a number")?,
    );
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {k}/{n}: need 1 ≤ K ≤ N"));
    }
    Ok((k, n))
}

/// What a sweep call did.
pub struct Report {
    /// Runs finished by this call.
    pub ran: Vec<String>,
    /// Runs already done before.
    pub skipped: Vec<String>,
    /// Runs of the sweep still missing (other shards).
    pub missing: Vec<String>,
    /// The fits, when every run is done.
    pub fits: Option<Fits>,
}

/// Runs the pending runs of the shard into `out/<name>/`, then fits when all runs are done.
/// Preparations are cached in `cache` (default `out/preparations`).
pub fn run(
    sweep: &Sweep,
    out: &Path,
    cache: Option<&Path>,
    shard: Option<(usize, usize)>,
    stop: &AtomicBool,
) -> anyhow::Result<Report> {
    let members = shard_members(sweep.spec.runs.len(), shard);
    run_members(sweep, out, cache, &members, true, stop)
}

/// Runs the pending ones of the runs `members` (indices into the sweep's runs) into
/// `out/<name>/`, then, with `fit`, fits when all runs of the sweep are done.
pub fn run_members(
    sweep: &Sweep,
    out: &Path,
    cache: Option<&Path>,
    members: &[usize],
    fit_when_done: bool,
    stop: &AtomicBool,
) -> anyhow::Result<Report> {
    let cache = cache
        .map(Path::to_path_buf)
        .unwrap_or_else(|| out.join("preparations"));
    // The folders first: a sweep that cannot write its results must not compute them first.
    crate::io::output::create_out(out)?;
    crate::io::output::check_writable_dir(&cache, "the preparation cache")?;
    let names: Vec<&str> = sweep.spec.runs.iter().map(|r| r.name.as_str()).collect();
    let done = |k: usize| read_summary(&out.join(names[k])).is_ok();
    let (pending, skipped): (Vec<usize>, Vec<usize>) = members.iter().partition(|&&k| !done(k));
    // Each pending run's folder is this call's until it ends (a shard or a second sweep that
    // reaches for it is refused); what an interrupted run left there is replaced.
    let _claims = pending
        .iter()
        .map(|&k| {
            crate::io::output::claim(&out.join(names[k]), crate::io::output::Start::Overwrite)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // 1. Preparations, one per distinct key, in parallel.
    let mut keys: Vec<(String, usize)> = pending
        .iter()
        .map(|&k| (biaxial::preparation_key(&sweep.scenarios[k]), k))
        .collect();
    keys.sort();
    keys.dedup_by(|a, b| a.0 == b.0);
    keys.par_iter()
        .try_for_each(|&(_, k)| biaxial::prepared(&sweep.scenarios[k], &cache, stop).map(|_| ()))?;
    // 2. Loadings, in parallel.
    let results: Vec<anyhow::Result<(usize, biaxial::End)>> = pending
        .par_iter()
        .map(|&k| {
            Ok((
                k,
                biaxial::run(
                    &sweep.scenarios[k],
                    &out.join(names[k]),
                    &cache,
                    None,
                    stop,
                    false,
                )?,
            ))
        })
        .collect();
    let mut ran = Vec::new();
    for r in results {
        let (k, end) = r?;
        match end {
            biaxial::End::Done(_) => ran.push(names[k].to_string()),
            // Exit 130: the runs done are kept, the same command finishes the sweep.
            biaxial::End::Interrupted => {
                return Err(
                    anyhow::Error::new(crate::engine::diagnostics::Interrupted).context(format!(
                    "interrupted during run \"{}\"; run the same command again to finish the sweep",
                    names[k]
                )),
                )
            }
            biaxial::End::BlewUp(d) => anyhow::bail!("run \"{}\" blew up: {d}", names[k]),
        }
    }
    let missing: Vec<String> = (0..names.len())
        .filter(|&k| !done(k))
        .map(|k| names[k].to_string())
        .collect();
    let fits = if missing.is_empty() && fit_when_done {
        Some(fit(sweep, out)?)
    } else {
        None
    };
    Ok(Report {
        ran,
        skipped: skipped.iter().map(|&k| names[k].to_string()).collect(),
        missing,
        fits,
    })
}

/// The summary of the finished run in `dir` (an error naming the file when it is missing or
/// damaged: such a run is not done, and runs again).
fn read_summary(dir: &Path) -> anyhow::Result<Summary> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is damaged (a run cut short while writing it?): run the sweep again to redo that run",
            path.display()
        )
    })
}

/// Reads every run's summary and fits the (μ, kc) groups; writes `fits.json` and the plots.
pub fn fit(sweep: &Sweep, out: &Path) -> anyhow::Result<Fits> {
    use crate::measure::ensemble::{fit_interval, PointStats, Reading};
    let mut runs = Vec::new();
    for r in &sweep.spec.runs {
        // The curves read again by today's definitions (the peak's window, the dilatancy's).
        let dir = out.join(&r.name);
        let rows = read_rows(&dir.join("series.csv"))?;
        let mut summary = analysis::refreshed(&read_summary(&dir)?, &rows);
        if let Some(bands) = read_band_rows(&dir.join("series.csv"))? {
            summary = summary.with_bands(&rows, &bands);
        }
        runs.push((r.name.clone(), summary));
    }
    // The points, in file order, each with its realisations.
    let mut names: Vec<&str> = Vec::new();
    for p in &sweep.points {
        if !names.contains(&p.as_str()) {
            names.push(p);
        }
    }
    let of_point = |name: &str| -> Vec<(String, Summary)> {
        (sweep.points.iter().zip(&runs))
            .filter(|(p, _)| *p == name)
            .map(|(_, r)| r.clone())
            .collect()
    };
    let points: Vec<PointStats> = names
        .iter()
        .map(|n| PointStats::of(n, &of_point(n)))
        .collect();
    let mut groups: Vec<Group> = Vec::new();
    let mut circles_by_group: Vec<Vec<Vec<(f64, f64)>>> = Vec::new();
    let mut box_circles_by_group: Vec<Vec<Vec<(f64, f64)>>> = Vec::new();
    // The groups: the runs' own (in file order), then one per (μ, kc) of the ungrouped runs.
    let mut labels: Vec<&str> = Vec::new();
    for g in &sweep.groups {
        if !labels.contains(&g.as_str()) {
            labels.push(g);
        }
    }
    labels.sort_by_key(|l| l.is_empty());
    let k2 = (sweep.scenarios.first())
        .map(|s| match s.law.normal {
            NormalModel::Luding(l) => l.k2,
            NormalModel::Linear(l) => l.k,
        })
        .unwrap_or(1.0);
    for label in labels {
        let member = |k: usize| sweep.groups[k] == label;
        let mut keys: Vec<(f64, f64)> = (runs.iter().enumerate())
            .filter(|(k, _)| member(*k))
            .map(|(_, (_, s))| (s.mu, s.kc))
            .collect();
        keys.sort_by(|a, b| a.partial_cmp(b).unwrap());
        keys.dedup();
        for (mu, kc) in keys {
            let of = |k: usize| member(k) && runs[k].1.mu == mu && runs[k].1.kc == kc;
            let circles_of = |circle: fn(&Summary) -> (f64, f64)| -> Vec<Vec<(f64, f64)>> {
                (names.iter())
                    .map(|n| {
                        (0..runs.len())
                            .filter(|&k| of(k) && sweep.points[k] == *n)
                            .map(|k| circle(&runs[k].1))
                            .collect::<Vec<_>>()
                    })
                    .filter(|c| !c.is_empty())
                    .collect()
            };
            let by_point = circles_of(|s| (s.peak_sigma_xx, s.peak_sigma_zz));
            // A tangent needs two pressures: the realisations of one point scatter about one
            // circle, and a line through them is noise (a friction sweep at one p has no fit).
            if by_point.len() < 2 {
                continue;
            }
            // The other readings of each run's circle, fitted the same way, with their
            // difference to the main fit (paired by run); a summary older than one has none.
            let reading = |circles: &[Vec<(f64, f64)>]| -> Option<Reading> {
                if !circles
                    .iter()
                    .flatten()
                    .all(|&(lo, hi)| hi > lo && lo > 0.0)
                {
                    return None;
                }
                let flat: Vec<(f64, f64)> = circles.iter().flatten().copied().collect();
                let fit = analysis::mohr_coulomb(&flat)?;
                let (phi, c) =
                    crate::measure::sensitivity::bootstrap_difference(&by_point, circles);
                Some(Reading {
                    fit,
                    interval: fit_interval(circles),
                    minus_main_phi_95: phi,
                    minus_main_c_95: c,
                })
            };
            let box_circles = circles_of(|s| (s.peak_sigma_xx_box, s.peak_sigma_zz_box));
            let raw = reading(&circles_of(|s| (s.peak_sigma_xx_raw, s.peak_sigma_zz_raw)));
            let box_averaged = reading(&box_circles);
            let circles: Vec<(f64, f64)> = by_point.iter().flatten().copied().collect();
            let Some(fit) = analysis::mohr_coulomb(&circles) else {
                continue;
            };
            let mine: Vec<&PointStats> = (points.iter())
                .filter(|p| (0..runs.len()).any(|k| of(k) && sweep.points[k] == p.name))
                .collect();
            groups.push(Group {
                label: label.to_owned(),
                mu,
                kc,
                kc_over_k2: kc / k2,
                fit,
                interval: fit_interval(&by_point),
                raw,
                box_averaged,
                pressures: mine.iter().map(|p| p.pressure).collect(),
                dilatancy_slope: mine.iter().map(|p| p.dilatancy_slope).collect(),
            });
            circles_by_group.push(by_point);
            box_circles_by_group.push(box_circles);
        }
    }
    let sensitivity = match &sweep.spec.reference {
        Some(r) => crate::measure::sensitivity::sensitivity(
            r,
            &groups,
            &circles_by_group,
            &box_circles_by_group,
        ),
        None => Vec::new(),
    };
    let fits = Fits {
        title: sweep.spec.title.clone(),
        runs,
        groups,
        points,
        reference: sweep.spec.reference.clone(),
        sensitivity,
    };
    std::fs::write(out.join("fits.json"), serde_json::to_string_pretty(&fits)?)?;
    // The bands, each point beside its group's φ (the first group it is in).
    let phi_of = |p: &PointStats| {
        (fits.groups.iter())
            .find(|g| g.mu == p.mu && g.kc == p.kc && g.pressures.contains(&p.pressure))
            .map(|g| g.fit.friction_angle_deg)
    };
    let rows: Vec<_> = fits.points.iter().map(|p| (p, phi_of(p))).collect();
    std::fs::write(
        out.join("bands.md"),
        crate::measure::ensemble::band_table(&rows),
    )?;
    crate::experiments::sweep_figures::sweep_plots(out, &fits)?;
    if let Some(r) = &sweep.spec.reference {
        let base = fits.groups.iter().find(|g| &g.label == r);
        let table = crate::measure::sensitivity::table(r, base, &fits.sensitivity);
        std::fs::write(out.join("sensitivity.md"), table)?;
        crate::experiments::sweep_figures::tornado_plot(
            &out.join("tornado.png"),
            &fits.title,
            &fits.sensitivity,
        )?;
    }
    Ok(fits)
}
