//! Statistics over realisations: a sweep's point (one p, μ, kc, …) run with several seeds of the
//! particle placement, and Mohr–Coulomb fits with confidence intervals from a bootstrap over
//! those seeds.
//!
//! Why a bootstrap over seeds, not the regression's errors: the scatter between realisations of
//! a 1950-disk packing is what makes one run's φ uncertain, and resampling the realisations of
//! each pressure keeps that scatter as it is (a point's spread may differ from another's); the
//! least-squares residuals would mix it with any curvature of the envelope between pressures.
//! The regression's standard error is reported beside it for comparison.
//!
//! Beside the intervals of the mean, the prediction intervals of **one** realisation
//! ([`Stat::prediction_95`], [`one_realisation`]): a paper's number is one run, and it is to be
//! judged against where one run falls, not against where the mean of several is.

use serde::{Deserialize, Serialize};

use crate::measure::analysis::{fit_line, mohr_coulomb, MohrCoulomb, Summary};

/// Mean, standard error of the mean and count of a quantity over realisations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean.
    pub mean: f64,
    /// Standard error of the mean, s/√n (0 for one realisation).
    pub se: f64,
    /// Sample standard deviation s (0 for one realisation).
    pub sd: f64,
    /// Realisations.
    pub n: usize,
}

impl Stat {
    /// Half the width of the 95 % interval of the mean, t_{0.975, n−1}·se (Student's t: with
    /// four realisations t = 3.18, not 1.96). `None` for fewer than two realisations.
    pub fn half_width_95(&self) -> Option<f64> {
        (self.n >= 2).then(|| t_975(self.n - 1) * self.se)
    }

    /// Half the width of the 95 % prediction interval of **one further realisation**,
    /// t_{0.975, n−1}·s·√(1 + 1/n): where a single run (the paper's, say) falls with 95 %
    /// probability if it is drawn from the same population. `None` for fewer than two.
    pub fn prediction_95(&self) -> Option<f64> {
        (self.n >= 2).then(|| t_975(self.n - 1) * self.sd * (1.0 + 1.0 / self.n as f64).sqrt())
    }

    /// The prediction interval `[lo, hi]` of one realisation with `digits` decimals, or "–".
    pub fn show_one(&self, digits: usize) -> String {
        match self.prediction_95() {
            Some(h) => format!(
                "[{:.*}, {:.*}]",
                digits,
                self.mean - h,
                digits,
                self.mean + h
            ),
            None => "–".to_owned(),
        }
    }

    /// `mean ± half width (n)` with `digits` decimals, or the mean alone for one realisation.
    pub fn show(&self, digits: usize) -> String {
        match self.half_width_95() {
            Some(h) => format!(
                "{:.*} ± {:.*} (n = {})",
                digits, self.mean, digits, h, self.n
            ),
            None => format!("{:.*} (one run)", digits, self.mean),
        }
    }

    /// The statistics of `values`.
    pub fn of(values: &[f64]) -> Stat {
        let n = values.len();
        if n == 0 {
            return Stat::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Stat {
            mean,
            se: sd / (n as f64).sqrt(),
            sd,
            n,
        }
    }
}

/// Student's t_{0.975} for `df` degrees of freedom (1.96 beyond 30).
pub fn t_975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    df.checked_sub(1)
        .and_then(|i| T.get(i).copied())
        .unwrap_or(1.96)
}

/// One point of a sweep over its realisations.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointStats {
    /// The [[run]]'s name.
    pub name: String,
    /// Side pressure p, N/m; μ; kc, N/m (as the realisations share them).
    pub pressure: f64,
    pub mu: f64,
    pub kc: f64,
    /// Its realisations' run names.
    pub runs: Vec<String>,
    /// Peak deviator (window average), N/m.
    pub peak_deviator: Stat,
    /// Compression at the peak.
    pub peak_strain: Stat,
    /// Critical-state deviator, N/m.
    pub critical_deviator: Stat,
    /// Initial slope dε_v/de.
    pub initial_volumetric_slope: Stat,
    /// Dilatancy slope.
    pub dilatancy_slope: Stat,
    /// The steepest dilatancy over 1 % of strain.
    #[serde(default)]
    pub dilatancy_slope_steepest: Stat,
    /// Area fraction after preparation: box average and bulk.
    pub area_fraction_prepared: Stat,
    pub area_fraction_bulk: Stat,
    /// σxx and σzz at the peak, N/m.
    pub peak_sigma_xx: Stat,
    pub peak_sigma_zz: Stat,
    /// Dilatancy angle ψ, degrees.
    #[serde(default)]
    pub dilatancy_angle: Stat,
    /// The shear band (crate::measure::bands), over the realisations that have one: onset
    /// (compression), acute angle to the horizontal at the peak and in critical state (degrees),
    /// width in critical state (mean diameters).
    #[serde(default)]
    pub band_onset_strain: Stat,
    #[serde(default)]
    pub band_angle_peak: Stat,
    #[serde(default)]
    pub band_angle_critical: Stat,
    #[serde(default)]
    pub band_width_critical: Stat,
}

