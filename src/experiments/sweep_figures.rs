//! The figures of a sweep: σ–ε and ε_v–ε curves of every run, Mohr circles with the fitted flow
//! function, macroscopic cohesion against kc/k2.

use std::path::Path;

use plotters::prelude::*;

use crate::io::plots::{
    axes, canvas, finish, line_chart, range, read_columns, Curves, StyledCurves,
};
use crate::measure::analysis::Fits;

/// Writes `stress_strain.png`, `volume_strain.png`, `mohr.png` and (with several kc)
/// `cohesion.png` into `out`.
pub fn sweep_plots(out: &Path, fits: &Fits) -> anyhow::Result<()> {
    let mut stress: StyledCurves = Vec::new();
    let mut volume: Curves = Vec::new();
    for (name, _) in &fits.runs {
        let c = read_columns(
            &out.join(name).join("series.csv"),
            &["strain_zz", "strain_v", "sigma_xx_wall", "sigma_zz_wall"],
        )?;
        let e: Vec<f64> = c[0].iter().map(|v| -v).collect();
        stress.push((
            format!("{name} σzz"),
            e.iter().copied().zip(c[3].iter().copied()).collect(),
            false,
        ));
        stress.push((
            format!("{name} σxx"),
            e.iter().copied().zip(c[2].iter().copied()).collect(),
            true,
        ));
        volume.push((
            name.clone(),
            e.iter().copied().zip(c[1].iter().copied()).collect(),
        ));
    }
    let title = if fits.title.is_empty() {
        "sweep".to_string()
    } else {
        fits.title.clone()
    };
    line_chart(
        &out.join("stress_strain.png"),
        &format!("{title}: wall stresses"),
        "vertical compression −ε_zz",
        "stress (N/m)",
        &stress,
    )?;
    let volume: StyledCurves = volume.into_iter().map(|(n, p)| (n, p, false)).collect();
    line_chart(
        &out.join("volume_strain.png"),
        &format!("{title}: volumetric strain"),
        "vertical compression −ε_zz",
        "ε_v",
        &volume,
    )?;
    mohr_plot(&out.join("mohr.png"), &title, fits)?;
    let with_kc: Vec<_> = fits
        .groups
        .iter()
        .map(|g| (g.kc_over_k2, g.fit.cohesion))
        .collect();
    if with_kc.len() >= 2 && with_kc.iter().any(|g| g.0 > 0.0) {
        cohesion_plot(&out.join("cohesion.png"), &title, &with_kc)?;
    }
    Ok(())
}

fn mohr_plot(path: &Path, title: &str, fits: &Fits) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let circles: Vec<(f64, f64)> = fits
        .runs
        .iter()
        .map(|(_, s)| (s.peak_sigma_xx, s.peak_sigma_zz))
        .collect();
    let smax = circles.iter().map(|c| c.1).fold(1.0, f64::max) * 1.05;
    let cmin = fits
        .groups
        .iter()
        .map(|g| g.fit.cohesion)
        .fold(0.0, f64::min);
    let x_lo = if cmin < 0.0 {
        -0.1 * smax
    } else {
        -0.05 * smax
    } - fits
        .groups
        .iter()
        .map(|g| (g.fit.cohesion / g.fit.slope_tan_phi.max(1e-3)).max(0.0))
        .fold(0.0, f64::max)
        .min(0.5 * smax);
    let mut chart = axes(
        &root,
        &format!("{title}: Mohr circles at peak"),
        x_lo..smax,
        0.0..0.6 * smax,
        "normal stress σ (N/m)",
        "shear stress τ (N/m)",
    )?;
    for (i, (name, s)) in fits.runs.iter().enumerate() {
        let (c, r) = (
            0.5 * (s.peak_sigma_xx + s.peak_sigma_zz),
            0.5 * (s.peak_sigma_zz - s.peak_sigma_xx),
        );
        let pts = (0..=180).map(|k| {
            let a = std::f64::consts::PI * k as f64 / 180.0;
            (c + r * a.cos(), r * a.sin())
        });
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    for g in &fits.groups {
        let f = &g.fit;
        let line = [
            (x_lo, f.cohesion + x_lo * f.slope_tan_phi),
            (smax, f.cohesion + smax * f.slope_tan_phi),
        ];
        chart
            .draw_series(LineSeries::new(line, BLACK.stroke_width(1)))?
            .label(format!(
                "μ = {}, kc/k2 = {:.2}: φ = {:.1}°, tan φ = {:.3}, c = {:.2} N/m",
                g.mu, g.kc_over_k2, f.friction_angle_deg, f.slope_tan_phi, f.cohesion
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}

/// Macroscopic cohesion against x = kc/k2, with the contact-level line A·x/(1 + x) (the
/// maximum attraction at fixed pre-load for k1 = k2/2, contact-model.md §4.3), A fitted by
/// least squares.
fn cohesion_plot(path: &Path, title: &str, points: &[(f64, f64)]) -> anyhow::Result<()> {
    let shape = |x: f64| x / (1.0 + x);
    let a = points.iter().map(|p| p.1 * shape(p.0)).sum::<f64>()
        / points
            .iter()
            .map(|p| shape(p.0).powi(2))
            .sum::<f64>()
            .max(1e-300);
    let root = canvas(path)?;
    let xmax = points.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1 + 1e-9;
    let yr = range(
        points.iter().map(|p| p.1).chain([0.0, a * shape(xmax)]),
        0.1,
    );
    let mut chart = axes(
        &root,
        &format!("{title}: macroscopic cohesion"),
        0.0..xmax,
        yr,
        "kc / k2",
        "cohesion c (N/m)",
    )?;
    chart
        .draw_series(points.iter().map(|&p| Circle::new(p, 6, BLUE.filled())))?
        .label("from the flow functions")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.filled()));
    chart
        .draw_series(LineSeries::new(
            (0..=100).map(|k| {
                let x = xmax * k as f64 / 100.0;
                (x, a * shape(x))
            }),
            RED.stroke_width(2),
        ))?
        .label(format!("contact level: {a:.3}·x/(1+x)"))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    finish(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}
