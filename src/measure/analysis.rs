//! Analysis of biaxial runs: per-run material parameters (`summary.json`) and the
//! Mohr–Coulomb fit over a pressure sweep.
//!
//! Strain axis: `e = −ε_zz`, the vertical compression (positive), as on the paper's figures.
//! Slopes of ε_v are d ε_v / d e, so the paper's "initial slope −0.59" and "dilatancy slope
//! +0.4" are read directly. With ε_v ≈ ε_xx + ε_zz and ν_2D = −dε_xx/dε_zz, the initial slope is
//! ν_2D − 1, so ν_2D = 1 + slope (docs/contact-model.md §5.3).

use serde::{Deserialize, Serialize};

/// One output row of a biaxial run (the columns of its `series.csv`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Simulation time since the start of loading, s.
    pub time: f64,
    /// ε_zz = (z − z0)/z0 (negative in compression).
    pub strain_zz: f64,
    /// ε_xx = (x − x0)/x0.
    pub strain_xx: f64,
    /// ε_v = (V − V0)/V0.
    pub strain_v: f64,
    /// σxx from the right wall, N/m.
    pub sigma_xx_wall: f64,
    /// σzz from the top wall, N/m.
    pub sigma_zz_wall: f64,
    /// σxx averaged over the box from contacts and velocities, N/m.
    pub sigma_xx: f64,
    /// σzz averaged, N/m.
    pub sigma_zz: f64,
    /// σxz averaged, N/m.
    pub sigma_xz: f64,
}

/// Least-squares line y = a + b x through the points; `None` with fewer than two distinct x.
pub fn fit_line(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let n = points.len() as f64;
    if points.len() < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let b = sxy / sxx;
    Some((my - b * mx, b))
}

/// The per-run material parameters of a biaxial test.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Side pressure p, N/m.
    pub pressure: f64,
    /// Friction coefficient μs (= μd unless given apart).
    pub mu: f64,
    /// Cohesive stiffness kc, N/m.
    pub kc: f64,
    /// kc / k2.
    pub kc_over_k2: f64,
    /// Area fraction after preparation.
    pub area_fraction_prepared: f64,
    /// Bulk area fraction after preparation: the disks' covered share of the box minus a band
    /// of `BULK_MARGIN` mean diameters along every wall, where the walls order the packing
    /// ([`crate::measure::box_state::bulk_area_fraction`]). 0 in summaries written before it.
    #[serde(default)]
    pub area_fraction_bulk: f64,
    /// The peak of σzz − σxx (wall stresses), N/m: the largest value of the deviator averaged
    /// over a strain window of `peak_window` centred on each row ([`PEAK_WINDOW`]), so that the
    /// box's elastic oscillation cannot be what picks it.
    pub peak_deviator: f64,
    /// Vertical compression e = −ε_zz at the peak.
    pub peak_strain: f64,
    /// σzz and σxx (walls) at the peak, averaged over the same window, N/m: the right- and
    /// left-most points of the Mohr circle.
    pub peak_sigma_zz: f64,
    /// σxx at the peak (window average), N/m.
    pub peak_sigma_xx: f64,
    /// The strain window of the peak's average.
    #[serde(default)]
    pub peak_window: f64,
    /// The largest single row of σzz − σxx (the raw maximum of a fluctuating curve), N/m.
    #[serde(default)]
    pub peak_deviator_raw: f64,
    /// e at the raw maximum.
    #[serde(default)]
    pub peak_strain_raw: f64,
    /// σzz and σxx (walls) in the row of the raw maximum, N/m: the circle a reading of the
    /// curve's highest point (the paper's arrow on one run) gives. 0 in older summaries.
    #[serde(default)]
    pub peak_sigma_zz_raw: f64,
    #[serde(default)]
    pub peak_sigma_xx_raw: f64,
    /// σzz and σxx of the box-averaged stress (contacts, walls' included, and velocities:
    /// [`crate::measure::box_state::measure_box`]) at that curve's own peak, found as the wall
    /// deviator's is, N/m. The walls read the force that drives the packing, and the moving top
    /// wall's share of it includes the force that accelerates the packing's mass; the box average
    /// is the material's stress alone (the two agree in equilibrium). 0 in older summaries.
    #[serde(default)]
    pub peak_sigma_zz_box: f64,
    #[serde(default)]
    pub peak_sigma_xx_box: f64,
    /// Critical-state σzz − σxx: mean over the last quarter of the strain range, N/m.
    pub critical_deviator: f64,
    /// Standard deviation of σzz − σxx over that range, N/m.
    pub critical_deviator_std: f64,
    /// Initial slope dε_v/de over e ≤ `initial_window` (paper: −0.59).
    pub initial_volumetric_slope: f64,
    /// Poisson ratio ν_2D = 1 + initial slope.
    pub poisson_ratio: f64,
    /// Dilatancy slope dε_v/de, fitted from the minimum of ε_v over `dilatancy_window` of strain
    /// (paper: about +0.4, +0.2, up to +0.8).
    pub dilatancy_slope: f64,
    /// Compression e at the minimum of ε_v.
    pub strain_at_min_volume: f64,
    /// The steepest dilatancy: the largest slope dε_v/de fitted over
    /// [`STEEPEST_DILATANCY_WINDOW`] of strain anywhere after the minimum of ε_v (a tangent
    /// drawn by eye on the curve's steepest part reads this rather than the 4 % fit). 0 in older
    /// summaries and when less than one window follows the minimum.
    #[serde(default)]
    pub dilatancy_slope_steepest: f64,
    /// Initial slope d(σzz − σxx)/de over e ≤ `initial_window`, N/m (2D Young-type modulus).
    pub initial_modulus: f64,
    /// Initial bulk modulus dp/d(−ε_v), p = (σzz + σxx)/2, over the same window, N/m.
    pub bulk_modulus: f64,
    /// Strain window of the initial slopes.
    pub initial_window: f64,
    /// Strain window of the dilatancy fit.
    pub dilatancy_window: f64,
    /// Peak inertial number of the loading, I = ε̇_max d √(ρ/p).
    pub inertial_number: f64,
    /// Largest γ_w ẋ/(p z) during loading: the share of σxx that is the right wall's damping
    /// force rather than the packing's response to p.
    pub side_wall_damping_bias: f64,
    /// Dilatancy angle ψ, degrees: sin ψ = dε_v/dγ with γ = ε1 − ε3 (compression positive), in
    /// terms of the dilatancy slope D = dε_v/de: sin ψ = D/(2 + D) (docs/shear-bands.md).
    #[serde(default)]
    pub dilatancy_angle: f64,
    /// The shear band: onset, angle and width at the peak and in critical state (its keys in
    /// summary.json are `band_onset_strain`, `band_angle_peak`, …; absent in older summaries).
    #[serde(flatten)]
    pub band: crate::measure::bands::BandSummary,
}