impl PointStats {
    /// The statistics of the realisations `runs` (name, summary) of the point `name`.
    pub fn of(name: &str, runs: &[(String, Summary)]) -> PointStats {
        let stat =
            |f: fn(&Summary) -> f64| Stat::of(&runs.iter().map(|(_, s)| f(s)).collect::<Vec<_>>());
        let some = |f: fn(&Summary) -> Option<f64>| {
            Stat::of(&runs.iter().filter_map(|(_, s)| f(s)).collect::<Vec<_>>())
        };
        let first = runs.first().map(|(_, s)| s.clone()).unwrap_or_default();
        PointStats {
            name: name.to_owned(),
            pressure: first.pressure,
            mu: first.mu,
            kc: first.kc,
            runs: runs.iter().map(|(n, _)| n.clone()).collect(),
            peak_deviator: stat(|s| s.peak_deviator),
            peak_strain: stat(|s| s.peak_strain),
            critical_deviator: stat(|s| s.critical_deviator),
            initial_volumetric_slope: stat(|s| s.initial_volumetric_slope),
            dilatancy_slope: stat(|s| s.dilatancy_slope),
            dilatancy_slope_steepest: stat(|s| s.dilatancy_slope_steepest),
            area_fraction_prepared: stat(|s| s.area_fraction_prepared),
            area_fraction_bulk: stat(|s| s.area_fraction_bulk),
            peak_sigma_xx: stat(|s| s.peak_sigma_xx),
            peak_sigma_zz: stat(|s| s.peak_sigma_zz),
            dilatancy_angle: stat(|s| s.dilatancy_angle),
            band_onset_strain: some(|s| s.band.onset),
            band_angle_peak: some(|s| s.band.angle_peak),
            band_angle_critical: some(|s| s.band.angle_critical),
            band_width_critical: some(|s| s.band.width_critical),
        }
    }
}

/// The sweep's shear-band table (bands.md): per point the band's onset, angle at the peak and
/// in critical state, width and the dilatancy angle ψ, beside the classical angles from the
/// point's group φ (`phi`, degrees) and its own ψ: Mohr–Coulomb 45° + φ/2, Roscoe 45° + ψ/2,
/// Arthur 45° + (φ + ψ)/4 (all against the minor principal stress direction, the horizontal).
pub fn band_table(points: &[(&PointStats, Option<f64>)]) -> String {
    use std::fmt::Write as _;
    let mut t = String::from(
        "Angles against the horizontal (the minor principal stress direction), degrees; mean ± 95 % interval over the realisations that have a band (n of them); onset as % of compression.\n\n| point | p (N/m) | μ | onset (%) | θ at peak | θ critical | width (d) | ψ | Mohr–Coulomb 45 + φ/2 | Roscoe 45 + ψ/2 | Arthur 45 + (φ + ψ)/4 |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let show = |s: &Stat, k: f64, digits: usize| -> String {
        if s.n == 0 {
            return "–".to_owned();
        }
        let scaled = Stat {
            mean: k * s.mean,
            se: k * s.se,
            sd: k * s.sd,
            n: s.n,
        };
        scaled.show(digits)
    };
    for (p, phi) in points {
        let psi = p.dilatancy_angle.mean;
        let or_dash = |v: Option<f64>| v.map_or("–".to_owned(), |v| format!("{v:.1}"));
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {} |",
            p.name,
            p.pressure,
            p.mu,
            show(&p.band_onset_strain, 100.0, 1),
            show(&p.band_angle_peak, 1.0, 1),
            show(&p.band_angle_critical, 1.0, 1),
            show(&p.band_width_critical, 1.0, 1),
            show(&p.dilatancy_angle, 1.0, 1),
            or_dash(phi.map(|f| 45.0 + 0.5 * f)),
            45.0 + 0.5 * psi,
            or_dash(phi.map(|f| 45.0 + 0.25 * (f + psi))),
        );
    }
    t
}

