//! A parsed scenario checked and assembled: the law, the particles and walls, the time step and
//! its bound, the step counts, the recording; every derived number finite, or refused.

use crate::model::timestep::Integrator;
use glam::DVec2;

use crate::engine::neighbours;
use crate::engine::world::Settings;
use crate::model::particles::Particles;
use crate::model::timestep;
use crate::model::units::short;
use crate::model::walls::{Wall, WallControl};

use super::parse::join;
use super::*;

impl Ctx {
    pub(super) fn build(mut self, spec: ScenarioSpec) -> Res<Scenario> {
        let sim = &spec.simulation;
        self.integrator = self.integrator(sim.integrator.as_deref())?;
        let integrator = self.integrator;
        let law = self.contact_law(&spec.contact)?;
        let max_overlap = sim.max_overlap.unwrap_or(DEFAULT_MAX_OVERLAP);
        if !(max_overlap > 0.0 && max_overlap <= 1.0) {
            return Err(self.err(
                "simulation.max_overlap",
                format!("max_overlap must be in (0, 1], got {}", short(max_overlap)),
                "give the largest allowed overlap as a fraction of the smaller radius, e.g. 0.2",
            ));
        }
        let particles = self.particles(&spec.particles)?;
        self.particle_numbers(&particles, &spec.particles)?;
        let (walls, box_walls) = match &spec.biaxial {
            Some(b) => {
                let (walls, roles) = self.biaxial_walls(b, &spec, &law)?;
                (walls, Some(roles))
            }
            None => (self.walls(&spec.walls, &law)?, None),
        };
        self.check_initial_overlaps(&particles, &walls, max_overlap)?;

        // Time step: the stiffest spring and the smallest pair mass bound it.
        let mut masses = particles.mass.clone();
        masses.sort_by(f64::total_cmp);
        let m12_min = if masses.len() >= 2 {
            masses[0] * masses[1] / (masses[0] + masses[1])
        } else {
            masses[0]
        };
        let k = law.normal.stiffest();
        let gamma = law.normal.damping();
        let collision_time = timestep::linear_collision(k, gamma, m12_min)
            .map(|(tc, _)| tc)
            .unwrap_or(std::f64::consts::PI * (m12_min / k).sqrt());
        let mut dt_critical = integrator.critical_dt(k, gamma, m12_min);
        // Which spring sets the bound, for the message (the normal one unless kt, γt bind).
        let mut bound_by = format!("the normal spring k = {k:.4e} N/m with γn = {gamma:e} kg/s");
        let mut bound_field = "contact";
        if let Some(f) = law.friction.filter(|f| f.kt > 0.0) {
            let tangential = integrator.critical_dt(
                f.kt,
                f.gamma_t,
                timestep::tangential_effective_mass(m12_min),
            );
            if tangential < dt_critical {
                dt_critical = tangential;
                bound_field = "contact.kt";
                bound_by = format!(
                    "the tangential spring kt = {:.4e} N/m with γt = {:e} kg/s",
                    f.kt, f.gamma_t
                );
            }
        }
        if !(dt_critical.is_normal() && dt_critical > 0.0 && collision_time.is_normal()) {
            let zeta = timestep::damping_ratio(k, gamma, m12_min);
            let (field, fix) = if zeta > 1e3 {
                ("contact.gamma_n", format!("lower gamma_n: critical damping (ζ = 1) of the smallest pair is γn = {} kg/s", short(2.0 * (k * m12_min).sqrt())))
            } else {
                ("contact", "give stiffnesses (N/m) and particle masses (kg) whose collision time √(m/k) a double can hold".into())
            };
            return Err(self.err(field, format!("no time step can integrate {bound_by} on the smallest pair mass {} kg: its stability bound is {} s (damping ratio ζ = {})", short(m12_min), short(dt_critical), short(zeta)), fix));
        }
        let (dt, dt_auto) = match &sim.dt {
            TimeStepSpec::Seconds(dt) => (
                self.positive("simulation.dt", *dt, "the time step in seconds")?,
                false,
            ),
            TimeStepSpec::Keyword(k) if k == "auto" => (collision_time / AUTO_DT_DIVISOR, true),
            TimeStepSpec::Keyword(k) => {
                return Err(self.err(
                    "simulation.dt",
                    format!("dt = \"{k}\" is neither a number nor \"auto\""),
                    "write dt = 2e-7 (seconds) or dt = \"auto\" (collision time / 50)",
                ))
            }
        };
        if dt >= dt_critical {
            let zeta = timestep::damping_ratio(k, gamma, m12_min);
            let overdamped = match zeta > 1.0 {
                true => format!("; the dashpot sets this bound (damping ratio ζ = {}): lowering gamma_n to critical damping, {} kg/s, allows {} s", short(zeta), short(2.0 * (k * m12_min).sqrt()), short(integrator.critical_dt(k, 2.0 * (k * m12_min).sqrt(), m12_min))),
                false => String::new(),
            };
            let fix = if dt_auto {
                // "auto" is t_c/50 of the normal spring; a stiff kt or a heavy damping (ζ ≫ 1)
                // can bound dt below it.
                format!(
                    "dt = \"auto\" ({dt:.4e} s) follows the normal collision time only: give dt = {:.4e} s \
                     (0.9 of the bound) explicitly, or lower the stiffness or damping that sets the bound",
                    0.9 * dt_critical
                ) + &overdamped
            } else if collision_time / AUTO_DT_DIVISOR < dt_critical {
                format!(
                    "use dt = \"auto\" ({:.4e} s, the collision time / 50) or any dt well below {dt_critical:.4e} s",
                    collision_time / AUTO_DT_DIVISOR
                ) + &overdamped
            } else {
                format!("give dt = {:.4e} s (0.9 of the bound)", 0.9 * dt_critical) + &overdamped
            };
            return Err(self.err(
                if dt_auto { bound_field } else { "simulation.dt" },
                format!(
                    "dt = {dt:.4e} s is beyond the stability bound {dt_critical:.4e} s set by {bound_by} \
                     on the smallest pair mass {m12_min:.4e} kg (ω·dt must stay below {})",
                    integrator.bound_formula().to_owned()
                        + match integrator {
                            Integrator::VelocityVerlet => "",
                            Integrator::Predicted => " with integrator = \"predicted\"",
                        }
                ),
                fix,
            ));
        }
        let duration = match (sim.duration, &spec.biaxial) {
            (Some(d), _) => {
                self.positive("simulation.duration", d, "the simulated time in seconds")?
            }
            (None, Some(b)) => 0.5 * b.period,
            (None, None) => {
                return Err(self.err(
                    "simulation",
                    "missing field `duration`",
                    "add `duration = …` (seconds) to [simulation]",
                ))
            }
        };
        let interval = self.positive(
            "simulation.output_interval",
            sim.output_interval,
            "the time between output rows in seconds",
        )?;
        // Shorter than a step, either would run silently as one step.
        for (key, v, what) in [
            ("duration", duration, "the run"),
            ("output_interval", interval, "a row"),
        ] {
            if v < dt {
                return Err(self.err(
                    &join("simulation", key),
                    format!("{key} = {v:e} s is shorter than one time step ({dt:.4e} s)"),
                    format!("give {what} at least one step: {key} ≥ {dt:.4e} s"),
                ));
            }
        }
        let gravity = DVec2::from(sim.gravity);
        if !gravity.is_finite() {
            return Err(self.err(
                "simulation.gravity",
                "gravity must be finite",
                "e.g. gravity = [0.0, -9.81]",
            ));
        }
        let a_min = particles
            .radius
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let skin = match sim.skin {
            Some(s) => self.positive("simulation.skin", s, "the Verlet skin in metres")?,
            None => DEFAULT_SKIN_FRACTION * a_min,
        };
        // Step counts beyond 10¹² (a week at 10⁶ steps per second) are refused: `dt = 1e-320` had
        // asked for 18446744073709551615 steps and run on and on.
        let count = |time: f64, time_field: &str| -> Res<u64> {
            let n = (time / dt).round();
            if n.is_finite() && n <= MAX_STEPS {
                return Ok(n.max(1.0) as u64);
            }
            let (field, fix) = if dt < 1e-6 * collision_time {
                (
                    "simulation.dt",
                    format!(
                        "use dt = \"auto\" ({} s, the collision time / 50)",
                        short(collision_time / AUTO_DT_DIVISOR)
                    ),
                )
            } else {
                (
                    time_field,
                    format!("give at most {} s", short(MAX_STEPS * dt)),
                )
            };
            Err(self.err(
                field,
                format!(
                    "{time_field} / dt = {} / {} s is {}: beyond the {} steps a run may take",
                    short(time),
                    short(dt),
                    match n.is_finite() {
                        true => format!("{} steps", short(n)),
                        false => "more steps than a double counts".into(),
                    },
                    short(MAX_STEPS)
                ),
                fix,
            ))
        };
        let duration_field = match (sim.duration, &spec.biaxial) {
            (None, Some(_)) => "biaxial.period",
            _ => "simulation.duration",
        };
        let steps = count(duration, duration_field)?;
        if let Some(b) = &spec.biaxial {
            count(b.preparation_max_time, "biaxial.preparation_max_time")?;
            let i = {
                let d = 2.0 * particles.radius.iter().sum::<f64>() / particles.len() as f64;
                let rho = particles.total_mass() / particles.total_area();
                b.final_strain * std::f64::consts::PI / b.period * d * (rho / b.pressure).sqrt()
            };
            if !(i.is_finite() && i > 0.0) {
                return Err(self.err(
                    "biaxial.pressure",
                    format!(
                        "p = {} N/m gives the inertial number I = ε̇ d √(ρ/p) = {}",
                        short(b.pressure),
                        short(i)
                    ),
                    "give the side pressure in N/m (the paper: 20 to 500 N/m)",
                ));
            }
        }
        let output_every = ((interval / dt).round() as u64).max(1);
        // A stress-controlled wall's damping is integrated explicitly: stable for γ_w Δt/m_w < 2.
        // (A biaxial scenario's walls are made fixed here and checked below.)
        for (k, w) in walls.iter().enumerate() {
            if let WallControl::Stress { mass, damping, .. } = w.control {
                let field = format!("walls[{k}].motion.damping");
                let wall = (format!("wall \"{}\": ", w.name), "the wall heavier (mass");
                self.explicit_damping(&field, wall, damping, mass, dt)?;
            }
        }
        if let Some(b) = &spec.biaxial {
            self.biaxial_wall_stability(b, dt, particles.total_area())?;
        }
        let r = &spec.recording;
        if r.every_steps.is_some() && r.every_time.is_some() {
            return Err(self.err(
                "recording.every_time",
                "both `every_steps` and `every_time` are given",
                "keep one: every_steps = 500 (steps) or every_time = 1e-4 (seconds)",
            ));
        }
        if r.every_steps == Some(0) {
            return Err(self.err(
                "recording.every_steps",
                "every_steps = 0",
                "give the steps between frames, at least 1",
            ));
        }
        if let Some(t) = r.every_time {
            self.positive(
                "recording.every_time",
                t,
                "the simulated time between frames in seconds",
            )?;
        }
        self.non_negative(
            "recording.contact_force_min",
            r.contact_force_min,
            "a multiple of the mean normal force (0 draws every contact)",
        )?;
        self.positive(
            "recording.strain_radius",
            r.strain_radius,
            "the coarse-graining radius in mean diameters, e.g. 3",
        )?;
        self.positive(
            "recording.queue",
            r.queue as f64,
            "the frames held for the logger, e.g. 4",
        )?;
        let settings = Settings {
            dt,
            gravity,
            skin,
            max_overlap,
            suggested_dt: collision_time / AUTO_DT_DIVISOR,
            integrator,
        };
        Ok(Scenario {
            path: self.file.clone(),
            text: self.text.clone(),
            spec,
            particles,
            walls,
            box_walls,
            law,
            dt,
            dt_auto,
            dt_critical,
            collision_time,
            steps,
            output_every,
            settings,
        })
    }

