//! The biaxial peak against Δt for both schemes over an ensemble of packings: one realisation's
//! peak moves by about 1 % between any two runs that differ in a bit (chaos), as much as Δt
//! moves it, so each Δt is run on several packings and compared with velocity Verlet's finest
//! run on the same packing (paired differences: the packing-to-packing spread drops out, the
//! decorrelation stays and is what the interval measures).

use std::path::Path;
use std::sync::atomic::AtomicBool;

use super::accuracy::{self, BiaxialPoint};
use crate::io::scenario::Scenario;
use crate::model::timestep::Integrator;

/// The packings' seeds (the study scenario's own seed first).
pub const SEEDS: [u64; 8] = [3, 4, 5, 6, 7, 8, 9, 10];

/// One scheme at one Δt over the ensemble.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DtRow {
    /// The scheme's scenario name.
    pub scheme: &'static str,
    /// Time step, s.
    pub dt: f64,
    /// Packings run.
    pub runs: usize,
    /// Mean peak deviator, N/m.
    pub peak: f64,
    /// Mean relative change of the peak against velocity Verlet's finest Δt on the same
    /// packing, and its standard error.
    pub change: (f64, f64),
    /// Mean change of φ_peak, degrees, and its standard error.
    pub angle_change: (f64, f64),
    /// Mean run time of the loading, s.
    pub run_time: f64,
}

impl DtRow {
    /// True when the 95 % interval (± 2 SE) of the peak's change lies within ±`tolerance`.
    pub fn within(&self, tolerance: f64) -> bool {
        self.change.0.abs() + 2.0 * self.change.1 <= tolerance
    }
}

/// Mean and standard error of `x` (SE 0 for fewer than two values).
fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (m, 0.0);
    }
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

/// The base scenario with the packing's seed `seed`.
fn with_seed(base: &Scenario, seed: u64) -> anyhow::Result<Scenario> {
    let text = base
        .text
        .lines()
        .map(|l| match l.split('=').next().unwrap_or("").trim() {
            "seed" => format!("seed = {seed}"),
            _ => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    Scenario::from_text(&base.path, &text).map_err(|e| anyhow::anyhow!("seed {seed}: {e}"))
}

/// Runs `dts` at `period` for both schemes on every packing of [`SEEDS`] (work in `work`);
/// returns the rows (velocity Verlet's, then the predicted scheme's, finest Δt first) and every
/// run.
pub fn run(
    base: &Scenario,
    dts: &[f64],
    period: f64,
    work: &Path,
    stop: &AtomicBool,
) -> anyhow::Result<(Vec<DtRow>, Vec<BiaxialPoint>)> {
    let schemes = [Integrator::VelocityVerlet, Integrator::Predicted];
    let cases: Vec<_> = schemes
        .iter()
        .flat_map(|&s| dts.iter().map(move |&d| (d, period, s)))
        .collect();
    let mut all = Vec::new();
    // Per scheme and Δt: the paired changes of the peak and of φ, and the run times.
    let mut changes = vec![(Vec::new(), Vec::new(), Vec::new(), Vec::new()); cases.len()];
    for seed in SEEDS {
        let scenario = with_seed(base, seed)?;
        let points =
            accuracy::biaxial_cases(&scenario, &cases, &work.join(format!("seed-{seed}")), stop)?;
        let reference = points
            .iter()
            .find(|p| p.scheme == schemes[0].name() && p.dt == dts[0])
            .cloned();
        if let Some(r) = reference {
            for p in &points {
                let k = cases
                    .iter()
                    .position(|c| c.2.name() == p.scheme && c.0 == p.dt)
                    .expect("a point of a case");
                let c = &mut changes[k];
                c.0.push((p.peak_deviator - r.peak_deviator) / r.peak_deviator);
                c.1.push(p.peak_angle - r.peak_angle);
                c.2.push(p.peak_deviator);
                c.3.push(p.run_time);
            }
        }
        all.extend(points);
    }
    let rows = cases
        .iter()
        .zip(&changes)
        .filter(|(_, c)| !c.0.is_empty())
        .map(|(&(dt, _, scheme), c)| DtRow {
            scheme: scheme.name(),
            dt,
            runs: c.0.len(),
            peak: mean_se(&c.2).0,
            change: mean_se(&c.0),
            angle_change: mean_se(&c.1),
            run_time: mean_se(&c.3).0,
        })
        .collect();
    Ok((rows, all))
}

/// The largest Δt of `scheme`, beyond velocity Verlet's finest (the reference), whose row and
/// every finer one's are within `tolerance` ([`DtRow::within`]); `None` when the first is not.
pub fn largest_within(rows: &[DtRow], scheme: Integrator, tolerance: f64) -> Option<f64> {
    let mut best = None;
    let reference = rows.first().map(|r| (r.scheme, r.dt));
    for r in rows.iter().filter(|r| r.scheme == scheme.name()) {
        if Some((r.scheme, r.dt)) == reference {
            continue;
        }
        if !r.within(tolerance) {
            break;
        }
        best = Some(r.dt);
    }
    best
}

/// The narrowest 95 % interval (2 SE) of the peak's change among `scheme`'s rows beyond the
/// reference, relative.
pub fn narrowest_interval(rows: &[DtRow], scheme: Integrator) -> f64 {
    rows.iter()
        .filter(|r| r.scheme == scheme.name() && r.change.1 > 0.0)
        .map(|r| 2.0 * r.change.1)
        .fold(f64::INFINITY, f64::min)
}