/// A Mohr–Coulomb fit over every realisation of a group's points, with intervals.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitInterval {
    /// 95 % interval of φ (degrees) and of c (N/m): the 2.5th and 97.5th percentiles of the fits
    /// to [`BOOTSTRAP_SAMPLES`] resamples, each point's realisations drawn with replacement.
    /// `None` when no point has two realisations.
    pub friction_angle_deg_95: Option<[f64; 2]>,
    pub cohesion_95: Option<[f64; 2]>,
    /// The bootstrap's standard deviations of φ (degrees) and c (N/m).
    pub friction_angle_deg_sd: Option<f64>,
    pub cohesion_sd: Option<f64>,
    /// The least-squares standard errors of φ (degrees) and c (N/m) from the residuals of the
    /// p–q line (for comparison; `None` with fewer than three circles).
    pub friction_angle_deg_regression_se: Option<f64>,
    pub cohesion_regression_se: Option<f64>,
    /// Where the fit to **one realisation per point** falls (a paper's single set of circles):
    /// the 95 % prediction interval of φ (degrees) and of c (N/m) ([`one_realisation`]).
    #[serde(default)]
    pub friction_angle_deg_one_95: Option<[f64; 2]>,
    #[serde(default)]
    pub cohesion_one_95: Option<[f64; 2]>,
    /// The standard deviation of φ (degrees) and c (N/m) of one realisation's fit.
    #[serde(default)]
    pub friction_angle_deg_one_sd: Option<f64>,
    #[serde(default)]
    pub cohesion_one_sd: Option<f64>,
}

/// Resamples of the bootstrap.
pub const BOOTSTRAP_SAMPLES: usize = 2000;

/// Intervals of the Mohr–Coulomb fit to `points`: per point, its realisations' circles
/// (σ_min, σ_max). Deterministic (a fixed-seed generator).
pub fn fit_interval(points: &[Vec<(f64, f64)>]) -> FitInterval {
    let all: Vec<(f64, f64)> = points.iter().flatten().copied().collect();
    let mut out = FitInterval::default();
    if let Some((se_phi, se_c)) = regression_errors(&all) {
        out.friction_angle_deg_regression_se = Some(se_phi);
        out.cohesion_regression_se = Some(se_c);
    }
    if !points.iter().any(|p| p.len() > 1) {
        return out;
    }
    let mut rng = SplitMix(0x5eed);
    let mut phis = Vec::with_capacity(BOOTSTRAP_SAMPLES);
    let mut cs = Vec::with_capacity(BOOTSTRAP_SAMPLES);
    let mut sample = Vec::with_capacity(all.len());
    for _ in 0..BOOTSTRAP_SAMPLES {
        sample.clear();
        for p in points {
            for _ in 0..p.len() {
                sample.push(p[rng.below(p.len())]);
            }
        }
        if let Some(f) = mohr_coulomb(&sample) {
            phis.push(f.friction_angle_deg);
            cs.push(f.cohesion);
        }
    }
    let interval = |v: &mut Vec<f64>| -> Option<[f64; 2]> {
        v.sort_by(f64::total_cmp);
        (v.len() >= 20).then(|| [percentile(v, 0.025), percentile(v, 0.975)])
    };
    out.friction_angle_deg_sd = Some(Stat::of(&phis).sd);
    out.cohesion_sd = Some(Stat::of(&cs).sd);
    out.friction_angle_deg_95 = interval(&mut phis);
    out.cohesion_95 = interval(&mut cs);
    if let (Some(whole), Some(one)) = (mohr_coulomb(&all), one_realisation(points)) {
        let range = |centre: f64, half: f64| [centre - half, centre + half];
        out.friction_angle_deg_one_sd = Some(one.phi_sd);
        out.cohesion_one_sd = Some(one.c_sd);
        out.friction_angle_deg_one_95 = Some(range(whole.friction_angle_deg, one.phi_half_95));
        out.cohesion_one_95 = Some(range(whole.cohesion, one.c_half_95));
    }
    out
}

