//! A sensitivity study: each group of a sweep (one parameter changed from the base, the same
//! pressures, several seeds) against the reference group, as differences with 95 % intervals.
//!
//! - Δφ and Δc: the Mohr–Coulomb fit of the group minus the reference's, with the interval from
//!   a bootstrap over seeds. The k-th realisations of both groups share the particle placement
//!   (and, for a change the preparation does not read, the very packing), so the resample is
//!   paired: it draws seeds, and each drawn seed brings its run of both groups; the packing's
//!   noise common to both cancels. Groups with different realisation counts are resampled
//!   independently.
//! - Δ dilatancy: the mean over the pressures both groups have of (the group's mean slope − the
//!   reference's), with the standard errors added in quadrature and Student's t on the pooled
//!   degrees of freedom (unpaired, so conservative). Matching the pressures keeps the pressure
//!   dependence of the dilatancy out of the noise.

use crate::measure::analysis::mohr_coulomb;
use crate::measure::ensemble::{percentile, t_975, Delta, Group, SplitMix, BOOTSTRAP_SAMPLES};

/// Every group of `groups` (with their circles per point, in the same order) but the first
/// labelled `reference`, against it; with `box_circles` (the box-averaged stress's circles, in
/// the same order; empty for none) also Δφ of that reading. Deterministic (a fixed-seed
/// bootstrap).
pub fn sensitivity(
    reference: &str,
    groups: &[Group],
    circles: &[Vec<Vec<(f64, f64)>>],
    box_circles: &[Vec<Vec<(f64, f64)>>],
) -> Vec<Delta> {
    let Some(r) = groups.iter().position(|g| g.label == reference) else {
        return Vec::new();
    };
    (0..groups.len())
        .filter(|&g| g != r)
        .map(|g| {
            let mut d = delta(&groups[r], &circles[r], &groups[g], &circles[g]);
            if let (Some(a), Some(b), Some(ca), Some(cb)) = (
                &groups[r].box_averaged,
                &groups[g].box_averaged,
                box_circles.get(r),
                box_circles.get(g),
            ) {
                d.box_friction_angle_deg =
                    Some(b.fit.friction_angle_deg - a.fit.friction_angle_deg);
                d.box_friction_angle_deg_95 = bootstrap_difference(ca, cb).0;
            }
            // A label several groups share (one per kc) names the group with its kc/k2.
            if groups.iter().filter(|h| h.label == groups[g].label).count() > 1 {
                d.label = format!("{}, kc/k2 = {}", d.label, groups[g].kc_over_k2);
            }
            d
        })
        .collect()
}

fn delta(
    base: &Group,
    base_circles: &[Vec<(f64, f64)>],
    g: &Group,
    circles: &[Vec<(f64, f64)>],
) -> Delta {
    let (phi, c) = bootstrap_difference(base_circles, circles);
    // Dilatancy, pressure by pressure.
    let mut sum = 0.0;
    let mut var = 0.0;
    let mut df = 0;
    let mut pressures = Vec::new();
    for (p, s) in g.pressures.iter().zip(&g.dilatancy_slope) {
        if let Some(b) = (base.pressures.iter().zip(&base.dilatancy_slope)).find(|(bp, _)| *bp == p)
        {
            sum += s.mean - b.1.mean;
            var += s.se * s.se + b.1.se * b.1.se;
            df += (s.n + b.1.n).saturating_sub(2);
            pressures.push(*p);
        }
    }
    let m = pressures.len().max(1) as f64;
    Delta {
        label: g.label.clone(),
        friction_angle_deg: g.fit.friction_angle_deg - base.fit.friction_angle_deg,
        friction_angle_deg_95: phi,
        cohesion: g.fit.cohesion - base.fit.cohesion,
        cohesion_95: c,
        dilatancy: sum / m,
        dilatancy_95: (df > 0).then(|| t_975(df) * var.sqrt() / m),
        pressures,
        ..Delta::default()
    }
}

