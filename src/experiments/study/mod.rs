//! Studies for users who must know what their settings buy: error against run time
//! ([`accuracy`]) and the stability of stiff and extreme scenes ([`stability`]).

pub mod accuracy;
pub mod biaxial_dt;
pub mod stability;

use std::fmt::Write as _;

use crate::model::timestep::Integrator;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// `dem study accuracy`: the analytic work-precision curves → OUT/accuracy.md, accuracy.json,
/// accuracy.png (error against steps per contact) and work_precision.png (error against run
/// time). Returns the markdown table.
/// A set `stop` ends it early with the error [`crate::engine::diagnostics::Interrupted`].
pub fn run_accuracy(out: &Path, stop: &AtomicBool) -> anyhow::Result<String> {
    // One study per folder at a time (what it writes is regenerated whole).
    let _claim = crate::io::output::claim(out, crate::io::output::Start::Overwrite)?;
    let curves = accuracy::analytic(&accuracy::RESOLUTIONS, stop)?;
    let mut md = String::new();
    writeln!(md, "| quantity | scheme | exact | observed order | error at 10 / 40 / 160 / 640 steps per contact | run time at 40 / 640 |")?;
    writeln!(md, "|---|---|---|---|---|---|")?;
    for c in &curves {
        let at = |n: f64| c.points.iter().find(|p| p.steps_per_time == n);
        let err = [10.0, 40.0, 160.0, 640.0]
            .map(|n| at(n).map_or("–".into(), |p| format!("{:.1e}", p.error)))
            .join(" / ");
        let time = [40.0, 640.0]
            .map(|n| at(n).map_or("–".into(), |p| format!("{:.0} µs", p.run_time * 1e6)))
            .join(" / ");
        writeln!(
            md,
            "| {} | {} | {:.6e} | {:.2} | {err} | {time} |",
            c.name, c.scheme, c.exact, c.order
        )?;
    }
    std::fs::write(
        out.join("accuracy.json"),
        serde_json::to_string_pretty(&curves)?,
    )?;
    let by = |f: fn(&accuracy::Point) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        curves
            .iter()
            .map(|c| {
                (
                    format!("{}, {} (order {:.2})", c.name, c.scheme, c.order),
                    c.points.iter().map(|p| (f(p), p.error)).collect(),
                )
            })
            .collect()
    };
    crate::io::plots::loglog(
        &out.join("accuracy.png"),
        "Relative error against the time step",
        "steps per contact duration, t_c/Δt",
        "relative error",
        &by(|p| p.steps_per_time),
    )?;
    crate::io::plots::loglog(
        &out.join("work_precision.png"),
        "Work-precision: error against run time",
        "run time (s)",
        "relative error",
        &by(|p| p.run_time),
    )?;
    md.push('\n');
    md.push_str(&biaxial_study(out, stop)?);
    std::fs::write(out.join("accuracy.md"), &md)?;
    Ok(md)
}

/// The folder of the stability suite's scenes.
pub const STABILITY_SCENES: &str = "scenarios/stability";

/// The scenario of the biaxial part of the accuracy study.
pub const STUDY_BIAXIAL: &str = "scenarios/study-biaxial.toml";