/// The dilatancy angle ψ (degrees) of a dilatancy slope D = dε_v/de: with ε_v = ε_xx + ε_zz,
/// e = −ε_zz, dε_xx/de = 1 + D and dγ/de = 2 + D, so sin ψ = dε_v/dγ = D/(2 + D).
pub fn dilatancy_angle(slope: f64) -> f64 {
    (slope / (2.0 + slope)).asin().to_degrees()
}

impl Summary {
    /// Fills in the band parts from the run's band rows (one per row of `rows`).
    pub fn with_bands(mut self, rows: &[Row], bands: &[crate::measure::bands::BandRow]) -> Self {
        let e: Vec<f64> = rows.iter().map(|r| -r.strain_zz).collect();
        let peak = e.iter().position(|&v| v == self.peak_strain).unwrap_or(0);
        let e_end = e.iter().copied().fold(0.0, f64::max);
        self.band = crate::measure::bands::summarize(&e, bands, peak, 0.75 * e_end);
        self
    }
}

/// Window of the initial slopes (0.15 % compression): the tangent at the origin. The minimum
/// of ε_v comes at ≈ 0.5 % with friction, so a wider window would mix in the turn to dilatancy.
pub const INITIAL_WINDOW: f64 = 0.0015;
/// Window of the dilatancy fit (4 % compression after the minimum of ε_v, or the last 4 % when
/// the minimum comes later than 4 % before the end).
pub const DILATANCY_WINDOW: f64 = 0.04;
/// Window of the steepest dilatancy (1 % compression: a quarter of the 4 % fit, still about 30
/// rows at the paper's rates).
pub const STEEPEST_DILATANCY_WINDOW: f64 = 0.01;
/// Strain window of the peak's moving average (1 % compression). After the peak the stresses
/// oscillate with the box's own elastic mode: its period scales with the box size and hardly
/// with the side wall's mass or damping (docs/biaxial-test.md, "The oscillations"), 4.9 ms at
/// p = 100 N/m, which the paper's loading rates turn into about 1 % of strain. A window of one
/// period averages it out, and is short against the rise to the peak (1.5–4 % of strain).
/// Measured on 25 runs (p = 20 … 500 N/m, μ = 0.5): the raw maximum had scattered the peak
/// strain at p = 100 N/m by ±2.8 %, the window's by ±0.2 %; φ moved by 0.1° (raw 29.4°).
pub const PEAK_WINDOW: f64 = 0.01;

/// A window's edge with room for rounding: rows on a grid of strains (k·Δε) whose distance is
/// the half window up to the last bit are in it, on both sides alike.
const WINDOW_SLACK: f64 = 1.0 + 1e-9;

