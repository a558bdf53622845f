//! The paper's biaxial test (§2.2–3.3; protocol in contact-model.md §5): frictionless isotropic
//! preparation, then loading with friction and cohesion, measured every output interval.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use serde::{Deserialize, Serialize};

use crate::measure::analysis::{self, Row, Summary};
use crate::model::contact::{ContactLaw, NormalModel};
use crate::engine::diagnostics::Diagnosis;
use crate::measure::box_state::{self as measure, BoxState};
use crate::watch::{self as monitor, Context, Level, Monitor, Phase, Reference, Unwatched};
use crate::experiments::prepare::{self, Compression};
use crate::io::restart;
use crate::io::scenario::{BiaxialSpec, Scenario};
use crate::model::walls::{WallControl, WallLength};
use crate::engine::world::World;

/// The loading's reference state and the rows measured so far (kept in restart files).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Loading {
    /// Box width at the start of loading, m.
    pub x0: f64,
    /// Box height at the start of loading, m.
    pub z0: f64,
    /// Time at the start of loading, s.
    pub t0: f64,
    /// Step at the start of loading.
    pub step0: u64,
    /// Area fraction after preparation.
    pub area_fraction_prepared: f64,
    /// Rows so far.
    pub rows: Vec<Row>,
    /// [`loading_key`] of the scenario that ran it (empty in restart files written before it
    /// was kept: not checked).
    #[serde(default)]
    pub scenario_key: String,
    /// The step at which the run that saved it blew up, if it did: such a state is not resumed.
    #[serde(default)]
    pub blew_up_at: Option<u64>,
}

impl Loading {
    /// The loading state saved with a restart file, checked against its world and the scenario
    /// resuming it: every refusal is bad input (exit 2) naming the file and the fix.
    fn from_restart(
        path: &Path,
        extra: Option<serde_json::Value>,
        w: &World,
        s: &Scenario,
    ) -> anyhow::Result<Loading> {
        use crate::io::error::BadInput;
        let bad = |what: String| -> anyhow::Error { BadInput(what).into() };
        let loading: Loading = extra
            .and_then(|v| serde_json::from_value(v).ok())
            .ok_or_else(|| bad(format!("{} holds no biaxial loading state\n  fix: resume with the restart.json of a biaxial run", path.display())))?;
        let positive = |v: f64| v > 0.0 && v.is_finite();
        if !(positive(loading.x0) && positive(loading.z0))
            || loading.step0 > w.step
            || !(loading.t0 <= w.time)
            || w.walls.len() != 4
        {
            return Err(bad(format!(
                "{}: field `experiment`: the loading's reference box ({} × {} m from step {}) does not fit its world (step {}, {} walls)\n  fix: the file is damaged or was edited: resume from an unedited restart.json, or run the scenario again",
                path.display(), loading.x0, loading.z0, loading.step0, w.step, w.walls.len()
            )));
        }
        if let Some(step) = loading.blew_up_at {
            return Err(bad(format!(
                "{}: the run that wrote it blew up at step {step}; resumed, it would start from the failed state\n  fix: mend what its diagnosis names (e.g. a smaller dt) and run again without --resume",
                path.display()
            )));
        }
        if !(loading.scenario_key.is_empty() || loading.scenario_key == loading_key(s)) {
            return Err(bad(format!(
                "{}: written by another scenario (or by this one before its particles, law, loading, time step or output interval changed)\n  fix: resume with the scenario that wrote it (only its duration may grow), or run this one without --resume",
                path.display()
            )));
        }
        Ok(loading)
    }
}

/// How a biaxial run ended.
#[derive(Debug)]
pub enum End {
    /// Loading finished; its summary.
    Done(Box<Summary>),
    /// Stopped by Ctrl-C; `restart.json` resumes it.
    Interrupted,
    /// Blew up.
    BlewUp(Diagnosis),
}

fn spec(s: &Scenario) -> &BiaxialSpec {
    s.spec.biaxial.as_ref().expect("a biaxial scenario")
}

/// Everything a preparation reads, and nothing else: [`prepared`] builds the world and the
/// compression from this value alone, and the cache key is the hash of it, so two scenarios
/// share a preparation exactly when they would compute the same one (gravity had been left out
/// of a hand-written key, and two runs that differed in it shared one packing).
#[derive(Clone, Debug, Serialize)]
pub struct PreparationInputs {
    /// The generated disks in the large box, at rest or with the gas speed of the scenario.
    pub particles: crate::model::particles::Particles,
    /// The box's four walls (frictionless, cohesionless), as the scenario builds them.
    pub walls: Vec<crate::model::walls::Wall>,
    /// The preparation's law: the scenario's normal law without cohesion, no friction.
    pub law: ContactLaw,
    /// Time step, gravity, skin, overlap limit (and the time step a diagnosis suggests).
    pub settings: crate::engine::world::Settings,
    /// The compression protocol: pressure, wall mass and damping, stages, relaxation criterion.
    pub compression: Compression,
}

