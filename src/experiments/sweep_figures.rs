//! The figures of a sweep: σ–ε and ε_v–ε curves of every run, Mohr circles with the fitted flow
//! function, macroscopic cohesion against kc/k2.

use std::path::Path;

use plotters::element::ErrorBar;
use plotters::prelude::*;

use crate::io::plots::{
    axes, canvas, finish, line_chart, range, read_columns, Curves, StyledCurves,
};
use crate::measure::analysis::fit_line;
use crate::measure::ensemble::Fits;

/// Writes `stress_strain.png`, `volume_strain.png`, `mohr.png`, `peaks.png` (mean ± 95 % per
/// point), `peak_definition.png` (the first run's raw and averaged deviator) and (with several
/// kc) `cohesion.png` into `out`.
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
    let mut series: Vec<CohesionSeries> = Vec::new();
    for g in &fits.groups {
        let point = (g.kc_over_k2, g.fit.cohesion, g.interval.cohesion_95);
        match series.iter_mut().find(|s| s.0 == g.label) {
            Some(s) => s.1.push(point),
            None => series.push((g.label.clone(), vec![point])),
        }
    }
    series.retain(|s| s.1.len() >= 2 && s.1.iter().any(|p| p.0 > 0.0));
    if !series.is_empty() {
        cohesion_plot(&out.join("cohesion.png"), &title, &series)?;
    }
    if !fits.points.is_empty() {
        peaks_plot(&out.join("peaks.png"), &title, fits)?;
    }
    if let Some((name, _)) = fits.runs.first() {
        peak_definition_plot(&out.join("peak_definition.png"), &out.join(name), name)?;
    }
    Ok(())
}

