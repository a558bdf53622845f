//! PNG charts (plotters) with the fonts egui ships: the primitives the figures of sweeps and
//! studies are drawn with, and a series.csv reader.

use std::path::Path;

use anyhow::Context;
use plotters::prelude::*;

pub(crate) fn fonts() {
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

pub(crate) fn range(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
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

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;
type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A white 1000 × 650 PNG canvas, fonts registered.
pub(crate) fn canvas(path: &Path) -> anyhow::Result<Area<'_>> {
    fonts();
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    Ok(root)
}

/// Axes with a title and axis labels.
pub(crate) fn axes<'a, 'b>(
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
pub(crate) fn finish<'a, 'b: 'a>(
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

pub(crate) type Curves = Vec<(String, Vec<(f64, f64)>)>;

/// Named curves, each with whether it is drawn dashed.
pub(crate) type StyledCurves = Vec<StyledCurve>;

/// A named curve and whether it is drawn dashed.
type StyledCurve = (String, Vec<(f64, f64)>, bool);

pub(crate) fn line_chart(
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