/// The inputs of `s`'s preparation.
pub fn preparation_inputs(s: &Scenario) -> PreparationInputs {
    let b = spec(s);
    PreparationInputs {
        particles: s.particles.clone(),
        walls: s.walls.clone(),
        law: preparation_law(&s.law),
        settings: s.settings.clone(),
        compression: Compression {
            pressure: b.pressure,
            wall_mass: b.wall_mass,
            wall_damping: preparation_damping(s),
            fast_speed: 2.0,
            switch_fraction: 0.75,
            kinetic_ratio: b.relaxed_kinetic_ratio,
            stress_tolerance: 0.01,
            check_every: ((1e-3 / s.dt).round() as u64).max(1),
            max_steps: (b.preparation_max_time / s.dt).round() as u64,
        },
    }
}

/// A stable key of everything the preparation depends on: FNV-1a of the canonical JSON of its
/// [`PreparationInputs`], so runs that differ only in friction, cohesion or loading rate share
/// one preparation, and runs that differ in anything the preparation reads do not.
pub fn preparation_key(s: &Scenario) -> String {
    key_of(&preparation_inputs(s))
}

/// FNV-1a of `value`'s JSON with the key format's version.
fn key_of(value: &impl Serialize) -> String {
    let json = serde_json::json!({ "inputs": value, "version": 3 });
    fnv1a(&json.to_string())
}

/// A stable key of everything a loading's trajectory depends on but its length: the
/// preparation, the law, the loading (pressure, period, final strain, the side wall's mass and
/// damping), the settings (time step, gravity, skin, overlap limit) and the rows' interval. A
/// restart file is resumed only by a scenario of the same key (a longer `duration` continues
/// the loading).
pub fn loading_key(s: &Scenario) -> String {
    let b = spec(s);
    key_of(&serde_json::json!({
        "preparation": preparation_key(s),
        "law": s.law,
        "pressure": b.pressure, "period": b.period, "final_strain": b.final_strain,
        "wall_mass": b.wall_mass, "wall_damping": b.wall_damping,
        "settings": s.settings, "output_every": s.output_every,
    }))
}

