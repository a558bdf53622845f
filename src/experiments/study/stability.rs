//! Stability: the measured limit of a contact oscillation against the bound of
//! docs/contact-model.md §4.7, ω0 Δt < 2(√(1 + ζ²) − ζ).

use std::sync::atomic::{AtomicBool, Ordering};

use glam::DVec2;

use crate::engine::diagnostics::Interrupted;

use crate::engine::world::{Settings, World};
use crate::model::contact::{ContactLaw, LinearNormal, NormalModel};
use crate::model::particles::Particles;
use crate::model::timestep::Integrator;
use crate::model::walls::Wall;

/// A disk of radius 1 mm pressed between two walls (overlap δ0 on each side) and displaced by
/// δ0/100: a linear oscillator of stiffness 2k and dashpot 2γ whose contacts never open.
/// Returns the world, integrated by `scheme`, and the scheme's stability bound (s).
pub fn pressed_disk(k: f64, zeta: f64, dt_over_bound: f64, scheme: Integrator) -> (World, f64) {
    let (a, m) = (1e-3, 3.0 * std::f64::consts::PI * 1e-6);
    let gamma = zeta * (2.0 * k * m).sqrt(); // ζ = 2γ / (2√(2k m))
    let bound = scheme.critical_dt(2.0 * k, 2.0 * gamma, m);
    let law = ContactLaw {
        normal: NormalModel::Linear(LinearNormal { k, gamma }),
        friction: None,
    };
    let delta0 = 1e-2 * a;
    let mut p = Particles::default();
    p.push(DVec2::new(0.01 * delta0, 0.0), DVec2::ZERO, 0.0, a, m);
    let walls = vec![
        Wall::new("left", DVec2::new(-a + delta0, 0.0), DVec2::X, law),
        Wall::new("right", DVec2::new(a - delta0, 0.0), -DVec2::X, law),
    ];
    let dt = dt_over_bound * bound;
    let settings = Settings {
        dt,
        gravity: DVec2::ZERO,
        skin: 0.5 * a,
        max_overlap: 0.9,
        suggested_dt: 0.5 * bound,
        integrator: scheme,
    };
    (World::new(p, walls, law, settings), bound)
}

/// True when the oscillation of [`pressed_disk`] at `dt_over_bound` grows tenfold within
/// 20 000 steps.
pub fn grows(k: f64, zeta: f64, dt_over_bound: f64, scheme: Integrator) -> bool {
    let (mut w, _) = pressed_disk(k, zeta, dt_over_bound, scheme);
    let x0 = w.particles.pos[0].x.abs();
    for _ in 0..20_000 {
        if w.step().is_err() {
            return true;
        }
        let x = w.particles.pos[0].x.abs();
        if !x.is_finite() || x > 10.0 * x0 {
            return true;
        }
    }
    false
}

/// The measured stability limit Δt_max / bound of the pressed-disk oscillation, by bisection
/// to 0.1 % (a set `stop` ends it early).
pub fn measured_limit(
    k: f64,
    zeta: f64,
    scheme: Integrator,
    stop: &AtomicBool,
) -> Result<f64, Interrupted> {
    let (mut lo, mut hi) = (0.5, 1.5);
    assert!(
        !grows(k, zeta, lo, scheme) && grows(k, zeta, hi, scheme),
        "the limit lies in [0.5, 1.5] of the bound"
    );
    while hi - lo > 1e-3 {
        if stop.load(Ordering::Relaxed) {
            return Err(Interrupted);
        }
        let mid = 0.5 * (lo + hi);
        if grows(k, zeta, mid, scheme) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// How a scene of the stability suite ended.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum Outcome {
    /// Ran to the end without a failure.
    Stable,
    /// `dem check` refused it (the message names the field and the fix).
    Refused(String),
    /// Stopped at run time with a diagnosis.
    Stopped(String),
}

impl Outcome {
    /// "stable", "refused", "stopped".
    pub fn kind(&self) -> &'static str {
        match self {
            Outcome::Stable => "stable",
            Outcome::Refused(_) => "refused",
            Outcome::Stopped(_) => "stopped",
        }
    }
}

/// A scene's result.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SceneResult {
    /// Scenario file.
    pub file: String,
    /// Its title.
    pub title: String,
    /// What happened.
    pub outcome: Outcome,
    /// Steps run.
    pub steps: u64,
    /// (E_end − E_0 − W) / max(E_0, E_end, W): energy gained beyond the work put in
    /// (negative: dissipated), relative.
    pub energy_change: f64,
    /// Largest overlap seen at the outputs, relative to the smaller radius of the pair.
    pub max_overlap: f64,
    /// Largest number of contacts of one disk seen.
    pub max_coordination: u32,
    /// The multi-contact bound Δt_pair/√Z_max over Δt (< 1: tighter than the time step).
    pub multi_contact_margin: f64,
    /// The run-time warning `dem run` gives when the margin drops below 1.
    pub warning: Option<String>,
}

