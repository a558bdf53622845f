//! PNG figures of a sweep (plotters): σ–ε and ε_v–ε curves of every run, Mohr circles with the
//! fitted flow function, macroscopic cohesion against kc/k2.

use std::path::Path;

use anyhow::Context;
use plotters::prelude::*;

use crate::sweep::{Fits, Sweep};

fn fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// Columns of a biaxial `series.csv` by name.
pub fn read_columns(path: &Path, names: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .with_context(|| format!("{} has no column {n}", path.display()))
        })
        .collect::<anyhow::Result<_>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        for (c, &i) in cols.iter_mut().zip(&idx) {
            c.push(v.get(i).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN));
        }
    }
    Ok(cols)
}

fn range(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let span = (hi - lo).max(1e-12);
    (lo - pad * span)..(hi + pad * span)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A white 1000 × 650 PNG canvas, fonts registered.
fn canvas(path: &Path) -> anyhow::Result<Area<'_>> {
    fonts();
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    Ok(root)
}

/// Axes with a title and axis labels.
fn axes<'a, 'b>(
    root: &'a Area<'b>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> anyhow::Result<Chart<'a, 'b>> {
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 16))
        .draw()?;
    Ok(chart)
}

/// Draws the legend at `position` and writes the file.
fn finish<'a, 'b: 'a>(
    chart: &mut Chart<'a, 'b>,
    root: &Area<'b>,
    position: SeriesLabelPosition,
) -> anyhow::Result<()> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()?;
    root.present()?;
    Ok(())
}

type Curves = Vec<(String, Vec<(f64, f64)>)>;

/// Named curves, each with whether it is drawn dashed.
type StyledCurves = Vec<StyledCurve>;

/// A named curve and whether it is drawn dashed.
type StyledCurve = (String, Vec<(f64, f64)>, bool);

fn line_chart(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    curves: &[StyledCurve],
) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let xr = range(curves.iter().flat_map(|c| c.1.iter().map(|p| p.0)), 0.02);
    let yr = range(curves.iter().flat_map(|c| c.1.iter().map(|p| p.1)), 0.05);
    let mut chart = axes(&root, title, xr, yr, x_desc, y_desc)?;
    for (i, (name, pts, dashed)) in curves.iter().enumerate() {
        let color = Palette99::pick(i / if curves.iter().any(|c| c.2) { 2 } else { 1 }).to_rgba();
        let style = if *dashed {
            color.stroke_width(1)
        } else {
            color.stroke_width(2)
        };
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), style))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    finish(&mut chart, &root, SeriesLabelPosition::MiddleRight)
}

/// Writes `stress_strain.png`, `volume_strain.png`, `mohr.png` and (with several kc)
/// `cohesion.png` into `out`.
pub fn sweep_plots(sweep: &Sweep, out: &Path, fits: &Fits) -> anyhow::Result<()> {
    let mut stress: StyledCurves = Vec::new();
    let mut volume: Curves = Vec::new();
    for r in &sweep.spec.runs {
        let c = read_columns(
            &out.join(&r.name).join("series.csv"),
            &["strain_zz", "strain_v", "sigma_xx_wall", "sigma_zz_wall"],
        )?;
        let e: Vec<f64> = c[0].iter().map(|v| -v).collect();
        stress.push((
            format!("{} σzz", r.name),
            e.iter().copied().zip(c[3].iter().copied()).collect(),
            false,
        ));
        stress.push((
            format!("{} σxx", r.name),
            e.iter().copied().zip(c[2].iter().copied()).collect(),
            true,
        ));
        volume.push((
            r.name.clone(),
            e.iter().copied().zip(c[1].iter().copied()).collect(),
        ));
    }
    let title = if sweep.spec.title.is_empty() {
        "sweep".to_string()
    } else {
        sweep.spec.title.clone()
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

/// A log-log chart of several curves (points joined), e.g. error against time step.
pub fn loglog(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let finite = |v: f64| v.is_finite() && v > 0.0;
    let xs: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.0))
        .filter(|v| finite(*v))
        .collect();
    let ys: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.1.iter().map(|p| p.1))
        .filter(|v| finite(*v))
        .collect();
    let span = |v: &[f64]| {
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(0.0, f64::max);
        if lo.is_finite() && hi > lo {
            (lo / 1.5)..(hi * 1.5)
        } else {
            1e-3..1.0
        }
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(span(&xs).log_scale(), span(&ys).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 16))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (i, (name, pts)) in curves.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let pts: Vec<(f64, f64)> = pts
            .iter()
            .copied()
            .filter(|p| finite(p.0) && finite(p.1))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()?;
    root.present()?;
    Ok(())
}
