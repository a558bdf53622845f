//! Error against run time for scenes with analytic answers: each scene is run by the real
//! `World` at time steps over two decades and its error against the exact value is measured
//! together with the wall-clock time of the run.
//!
//! Scenes (docs/contact-model.md §4):
//! * linear spring–dashpot collision: duration t_c and restitution e_n (§4.1, exact formulas);
//! * Luding collision without damping: restitution √(k1/k2), and with cohesion the most
//!   attractive force f_min = −kc k2 δ0/(k2 + kc), δ0 = (1 − k1/k2) δmax, δmax = v0 √(m12/k1);
//! * slide-to-roll: a disk sliding on a frictional floor ends rolling at 2 v0/3 after
//!   t* = v0/(3 μ g) (angular momentum about the contact point is conserved).
//! * viscous slip: a disk resting on a floor slides under a purely viscous tangential force;
//!   its slip decays exponentially at a rate set by γt, the mass and the inertia.
//!
//! Each scene runs under both integration schemes
//! ([`crate::model::timestep::Integrator`]).
//!
//! Contact start and end are located by linear interpolation of the overlap between steps, so
//! the detection itself does not limit the order to one.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec2;

use crate::engine::diagnostics::Interrupted;

use crate::engine::world::{Settings, World};
use crate::model::contact::{
    ContactLaw, CoulombFriction, FrictionLoad, LinearNormal, LudingNormal, NormalModel,
};
use crate::model::particles::Particles;
use crate::model::timestep::Integrator;
use crate::model::walls::Wall;

/// One point of a work-precision curve.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Point {
    /// Time step, s.
    pub dt: f64,
    /// Steps per contact duration, t_c/Δt.
    pub steps_per_time: f64,
    /// |measured − exact| / |exact|.
    pub error: f64,
    /// Wall-clock time of the run, s.
    pub run_time: f64,
}

impl Point {
    /// The point of a run at `dt` (`n` steps per contact) that measured `value` against
    /// `exact` in `run_time` seconds.
    fn new(dt: f64, n: f64, value: f64, exact: f64, run_time: f64) -> Self {
        Point {
            dt,
            steps_per_time: n,
            error: ((value - exact) / exact).abs(),
            run_time,
        }
    }
}

/// A quantity measured over a sweep of time steps.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Curve {
    /// The integration scheme (its scenario name).
    pub scheme: &'static str,
    /// What is measured, e.g. "linear collision: t_c".
    pub name: String,
    /// The exact value.
    pub exact: f64,
    /// The points, coarsest first.
    pub points: Vec<Point>,
    /// Observed order: slope of log(error) against log(Δt) (least squares over the points whose
    /// error is above round-off).
    pub order: f64,
}

/// Least-squares slope of log(error) against log(dt), over points with error > 1e-13.
pub fn observed_order(points: &[Point]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.error > 1e-13)
        .map(|p| (p.dt.ln(), p.error.ln()))
        .collect();
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return f64::NAN;
    }
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2))
    });
    num / den
}

fn settings(dt: f64, skin: f64, scheme: Integrator) -> Settings {
    Settings {
        dt,
        gravity: DVec2::ZERO,
        skin,
        max_overlap: 0.9,
        suggested_dt: dt,
        integrator: scheme,
    }
}

/// Two equal disks (radius a, mass m) approaching head-on at relative speed v0, just apart.
pub fn head_on(a: f64, m: f64, v0: f64, law: ContactLaw, dt: f64) -> World {
    head_on_with(a, m, v0, law, dt, Integrator::VelocityVerlet)
}

/// [`head_on`] integrated by `scheme`.
pub fn head_on_with(
    a: f64,
    m: f64,
    v0: f64,
    law: ContactLaw,
    dt: f64,
    scheme: Integrator,
) -> World {
    let mut p = Particles::default();
    let gap = 1e-9 * a;
    p.push(
        DVec2::new(-a - gap, 0.0),
        DVec2::new(0.5 * v0, 0.0),
        0.0,
        a,
        m,
    );
    p.push(
        DVec2::new(a + gap, 0.0),
        DVec2::new(-0.5 * v0, 0.0),
        0.0,
        a,
        m,
    );
    World::new(p, Vec::new(), law, settings(dt, 0.5 * a, scheme))
}