    /// The scheme named by `simulation.integrator` (velocity Verlet when absent).
    fn integrator(&self, name: Option<&str>) -> Res<Integrator> {
        let Some(name) = name else {
            return Ok(Integrator::VelocityVerlet);
        };
        Integrator::from_name(name).ok_or_else(|| {
            self.err(
                "simulation.integrator",
                format!("integrator = \"{name}\" is not a scheme dem has"),
                format!(
                    "write integrator = \"{}\" (the default: dashpots on the half-step velocity) or \"{}\" (second order with dashpots)",
                    Integrator::NAMES[0],
                    Integrator::NAMES[1]
                ),
            )
        })
    }

    /// A stress-controlled wall's damping γ on a wall of `mass`, integrated explicitly: stable
    /// for γ Δt/m_w below the scheme's limit (2 for velocity Verlet, 1 for the predicted one). `(wall, heavier)` name the wall and what to make heavier in the messages.
    pub(super) fn explicit_damping(
        &self,
        field: &str,
        (wall, heavier): (String, &str),
        damping: f64,
        mass: f64,
        dt: f64,
    ) -> Res<()> {
        let c = damping * dt / mass;
        let limit = self.integrator.damping_limit();
        if c < limit {
            return Ok(());
        }
        Err(self.err(
            field,
            format!("{wall}damping·dt/mass = {damping:e}·{dt:.4e}/{mass:e} = {} ≥ {limit} (the bound of integrator = \"{}\"): its explicit damping is unstable", ratio(c), self.integrator.name()),
            format!("make {heavier} ≥ {:.2e} kg) or the damping lighter (≤ {:.2e} kg/s)", damping * dt / limit, limit * mass / dt),
        ))
    }