/// FNV-1a of `text`, as 16 hex digits.
fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.bytes() {
        h ^= byte as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The preparation's law: the scenario's normal law without cohesion, no friction.
fn preparation_law(law: &ContactLaw) -> ContactLaw {
    ContactLaw {
        normal: law.normal.without_cohesion(),
        friction: None,
    }
}

/// The prepared (relaxed) packing: from `cache/prep-<key>.json` when present, else made by
/// frictionless, cohesionless isotropic compression at p and saved there.
/// A set `stop` ends it early with the error [`crate::engine::diagnostics::Interrupted`] (nothing is cached).
pub fn prepared(s: &Scenario, cache: &Path, stop: &AtomicBool) -> anyhow::Result<World> {
    prepared_watched(s, cache, &mut Unwatched, stop)
}

/// [`prepared`], with a monitor that sees the preparation (when it is not cached).
pub fn prepared_watched(
    s: &Scenario,
    cache: &Path,
    watch: &mut dyn Monitor,
    stop: &AtomicBool,
) -> anyhow::Result<World> {
    let path = cache.join(format!("prep-{}.json", preparation_key(s)));
    if path.exists() {
        let w = restart::load(&path)?;
        watch.event(
            &w,
            Level::Info,
            &format!("preparation: relaxed packing read from {}", path.display()),
        );
        return Ok(w);
    }
    let b = spec(s);
    // (The walls' explicit damping, γ Δt/m_w < 2, is checked with the scenario.)
    let inputs = preparation_inputs(s);
    let mut w = World::new(inputs.particles, inputs.walls, inputs.law, inputs.settings);
    let c = inputs.compression;
    watch.event(
        &w,
        Level::Info,
        &format!(
            "preparation: frictionless, cohesionless isotropic compression to p = {} N/m",
            b.pressure
        ),
    );
    let relaxed = prepare::compress_box(&mut w, &c, watch, stop).map_err(|d| {
        watch.event(&w, Level::Error, &format!("the preparation blew up: {d}"));
        // The diagnosis stays in the error, so that `dem` exits with 3 for it as for a loading's.
        anyhow::Error::new(d).context("the preparation blew up")
    })?;
    if relaxed.interrupted {
        watch.event(&w, Level::Warning, "preparation: interrupted (Ctrl-C)");
        return Err(crate::engine::diagnostics::Interrupted.into());
    }
    watch.event(
        &w,
        Level::Info,
        &format!(
            "preparation: relaxed after {} steps (kinetic/elastic energy {:.1e})",
            relaxed.steps, relaxed.kinetic_ratio
        ),
    );
    anyhow::ensure!(
        relaxed.converged,
        "{}: the preparation did not relax within biaxial.preparation_max_time = {} s (kinetic/elastic energy {:.2e}, wanted < {:.2e})\n  fix: raise preparation_max_time, or wall_damping for a calmer compression",
        s.path.display(),
        b.preparation_max_time,
        relaxed.kinetic_ratio,
        b.relaxed_kinetic_ratio
    );
    std::fs::create_dir_all(cache).map_err(|e| {
        anyhow::anyhow!(
            "cannot create the preparation cache {}: {e}\n  fix: give --prep-cache a folder that can be written (or leave it out: OUT/../preparations)",
            cache.display()
        )
    })?;
    restart::save(&w, &path)?;
    Ok(w)
}

/// The closing speed of the preparation's last stage, m/s (see `BiaxialSpec::preparation_speed`).
pub fn preparation_speed(s: &Scenario) -> f64 {
    spec(s).closing_speed()
}

/// The preparation's wall damping γ = p·L/speed with L the box side at area fraction 0.75, kg/s.
pub fn preparation_damping(s: &Scenario) -> f64 {
    spec(s).preparation_damping(s.particles.total_area())
}

/// Turns a prepared world into the start of loading: the scenario's law (friction, cohesion),
/// right wall at p, top wall on the cosine.
pub fn start_loading(mut w: World, s: &Scenario) -> (World, Loading) {
    let b = spec(s);
    w.law = s.law;
    // The loading runs under the scenario's settings: a preparation read from the cache was
    // made under the same ones (they are part of its key), and a world prepared another way (a
    // study's re-timed copy) keeps its clock through `set_dt`. (The cached world's gravity had
    // been kept.)
    if w.settings.dt != s.settings.dt {
        w.set_dt(s.settings.dt);
    }
    w.settings = s.settings.clone();
    let state = measure::measure_box(&w);
    w.set_wall_control(
        1,
        WallControl::Stress {
            pressure: b.pressure,
            mass: b.wall_mass,
            damping: b.wall_damping,
            length: WallLength::Between(2, 3),
        },
    );
    w.set_wall_control(
        3,
        WallControl::Cosine {
            travel: b.final_strain * state.height,
            period: b.period,
            start: w.time,
        },
    );
    let loading = Loading {
        x0: state.width,
        z0: state.height,
        t0: w.time,
        step0: w.step,
        area_fraction_prepared: state.area_fraction,
        rows: Vec::new(),
        scenario_key: loading_key(s),
        blew_up_at: None,
    };
    (w, loading)
}

/// The measured row of the current state.
pub fn row(w: &World, l: &Loading) -> (Row, BoxState) {
    let b = measure::measure_box(w);
    let (strain_xx, strain_zz, strain_v) = b.strains(l.x0, l.z0);
    let row = Row {
        time: w.time - l.t0,
        strain_zz,
        strain_xx,
        strain_v,
        sigma_xx_wall: b.wall_xx,
        sigma_zz_wall: b.wall_zz,
        sigma_xx: b.stress.xx,
        sigma_zz: b.stress.zz,
        sigma_xz: b.stress.xz,
    };
    (row, b)
}

const HEADER: &str = "step,time,strain_zz,strain_xx,strain_v,sigma_xx_wall,sigma_zz_wall,sigma_xx,sigma_zz,sigma_xz,sigma_1,sigma_2,sigma_kinetic_xx,sigma_kinetic_zz,area_fraction,coordination,kinetic_energy,rotational_energy,elastic_energy,width,height";

/// Peak inertial number of the loading, I = ε̇_max d̄ √(ρ/p), ε̇_max = final_strain·π/T.
pub fn inertial_number(s: &Scenario) -> f64 {
    let b = spec(s);
    let p = &s.particles;
    let d = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let rho = p.total_mass() / p.total_area();
    b.final_strain * std::f64::consts::PI / b.period * d * (rho / b.pressure).sqrt()
}

/// Runs (or resumes from `resume`) the biaxial test of `s` into `out`: `series.csv`,
/// `summary.json`, `final.csv`, `restart.json`. Preparations are cached in `cache`.
pub fn run(
    s: &Scenario,
    out: &Path,
    cache: &Path,
    resume: Option<&Path>,
    stop: &AtomicBool,
    progress: bool,
) -> anyhow::Result<End> {
    run_watched(s, out, cache, resume, stop, progress, &mut Unwatched)
}

/// [`run`], with a monitor that sees the preparation and the loading.
pub fn run_watched(
    s: &Scenario,
    out: &Path,
    cache: &Path,
    resume: Option<&Path>,
    stop: &AtomicBool,
    progress: bool,
    watch: &mut dyn Monitor,
) -> anyhow::Result<End> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let series_path = out.join("series.csv");
    let (mut w, mut loading, mut series) = match resume {
        Some(path) => {
            let (w, extra) = restart::load_with(path)?;
            let loading = Loading::from_restart(path, extra, &w, s)?;
            belongs_together(s, out, &w, &loading)?;
            let series = std::fs::OpenOptions::new()
                .append(true)
                .open(&series_path)
                .with_context(|| {
                    format!(
                        "cannot append to {}\n  fix: give --out the folder of the run being resumed (the one holding its series.csv and restart.json)",
                        series_path.display()
                    )
                })?;
            (w, loading, std::io::BufWriter::new(series))
        }
        None => {
            let (w, loading) = start_loading(prepared_watched(s, cache, watch, stop)?, s);
            let mut series = std::io::BufWriter::new(
                std::fs::File::create(&series_path).with_context(|| cannot_write(&series_path))?,
            );
            writeln!(series, "{HEADER}").with_context(|| cannot_write(&series_path))?;
            (w, loading, series)
        }
    };
    let total = s.steps;
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(total),
        if progress {
            indicatif::ProgressDrawTarget::stderr()
        } else {
            indicatif::ProgressDrawTarget::hidden()
        },
    );
    let context = Context {
        phase: Phase::Loading,
        reference: Some(Reference {
            x0: loading.x0,
            z0: loading.z0,
            t0: loading.t0,
        }),
    };
    let b = spec(s);
    watch.event(
        &w,
        Level::Info,
        &format!(
            "loading: μ = {}, kc = {} N/m, side pressure {} N/m, top wall on a cosine of period {} s to ε_zz = −{}",
            s.law.friction.map_or(0.0, |f| f.mu_s),
            match s.law.normal {
                NormalModel::Luding(n) => n.kc,
                NormalModel::Linear(_) => 0.0,
            },
            b.pressure,
            b.period,
            b.final_strain
        ),
    );
    watch.frame(&w, &context);
    let mut warned = false;
    let end = loop {
        let done = w.step - loading.step0;
        let due = loading.rows.is_empty() || done % s.output_every == 0 || done >= total;
        // (A resumed run starts on the row its first part ended with: not written twice.)
        let fresh = loading
            .rows
            .last()
            .is_none_or(|last: &Row| last.time < w.time - loading.t0);
        if due && fresh {
            let e = match w.check_health(0.05) {
                Ok(e) => e,
                Err(d) => break End::BlewUp(d),
            };
            if !warned {
                if let Some(text) = crate::engine::health::multi_contact_warning(&w, s.dt_critical) {
                    bar.suspend(|| eprintln!("warning: {text}"));
                    watch.event(&w, Level::Warning, &text);
                    warned = true;
                }
            }
            let (r, b) = row(&w, &loading);
            let (s1, s2) = b.stress.principal();
            writeln!(
                series,
                "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                w.step, r.time, r.strain_zz, r.strain_xx, r.strain_v, r.sigma_xx_wall, r.sigma_zz_wall, r.sigma_xx, r.sigma_zz, r.sigma_xz,
                s1, s2, b.kinetic_stress.xx, b.kinetic_stress.zz, b.area_fraction, b.coordination, e.kinetic, e.rotational, e.elastic, b.width, b.height
            )
            .and_then(|_| series.flush())
            .with_context(|| cannot_write(&series_path))?;
            loading.rows.push(r);
        }
        if done >= total {
            break End::Done(Box::default());
        }
        if stop.load(Ordering::SeqCst) {
            break End::Interrupted;
        }
        let chunk = s.output_every - done % s.output_every;
        match monitor::run(&mut w, chunk.min(total - done), watch, &context, stop) {
            Ok(true) => {}
            Ok(false) => break End::Interrupted,
            Err(d) => break End::BlewUp(d),
        }
        bar.set_position(w.step - loading.step0);
    };
    watch.frame(&w, &context);
    match &end {
        End::Done(_) => watch.event(&w, Level::Info, "loading: done"),
        End::Interrupted => watch.event(
            &w,
            Level::Warning,
            "interrupted (Ctrl-C): restart.json resumes the loading",
        ),
        End::BlewUp(d) => watch.event(&w, Level::Error, &format!("blew up: {d}")),
    }
    bar.finish_and_clear();
    if let End::BlewUp(d) = &end {
        loading.blew_up_at = Some(d.step);
    }
    restart::save_with(
        &w,
        Some(serde_json::to_value(&loading)?),
        &out.join("restart.json"),
    )?;
    let final_path = out.join("final.csv");
    crate::io::output::write_final(&final_path, &w).with_context(|| cannot_write(&final_path))?;
    Ok(match end {
        End::Done(_) => {
            let summary = summary(s, &loading);
            let path = out.join("summary.json");
            std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
                .with_context(|| cannot_write(&path))?;
            End::Done(Box::new(summary))
        }
        other => other,
    })
}