/// What a two-body collision gave: duration, restitution, most attractive normal force.
#[derive(Clone, Copy, Debug)]
pub struct Collision {
    /// Contact duration, s (overlap zero crossings interpolated between steps).
    pub duration: f64,
    /// −v_rel,out / v_rel,in.
    pub restitution: f64,
    /// The most negative normal force reached, N (0 without cohesion).
    pub f_min: f64,
    /// Wall-clock time, s.
    pub run_time: f64,
}

/// Runs a head-on collision until the pair separates (or `max_time` passes).
pub fn collide(mut w: World, max_time: f64) -> Collision {
    let a = w.particles.radius[0] + w.particles.radius[1];
    let overlap = |w: &World| a - (w.particles.pos[1] - w.particles.pos[0]).length();
    let v_in = (w.particles.vel[0] - w.particles.vel[1]).x;
    let start = Instant::now();
    let (mut t_in, mut f_min) = (None, 0.0f64);
    let mut prev = (w.time, overlap(&w));
    while w.time < max_time {
        w.step().expect("the study's collisions are stable");
        let d = overlap(&w);
        if let Some(o) = w.outcomes().first() {
            f_min = f_min.min(o.normal);
        }
        // The predicted scheme locates its switches inside the step: the force there was
        // reached too (Luding's most attractive force sits at one).
        for s in w.switches() {
            f_min = f_min.min(s.normal);
        }
        let cross = |(t0, d0): (f64, f64), (t1, d1): (f64, f64)| t0 + (t1 - t0) * d0 / (d0 - d1);
        match t_in {
            None if d > 0.0 => t_in = Some(cross(prev, (w.time, d))),
            Some(t0) if d <= 0.0 => {
                let t_out = cross(prev, (w.time, d));
                let v_out = (w.particles.vel[0] - w.particles.vel[1]).x;
                return Collision {
                    duration: t_out - t0,
                    restitution: -v_out / v_in,
                    f_min,
                    run_time: start.elapsed().as_secs_f64(),
                };
            }
            _ => {}
        }
        prev = (w.time, d);
    }
    Collision {
        duration: f64::INFINITY,
        restitution: 0.0,
        f_min,
        run_time: start.elapsed().as_secs_f64(),
    }
}

/// Time steps t/N for N over two and a half decades (coarse first).
fn steps_per(time: f64, ns: &[f64]) -> Vec<(f64, f64)> {
    ns.iter().map(|&n| (time / n, n)).collect()
}

/// The sweep's resolutions: steps per collision (or per sliding time).
pub const RESOLUTIONS: [f64; 8] = [10.0, 20.0, 40.0, 80.0, 160.0, 320.0, 640.0, 1280.0];

/// Linear collision of two 1 mm disks (m = 3π·1e-6 kg), k = 1e5 N/m, damping ratio ζ: t_c and e_n.
pub fn linear_collision(zeta: f64, resolutions: &[f64], scheme: Integrator) -> [Curve; 2] {
    let (a, m, k, v0) = (1e-3, 3.0 * std::f64::consts::PI * 1e-6, 1e5, 0.1);
    let m12 = 0.5 * m;
    let gamma = 2.0 * zeta * (k * m12).sqrt();
    let (tc, e) = crate::model::timestep::linear_collision(k, gamma, m12).expect("underdamped");
    let law = ContactLaw {
        normal: NormalModel::Linear(LinearNormal { k, gamma }),
        friction: None,
    };
    let mut dur = Vec::new();
    let mut res = Vec::new();
    for (dt, n) in steps_per(tc, resolutions) {
        let c = collide(head_on_with(a, m, v0, law, dt, scheme), 10.0 * tc);
        dur.push(Point::new(dt, n, c.duration, tc, c.run_time));
        res.push(Point::new(dt, n, c.restitution, e, c.run_time));
    }
    [
        curve(scheme, format!("linear, ζ = {zeta}: t_c"), tc, dur),
        curve(scheme, format!("linear, ζ = {zeta}: e_n"), e, res),
    ]
}

