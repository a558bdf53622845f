//! `dem paper`: runs the sweeps behind the paper's figures (scenarios/paper/) and writes the
//! table of agreement with the paper (`agreement.md`).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use crate::experiments::sweep;
use crate::measure::analysis::MohrCoulomb;
use crate::measure::ensemble::{FitInterval, Fits, Group, Reading};
use crate::measure::ensemble::{PointStats, Stat};

/// The figure sweeps, the sensitivity study, the cohesion protocols, the system size at μ = 0.5
/// and μ = 0, and the frictionless sensitivity, by file stem in `scenarios/paper/`.
pub const SWEEPS: [&str; 10] = [
    "fig6-7-pressure-mu05",
    "fig5-mohr-cohesion",
    "fig3-cohesion-p100",
    "fig4-cohesion-p500",
    "fig8-friction-p200",
    "sensitivity",
    "cohesion-protocols",
    "sensitivity-size",
    "sensitivity-size-mu0",
    "sensitivity-mu0",
];

/// The five figure sweeps: the first of [`SWEEPS`] (`dem paper --figures`).
pub const FIGURE_SWEEPS: usize = 5;

/// Runs every sweep of [`SWEEPS`] (all at once, all cores), or with `figures_only` the five
/// figure sweeps alone (the agreement table without the studies that explain it: about 1.8 h
/// against 4.9 h here), into `out/<sweep>/` and returns the agreement table (markdown), also
/// written to `out/agreement.md`.
pub fn run(
    dir: &Path,
    out: &Path,
    seeds: Option<u32>,
    figures_only: bool,
    stop: &AtomicBool,
) -> anyhow::Result<String> {
    let names = match figures_only {
        true => &SWEEPS[..FIGURE_SWEEPS],
        false => &SWEEPS[..],
    };
    let sweeps: Vec<sweep::Sweep> = names
        .iter()
        .map(|s| sweep::load_with_seeds(&dir.join(format!("{s}.toml")), seeds))
        .collect::<anyhow::Result<_>>()?;
    // 1. Every distinct run once: a run of one sweep that another sweep before it has too (the
    //    same loading key and length: fig3's and fig4's runs are fig5's, the sensitivity's base
    //    is fig6-7's) is a link to that run's folder.
    let owned = link_shared_runs(&sweeps, out)?;
    let cache = out.join("preparations");
    sweeps
        .par_iter()
        .zip(names.par_iter())
        .zip(owned.par_iter())
        .try_for_each(|((s, name), mine)| {
            sweep::run_members(s, &out.join(name), Some(&cache), mine, false, stop).map(|_| ())
        })?;
    // 2. The fits, every run being done.
    let fits: Vec<Fits> = sweeps
        .iter()
        .zip(names.iter())
        .map(|(s, name)| {
            let r = sweep::run(s, &out.join(name), Some(&cache), None, stop)?;
            r.fits
                .ok_or_else(|| anyhow::anyhow!("sweep {name} did not finish"))
        })
        .collect::<anyhow::Result<_>>()?;
    let table = agreement(&fits);
    std::fs::write(out.join("agreement.md"), &table)?;
    Ok(table)
}

/// Per sweep, the runs it computes itself; the others, the same runs as an earlier one's (of
/// an earlier sweep, or of the same sweep), become symbolic links `out/<sweep>/<name>` →
/// `../<that sweep>/<its name>` (a folder already there is kept and, when not done, run).
fn link_shared_runs(sweeps: &[sweep::Sweep], out: &Path) -> anyhow::Result<Vec<Vec<usize>>> {
    use std::collections::HashMap;
    let mut first: HashMap<(String, u64), (usize, usize)> = HashMap::new();
    let mut owned = vec![Vec::new(); sweeps.len()];
    for (i, sw) in sweeps.iter().enumerate() {
        crate::io::output::create_out(&out.join(SWEEPS[i]))?;
        for (k, sc) in sw.scenarios.iter().enumerate() {
            let key = (crate::experiments::biaxial::loading_key(sc), sc.steps);
            let here = out.join(SWEEPS[i]).join(&sw.spec.runs[k].name);
            match first.get(&key) {
                Some(&(j, l)) if here.symlink_metadata().is_err() => {
                    let name = &sweeps[j].spec.runs[l].name;
                    let target = if j == i {
                        Path::new(name).to_path_buf()
                    } else {
                        Path::new("..").join(SWEEPS[j]).join(name)
                    };
                    link(&target, &here)?;
                }
                Some(_) if here.symlink_metadata().is_ok_and(|m| m.is_symlink()) => {}
                _ => {
                    first.entry(key).or_insert((i, k));
                    owned[i].push(k);
                }
            }
        }
    }
    Ok(owned)
}