/// The scatter of a fit to one realisation per point, the way a paper measures φ and c from
/// one run at each pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneRealisation {
    /// Standard deviations of φ (degrees) and c (N/m) of a fit to one realisation per point.
    pub phi_sd: f64,
    pub c_sd: f64,
    /// Half widths of the 95 % prediction intervals of φ and c: t_{0.975, ν}·√(Σ v_i (1 + 1/n_i)),
    /// ν the Welch–Satterthwaite degrees of freedom (below).
    pub phi_half_95: f64,
    pub c_half_95: f64,
}

/// How a fit to one realisation per point scatters, to first order. Point i alone varies: its
/// n_i realisations each fitted with every other point at its mean circle give the variance
/// v_i that point i brings to φ (the sample variance of those n_i fits, divisor n_i − 1). One
/// realisation per point then scatters with Σ v_i, and a further one falls about the fit to all
/// realisations (whose own variance is Σ v_i / n_i) within t·√(Σ v_i (1 + 1/n_i)). The points
/// weigh unequally (the extreme pressures lever the slope), so the degrees of freedom are
/// Welch–Satterthwaite's ν = (Σ w_i)² / Σ w_i²/(n_i − 1), w_i = v_i (1 + 1/n_i), not the pooled
/// Σ(n_i − 1): with one point dominant ν falls towards its n_i − 1 (pooled ones had covered
/// only 90 % on constructed circles, tests/ensemble.rs). `None` unless there are two points
/// or more, each with two realisations or more.
pub fn one_realisation(points: &[Vec<(f64, f64)>]) -> Option<OneRealisation> {
    if points.len() < 2 || points.iter().any(|p| p.len() < 2) {
        return None;
    }
    let mean = |p: &[(f64, f64)]| {
        let n = p.len() as f64;
        (
            p.iter().map(|c| c.0).sum::<f64>() / n,
            p.iter().map(|c| c.1).sum::<f64>() / n,
        )
    };
    let centres: Vec<(f64, f64)> = points.iter().map(|p| mean(p)).collect();
    // Per point, the variances it brings to φ and to c and its weight n_i.
    let mut parts = Vec::with_capacity(points.len());
    let mut circles = centres.clone();
    for (i, p) in points.iter().enumerate() {
        let (mut phis, mut cs) = (Vec::new(), Vec::new());
        for &c in p {
            circles[i] = c;
            let f = mohr_coulomb(&circles)?;
            phis.push(f.friction_angle_deg);
            cs.push(f.cohesion);
        }
        circles[i] = centres[i];
        let var = |v: &[f64]| Stat::of(v).sd.powi(2);
        parts.push((var(&phis), var(&cs), p.len()));
    }
    let spread = |pick: fn(&(f64, f64, usize)) -> f64| -> (f64, f64) {
        let w = |q: &(f64, f64, usize)| pick(q) * (1.0 + 1.0 / q.2 as f64);
        let total: f64 = parts.iter().map(w).sum();
        let denominator: f64 = parts.iter().map(|q| w(q).powi(2) / (q.2 - 1) as f64).sum();
        let dof = if denominator > 0.0 {
            (total * total / denominator).floor().max(1.0) as usize
        } else {
            usize::MAX
        };
        let sd = parts.iter().map(pick).sum::<f64>().sqrt();
        (sd, t_975(dof) * total.sqrt())
    };
    let (phi_sd, phi_half_95) = spread(|q| q.0);
    let (c_sd, c_half_95) = spread(|q| q.1);
    Some(OneRealisation {
        phi_sd,
        c_sd,
        phi_half_95,
        c_half_95,
    })
}

/// The `q`-quantile of sorted `v` (linear between ranks).
pub(crate) fn percentile(v: &[f64], q: f64) -> f64 {
    let x = q * (v.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x - x.floor());
    if i + 1 < v.len() {
        v[i] * (1.0 - f) + v[i + 1] * f
    } else {
        v[i]
    }
}

/// Standard errors of φ (degrees) and c from the least-squares p–q line q = a + b p through
/// the circles, b = sin φ, a = c cos φ (propagated to first order).
fn regression_errors(circles: &[(f64, f64)]) -> Option<(f64, f64)> {
    let pq: Vec<(f64, f64)> = circles
        .iter()
        .map(|&(lo, hi)| (0.5 * (lo + hi), 0.5 * (hi - lo)))
        .collect();
    let n = pq.len();
    if n < 3 {
        return None;
    }
    let (a, b) = fit_line(&pq)?;
    let mx = pq.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let sxx: f64 = pq.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let s2 = pq.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum::<f64>() / (n - 2) as f64;
    let se_b = (s2 / sxx).sqrt();
    let se_a = (s2 * (1.0 / n as f64 + mx * mx / sxx)).sqrt();
    let b = b.clamp(-0.999_999, 0.999_999);
    let cos = (1.0 - b * b).sqrt();
    let se_phi = se_b / cos;
    // c = a / cos φ: dc = da / cos φ + a sin φ / cos² φ dφ (the two errors taken as independent
    // is an approximation; a and b are correlated through the mean pressure).
    let se_c = ((se_a / cos).powi(2) + (a * b / (cos * cos) * se_phi).powi(2)).sqrt();
    Some((se_phi.to_degrees(), se_c))
}