/// Luding collision (k1 = k2/2, k2 = 1e5 N/m, no damping): restitution √(k1/k2); with kc = k2/2,
/// the most attractive force f_min.
pub fn luding_collision(resolutions: &[f64], scheme: Integrator) -> [Curve; 2] {
    let (a, m, v0) = (1e-3, 3.0 * std::f64::consts::PI * 1e-6, 0.5);
    let m12 = 0.5 * m;
    let (k1, k2) = (5e4, 1e5);
    let w1 = (k1 / m12).sqrt();
    let w2 = (k2 / m12).sqrt();
    let tc = 0.5 * std::f64::consts::PI * (1.0 / w1 + 1.0 / w2);
    let plain = ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(k1, k2, 0.0, 0.0, None)),
        friction: None,
    };
    let kc = 0.5 * k2;
    let sticky = ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(k1, k2, kc, 0.0, None)),
        friction: None,
    };
    let e = (k1 / k2).sqrt();
    let dmax = v0 * (m12 / k1).sqrt();
    let f_min = -kc * k2 * (1.0 - k1 / k2) * dmax / (k2 + kc);
    let mut res = Vec::new();
    let mut fmin = Vec::new();
    for (dt, n) in steps_per(tc, resolutions) {
        let c = collide(head_on_with(a, m, v0, plain, dt, scheme), 10.0 * tc);
        res.push(Point::new(dt, n, c.restitution, e, c.run_time));
        let c = collide(head_on_with(a, m, v0, sticky, dt, scheme), 10.0 * tc);
        fmin.push(Point::new(dt, n, c.f_min, f_min, c.run_time));
    }
    [
        curve(scheme, "Luding: e_n = √(k1/k2)".into(), e, res),
        curve(scheme, "Luding + cohesion: f_min".into(), f_min, fmin),
    ]
}

/// Slide-to-roll: a 1 mm disk sliding at 5 cm/s on a floor with μ = 0.3 (Luding normal law with
/// k1 = k2 = 1e5 N/m, kt = 2e4 N/m, a little tangential damping so the stuck spring settles):
/// the rolling speed 2v0/3, measured 2 t* after the start. The time step is a fraction of the
/// disk–floor contact time t_c = π √(m/k).
pub fn slide_to_roll(resolutions: &[f64], scheme: Integrator) -> Curve {
    let (a, rho, g, mu, v0) = (1e-3, 3.0, 9.81, 0.3, 0.05);
    let m = rho * std::f64::consts::PI * a * a;
    let t_star = v0 / (3.0 * mu * g);
    let tc = std::f64::consts::PI * (m / 1e5f64).sqrt();
    let law = ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(1e5, 1e5, 0.0, 0.05, None)),
        friction: Some(CoulombFriction {
            kt: 2e4,
            gamma_t: 0.02,
            mu_s: mu,
            mu_d: mu,
            load: FrictionLoad::NetPlusAdhesion,
        }),
    };
    let exact = 2.0 * v0 / 3.0;
    let mut pts = Vec::new();
    for (dt, n) in steps_per(tc, resolutions) {
        let mut p = Particles::default();
        p.push(
            DVec2::new(0.0, a - m * g / 1e5),
            DVec2::new(v0, 0.0),
            0.0,
            a,
            m,
        );
        let mut s = settings(dt, 0.3 * a, scheme);
        s.gravity = DVec2::new(0.0, -g);
        let floor = Wall::new("floor", DVec2::ZERO, DVec2::Y, law);
        let mut w = World::new(p, vec![floor], law, s);
        let start = Instant::now();
        let steps = (2.0 * t_star / dt).round() as u64;
        w.run(steps).expect("the sliding disk is stable");
        let run_time = start.elapsed().as_secs_f64();
        let v = w.particles.vel[0].x;
        pts.push(Point::new(dt, n, v, exact, run_time));
    }
    curve(scheme, "slide-to-roll: v = 2v0/3".into(), exact, pts)
}