/// The mean of `y` over the samples whose `x` lies within `window/2` of sample `i`'s.
pub fn window_mean(x: &[f64], y: &[f64], i: usize, window: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (xj, yj) in x.iter().zip(y) {
        if (xj - x[i]).abs() <= WINDOW_SLACK * 0.5 * window {
            sum += yj;
            n += 1;
        }
    }
    sum / n as f64
}

/// `y` averaged, at each sample, over the samples whose `x` lies within `window/2` of its own
/// (the peak's moving average, [`PEAK_WINDOW`], on any curve: the figures draw it).
pub fn window_average(x: &[f64], y: &[f64], window: f64) -> Vec<f64> {
    (0..x.len()).map(|i| window_mean(x, y, i, window)).collect()
}

/// The peak of a stress curve: the row where σzz − σxx averaged over [`PEAK_WINDOW`] of strain
/// is largest, that average, and σzz and σxx averaged over the same window.
struct WindowPeak {
    row: usize,
    deviator: f64,
    zz: f64,
    xx: f64,
}

fn window_peak(es: &[f64], zz: &[f64], xx: &[f64]) -> WindowPeak {
    let devs: Vec<f64> = zz.iter().zip(xx).map(|(z, x)| z - x).collect();
    let smoothed = window_average(es, &devs, PEAK_WINDOW);
    let row = (0..es.len())
        .max_by(|&a, &b| smoothed[a].total_cmp(&smoothed[b]))
        .unwrap();
    WindowPeak {
        row,
        deviator: smoothed[row],
        zz: window_mean(es, zz, row, PEAK_WINDOW),
        xx: window_mean(es, xx, row, PEAK_WINDOW),
    }
}

/// Computes the strain-derived parts of a [`Summary`] from the rows; the caller fills in the
/// parameters (pressure, μ, kc, …).
pub fn summarize(rows: &[Row]) -> Summary {
    let e = |r: &Row| -r.strain_zz;
    let dev = |r: &Row| r.sigma_zz_wall - r.sigma_xx_wall;
    let mut s = Summary {
        initial_window: INITIAL_WINDOW,
        dilatancy_window: DILATANCY_WINDOW,
        ..Default::default()
    };
    if rows.is_empty() {
        return s;
    }
    let raw = rows
        .iter()
        .max_by(|a, b| dev(a).total_cmp(&dev(b)))
        .unwrap();
    s.peak_deviator_raw = dev(raw);
    s.peak_strain_raw = e(raw);
    s.peak_sigma_zz_raw = raw.sigma_zz_wall;
    s.peak_sigma_xx_raw = raw.sigma_xx_wall;
    s.peak_window = PEAK_WINDOW;
    let es: Vec<f64> = rows.iter().map(e).collect();
    let column = |f: fn(&Row) -> f64| rows.iter().map(f).collect::<Vec<f64>>();
    let walls = window_peak(
        &es,
        &column(|r| r.sigma_zz_wall),
        &column(|r| r.sigma_xx_wall),
    );
    s.peak_deviator = walls.deviator;
    s.peak_strain = es[walls.row];
    (s.peak_sigma_zz, s.peak_sigma_xx) = (walls.zz, walls.xx);
    let boxed = window_peak(&es, &column(|r| r.sigma_zz), &column(|r| r.sigma_xx));
    (s.peak_sigma_zz_box, s.peak_sigma_xx_box) = (boxed.zz, boxed.xx);
    let e_end = rows.iter().map(e).fold(0.0, f64::max);
    let late: Vec<f64> = rows
        .iter()
        .filter(|r| e(r) >= 0.75 * e_end)
        .map(dev)
        .collect();
    if !late.is_empty() {
        let m = late.iter().sum::<f64>() / late.len() as f64;
        s.critical_deviator = m;
        s.critical_deviator_std =
            (late.iter().map(|v| (v - m).powi(2)).sum::<f64>() / late.len() as f64).sqrt();
    }
    let initial: Vec<&Row> = rows.iter().filter(|r| e(r) <= INITIAL_WINDOW).collect();
    let pts = |f: &dyn Fn(&Row) -> (f64, f64)| initial.iter().map(|r| f(r)).collect::<Vec<_>>();
    if let Some((_, b)) = fit_line(&pts(&|r| (e(r), r.strain_v))) {
        s.initial_volumetric_slope = b;
        s.poisson_ratio = 1.0 + b;
    }
    if let Some((_, b)) = fit_line(&pts(&|r| (e(r), dev(r)))) {
        s.initial_modulus = b;
    }
    if let Some((_, b)) = fit_line(&pts(&|r| {
        (-r.strain_v, 0.5 * (r.sigma_zz_wall + r.sigma_xx_wall))
    })) {
        s.bulk_modulus = b;
    }
    let min = rows
        .iter()
        .min_by(|a, b| a.strain_v.total_cmp(&b.strain_v))
        .unwrap();
    s.strain_at_min_volume = e(min);
    // A packing whose volume is least within the window's length of the end (one that compacts
    // to the end, or turns late) is fitted over the last window: never over a few rows.
    let e_end = rows.iter().map(e).fold(0.0, f64::max);
    let start = e(min).min(e_end - DILATANCY_WINDOW).max(0.0);
    let dil: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| e(r) >= start && e(r) <= start + DILATANCY_WINDOW)
        .map(|r| (e(r), r.strain_v))
        .collect();
    if let Some((_, b)) = fit_line(&dil) {
        s.dilatancy_slope = b;
    }
    s.dilatancy_angle = dilatancy_angle(s.dilatancy_slope);
    s.dilatancy_slope_steepest = steepest_slope(rows, e(min), STEEPEST_DILATANCY_WINDOW);
    s
}