#[cfg(unix)]
fn link(target: &Path, at: &Path) -> anyhow::Result<()> {
    std::os::unix::fs::symlink(target, at)
        .map_err(|e| anyhow::anyhow!("cannot link {} to {}: {e}", at.display(), target.display()))
}

#[cfg(not(unix))]
fn link(target: &Path, at: &Path) -> anyhow::Result<()> {
    anyhow::bail!(
        "cannot link {} to {}: shared runs need symbolic links (Unix)",
        at.display(),
        target.display()
    )
}

fn point<'a>(f: &'a Fits, name: &str) -> Option<&'a PointStats> {
    f.points.iter().find(|p| p.name == name)
}

/// `φ [lo, hi]`, from a fit and its bootstrap.
fn angle_of(fit: &MohrCoulomb, iv: &FitInterval) -> String {
    match iv.friction_angle_deg_95 {
        Some([lo, hi]) => format!("{:.1}° [{lo:.1}, {hi:.1}]", fit.friction_angle_deg),
        None => format!("{:.1}° (one realisation per point)", fit.friction_angle_deg),
    }
}

/// `[lo°, hi°]` of one realisation per point's φ, or "–".
fn angle_one_of(iv: &FitInterval) -> String {
    match iv.friction_angle_deg_one_95 {
        Some([lo, hi]) => format!("[{lo:.1}°, {hi:.1}°]"),
        None => "–".to_owned(),
    }
}

fn angle(g: &Group) -> String {
    angle_of(&g.fit, &g.interval)
}

fn angle_one(g: &Group) -> String {
    angle_one_of(&g.interval)
}

fn cohesion_one(g: &Group) -> String {
    match g.interval.cohesion_one_95 {
        Some([lo, hi]) => format!("[{lo:.1}, {hi:.1}] N/m"),
        None => "–".to_owned(),
    }
}

/// Another reading's fit (the raw maxima, the box-averaged stress) with its interval and its
/// difference to the main fit, and where one realisation of it falls.
fn angle_reading(g: &Group, r: Option<&Reading>, against: &str) -> Option<(String, String)> {
    let r = r?;
    let mut mean = angle_of(&r.fit, &r.interval);
    if let Some([lo, hi]) = r.minus_main_phi_95 {
        let d = r.fit.friction_angle_deg - g.fit.friction_angle_deg;
        mean += &format!(", {d:+.1}° [{lo:+.1}, {hi:+.1}] against {against}");
    }
    Some((mean, angle_one_of(&r.interval)))
}

/// The fit at the runs' raw maxima (the paper's arrows).
fn angle_raw(g: &Group) -> Option<(String, String)> {
    angle_reading(g, g.raw.as_ref(), "the window's peaks")
}

/// The fit to the box-averaged stress (the material's, without the packing's inertia).
fn angle_box(g: &Group) -> Option<(String, String)> {
    angle_reading(g, g.box_averaged.as_ref(), "the walls'")
}

fn cohesion(g: &Group) -> String {
    match g.interval.cohesion_95 {
        Some([lo, hi]) => format!("{:.1} N/m [{lo:.1}, {hi:.1}]", g.fit.cohesion),
        None => format!("{:.1} N/m", g.fit.cohesion),
    }
}