    /// The biaxial walls' explicit damping, stable for γ Δt/m_w < 2: the loading's
    /// `wall_damping`, and the preparation's γ = p·L/speed (both on walls of `wall_mass`).
    pub(super) fn biaxial_wall_stability(
        &self,
        b: &BiaxialSpec,
        dt: f64,
        particle_area: f64,
    ) -> Res<()> {
        if let Some(v) = b.preparation_speed {
            self.positive(
                "biaxial.preparation_speed",
                v,
                "the preparation's closing speed in m/s",
            )?;
        }
        if let Some(m) = b.preparation_wall_mass {
            self.positive(
                "biaxial.preparation_wall_mass",
                m,
                "the preparation's wall mass in kg",
            )?;
        }
        let m = b.wall_mass;
        let wall = (
            "the side wall's ".to_owned(),
            "the walls heavier (biaxial.wall_mass",
        );
        self.explicit_damping("biaxial.wall_damping", wall, b.wall_damping, m, dt)?;
        if let Some(p) = b.preparation_pressure {
            self.positive(
                "biaxial.preparation_pressure",
                p,
                "the pre-load pressure in N/m",
            )?;
        }
        // Each stage: the pre-load's and, after a pre-load, the one at the run's pressure.
        let m = b.preparation_mass();
        let mut stages = vec![b.preload()];
        if b.preload() != b.pressure {
            stages.push(b.pressure);
        }
        for p in stages {
            let speed = b.closing_speed_at(p);
            let damping = b.stage_damping(p, particle_area);
            let c = damping * dt / m;
            let limit = self.integrator.damping_limit();
            if c >= limit {
                return Err(self.err(
                    "biaxial.preparation_speed",
                    format!("the preparation's wall damping p·L/speed = {damping:.3e} kg/s (p = {} N/m, speed {} m/s) on walls of {m:e} kg is unstable at dt = {dt:.4e} s (damping·dt/mass = {} ≥ {limit})", short(p), short(speed), ratio(c)),
                    format!(
                        "raise biaxial.{} to at least {} kg or preparation_speed to at least {} m/s",
                        if b.preparation_wall_mass.is_some() { "preparation_wall_mass" } else { "wall_mass" },
                        short(m * c / (0.95 * limit)),
                        short(speed * c / (0.95 * limit))
                    ),
                ));
            }
        }
        Ok(())
    }