/// The largest least-squares slope dε_v/de over any strain window of `window` whose start is a
/// row at or after `from` (0 when less than one window of rows follows `from`).
fn steepest_slope(rows: &[Row], from: f64, window: f64) -> f64 {
    let pts: Vec<(f64, f64)> = (rows.iter())
        .map(|r| (-r.strain_zz, r.strain_v))
        .filter(|p| p.0 >= from)
        .collect();
    let mut best: Option<f64> = None;
    let mut end = 0;
    for start in 0..pts.len() {
        let limit = pts[start].0 + WINDOW_SLACK * window;
        while end < pts.len() && pts[end].0 <= limit {
            end += 1;
        }
        if end == pts.len() && pts[end - 1].0 < pts[start].0 + window / WINDOW_SLACK {
            break; // the rest is shorter than one window
        }
        if let Some((_, b)) = fit_line(&pts[start..end]) {
            best = Some(best.map_or(b, |m: f64| m.max(b)));
        }
    }
    best.unwrap_or(0.0)
}

/// `stored` (a run's summary.json) with its strain-derived parts recomputed from the run's rows
/// (its series.csv), the run's parameters and its preparation's numbers kept: a change in how
/// the curves are read reaches the runs made before it.
pub fn refreshed(stored: &Summary, rows: &[Row]) -> Summary {
    if rows.is_empty() {
        return stored.clone();
    }
    Summary {
        pressure: stored.pressure,
        mu: stored.mu,
        kc: stored.kc,
        kc_over_k2: stored.kc_over_k2,
        area_fraction_prepared: stored.area_fraction_prepared,
        area_fraction_bulk: stored.area_fraction_bulk,
        inertial_number: stored.inertial_number,
        side_wall_damping_bias: stored.side_wall_damping_bias,
        // (The band rows are not in the rows read again: the run's own band numbers stay.)
        band: stored.band,
        ..summarize(rows)
    }
}

/// A Mohr–Coulomb fit of peak states: the tangent to the Mohr circles with σ_max = σzz and
/// σ_min = σxx at peak. In p–q form q = (σ1 − σ2)/2 = p sin φ + c cos φ (p = (σ1 + σ2)/2);
/// a least-squares line through the (p, q) of the circles gives sin φ and c cos φ. The
/// τ–σ tangent then has slope **tan φ** (the paper's "slope 0.588" is tan φ = tan 30.5°) and
/// intercept c, the macroscopic cohesion.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MohrCoulomb {
    /// Macroscopic friction angle φ, degrees.
    pub friction_angle_deg: f64,
    /// tan φ: the slope of the flow function (τ–σ tangent).
    pub slope_tan_phi: f64,
    /// sin φ: the slope in the p–q plane.
    pub sin_phi: f64,
    /// Macroscopic cohesion c, N/m (τ at σ = 0 on the tangent).
    pub cohesion: f64,
    /// Circles used: (σ_min, σ_max), N/m.
    pub circles: Vec<(f64, f64)>,
}

/// Fits the tangent to circles `(σ_min, σ_max)`; `None` with fewer than two circles.
pub fn mohr_coulomb(circles: &[(f64, f64)]) -> Option<MohrCoulomb> {
    let pq: Vec<(f64, f64)> = circles
        .iter()
        .map(|&(lo, hi)| (0.5 * (lo + hi), 0.5 * (hi - lo)))
        .collect();
    let (a, sin_phi) = fit_line(&pq)?;
    let sin_phi = sin_phi.clamp(-0.999_999, 0.999_999);
    let phi = sin_phi.asin();
    Some(MohrCoulomb {
        friction_angle_deg: phi.to_degrees(),
        slope_tan_phi: phi.tan(),
        sin_phi,
        cohesion: a / phi.cos(),
        circles: circles.to_vec(),
    })
}