/// SplitMix64: a small, fixed-seed generator, so that a sweep's intervals are reproducible.
pub struct SplitMix(pub u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (n ≥ 1; the modulo's bias is below 2⁻⁵⁰ for the counts used).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    /// Uniform in [0, 1), from the top 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The fits of a finished sweep (`fits.json`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Fits {
    /// Sweep title.
    pub title: String,
    /// Every run's summary, with its name.
    pub runs: Vec<(String, Summary)>,
    /// One Mohr–Coulomb fit per (μ, kc) group with at least two pressures.
    pub groups: Vec<Group>,
    /// Every point of the sweep (a [[run]]) over its realisations (seeds).
    #[serde(default)]
    pub points: Vec<PointStats>,
    /// With a sweep's `reference` (that group's label): every other group against it.
    #[serde(default)]
    pub reference: Option<String>,
    #[serde(default)]
    pub sensitivity: Vec<Delta>,
}

/// Runs that share μ and kc, fitted over their pressures.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Group {
    /// The runs' `group` ("" for a group made by μ and kc).
    #[serde(default)]
    pub label: String,
    /// Friction μ.
    pub mu: f64,
    /// kc, N/m.
    pub kc: f64,
    /// kc / k2.
    pub kc_over_k2: f64,
    /// The fit (slope tan φ, angle, cohesion) to every realisation's circle.
    pub fit: MohrCoulomb,
    /// Its intervals: a bootstrap over each point's realisations, and the regression's errors.
    #[serde(default)]
    pub interval: FitInterval,
    /// The same fit to the circles at each run's raw maximum of σzz − σxx instead of the
    /// window's peak (`None` when a summary predates the raw circle).
    #[serde(default)]
    pub raw: Option<Reading>,
    /// The same fit to the box-averaged stress's circles (the material's stress, without the
    /// force the moving wall spends accelerating the packing) instead of the walls'.
    #[serde(default)]
    pub box_averaged: Option<Reading>,
    /// Its points' pressures, N/m, and their dilatancy slopes over realisations.
    #[serde(default)]
    pub pressures: Vec<f64>,
    #[serde(default)]
    pub dilatancy_slope: Vec<Stat>,
}

/// A group's fit to another reading of each run's circle, beside its main one (the window's
/// peak of the wall stresses).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Reading {
    /// The fit to every realisation's circle read this way.
    pub fit: MohrCoulomb,
    /// Its intervals, as the main fit's.
    pub interval: FitInterval,
    /// φ (degrees) and c (N/m) of this reading minus the main fit's, 95 % intervals of a
    /// bootstrap paired by run (both circles of a run enter a resample together).
    pub minus_main_phi_95: Option<[f64; 2]>,
    pub minus_main_c_95: Option<[f64; 2]>,
}

/// One group of a sensitivity study against the reference (measured by
/// [`crate::measure::sensitivity`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Delta {
    /// The group's label.
    pub label: String,
    /// φ_group − φ_reference, degrees, and its 95 % interval.
    pub friction_angle_deg: f64,
    pub friction_angle_deg_95: Option<[f64; 2]>,
    /// c_group − c_reference, N/m, and its 95 % interval.
    pub cohesion: f64,
    pub cohesion_95: Option<[f64; 2]>,
    /// Dilatancy slope, group − reference, and the half width of its 95 % interval.
    pub dilatancy: f64,
    pub dilatancy_95: Option<f64>,
    /// The pressures both groups have, N/m.
    pub pressures: Vec<f64>,
    /// Δφ of the fits to the box-averaged stress ([`Group::box_averaged`]), degrees, and its
    /// 95 % interval (`None` when a group has no such reading).
    #[serde(default)]
    pub box_friction_angle_deg: Option<f64>,
    #[serde(default)]
    pub box_friction_angle_deg_95: Option<[f64; 2]>,
}