    pub(super) fn check_initial_overlaps(
        &self,
        p: &Particles,
        walls: &[Wall],
        limit: f64,
    ) -> Res<()> {
        for [i, j] in neighbours::candidate_pairs(&p.pos, &p.radius, 0.0) {
            let (i, j) = (i as usize, j as usize);
            let delta = p.radius[i] + p.radius[j] - (p.pos[i] - p.pos[j]).length();
            let ratio = delta / p.radius[i].min(p.radius[j]);
            if ratio > limit {
                let field = if self.text.contains("[[particles.list]]") {
                    format!("particles.list[{j}]")
                } else {
                    "particles".into()
                };
                return Err(self.err(&field, format!("particles {i} and {j} overlap by {delta:.3e} m = {ratio:.3} of the smaller radius at the start (limit simulation.max_overlap = {})", short(limit)), "move them apart (the centres must be at least a_i + a_j apart), or raise simulation.max_overlap if the overlap is intended"));
            }
        }
        for (k, w) in walls.iter().enumerate() {
            for i in 0..p.len() {
                let delta = p.radius[i] - w.distance(p.pos[i]);
                if delta > limit * p.radius[i] {
                    return Err(self.err(&format!("walls[{k}].point"), format!("particle {i} overlaps wall \"{}\" by {delta:.3e} m = {} of its radius at the start (or lies behind it)", w.name, short(delta / p.radius[i])), "move the wall or the particles; the wall's normal must point into the domain where the particles are"));
                }
            }
        }
        Ok(())
    }
}

/// A ratio for a message: two decimals, or three significant digits when large (1e299 had
/// printed with 300 digits).
fn ratio(c: f64) -> String {
    if c.abs() < 1e4 {
        format!("{c:.2}")
    } else {
        format!("{c:.3e}")
    }
}