/// Peak stress, friction angle and critical-state stress against Δt and T, relative to fine
/// reference runs → OUT/biaxial.json, biaxial_dt.png, biaxial_period.png; the markdown table.
fn biaxial_study(out: &Path, stop: &AtomicBool) -> anyhow::Result<String> {
    let base =
        crate::io::scenario::Scenario::load(STUDY_BIAXIAL).map_err(|e| anyhow::anyhow!("{e}"))?;
    let b = base.spec.biaxial.as_ref().expect("a biaxial scenario");
    let (dt0, t0) = (base.dt, b.period);
    // The time step at a quasi-static period 4 T (reference Δt/2), then the period at the base
    // Δt (reference 8 T).
    let dts = [0.5 * dt0, dt0, 2.0 * dt0, 4.0 * dt0, 8.0 * dt0, 16.0 * dt0];
    let periods = [8.0 * t0, 4.0 * t0, 2.0 * t0, t0, 0.5 * t0, 0.25 * t0];
    // Both schemes against Δt over an ensemble of packings, paired with velocity Verlet's
    // finest run on each.
    let (vv, pr) = (Integrator::VelocityVerlet, Integrator::Predicted);
    let (dt_rows, dt_runs) = biaxial_dt::run(&base, &dts, 4.0 * t0, &out.join("biaxial-dt"), stop)?;
    let by_t = accuracy::biaxial_cases(
        &base,
        &periods.map(|t| (dt0, t, vv)),
        &out.join("biaxial-period"),
        stop,
    )?;
    std::fs::write(
        out.join("biaxial.json"),
        serde_json::to_string_pretty(&(&dt_rows, &dt_runs, &by_t))?,
    )?;
    let mut md = String::new();
    writeln!(md, "Biaxial test ({}).\n", STUDY_BIAXIAL)?;
    writeln!(
        md,
        "Against Δt at T = {:.2} s, both schemes, {} packings (seeds {:?}); each change is the mean over the packings of the run against velocity Verlet's Δt = {:.1e} s on the same packing, ± 2 standard errors:\n",
        4.0 * t0,
        biaxial_dt::SEEDS.len(),
        biaxial_dt::SEEDS,
        dts[0]
    )?;
    writeln!(
        md,
        "| scheme | Δt (s) | runs | mean peak q (N/m) | Δ peak | Δφ_peak (°) | run time (s) |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|")?;
    for r in &dt_rows {
        writeln!(
            md,
            "| {} | {:.1e} | {} | {:.2} | {:+.2} ± {:.2} % | {:+.2} ± {:.2} | {:.1} |",
            r.scheme,
            r.dt,
            r.runs,
            r.peak,
            100.0 * r.change.0,
            200.0 * r.change.1,
            r.angle_change.0,
            2.0 * r.angle_change.1,
            r.run_time
        )?;
    }
    for scheme in [vv, pr] {
        match biaxial_dt::largest_within(&dt_rows, scheme, 0.01) {
            Some(dt) => writeln!(md, "\nThe largest Δt whose peak is within 1 % (its 95 % interval and every finer Δt's), {}: {dt:.1e} s", scheme.name())?,
            None => writeln!(
                md,
                "\n{}: no Δt is shown within 1 %: the 95 % intervals of {} packings are ±{:.1} % and wider, so a 1 % change of the peak is not resolved (it would take about {} packings)",
                scheme.name(),
                biaxial_dt::SEEDS.len(),
                100.0 * biaxial_dt::narrowest_interval(&dt_rows, scheme),
                // The interval shrinks as 1/√n: n for ±0.5 %, half the tolerance.
                ((biaxial_dt::narrowest_interval(&dt_rows, scheme) / 0.005).powi(2)
                    * biaxial_dt::SEEDS.len() as f64)
                    .ceil()
            )?,
        }
    }
    writeln!(
        md,
        "\nAgainst the loading period T at Δt = {:.1e} s, velocity Verlet, one packing:\n",
        dt0
    )?;
    writeln!(md, "| scheme | Δt (s) | T (s) | I | peak q (N/m) | Δ peak | φ_peak (°) | Δφ (°) | critical q (N/m) | Δ critical | run time (s) |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    let r = &by_t[0];
    let (mut peak, mut angle) = (Vec::new(), Vec::new());
    for p in &by_t {
        let dq = (p.peak_deviator - r.peak_deviator) / r.peak_deviator;
        let dphi = p.peak_angle - r.peak_angle;
        let dc = (p.critical_deviator - r.critical_deviator) / r.critical_deviator;
        writeln!(
            md,
            "| {} | {:.1e} | {:.3} | {:.1e} | {:.2} | {:+.1} % | {:.2} | {:+.2} | {:.2} | {:+.1} % | {:.1} |",
            p.scheme, p.dt, p.period, p.inertial_number, p.peak_deviator, 100.0 * dq, p.peak_angle, dphi, p.critical_deviator, 100.0 * dc, p.run_time
        )?;
        if !std::ptr::eq(p, r) {
            peak.push((p.period, dq.abs().max(1e-6)));
            angle.push((p.period, (dphi.abs() / r.peak_angle).max(1e-6)));
        }
    }
    let series_of = |scheme: Integrator, f: fn(&biaxial_dt::DtRow) -> f64| -> Vec<(f64, f64)> {
        dt_rows
            .iter()
            // Every row but the reference itself (velocity Verlet's finest Δt).
            .filter(|r| r.scheme == scheme.name() && !(scheme == vv && r.dt == dts[0]))
            .map(|r| (r.dt, f(r).max(1e-6)))
            .collect()
    };
    crate::io::plots::loglog(
        &out.join("biaxial_dt.png"),
        "Biaxial test: change against the reference, by Δt",
        "time step Δt (s)",
        "relative change",
        &[
            (
                "|mean Δ peak|, velocity Verlet".into(),
                series_of(vv, |r| r.change.0.abs()),
            ),
            (
                "|mean Δ peak|, predicted".into(),
                series_of(pr, |r| r.change.0.abs()),
            ),
            (
                "2 SE, velocity Verlet".into(),
                series_of(vv, |r| 2.0 * r.change.1),
            ),
            (
                "2 SE, predicted".into(),
                series_of(pr, |r| 2.0 * r.change.1),
            ),
        ],
    )?;
    crate::io::plots::loglog(
        &out.join("biaxial_period.png"),
        "Biaxial test: change against the reference, by T",
        "loading period T (s)",
        "relative change",
        &[
            ("peak deviator".into(), peak),
            ("peak friction angle".into(), angle),
        ],
    )?;
    Ok(md)
}

/// `dem study stability`: the measured limit of the pressed-disk oscillation for ζ = 0, 0.1,
/// 0.5 against the bound → OUT/stability.md. Returns the table.
/// A set `stop` ends it early with the error [`crate::engine::diagnostics::Interrupted`].
pub fn run_stability(out: &Path, stop: &AtomicBool) -> anyhow::Result<String> {
    let _claim = crate::io::output::claim(out, crate::io::output::Start::Overwrite)?;
    let mut md = String::new();
    writeln!(
        md,
        "| ζ | velocity Verlet: bound ω0Δt = {} | measured / bound | predicted: bound {} | measured / bound |",
        Integrator::VelocityVerlet.bound_formula(),
        Integrator::Predicted.bound_formula()
    )?;
    writeln!(md, "|---|---|---|---|---|")?;
    for zeta in [0.0, 0.1, 0.3, 0.5, 1.0] {
        let (vv, pr) = (Integrator::VelocityVerlet, Integrator::Predicted);
        let limit = stability::measured_limit(1e5, zeta, vv, stop)?;
        let limit_p = stability::measured_limit(1e5, zeta, pr, stop)?;
        writeln!(
            md,
            "| {zeta} | {:.4} | {limit:.4} | {:.4} | {limit_p:.4} |",
            vv.bound(zeta),
            pr.bound(zeta)
        )?;
    }
    md.push('\n');
    writeln!(md, "| scheme | scene | expected | outcome | steps | energy change beyond work | largest overlap / radius | Z_max | Δt_pair/(√Z_max Δt) | multi-contact warning |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|")?;
    let mut results = Vec::new();
    let runs = stability::SUITE.iter().flat_map(|&(file, vv, pr)| {
        [
            (file, Integrator::VelocityVerlet, vv),
            (file, Integrator::Predicted, pr),
        ]
    });
    for (file, scheme, expected) in runs {
        let path = Path::new(STABILITY_SCENES).join(file);
        let r = stability::run_scene_with(&path, Some(scheme), stop)?;
        let detail = match &r.outcome {
            stability::Outcome::Stable => String::new(),
            stability::Outcome::Refused(m) | stability::Outcome::Stopped(m) => {
                format!(
                    ": {}",
                    m.lines()
                        .next()
                        .unwrap_or("")
                        .split(": ")
                        .skip(1)
                        .collect::<Vec<_>>()
                        .join(": ")
                )
            }
        };
        writeln!(
            md,
            "| {} | `{file}` | {expected} | **{}**{} | {} | {:+.1e} | {:.3} | {} | {:.2} | {} |",
            scheme.name(),
            r.outcome.kind(),
            detail,
            r.steps,
            r.energy_change,
            r.max_overlap,
            r.max_coordination,
            r.multi_contact_margin,
            if r.warning.is_some() { "yes" } else { "–" }
        )?;
        results.push(r);
    }
    std::fs::write(
        out.join("stability.json"),
        serde_json::to_string_pretty(&results)?,
    )?;
    std::fs::write(out.join("stability.md"), &md)?;
    Ok(md)
}
