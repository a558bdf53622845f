//! The Mohr plane of a 2D stress state (compression positive, N/m): circles, yield lines, and
//! the paper's flow functions as references.
//!
//! A stress state with principal values σ1 ≥ σ2 is the circle of centre (σ1 + σ2)/2 and radius
//! (σ1 − σ2)/2 in the (σ, τ) plane. A Mohr–Coulomb yield line is τ = c + σ tan φ. A circle
//! touches the line when its radius equals its distance to it, R = C sin φ + c cos φ: the p–q
//! form of the fit in [`crate::measure::analysis::mohr_coulomb`].

use crate::measure::box_state::Tensor2;
use crate::measure::ensemble::Fits;

/// A Mohr circle, N/m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MohrCircle {
    /// (σ1 + σ2)/2.
    pub centre: f64,
    /// (σ1 − σ2)/2 ≥ 0.
    pub radius: f64,
}

impl MohrCircle {
    /// The circle of a full 2D tensor (shear included: the principal axes need not be the box's).
    pub fn of_tensor(t: &Tensor2) -> Self {
        let (s1, s2) = t.principal();
        Self::of_principal(s1, s2)
    }

    /// The circle through two normal stresses on perpendicular planes without shear (the walls'
    /// σzz and σxx), in either order.
    pub fn of_principal(a: f64, b: f64) -> Self {
        MohrCircle {
            centre: 0.5 * (a + b),
            radius: 0.5 * (a - b).abs(),
        }
    }

    /// The mobilised friction angle without cohesion, degrees: the line through the origin
    /// tangent to the circle, sin φ_mob = R / C. `None` when the centre is not in compression.
    pub fn mobilised_angle_deg(&self) -> Option<f64> {
        (self.centre > 0.0).then(|| (self.radius / self.centre).min(1.0).asin().to_degrees())
    }

    /// How far the circle is below `line`, N/m: (C sin φ + c cos φ) − R, the shear the state can
    /// still take at its mean stress. Zero when it touches, negative when it crosses the line.
    pub fn margin_to(&self, line: &YieldLine) -> f64 {
        let phi = line.friction_angle_deg.to_radians();
        self.centre * phi.sin() + line.cohesion * phi.cos() - self.radius
    }
}

/// A Mohr–Coulomb yield line τ = c + σ tan φ, with what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct YieldLine {
    /// φ, degrees.
    pub friction_angle_deg: f64,
    /// c, N/m.
    pub cohesion: f64,
    /// Where it comes from (shown beside the line).
    pub label: String,
}

impl YieldLine {
    /// τ on the line at σ, N/m.
    pub fn tau(&self, sigma: f64) -> f64 {
        self.cohesion + sigma * self.friction_angle_deg.to_radians().tan()
    }
}

/// The paper's macroscopic friction without cohesion (Luding 2004, Figs. 5 and 7), for the
/// friction coefficients it reports: μ = 0.5 gives the flow function's slope 0.588 (tan 30.5°),
/// μ = 0 about 13°. Both with c = 0. `None` for any other μ (the paper has no line to compare
/// with).
pub fn paper_line(mu: f64) -> Option<YieldLine> {
    const PAPER: [(f64, f64, &str); 2] = [
        (0.5, 30.5, "paper, μ = 0.5: τ = 0.588 σ (φ = 30.5°)"),
        (0.0, 13.0, "paper, μ = 0: φ ≈ 13°"),
    ];
    PAPER
        .iter()
        .find(|(m, _, _)| (mu - m).abs() < 1e-9)
        .map(|&(_, phi, label)| YieldLine {
            friction_angle_deg: phi,
            cohesion: 0.0,
            label: label.to_owned(),
        })
}

/// The flow function a sweep measured for friction `mu` and cohesion `kc` (N/m): the group of
/// `fits` with that μ and kc (of several, the sweep's reference), or, when there is none, the
/// group closest in μ and then in kc (the label says which group it is). `None` when the sweep
/// has no fitted group.
pub fn fitted_line(fits: &Fits, mu: f64, kc: f64) -> Option<YieldLine> {
    let reference = fits.reference.as_deref();
    let key = |g: &crate::measure::ensemble::Group| {
        (
            (g.mu - mu).abs(),
            (g.kc - kc).abs(),
            u8::from(Some(g.label.as_str()) != reference),
        )
    };
    let g = fits.groups.iter().min_by(|a, b| {
        key(a)
            .partial_cmp(&key(b))
            .unwrap_or(std::cmp::Ordering::Equal)
    })?;
    let phi = g.fit.friction_angle_deg;
    let range =
        |i: Option<[f64; 2]>| i.map_or(String::new(), |[a, b]| format!(" [{a:.1}, {b:.1}]"));
    let mut name = if fits.title.is_empty() {
        "sweep".to_owned()
    } else {
        fits.title.clone()
    };
    if !g.label.is_empty() {
        name = format!("{name}, group {}", g.label);
    }
    Some(YieldLine {
        friction_angle_deg: phi,
        cohesion: g.fit.cohesion,
        label: format!(
            "fit ({name}; μ = {}, kc/k2 = {:.3}, {} circles): φ = {phi:.1}°{}, c = {:.1}{} N/m",
            g.mu,
            g.kc_over_k2,
            g.fit.circles.len(),
            range(g.interval.friction_angle_deg_95),
            g.fit.cohesion,
            range(g.interval.cohesion_95),
        ),
    })
}