/// The stability suite's scenes with the outcome each must have under velocity Verlet and
/// under the predicted scheme (the same file with `integrator = "predicted"`).
pub const SUITE: [(&str, &str, &str); 13] = [
    // At 3 steps per contact the predicted scheme's located touch (at 0.46 of a step here)
    // carries the energy 26 % over mid-contact (exit speed 1.6 % low): the run-time energy
    // check stops it. Its integration is stable (the pressed disk's limit is its bound);
    // at 10 steps per contact and finer its restitution error is 1000× below Verlet's.
    ("dt-0.5.toml", "stable", "stopped"),
    // Stable integration (the pressed-disk limit is at 1.0), but the energy error within one
    // contact exceeds the run-time check's 5 %: stopped as inaccurate.
    ("dt-0.9.toml", "stopped", "stopped"),
    ("dt-1.0.toml", "refused", "refused"),
    ("dt-1.1.toml", "refused", "refused"),
    ("stiff-k2-1e8.toml", "stable", "stable"),
    ("soft-k1-0.05.toml", "stable", "stable"),
    ("sticky-kc-5.toml", "stable", "stable"),
    ("radius-1-10.toml", "stable", "stable"),
    ("impact-10ms.toml", "stable", "stable"),
    ("pressure-1e4.toml", "stopped", "stopped"),
    ("undamped-1e6.toml", "stable", "stable"),
    ("mu-10.toml", "stable", "stable"),
    // A packing at 0.9 of the two-disk bound: velocity Verlet's energy error grows past the
    // check; the predicted scheme's stays below it for the whole run (measured, not derived).
    ("dense-dt-0.9.toml", "stopped", "stable"),
];

/// Runs one scene: checked as `dem check` does, then stepped with the run-time checks of
/// `dem run` (energy growth beyond 5 %, overlaps beyond `max_overlap`); a set `stop` ends it
/// early.
pub fn run_scene(path: &std::path::Path, stop: &AtomicBool) -> Result<SceneResult, Interrupted> {
    run_scene_with(path, None, stop)
}

/// [`run_scene`] with the scene's `[simulation] integrator` set to `scheme` (as the scene
/// says when `None`): the same file, checked and run under the other scheme.
pub fn run_scene_with(
    path: &std::path::Path,
    scheme: Option<Integrator>,
    stop: &AtomicBool,
) -> Result<SceneResult, Interrupted> {
    let file = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let loaded = match scheme {
        None => crate::io::scenario::Scenario::load(path),
        Some(scheme) => {
            let text = std::fs::read_to_string(path).unwrap_or_default();
            let line = format!("[simulation]\nintegrator = \"{}\"", scheme.name());
            crate::io::scenario::Scenario::from_text(path, &text.replacen("[simulation]", &line, 1))
        }
    };
    let s = match loaded {
        Ok(s) => s,
        Err(e) => {
            return Ok(SceneResult {
                file,
                title: String::new(),
                outcome: Outcome::Refused(e.to_string()),
                steps: 0,
                energy_change: 0.0,
                max_overlap: 0.0,
                max_coordination: 0,
                multi_contact_margin: f64::INFINITY,
                warning: None,
            })
        }
    };
    let mut w = s.world();
    let e0 = w.energies().total();
    let (mut max_overlap, mut zmax) = (0.0f64, 0u32);
    let mut outcome = Outcome::Stable;
    let mut warning = None;
    loop {
        if warning.is_none() {
            warning = crate::engine::world::health::multi_contact_warning(&w, s.dt_critical);
        }
        if let Err(d) = w.check_health(0.05) {
            outcome = Outcome::Stopped(d.to_string());
            break;
        }
        max_overlap = max_overlap.max(w.worst_pair_overlap().0);
        let z = crate::engine::world::health::coordination(
            w.particles.len(),
            &w.pairs.pairs,
            w.outcomes().iter().map(|o| o.overlap),
        );
        zmax = zmax.max(z.into_iter().max().unwrap_or(0));
        if w.step >= s.steps {
            break;
        }
        let chunk = s.output_every.min(s.steps - w.step);
        match w.run_until(chunk, stop) {
            Ok(ran) if ran < chunk => return Err(Interrupted),
            Ok(_) => {}
            Err(d) => {
                outcome = Outcome::Stopped(d.to_string());
                break;
            }
        }
    }
    let e1 = w.energies().total();
    Ok(SceneResult {
        file,
        title: s.spec.title.clone(),
        outcome,
        steps: w.step,
        energy_change: (e1 - e0 - w.work_in)
            / e0.abs()
                .max(e1.abs())
                .max(w.work_in.abs())
                .max(f64::MIN_POSITIVE),
        max_overlap,
        max_coordination: zmax,
        multi_contact_margin: s.dt_critical / (zmax.max(1) as f64).sqrt() / s.dt,
        warning,
    })
}