/// Refuses to resume from a restart that the folder's `series.csv` and `summary.json` do not
/// belong with: the series must hold exactly the restart's rows, its last row at the restart's
/// step, and a summary (of a finished run whose duration grows) must be the restart's rows'.
/// (A new run into the folder of an older one, killed, had left the older restart beside the
/// new series, and a resume had jumped back 100 000 steps.)
fn belongs_together(s: &Scenario, out: &Path, w: &World, l: &Loading) -> anyhow::Result<()> {
    use crate::io::error::BadInput;
    let series_path = out.join("series.csv");
    let text = std::fs::read_to_string(&series_path).map_err(|e| {
        BadInput(format!(
            "cannot read {}: {e}\n  fix: give --out the folder of the run being resumed (the one holding its series.csv and restart.json)",
            series_path.display()
        ))
    })?;
    let rows: Vec<&str> = text.lines().skip(1).filter(|r| !r.is_empty()).collect();
    let last_step = rows
        .last()
        .and_then(|r| r.split(',').next())
        .and_then(|v| v.parse::<u64>().ok());
    if rows.len() != l.rows.len() || last_step != Some(w.step) {
        return Err(BadInput(format!(
            "{} and its restart.json are not of the same run: the series has {} rows ending at step {}, the restart {} rows at step {}\n  fix: resume only the run that wrote both (run again with --overwrite to start afresh)",
            series_path.display(),
            rows.len(),
            last_step.map_or("–".into(), |s| s.to_string()),
            l.rows.len(),
            w.step
        ))
        .into());
    }
    let summary_path = out.join("summary.json");
    if let Ok(text) = std::fs::read_to_string(&summary_path) {
        // As JSON values: a NaN (a slope that could not be fitted) is `null` in both.
        let same = serde_json::from_str::<serde_json::Value>(&text)
            .is_ok_and(|f| serde_json::to_value(summary(s, l)).is_ok_and(|mine| f == mine));
        if !same {
            return Err(BadInput(format!(
                "{} is not the summary of the restart's rows (another run's, or damaged)\n  fix: resume only the run that wrote both (run again with --overwrite to start afresh)",
                summary_path.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// The message of an output that could not be written (a full disk, most often).
fn cannot_write(path: &Path) -> String {
    format!(
        "cannot write {}\n  fix: free space on its disk (or give --out a folder on another one); what was written before is complete",
        path.display()
    )
}

/// The summary of a finished loading.
pub fn summary(s: &Scenario, l: &Loading) -> Summary {
    let mut sum = analysis::summarize(&l.rows);
    let b = spec(s);
    sum.pressure = b.pressure;
    sum.mu = s.law.friction.map_or(0.0, |f| f.mu_s);
    if let NormalModel::Luding(n) = s.law.normal {
        sum.kc = n.kc;
        sum.kc_over_k2 = n.kc / n.k2;
    }
    sum.area_fraction_prepared = l.area_fraction_prepared;
    sum.inertial_number = inertial_number(s);
    // γ_w ẋ / (p z): how much the right wall's damping adds to σxx, at its worst.
    sum.side_wall_damping_bias = l
        .rows
        .windows(2)
        .map(|w| {
            let (x0, x1) = (l.x0 * (1.0 + w[0].strain_xx), l.x0 * (1.0 + w[1].strain_xx));
            let z = l.z0 * (1.0 + w[1].strain_zz);
            b.wall_damping * ((x1 - x0) / (w[1].time - w[0].time)).abs() / (b.pressure * z)
        })
        .fold(0.0, f64::max);
    sum
}

/// Where a run's preparations are cached by default: `<out>/../preparations`.
pub fn default_cache(out: &Path) -> PathBuf {
    out.parent()
        .map(|p| p.join("preparations"))
        .unwrap_or_else(|| PathBuf::from("preparations"))
}