/// The peak deviator of every point against its pressure, mean ± the 95 % interval over its
/// realisations, one series per (μ, kc).
fn peaks_plot(path: &Path, title: &str, fits: &Fits) -> anyhow::Result<()> {
    let root = canvas(path)?;
    let pts: Vec<(f64, f64, f64)> = (fits.points.iter())
        .map(|p| {
            let h = p.peak_deviator.half_width_95().unwrap_or(0.0);
            (p.pressure, p.peak_deviator.mean, h)
        })
        .collect();
    let xr = range(pts.iter().map(|p| p.0).chain([0.0]), 0.05);
    let yr = range(
        pts.iter().flat_map(|p| [p.1 - p.2, p.1 + p.2]).chain([0.0]),
        0.1,
    );
    let mut chart = axes(
        &root,
        &format!("{title}: peak deviator (mean ± 95 % over seeds)"),
        xr,
        yr,
        "side pressure p (N/m)",
        "peak σzz − σxx (N/m)",
    )?;
    let mut keys: Vec<(f64, f64)> = fits.points.iter().map(|p| (p.mu, p.kc)).collect();
    keys.sort_by(|a, b| a.partial_cmp(b).unwrap());
    keys.dedup();
    for (i, (mu, kc)) in keys.into_iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let mine: Vec<(f64, f64, f64)> = (fits.points.iter())
            .filter(|p| p.mu == mu && p.kc == kc)
            .map(|p| {
                let h = p.peak_deviator.half_width_95().unwrap_or(0.0);
                (p.pressure, p.peak_deviator.mean, h)
            })
            .collect();
        chart.draw_series(
            mine.iter()
                .map(|&(x, y, h)| ErrorBar::new_vertical(x, y - h, y, y + h, color.filled(), 8)),
        )?;
        chart
            .draw_series(
                mine.iter()
                    .map(|&(x, y, _)| Circle::new((x, y), 4, color.filled())),
            )?
            .label(format!("μ = {mu}, kc = {kc} N/m"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}

/// One run's deviator as recorded and averaged over the peak's window, with the raw maximum
/// and the peak the summary reports.
fn peak_definition_plot(path: &Path, run: &Path, name: &str) -> anyhow::Result<()> {
    use crate::measure::analysis::{window_average, PEAK_WINDOW};
    let c = read_columns(
        &run.join("series.csv"),
        &["strain_zz", "sigma_xx_wall", "sigma_zz_wall"],
    )?;
    let e: Vec<f64> = c[0].iter().map(|v| -v).collect();
    let dev: Vec<f64> = c[2].iter().zip(&c[1]).map(|(z, x)| z - x).collect();
    let smooth = window_average(&e, &dev, PEAK_WINDOW);
    let arg = |v: &[f64]| {
        (0..v.len())
            .max_by(|&a, &b| v[a].total_cmp(&v[b]))
            .unwrap_or(0)
    };
    let (kr, ks) = (arg(&dev), arg(&smooth));
    let curves: StyledCurves = vec![
        (
            format!(
                "{name}: σzz − σxx, every row (raw maximum {:.1} N/m at {:.2} %)",
                dev[kr],
                100.0 * e[kr]
            ),
            e.iter().copied().zip(dev.iter().copied()).collect(),
            true,
        ),
        (
            format!(
                "averaged over {:.0} % of strain: the peak, {:.1} N/m at {:.2} %",
                100.0 * PEAK_WINDOW,
                smooth[ks],
                100.0 * e[ks]
            ),
            e.iter().copied().zip(smooth.iter().copied()).collect(),
            false,
        ),
    ];
    line_chart(
        path,
        "the peak: the maximum of the window average, not of the rows",
        "vertical compression −ε_zz",
        "σzz − σxx (N/m)",
        &curves,
    )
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
        let drawn = chart.draw_series(LineSeries::new(pts, color.stroke_width(2)))?;
        // One legend entry per point: its first realisation (`-s01`) or its only run.
        let later = name
            .rsplit_once("-s")
            .is_some_and(|(_, k)| k != "01" && k.parse::<u32>().is_ok());
        if !later {
            drawn.label(name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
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

/// Macroscopic cohesion against kc/k2 with its bootstrap intervals, one series per group label
/// (a protocol of the cohesion study; one series for an unlabelled sweep), each with the
/// least-squares c = c0 + A·x/(1 + x), x = kc/k2: Luding's f_min ∝ x/(1 + x) at a given δmax.
fn cohesion_plot(path: &Path, title: &str, series: &[CohesionSeries]) -> anyhow::Result<()> {
    let shape = |x: f64| x / (1.0 + x);
    let root = canvas(path)?;
    let all = || series.iter().flat_map(|s| s.1.iter());
    let xmax = all().map(|p| p.0).fold(0.0, f64::max) * 1.1 + 1e-9;
    let yr = range(
        all()
            .flat_map(|p| [p.1, p.2.map_or(p.1, |b| b[0]), p.2.map_or(p.1, |b| b[1])])
            .chain([0.0]),
        0.15,
    );
    let mut chart = axes(
        &root,
        &format!("{title}: macroscopic cohesion"),
        0.0..xmax,
        yr,
        "kc / k2",
        "cohesion c (N/m), 95 % bootstrap intervals",
    )?;
    for (i, (label, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart.draw_series(pts.iter().filter_map(|&(x, y, b)| {
            b.map(|[lo, hi]| ErrorBar::new_vertical(x, lo, y, hi, color.filled(), 8))
        }))?;
        let name = if label.is_empty() {
            "from the flow functions"
        } else {
            label
        };
        let fit = fit_line(&pts.iter().map(|p| (shape(p.0), p.1)).collect::<Vec<_>>());
        let legend = match fit {
            Some((c0, a)) => format!("{name}: c = {c0:.1} + {a:.1}·x/(1+x)"),
            None => name.to_string(),
        };
        chart
            .draw_series(
                pts.iter()
                    .map(|&(x, y, _)| Circle::new((x, y), 6, color.filled())),
            )?
            .label(legend)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
        if let Some((c0, a)) = fit {
            chart.draw_series(LineSeries::new(
                (0..=100).map(|k| {
                    let x = xmax * k as f64 / 100.0;
                    (x, c0 + a * shape(x))
                }),
                color.stroke_width(2),
            ))?;
        }
    }
    finish(&mut chart, &root, SeriesLabelPosition::UpperLeft)
}

/// A series of the cohesion figure: its label and points (kc/k2, c, 95 % interval).
type CohesionSeries = (String, Vec<(f64, f64, Option<[f64; 2]>)>);

/// A tornado chart of a sensitivity study: per change (rows, by |Δφ|), Δφ, Δ dilatancy and Δc
/// against the reference as bars with their 95 % intervals, one panel each.
pub fn tornado_plot(
    path: &Path,
    title: &str,
    deltas: &[crate::measure::ensemble::Delta],
) -> anyhow::Result<()> {
    crate::io::plots::fonts();
    let mut rows: Vec<&crate::measure::ensemble::Delta> = deltas.iter().collect();
    rows.sort_by(|a, b| {
        (a.friction_angle_deg.abs())
            .total_cmp(&b.friction_angle_deg.abs())
            .reverse()
    });
    let n = rows.len().max(1);
    let height = 140 + 38 * n as u32;
    let root = BitMapBackend::new(path, (1500, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("{title}: change against the reference (95 % intervals over seeds)"),
        ("sans-serif", 24),
    )?;
    let panels = root.split_evenly((1, 3));
    type Row<'a> = (f64, Option<[f64; 2]>);
    let columns: [(&str, Box<dyn Fn(&crate::measure::ensemble::Delta) -> Row>); 3] = [
        (
            "Δφ (degrees)",
            Box::new(|d| (d.friction_angle_deg, d.friction_angle_deg_95)),
        ),
        (
            "Δ dilatancy slope",
            Box::new(|d| {
                let h = d.dilatancy_95.unwrap_or(0.0);
                (d.dilatancy, Some([d.dilatancy - h, d.dilatancy + h]))
            }),
        ),
        ("Δc (N/m)", Box::new(|d| (d.cohesion, d.cohesion_95))),
    ];
    for (k, (panel, (desc, of))) in panels.iter().zip(columns.iter()).enumerate() {
        let values: Vec<Row> = rows.iter().map(|d| of(d)).collect();
        let xr = range(
            (values.iter())
                .flat_map(|(v, r)| [*v, r.map_or(*v, |r| r[0]), r.map_or(*v, |r| r[1])])
                .chain([0.0]),
            0.1,
        );
        let labels: Vec<String> = rows.iter().map(|d| d.label.clone()).collect();
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(if k == 0 { 190 } else { 10 })
            .build_cartesian_2d(xr, -0.5..(n as f64 - 0.5))?;
        chart
            .configure_mesh()
            .x_desc(*desc)
            .y_labels(n)
            .y_label_formatter(&|y| {
                let i = y.round() as usize;
                if k == 0 && (y - y.round()).abs() < 1e-6 {
                    labels
                        .get(n - 1 - i.min(n - 1))
                        .cloned()
                        .unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .label_style(("sans-serif", 15))
            .disable_y_mesh()
            .draw()?;
        let color = Palette99::pick(k).to_rgba();
        for (i, (v, r)) in values.iter().enumerate() {
            let y = (n - 1 - i) as f64;
            chart.draw_series([Rectangle::new(
                [(0.0, y - 0.3), (*v, y + 0.3)],
                color.mix(0.6).filled(),
            )])?;
            if let Some([lo, hi]) = r {
                chart.draw_series([ErrorBar::new_horizontal(
                    y,
                    *lo,
                    *v,
                    *hi,
                    BLACK.filled(),
                    10,
                )])?;
            }
        }
        chart.draw_series(LineSeries::new([(0.0, -0.5), (0.0, n as f64 - 0.5)], BLACK))?;
    }
    root.present()?;
    Ok(())
}