/// The markdown table from the fits of [`SWEEPS`] (in that order): every quantity as the mean
/// over realisations ± the half width of its 95 % interval (Student's t over seeds), the fits'
/// φ and c with their bootstrap 95 % intervals in brackets; and beside it where **one**
/// realisation falls (the 95 % prediction interval, [`Stat::prediction_95`] and
/// [`crate::measure::ensemble::one_realisation`]), since each of the paper's numbers is one run:
/// a paper value outside the mean's interval but inside this one is not told apart from noise.
pub fn agreement(fits: &[Fits]) -> String {
    let (pressure, coh, fig3, fig4, friction) = (&fits[0], &fits[1], &fits[2], &fits[3], &fits[4]);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| quantity | paper | dem (mean ± 95 % interval) | one realisation (95 %) | from |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|");
    let paper_phi = [
        (20, "0.849"),
        (50, "—"),
        (100, "—"),
        (200, "—"),
        (500, "0.864"),
    ];
    for (p, paper) in paper_phi {
        if let Some(s) = point(pressure, &format!("p{p:03}")) {
            let _ = writeln!(t, "| area fraction after preparation (bulk), p = {p} N/m | {paper} | {} (box average {:.3}) | {} | fig6-7 p{p:03} |", s.area_fraction_bulk.show(4), s.area_fraction_prepared.mean, s.area_fraction_bulk.show_one(4));
        }
    }
    if let Some(g) = pressure.groups.first() {
        let _ = writeln!(
            t,
            "| friction angle, μ = 0.5 | 30.5° | {} | {} | fig6-7, {} circles |",
            angle(g),
            angle_one(g),
            g.fit.circles.len()
        );
        if let Some((raw, one)) = angle_raw(g) {
            let _ = writeln!(
                t,
                "| friction angle, μ = 0.5, circles at each run's raw maximum | 30.5° (the paper's arrows) | {raw} | {one} | fig6-7 |"
            );
        }
        if let Some((boxed, one)) = angle_box(g) {
            let _ = writeln!(
                t,
                "| friction angle, μ = 0.5, circles of the box-averaged stress | 30.5° | {boxed} | {one} | fig6-7 |"
            );
        }
        let tan = |d: f64| d.to_radians().tan();
        let slope = match g.interval.friction_angle_deg_95 {
            Some([lo, hi]) => format!(
                "{:.3} [{:.3}, {:.3}]",
                g.fit.slope_tan_phi,
                tan(lo),
                tan(hi)
            ),
            None => format!("{:.3}", g.fit.slope_tan_phi),
        };
        let slope_one = match g.interval.friction_angle_deg_one_95 {
            Some([lo, hi]) => format!("[{:.3}, {:.3}]", tan(lo), tan(hi)),
            None => "–".to_owned(),
        };
        let _ = writeln!(
            t,
            "| flow-function slope tan φ, μ = 0.5 | 0.588 | {slope} | {slope_one} | fig6-7 |"
        );
        let _ = writeln!(
            t,
            "| macroscopic cohesion, μ = 0.5, kc = 0 | 0 | {} | {} | fig6-7 |",
            cohesion(g),
            cohesion_one(g)
        );
    }
    if let Some(g) = coh.groups.iter().find(|g| g.kc == 0.0) {
        let _ = writeln!(
            t,
            "| friction angle, μ = 0 | ≈ 13° | {} | {} | fig5, kc = 0 |",
            angle(g),
            angle_one(g)
        );
        if let Some((raw, one)) = angle_raw(g) {
            let _ = writeln!(
                t,
                "| friction angle, μ = 0, circles at each run's raw maximum | ≈ 13° (the paper's arrows) | {raw} | {one} | fig5, kc = 0 |"
            );
        }
        if let Some((boxed, one)) = angle_box(g) {
            let _ = writeln!(
                t,
                "| friction angle, μ = 0, circles of the box-averaged stress | ≈ 13° | {boxed} | {one} | fig5, kc = 0 |"
            );
        }
    }
    let slopes: Vec<f64> = (pressure.runs.iter())
        .map(|(_, s)| s.initial_volumetric_slope)
        .collect();
    if !slopes.is_empty() {
        let st = Stat::of(&slopes);
        let _ = writeln!(
            t,
            "| initial slope dε_v/d(−ε_zz) | −0.59 | {} (ν₂D = {:.2}) | {} | fig6-7, every run |",
            st.show(2),
            1.0 + st.mean,
            st.show_one(2)
        );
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
        if let Some(s) = point(f, name) {
            let _ = writeln!(
                t,
                "| {label} | {paper} | {} | {} | {name} |",
                s.dilatancy_slope.show(2),
                s.dilatancy_slope.show_one(2)
            );
        }
    }
    // The same curves' steepest 1 % after the minimum of ε_v (a tangent drawn by eye).
    for (f, name, paper, label) in [
        (fig3, "kc000000", "+0.4", "μ = 0, p = 100"),
        (fig4, "kc000000", "+0.2", "μ = 0, p = 500"),
        (friction, "mu100", "up to +0.8", "μ = 1, p = 200"),
    ] {
        if let Some(s) = point(f, name).filter(|s| s.dilatancy_slope_steepest.mean != 0.0) {
            let _ = writeln!(
                t,
                "| steepest dilatancy over 1 % of strain, {label} | {paper} | {} | {} | {name} |",
                s.dilatancy_slope_steepest.show(2),
                s.dilatancy_slope_steepest.show_one(2)
            );
        }
    }
    // The shear bands (not in the paper): per pressure, beside the classical angles.
    for (f, label) in [(pressure, "μ = 0.5"), (coh, "μ = 0, kc = 0")] {
        let mine: Vec<&PointStats> = (f.points.iter())
            .filter(|p| p.kc == 0.0 && p.band_angle_critical.n > 0)
            .collect();
        let Some(g) = f.groups.iter().find(|g| g.kc == 0.0) else {
            continue;
        };
        if mine.is_empty() {
            continue;
        }
        let phi = g.fit.friction_angle_deg;
        let psi = mine.iter().map(|p| p.dilatancy_angle.mean).sum::<f64>() / mine.len() as f64;
        let list = |s: fn(&PointStats) -> &Stat, digits: usize| {
            (mine.iter())
                .map(|p| match s(p).n {
                    0 => format!("{}: –", p.name),
                    _ => format!("{}: {}", p.name, s(p).show(digits)),
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let list_one = |s: fn(&PointStats) -> &Stat, digits: usize| {
            (mine.iter())
                .map(|p| format!("{}: {}", p.name, s(p).show_one(digits)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            t,
            "| shear band angle to the horizontal, critical state, {label} (°) | not given; Mohr–Coulomb 45 + φ/2 = {:.1}, Roscoe 45 + ψ/2 = {:.1}, Arthur {:.1} (φ = {phi:.1}°, mean ψ = {psi:.1}°) | {} | {} | {} |",
            45.0 + 0.5 * phi,
            45.0 + 0.5 * psi,
            45.0 + 0.25 * (phi + psi),
            list(|p| &p.band_angle_critical, 1),
            list_one(|p| &p.band_angle_critical, 1),
            f.title.split(':').next().unwrap_or("")
        );
        let _ = writeln!(
            t,
            "| shear band width, critical state, {label} (mean diameters) | not given | {} | {} | {} |",
            list(|p| &p.band_width_critical, 1),
            list_one(|p| &p.band_width_critical, 1),
            f.title.split(':').next().unwrap_or("")
        );
        let _ = writeln!(
            t,
            "| onset of localisation, {label} (compression) | not given | {} | {} | {} |",
            list(|p| &p.band_onset_strain, 3),
            list_one(|p| &p.band_onset_strain, 3),
            f.title.split(':').next().unwrap_or("")
        );
    }
    let c: Vec<String> = (coh.groups.iter())
        .map(|g| format!("{:.2}: {}", g.kc_over_k2, cohesion(g)))
        .collect();
    if !c.is_empty() {
        let by_kc = |f: fn(&Group) -> String| -> String {
            (coh.groups.iter())
                .map(|g| format!("{:.2}: {}", g.kc_over_k2, f(g)))
                .collect::<Vec<_>>()
                .join("; ")
        };
        let _ = writeln!(t, "| macroscopic cohesion against kc/k2 (μ = 0) | grows with kc, like x/(1+x) | {} | {} | fig5 |", c.join("; "), by_kc(cohesion_one));
        let _ = writeln!(
            t,
            "| friction angle against kc/k2 (μ = 0) | ≈ 13° for \"cohesion and no friction\" (Fig. 5, kc not given) | {} | {} | fig5 |",
            by_kc(angle),
            by_kc(angle_one)
        );
    }
    let peaks = |f: &Fits, one: bool| -> String {
        (f.points.iter())
            .map(|p| match one {
                false => format!("{}: {}", p.name, p.peak_deviator.show(0)),
                true => format!("{}: {}", p.name, p.peak_deviator.show_one(0)),
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        t,
        "| peak σzz − σxx against kc, μ = 0, p = 100 (N/m) | grows with kc | {} | {} | fig3 |",
        peaks(fig3, false),
        peaks(fig3, true)
    );
    let _ = writeln!(
        t,
        "| peak σzz − σxx against μ, p = 200 (N/m) | grows with μ | {} | {} | fig8 |",
        peaks(friction, false),
        peaks(friction, true)
    );
    if let Some((sens, r)) = fits.get(5).and_then(|f| Some((f, f.reference.as_deref()?))) {
        let base = sens.groups.iter().find(|g| g.label == r);
        let _ = writeln!(
            t,
            "\n## What moves the results: one parameter at a time from the base (sensitivity)\n"
        );
        t.push_str(&crate::measure::sensitivity::table(
            r,
            base,
            &sens.sensitivity,
        ));
    }
    if let Some(f) = fits.get(6) {
        let _ = writeln!(
            t,
            "\n## Cohesion: the flow function's intercept under three preparation protocols (μ = 0)\n"
        );
        let _ = writeln!(t, "| protocol, kc/k2 | φ | c (intercept) |");
        let _ = writeln!(t, "|---|---|---|");
        for g in &f.groups {
            let _ = writeln!(
                t,
                "| {}, kc/k2 = {} | {} | {} |",
                g.label,
                g.kc_over_k2,
                angle(g),
                cohesion(g)
            );
        }
    }
    for (k, what) in [
        (7, "System size, μ = 0.5: 1950 against 7800 disks"),
        (8, "System size, μ = 0, kc = 0: 1950 against 7800 disks"),
        (9, "What moves the frictionless results (μ = 0, kc = 0)"),
    ] {
        if let Some((f, r)) = fits.get(k).and_then(|f| Some((f, f.reference.as_deref()?))) {
            let base = f.groups.iter().find(|g| g.label == r);
            let _ = writeln!(t, "\n## {what}\n");
            t.push_str(&crate::measure::sensitivity::table(r, base, &f.sensitivity));
        }
    }
    t
}