/// Viscous slip: a 1 mm disk resting on a floor (linear spring k = 100 N/m at its equilibrium
/// overlap δ = mg/k, no normal dashpot) slides at v0 = 1 cm/s under a purely viscous tangential
/// force f_t = −γt v_t (kt = 0, μ = 10: it never reaches the Coulomb limit). The slip of the
/// contact point decays as v_t(t) = v0 exp(−c t), c = γt (1/m + l²/I) with the lever l = a − δ
/// and I = m a²/2 (translation and spin both take up the force); it is measured at t = 1/c.
/// The time step is a fraction of 1/c. This is the scene of friction's dependence on the slip
/// velocity: velocity Verlet's half-step slip makes it first order.
pub fn viscous_slip(resolutions: &[f64], scheme: Integrator) -> Curve {
    let (a, rho, g, v0, k) = (1e-3, 3.0, 9.81, 0.01, 100.0);
    let m = rho * std::f64::consts::PI * a * a;
    let gamma_t = m / 3e-3;
    let delta = m * g / k;
    let lever = a - delta;
    let c = gamma_t * (1.0 / m + lever * lever / (0.5 * m * a * a));
    let decay = 1.0 / c;
    let law = ContactLaw {
        normal: NormalModel::Linear(LinearNormal { k, gamma: 0.0 }),
        friction: Some(CoulombFriction {
            kt: 0.0,
            gamma_t,
            mu_s: 10.0,
            mu_d: 10.0,
            load: FrictionLoad::NetPlusAdhesion,
        }),
    };
    let exact = v0 * (-1.0f64).exp();
    let mut pts = Vec::new();
    for (dt, n) in steps_per(decay, resolutions) {
        let mut p = Particles::default();
        p.push(DVec2::new(0.0, a - delta), DVec2::new(v0, 0.0), 0.0, a, m);
        let mut s = settings(dt, 0.3 * a, scheme);
        s.gravity = DVec2::new(0.0, -g);
        let floor = Wall::new("floor", DVec2::ZERO, DVec2::Y, law);
        let mut w = World::new(p, vec![floor], law, s);
        let start = Instant::now();
        w.run(n.round() as u64).expect("the sliding disk is stable");
        let run_time = start.elapsed().as_secs_f64();
        // The contact point's slip: the centre's speed plus the spin's at the lever below it.
        let slip = w.particles.vel[0].x + lever * w.particles.omega[0];
        pts.push(Point::new(dt, n, slip, exact, run_time));
    }
    curve(scheme, "viscous slip: v_t = v0/e".into(), exact, pts)
}

fn curve(scheme: Integrator, name: String, exact: f64, points: Vec<Point>) -> Curve {
    let order = observed_order(&points);
    Curve {
        scheme: scheme.name(),
        name,
        exact,
        points,
        order,
    }
}

/// Every analytic curve of the study, one resolution at a time (a set `stop` ends it early
/// between two resolutions: each is one short run per curve).
pub fn analytic(resolutions: &[f64], stop: &AtomicBool) -> Result<Vec<Curve>, Interrupted> {
    let mut out: Vec<Curve> = Vec::new();
    for &n in resolutions {
        if stop.load(Ordering::Relaxed) {
            return Err(Interrupted);
        }
        let mut curves = Vec::new();
        for scheme in [Integrator::VelocityVerlet, Integrator::Predicted] {
            curves.extend(linear_collision(0.0, &[n], scheme));
            curves.extend(linear_collision(0.1, &[n], scheme));
            curves.extend(luding_collision(&[n], scheme));
            curves.push(slide_to_roll(&[n], scheme));
            curves.push(viscous_slip(&[n], scheme));
        }
        match out.is_empty() {
            true => out = curves,
            false => out
                .iter_mut()
                .zip(curves)
                .for_each(|(c, m)| c.points.extend(m.points)),
        }
    }
    for c in &mut out {
        c.order = observed_order(&c.points);
    }
    Ok(out)
}

