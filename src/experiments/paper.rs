//! `dem paper`: runs the sweeps behind the paper's figures (scenarios/paper/) and writes the
//! table of agreement with the paper (`agreement.md`).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use crate::experiments::sweep;
use crate::measure::analysis::Fits;
use crate::measure::analysis::Summary;

/// The figure sweeps, by file stem in `scenarios/paper/`.
pub const SWEEPS: [&str; 5] = [
    "fig6-7-pressure-mu05",
    "fig5-mohr-cohesion",
    "fig3-cohesion-p100",
    "fig4-cohesion-p500",
    "fig8-friction-p200",
];

/// Runs every figure sweep (all at once, all cores) into `out/<sweep>/` and returns the
/// agreement table (markdown), also written to `out/agreement.md`.
pub fn run(dir: &Path, out: &Path, stop: &AtomicBool) -> anyhow::Result<String> {
    let sweeps: Vec<sweep::Sweep> = SWEEPS
        .iter()
        .map(|s| sweep::load(&dir.join(format!("{s}.toml"))))
        .collect::<anyhow::Result<_>>()?;
    let fits: Vec<Fits> = sweeps
        .par_iter()
        .zip(SWEEPS.par_iter())
        .map(|(s, name)| {
            let r = sweep::run(
                s,
                &out.join(name),
                Some(&out.join("preparations")),
                None,
                stop,
            )?;
            r.fits
                .ok_or_else(|| anyhow::anyhow!("sweep {name} did not finish"))
        })
        .collect::<anyhow::Result<_>>()?;
    let table = agreement(&fits);
    std::fs::write(out.join("agreement.md"), &table)?;
    Ok(table)
}

fn run_named<'a>(f: &'a Fits, name: &str) -> Option<&'a Summary> {
    f.runs.iter().find(|(n, _)| n == name).map(|(_, s)| s)
}

/// The markdown table from the fits of [`SWEEPS`] (in that order).
pub fn agreement(fits: &[Fits]) -> String {
    let (pressure, cohesion, fig3, fig4, friction) =
        (&fits[0], &fits[1], &fits[2], &fits[3], &fits[4]);
    let mut t = String::new();
    let _ = writeln!(t, "| quantity | paper | dem | from |");
    let _ = writeln!(t, "|---|---|---|---|");
    let paper_phi = [
        (20, "0.849"),
        (50, "—"),
        (100, "—"),
        (200, "—"),
        (500, "0.864"),
    ];
    for (p, paper) in paper_phi {
        if let Some(s) = run_named(pressure, &format!("p{p:03}")) {
            let _ = writeln!(t, "| area fraction after preparation, p = {p} N/m | {paper} | {:.3} | fig6-7 p{p:03} |", s.area_fraction_prepared);
        }
    }
    if let Some(g) = pressure.groups.first() {
        let _ = writeln!(
            t,
            "| friction angle, μ = 0.5 | 30.5° | {:.1}° | fig6-7, {} circles |",
            g.fit.friction_angle_deg,
            g.fit.circles.len()
        );
        let _ = writeln!(
            t,
            "| flow-function slope tan φ, μ = 0.5 | 0.588 | {:.3} | fig6-7 |",
            g.fit.slope_tan_phi
        );
        let _ = writeln!(
            t,
            "| macroscopic cohesion, μ = 0.5, kc = 0 | 0 | {:.2} N/m | fig6-7 |",
            g.fit.cohesion
        );
    }
    if let Some(g) = cohesion.groups.iter().find(|g| g.kc == 0.0) {
        let _ = writeln!(
            t,
            "| friction angle, μ = 0 | ≈ 13° | {:.1}° | fig5, kc = 0 |",
            g.fit.friction_angle_deg
        );
    }
    let slopes: Vec<f64> = pressure
        .runs
        .iter()
        .map(|(_, s)| s.initial_volumetric_slope)
        .collect();
    if !slopes.is_empty() {
        let m = slopes.iter().sum::<f64>() / slopes.len() as f64;
        let sd = (slopes.iter().map(|v| (v - m).powi(2)).sum::<f64>() / slopes.len() as f64).sqrt();
        let _ = writeln!(t, "| initial slope dε_v/d(−ε_zz) | −0.59 | {m:.2} ± {sd:.2} (ν₂D = {:.2}) | fig6-7, mean over p |", 1.0 + m);
    }
    for (f, name, paper, label) in [
        (fig3, "kc000000", "+0.4", "dilatancy slope, μ = 0, p = 100"),
        (fig4, "kc000000", "+0.2", "dilatancy slope, μ = 0, p = 500"),
        (
            friction,
            "mu100",
            "up to +0.8",
            "dilatancy slope, μ = 1, p = 200",
        ),
        (friction, "mu050", "—", "dilatancy slope, μ = 0.5, p = 200"),
    ] {
        if let Some(s) = run_named(f, name) {
            let _ = writeln!(
                t,
                "| {label} | {paper} | {:+.2} | {} |",
                s.dilatancy_slope, name
            );
        }
    }
    let coh: Vec<String> = cohesion
        .groups
        .iter()
        .map(|g| format!("{:.2} → {:.1} N/m", g.kc_over_k2, g.fit.cohesion))
        .collect();
    if !coh.is_empty() {
        let _ = writeln!(t, "| macroscopic cohesion against kc/k2 (μ = 0) | grows with kc, like x/(1+x) | {} | fig5 |", coh.join("; "));
    }
    let peaks: Vec<String> = fig3
        .runs
        .iter()
        .map(|(n, s)| format!("{n}: {:.0}", s.peak_deviator))
        .collect();
    let _ = writeln!(
        t,
        "| peak σzz − σxx against kc, μ = 0, p = 100 (N/m) | grows with kc | {} | fig3 |",
        peaks.join(", ")
    );
    let peaks: Vec<String> = friction
        .runs
        .iter()
        .map(|(n, s)| format!("{n}: {:.0}", s.peak_deviator))
        .collect();
    let _ = writeln!(
        t,
        "| peak σzz − σxx against μ, p = 200 (N/m) | grows with μ | {} | fig8 |",
        peaks.join(", ")
    );
    t
}
