//! `dem check`: a scenario or sweep checked, and what matters before a long run printed.

use std::path::Path;
use std::process::ExitCode;

use crate::experiments::biaxial;
use crate::io::scenario::{Scenario, ScenarioError};
use crate::model::contact::NormalModel;
use crate::model::timestep;
use crate::model::walls;

/// `dem check FILE`: a sweep's runs, or a scenario's report.
pub(crate) fn check(path: &Path) -> anyhow::Result<ExitCode> {
    if super::args::is_sweep(path) {
        let sweep = crate::experiments::sweep::load(path)?;
        println!(
            "sweep         {} — {} runs of {}",
            path.display(),
            sweep.scenarios.len(),
            sweep.spec.base.display()
        );
        for (r, s) in sweep.spec.runs.iter().zip(&sweep.scenarios) {
            let b = s.spec.biaxial.as_ref().expect("sweeps vary biaxial tests");
            println!(
                "  {:<16} p = {:>6} N/m  μ = {:<4} kc = {:<8e} T = {:.3} s  I = {:.1e}  {} steps  preparation {}",
                r.name, b.pressure, s.law.friction.map_or(0.0, |f| f.mu_s),
                s.law.normal.kc(),
                b.period, biaxial::inertial_number(s), s.steps, biaxial::preparation_key(s)
            );
            let set: Vec<String> = (r.set.iter().flat_map(crate::experiments::sweep::flat_set))
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            if r.group.is_some() || !set.is_empty() {
                println!(
                    "  {:<16} group {}{}",
                    "",
                    r.group
                        .as_deref()
                        .map_or("(by μ, kc)".into(), |g| format!("\"{g}\"")),
                    if set.is_empty() {
                        String::new()
                    } else {
                        format!("; set {}", set.join(", "))
                    }
                );
            }
        }
        if let Some(r) = &sweep.spec.reference {
            println!("  every group is compared with \"{r}\" (sensitivity.md, tornado.png)");
        }
        return Ok(ExitCode::SUCCESS);
    }
    match Scenario::load(path) {
        Ok(s) => {
            print!("{}", check_report(&s));
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => Ok(bad_input(&e)),
    }
}

/// A scenario's refusal printed, exit 2.
pub(crate) fn bad_input(e: &ScenarioError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// What `dem check` prints.
pub fn check_report(s: &Scenario) -> String {
    use std::fmt::Write;
    let p = &s.particles;
    let mut r = String::new();
    let _ = writeln!(
        r,
        "scenario      {}{}",
        s.path.display(),
        if s.spec.title.is_empty() {
            String::new()
        } else {
            format!(" — {}", s.spec.title)
        }
    );
    let _ = writeln!(r, "particles     {}", p.len());
    let _ = writeln!(r, "total mass    {:.6e} kg", p.total_mass());
    match walls::enclosed_box(&s.walls) {
        Some((lo, hi)) => {
            let area = (hi - lo).element_product();
            let _ = writeln!(
                r,
                "area fraction {:.4}  (Σπa² = {:.4e} m² in the wall box {:.4e} × {:.4e} m)",
                p.total_area() / area,
                p.total_area(),
                hi.x - lo.x,
                hi.y - lo.y
            );
        }
        None => {
            let _ = writeln!(
                r,
                "area fraction n/a (the walls do not enclose a box); Σπa² = {:.4e} m²",
                p.total_area()
            );
        }
    }
    let law = match s.law.normal {
        NormalModel::Linear(l) => format!("linear, k = {:e} N/m, γn = {} kg/s", l.k, l.gamma),
        NormalModel::Luding(l) => format!(
            "Luding, k1 = {:e}, k2 = {:e}, kc = {:e} N/m, γn = {} kg/s{}",
            l.k1,
            l.k2,
            l.kc,
            l.gamma,
            l.phi_f
                .map(|f| format!(", φf = {f} (k2 grows with δmax, capped)"))
                .unwrap_or_default()
        ),
    };
    let _ = writeln!(r, "normal law    {law}");
    match s.law.friction {
        Some(f) => {
            let _ = writeln!(
                r,
                "friction      μs = {}, μd = {}, kt = {:e} N/m, γt = {} kg/s, load {:?}",
                f.mu_s, f.mu_d, f.kt, f.gamma_t, f.load
            );
        }
        None => {
            let _ = writeln!(r, "friction      none (frictionless: no tangential work)");
        }
    }
    // Smallest and largest pair.
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p.mass[a].total_cmp(&p.mass[b]));
    let pairs: Vec<(&str, usize, usize)> = if p.len() >= 2 {
        vec![
            ("smallest", idx[0], idx[1]),
            ("largest", idx[p.len() - 1], idx[p.len() - 2]),
        ]
    } else {
        vec![("single (wall)", idx[0], idx[0])]
    };
    for (name, a, b) in pairs {
        let (m12, a12) = if a == b {
            (p.mass[a], 2.0 * p.radius[a])
        } else {
            (
                p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]),
                crate::model::contact::reduced_radius(p.radius[a], p.radius[b]),
            )
        };
        let text = match s.law.normal {
            NormalModel::Linear(l) => match timestep::linear_collision(l.k, l.gamma, m12) {
                Some((tc, e)) => format!("t_c = {tc:.4e} s, e_n = {e:.4}"),
                None => "overdamped: no rebound".into(),
            },
            NormalModel::Luding(_) => {
                let (tc, e) = timestep::simulate_collision(&s.law.normal, m12, a12, 0.1);
                format!("t_c = {tc:.4e} s, e_n = {e:.4} (at 0.1 m/s impact)")
            }
        };
        let _ = writeln!(r, "{name:<13} pair m12 = {m12:.4e} kg: {text}");
    }
    let _ = writeln!(
        r,
        "time step     dt = {:.4e} s{}; stability bound {:.4e} s under integrator = \"{}\" (margin ×{:.1}); t_c(k2, smallest pair) / dt = {:.1}",
        s.dt,
        if s.dt_auto { " (auto = t_c/50)" } else { "" },
        s.dt_critical,
        s.settings.integrator.name(),
        s.dt_critical / s.dt,
        s.collision_time / s.dt
    );
    if let Some(b) = &s.spec.biaxial {
        let _ = writeln!(
            r,
            "biaxial       prepare at p = {} N/m (frictionless, cohesionless), then load: top wall to ε_zz = −{} on a cosine of period {} s, right wall at p",
            b.pressure, b.final_strain, b.period
        );
        let i = biaxial::inertial_number(s);
        let _ = writeln!(
            r,
            "              peak inertial number I = {i:.2e} ({}); preparation key {}",
            if i <= 1e-3 {
                "quasi-static, ≤ 1e-3"
            } else {
                "NOT quasi-static: raise biaxial.period"
            },
            biaxial::preparation_key(s)
        );
    }
    let _ = writeln!(
        r,
        "run           {} steps ({:.4e} s), a series row every {} steps",
        s.steps,
        s.steps as f64 * s.dt,
        s.output_every
    );
    r
}