/// 95 % intervals of φ_b − φ_a (degrees) and c_b − c_a from resampling each point's
/// realisations of both groups (paired by seed when the shapes match).
#[allow(clippy::type_complexity)]
pub fn bootstrap_difference(
    a: &[Vec<(f64, f64)>],
    b: &[Vec<(f64, f64)>],
) -> (Option<[f64; 2]>, Option<[f64; 2]>) {
    let several = |x: &[Vec<(f64, f64)>]| x.iter().any(|p| p.len() > 1);
    if !several(a) && !several(b) {
        return (None, None);
    }
    let mut rng = SplitMix(0xd1ff);
    // Paired when every point has as many realisations in both groups: the k-th realisations
    // share the particle placement (and, unless the change is the preparation's, the packing),
    // so a resample draws seeds, and both groups' runs of each seed enter it.
    let paired = a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.len() == q.len());
    let (mut sa, mut sb) = (Vec::new(), Vec::new());
    let (mut phis, mut cs) = (Vec::new(), Vec::new());
    for _ in 0..BOOTSTRAP_SAMPLES {
        sa.clear();
        sb.clear();
        if paired {
            for (p, q) in a.iter().zip(b) {
                for _ in 0..p.len() {
                    let k = rng.below(p.len());
                    sa.push(p[k]);
                    sb.push(q[k]);
                }
            }
        } else {
            for (x, out) in [(a, &mut sa), (b, &mut sb)] {
                for p in x {
                    for _ in 0..p.len() {
                        out.push(p[rng.below(p.len())]);
                    }
                }
            }
        }
        if let (Some(fa), Some(fb)) = (mohr_coulomb(&sa), mohr_coulomb(&sb)) {
            phis.push(fb.friction_angle_deg - fa.friction_angle_deg);
            cs.push(fb.cohesion - fa.cohesion);
        }
    }
    let interval = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (v.len() >= 20).then(|| [percentile(v, 0.025), percentile(v, 0.975)])
    };
    (interval(&mut phis), interval(&mut cs))
}

/// The table of a sensitivity study (markdown).
pub fn table(reference: &str, base: Option<&Group>, deltas: &[Delta]) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    if let Some(b) = base {
        let _ = writeln!(
            t,
            "Reference `{reference}`: φ = {:.2}°, c = {:.2} N/m (pressures {:?} N/m)\n",
            b.fit.friction_angle_deg, b.fit.cohesion, b.pressures
        );
    }
    // The box-averaged stress's Δφ, when the study has it: the walls' Δφ of a change that
    // makes the loading less quasi-static includes the force that accelerates the packing.
    let boxed = deltas.iter().any(|d| d.box_friction_angle_deg.is_some());
    let _ = writeln!(
        t,
        "| change | Δφ (°) [95 %] | Δ dilatancy ± 95 % | Δc (N/m) [95 %] |{}",
        if boxed {
            " Δφ, box-averaged stress (°) [95 %] |"
        } else {
            ""
        }
    );
    let _ = writeln!(t, "|---|---|---|---|{}", if boxed { "---|" } else { "" });
    let range = |v: f64, r: Option<[f64; 2]>, d: usize| match r {
        Some([lo, hi]) => format!("{v:+.d$} [{lo:+.d$}, {hi:+.d$}]"),
        None => format!("{v:+.d$}"),
    };
    for d in deltas {
        let dil = match d.dilatancy_95 {
            Some(h) => format!("{:+.3} ± {h:.3}", d.dilatancy),
            None => format!("{:+.3}", d.dilatancy),
        };
        let box_cell = match (boxed, d.box_friction_angle_deg) {
            (false, _) => String::new(),
            (true, Some(v)) => format!(" {} |", range(v, d.box_friction_angle_deg_95, 2)),
            (true, None) => " – |".to_owned(),
        };
        let _ = writeln!(
            t,
            "| {} | {} | {dil} | {} |{box_cell}",
            d.label,
            range(d.friction_angle_deg, d.friction_angle_deg_95, 2),
            range(d.cohesion, d.cohesion_95, 1)
        );
    }
    t
}
