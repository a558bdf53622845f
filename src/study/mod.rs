//! Studies for users who must know what their settings buy: error against run time
//! ([`accuracy`]) and the stability of stiff and extreme scenes ([`stability`]).

pub mod accuracy;
pub mod stability;

use std::fmt::Write as _;
use std::path::Path;

/// `dem study accuracy`: the analytic work-precision curves → OUT/accuracy.md, accuracy.json,
/// accuracy.png (error against steps per contact) and work_precision.png (error against run
/// time). Returns the markdown table.
pub fn run_accuracy(out: &Path) -> anyhow::Result<String> {
    std::fs::create_dir_all(out)?;
    let curves = accuracy::analytic(&accuracy::RESOLUTIONS);
    let mut md = String::new();
    writeln!(md, "| quantity | exact | observed order | error at 10 / 40 / 160 / 640 steps per contact | run time at 40 / 640 |")?;
    writeln!(md, "|---|---|---|---|---|")?;
    for c in &curves {
        let at = |n: f64| c.points.iter().find(|p| p.steps_per_time == n);
        let err = [10.0, 40.0, 160.0, 640.0]
            .map(|n| at(n).map_or("–".into(), |p| format!("{:.1e}", p.error)))
            .join(" / ");
        let time = [40.0, 640.0]
            .map(|n| at(n).map_or("–".into(), |p| format!("{:.0} µs", p.run_time * 1e6)))
            .join(" / ");
        writeln!(md, "| {} | {:.6e} | {:.2} | {err} | {time} |", c.name, c.exact, c.order)?;
    }
    std::fs::write(out.join("accuracy.md"), &md)?;
    std::fs::write(out.join("accuracy.json"), serde_json::to_string_pretty(&curves)?)?;
    let by = |f: fn(&accuracy::Point) -> f64| -> Vec<(String, Vec<(f64, f64)>)> {
        curves
            .iter()
            .map(|c| (format!("{} (order {:.2})", c.name, c.order), c.points.iter().map(|p| (f(p), p.error)).collect()))
            .collect()
    };
    crate::plots::loglog(&out.join("accuracy.png"), "Relative error against the time step", "steps per contact duration, t_c/Δt", "relative error", &by(|p| p.steps_per_time))?;
    crate::plots::loglog(&out.join("work_precision.png"), "Work-precision: error against run time", "run time (s)", "relative error", &by(|p| p.run_time))?;
    Ok(md)
}

/// `dem study stability`: the measured limit of the pressed-disk oscillation for ζ = 0, 0.1,
/// 0.5 against the bound → OUT/stability.md. Returns the table.
pub fn run_stability(out: &Path) -> anyhow::Result<String> {
    std::fs::create_dir_all(out)?;
    let mut md = String::new();
    writeln!(md, "| ζ | bound ω0Δt = 2(√(1+ζ²) − ζ) | measured limit / bound |")?;
    writeln!(md, "|---|---|---|")?;
    for zeta in [0.0, 0.1, 0.3, 0.5, 1.0] {
        let limit = stability::measured_limit(1e5, zeta);
        writeln!(md, "| {zeta} | {:.4} | {limit:.4} |", 2.0 * ((1.0f64 + zeta * zeta).sqrt() - zeta))?;
    }
    std::fs::write(out.join("stability.md"), &md)?;
    Ok(md)
}