/// One biaxial run of the study: its setting, measured values and run time.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BiaxialPoint {
    /// The integration scheme.
    pub scheme: &'static str,
    /// Time step, s.
    pub dt: f64,
    /// Period T of the top wall, s.
    pub period: f64,
    /// Peak inertial number.
    pub inertial_number: f64,
    /// Peak deviator σzz − σxx, N/m.
    pub peak_deviator: f64,
    /// Friction angle at the peak, asin((σzz − σxx)/(σzz + σxx)), degrees.
    pub peak_angle: f64,
    /// Critical-state deviator, N/m.
    pub critical_deviator: f64,
    /// Wall-clock time of the loading, s.
    pub run_time: f64,
}

/// The preparation's wall mass of a biaxial scenario, kg.
fn spec_mass(s: &crate::io::scenario::Scenario) -> f64 {
    s.spec
        .biaxial
        .as_ref()
        .map_or(1.0, |b| b.preparation_mass())
}

/// Runs the loading of `base` (its preparation shared by every case, made once at the base
/// time step) for each `(dt, period, scheme)`; the first case is the reference. A case the
/// scenario check refuses (a Δt beyond the scheme's bound) is left out, with its reason on
/// stderr.
pub fn biaxial_cases(
    base: &crate::io::scenario::Scenario,
    cases: &[(f64, f64, Integrator)],
    work: &std::path::Path,
    stop: &AtomicBool,
) -> anyhow::Result<Vec<BiaxialPoint>> {
    use crate::experiments::biaxial;
    let cache = work.join("preparations");
    let prepared = biaxial::prepared(base, &cache, stop)?;
    let mut out = Vec::new();
    for (k, &(dt, period, scheme)) in cases.iter().enumerate() {
        let text = base
            .text
            .lines()
            .map(|l| {
                let key = l.split('=').next().unwrap_or("").trim();
                match key {
                    "dt" => format!("dt = {dt:e}"),
                    "period" => format!("period = {period:e}"),
                    "[simulation]" => format!("[simulation]\nintegrator = \"{}\"", scheme.name()),
                    "integrator" => String::new(),
                    _ => l.to_owned(),
                }
            })
            .collect::<Vec<_>>()
            .join("\n");
        // The case reuses the base preparation (made at the base Δt): its preparation walls are
        // made heavier in proportion to Δt so that their damping check, which a case's larger Δt
        // would fail, reads the base's damping·Δt/mass (the preparation itself is not rerun).
        let prep_mass = spec_mass(base) * (dt / base.dt).max(1.0);
        let text = text.replacen(
            "[biaxial]",
            &format!("[biaxial]\npreparation_wall_mass = {prep_mass:e}"),
            1,
        );
        let case = match crate::io::scenario::Scenario::from_text(&base.path, &text) {
            Ok(case) => case,
            // A Δt beyond what the scheme allows is a result of the study, not its failure.
            Err(e) => {
                eprintln!(
                    "study case dt = {dt:e}, T = {period}, {}: refused: {e}",
                    scheme.name()
                );
                continue;
            }
        };
        // The case's preparation is the base one, stepped from here on with the case's dt.
        let mut w = prepared.clone();
        w.set_dt(dt);
        w.settings.integrator = scheme;
        let key = biaxial::preparation_key(&case);
        crate::io::restart::save(&w, &cache.join(format!("prep-{key}.json")))?;
        let dir = work.join(format!("case-{k}"));
        let _claim = crate::io::output::claim(&dir, crate::io::output::Start::Overwrite)?;
        let start = Instant::now();
        let end = biaxial::run(&case, &dir, &cache, None, stop, false)?;
        let run_time = start.elapsed().as_secs_f64();
        let s = match end {
            biaxial::End::Done(s) => s,
            biaxial::End::BlewUp(d) => anyhow::bail!("study case dt = {dt:e}, T = {period}: {d}"),
            biaxial::End::Interrupted => return Err(Interrupted.into()),
        };
        out.push(BiaxialPoint {
            scheme: scheme.name(),
            dt,
            period,
            inertial_number: s.inertial_number,
            peak_deviator: s.peak_deviator,
            peak_angle: (s.peak_deviator / (s.peak_sigma_zz + s.peak_sigma_xx))
                .asin()
                .to_degrees(),
            critical_deviator: s.critical_deviator,
            run_time,
        });
    }
    Ok(out)
}
