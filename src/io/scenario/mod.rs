//! Scenarios: reading a TOML file, checking it, and building the [`World`] it describes.
//!
//! Loading is all-or-nothing: a scenario that would not run correctly (unknown key, missing
//! field, non-physical parameter, a time step beyond the stability bound, particles overlapping
//! at the start) gives a [`ScenarioError`] that names the file, the field and the fix.

mod error;
pub mod generate;
pub mod spec;

use std::path::{Path, PathBuf};

use glam::DVec2;

pub use error::{line_of, ScenarioError};

use crate::model::units::{short, short_numbers};
pub use spec::*;

use crate::model::contact::{ContactLaw, CoulombFriction, LinearNormal, LudingNormal, NormalModel};
use crate::engine::neighbours;
use crate::model::particles::Particles;
use crate::model::timestep;
use crate::model::walls::{Wall, WallControl, WallLength};
use crate::engine::world::{Settings, World};

/// Default of `simulation.max_overlap`.
pub const DEFAULT_MAX_OVERLAP: f64 = 0.2;
/// Default skin as a fraction of the smallest radius.
pub const DEFAULT_SKIN_FRACTION: f64 = 0.3;
/// The most steps a run (or a biaxial preparation) may take: 10¹².
pub const MAX_STEPS: f64 = 1e12;
/// `dt = "auto"` is the collision time divided by this.
pub const AUTO_DT_DIVISOR: f64 = 50.0;

/// A checked scenario, ready to build a world from.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// The file it came from.
    pub path: PathBuf,
    /// The file's text (kept for recordings and error lines).
    pub text: String,
    /// The parsed file.
    pub spec: ScenarioSpec,
    /// The particles it describes (generated ones included).
    pub particles: Particles,
    /// The walls.
    pub walls: Vec<Wall>,
    /// The particle–particle law.
    pub law: ContactLaw,
    /// The time step, s.
    pub dt: f64,
    /// True when `dt = "auto"`.
    pub dt_auto: bool,
    /// The stability bound of the time step, s.
    pub dt_critical: f64,
    /// The collision time of the stiffest spring and smallest pair mass, s.
    pub collision_time: f64,
    /// Steps to run.
    pub steps: u64,
    /// Steps between output rows.
    pub output_every: u64,
    /// World settings.
    pub settings: Settings,
}

type Res<T> = Result<T, ScenarioError>;

impl Scenario {
    /// How often a recording of this scenario takes a frame (`[recording]`, see
    /// [`RecordingSpec::every_steps`] for the default).
    pub fn recording_cadence(&self) -> crate::io::scenario::Cadence {
        use crate::io::scenario::Cadence;
        let r = &self.spec.recording;
        match (r.every_steps, r.every_time) {
            (Some(k), _) => Cadence::Steps(k),
            (None, Some(t)) => Cadence::Time(t),
            (None, None) => Cadence::Steps(self.output_every.max(self.steps / 400).max(200)),
        }
    }

    /// Reads and checks a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Res<Self> {
        let path = path.as_ref();
        let text = crate::io::output::read_input(path, "scenario file").map_err(|e| {
            let text = format!("{e:#}");
            let (problem, fix) = text.split_once("\n  fix: ").unwrap_or((&text, ""));
            let rerun = std::fs::File::open(path).ok().and_then(|mut f| {
                let mut head = [0u8; 3];
                std::io::Read::read_exact(&mut f, &mut head).ok()?;
                (&head == b"RRF").then_some(())
            });
            ScenarioError {
                file: path.to_path_buf(),
                field: String::new(),
                line: None,
                problem: problem.to_owned(),
                fix: match rerun {
                    Some(_) => "this is a Rerun recording: open it with `dem view` under a name that ends in .rrd".into(),
                    None if !fix.is_empty() => format!("{fix}; scenarios are TOML files, e.g. scenarios/biaxial.toml"),
                    None => "check the path; scenarios are TOML files, e.g. scenarios/biaxial.toml".into(),
                },
            }
        })?;
        Self::from_text(path, &text)
    }

    /// Parses and checks scenario text; `path` is used in messages only.
    pub fn from_text(path: impl AsRef<Path>, text: &str) -> Res<Self> {
        let cx = Ctx {
            file: path.as_ref().to_path_buf(),
            text: text.to_string(),
        };
        let spec: ScenarioSpec = toml::from_str(text).map_err(|e| cx.parse_error(&e))?;
        cx.build(spec)
    }

    /// Checks an already parsed (e.g. modified) scenario; `text` is used for error lines.
    pub fn from_spec(path: impl AsRef<Path>, text: &str, spec: ScenarioSpec) -> Res<Self> {
        let cx = Ctx {
            file: path.as_ref().to_path_buf(),
            text: text.to_string(),
        };
        cx.build(spec)
    }

    /// A new world at t = 0.
    pub fn world(&self) -> World {
        World::new(
            self.particles.clone(),
            self.walls.clone(),
            self.law,
            self.settings.clone(),
        )
    }
}

struct Ctx {
    file: PathBuf,
    text: String,
}

impl Ctx {
    fn err(
        &self,
        field: &str,
        problem: impl Into<String>,
        fix: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            file: self.file.clone(),
            field: field.to_string(),
            line: line_of(&self.text, field),
            problem: problem.into(),
            fix: fix.into(),
        }
    }

    fn parse_error(&self, e: &toml::de::Error) -> ScenarioError {
        let line = e.span().map(|s| {
            self.text[..s.start.min(self.text.len())]
                .matches('\n')
                .count()
                + 1
        });
        let msg = short_numbers(e.message().trim());
        let quoted = msg.split('`').nth(1).unwrap_or("").to_string();
        let mut table = line.map(|l| self.table_at(l)).unwrap_or_default();
        // A key of an inline table (`motion = { type = "stress", … }`) belongs to that table.
        if let Some(inline) = line.and_then(|l| self.inline_table_at(l)) {
            table = join(&table, &inline);
        }
        // The top-level tables are missing from the document, not from the table of line 1.
        if msg.starts_with("missing field")
            && ["simulation", "contact", "particles"].contains(&quoted.as_str())
        {
            table.clear();
        }
        let (field, fix) = if msg.starts_with("unknown field") {
            (
                join(&table, &quoted),
                format!(
                    "remove `{quoted}` or correct its spelling; {}",
                    msg.split_once(", ")
                        .map(|x| x.1)
                        .unwrap_or("see README.md for the fields")
                ),
            )
        } else if msg.starts_with("missing field") {
            let fix = match table.is_empty() {
                true => format!("add a [{quoted}] table (see README.md, scenario format)"),
                false => {
                    format!("add `{quoted} = …` to the table (see README.md, scenario format)")
                }
            };
            (join(&table, &quoted), fix)
        } else if msg.starts_with("unknown variant") {
            (
                table.clone(),
                format!(
                    "use one of the allowed values: {}",
                    msg.split_once(", ").map(|x| x.1).unwrap_or("")
                ),
            )
        } else if msg.starts_with("invalid length") {
            let key = line.and_then(|l| self.key_at(l));
            (
                key.map_or(table.clone(), |k| join(&table, &k)),
                "give the list with as many values as the field has: [x, y] for a point, normal or gravity, [min, max] for a radius range, [xmin, ymin, xmax, ymax] for a region".into(),
            )
        } else {
            let key = line.and_then(|l| self.key_at(l));
            (key.map_or(table.clone(), |k| join(&table, &k)), "correct the TOML syntax or the value's type at that line (numbers need a digit before the decimal point, strings need quotes)".into())
        };
        ScenarioError {
            file: self.file.clone(),
            field,
            line,
            problem: msg,
            fix,
        }
    }

    /// The key of the inline table that 1-based `line` sets (`key = { … }`), if it sets one.
    fn inline_table_at(&self, line: usize) -> Option<String> {
        let key = self.key_at(line)?;
        let l = self.text.lines().nth(line - 1)?;
        let value = l.split_once('=')?.1.trim_start();
        value.starts_with('{').then_some(key)
    }

    /// The key that 1-based `line` sets (`key = …`), if it sets one.
    fn key_at(&self, line: usize) -> Option<String> {
        let l = self.text.lines().nth(line.checked_sub(1)?)?;
        let (key, _) = l.split('#').next()?.split_once('=')?;
        let key = key.trim();
        let bare = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        bare.then(|| key.to_string())
    }

    /// The dotted table name in force at 1-based `line`.
    fn table_at(&self, line: usize) -> String {
        let mut table = String::new();
        let mut counts = Default::default();
        for raw in self.text.lines().take(line) {
            let l = raw.split('#').next().unwrap_or("").trim();
            if let Some(name) = error::table_header(l, &mut counts) {
                table = name;
            }
        }
        table
    }

    fn positive(&self, field: &str, v: f64, what: &str) -> Res<f64> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("{what} must be a positive number, got {}", short(v)),
                format!("set `{field}` to a value > 0 ({what})"),
            ))
        }
    }

    fn non_negative(&self, field: &str, v: f64, what: &str) -> Res<f64> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("{what} must be zero or positive, got {}", short(v)),
                format!("set `{field}` to a value ≥ 0 ({what})"),
            ))
        }
    }

    fn require(&self, field: &str, v: Option<f64>, fix: &str) -> Res<f64> {
        v.ok_or_else(|| {
            self.err(
                field,
                format!("`{field}` is required here"),
                fix.to_string(),
            )
        })
    }

    fn build(self, spec: ScenarioSpec) -> Res<Scenario> {
        let law = self.contact_law(&spec.contact)?;
        let sim = &spec.simulation;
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
        let walls = match &spec.biaxial {
            Some(b) => self.biaxial_walls(b, &spec, &law)?,
            None => self.walls(&spec.walls, &law)?,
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
        let mut dt_critical = timestep::critical_dt(k, gamma, m12_min);
        // Which spring sets the bound, for the message (the normal one unless kt, γt bind).
        let mut bound_by = format!("the normal spring k = {k:.4e} N/m with γn = {gamma:e} kg/s");
        let mut bound_field = "contact";
        if let Some(f) = law.friction.filter(|f| f.kt > 0.0) {
            let tangential = timestep::critical_dt(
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
                true => format!("; the dashpot sets this bound (damping ratio ζ = {}): lowering gamma_n to critical damping, {} kg/s, allows {} s", short(zeta), short(2.0 * (k * m12_min).sqrt()), short(timestep::critical_dt(k, 2.0 * (k * m12_min).sqrt(), m12_min))),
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
                     on the smallest pair mass {m12_min:.4e} kg (ω·dt must stay below 2(√(1+ζ²) − ζ))"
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
        };
        Ok(Scenario {
            path: self.file.clone(),
            text: self.text.clone(),
            spec,
            particles,
            walls,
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

    fn contact_law(&self, c: &ContactSpec) -> Res<ContactLaw> {
        let gamma = self.non_negative(
            "contact.gamma_n",
            c.gamma_n.unwrap_or(0.0),
            "the normal dashpot in kg/s",
        )?;
        let normal = match c.law {
            LawKind::Linear => {
                for (name, v) in [("k1", c.k1), ("k2", c.k2), ("kc", c.kc), ("phi_f", c.phi_f)] {
                    if v.is_some() {
                        return Err(self.err(&format!("contact.{name}"), format!("`{name}` belongs to Luding's law, but law = \"linear\""), "set law = \"luding\" to use k1, k2, kc, phi_f, or remove the field and give the linear stiffness `k`"));
                    }
                }
                let k = self.require(
                    "contact.k",
                    c.k,
                    "the linear law needs its stiffness: add k = 1e5 (N/m) to [contact]",
                )?;
                NormalModel::Linear(LinearNormal {
                    k: self.positive("contact.k", k, "the spring stiffness in N/m")?,
                    gamma,
                })
            }
            LawKind::Luding => {
                if c.k.is_some() {
                    return Err(self.err(
                        "contact.k",
                        "`k` belongs to the linear law, but law = \"luding\"",
                        "give k1 (loading) and k2 (unloading) instead, or set law = \"linear\"",
                    ));
                }
                let k1 = self.require(
                    "contact.k1",
                    c.k1,
                    "Luding's law needs the loading stiffness: add k1 = 5e4 (N/m) to [contact]",
                )?;
                let k2 = self.require(
                    "contact.k2",
                    c.k2,
                    "Luding's law needs the unloading stiffness: add k2 = 1e5 (N/m) to [contact]",
                )?;
                let k1 = self.positive("contact.k1", k1, "the loading stiffness in N/m")?;
                let k2 = self.positive("contact.k2", k2, "the un-/reloading stiffness in N/m")?;
                if k1 > k2 {
                    return Err(self.err("contact.k1", format!("k1 = {k1:e} N/m is larger than k2 = {k2:e} N/m"), "Luding's law needs k1 ≤ k2 (plastic loading is softer than elastic unloading): swap them or lower k1; k1 = k2 is a purely elastic contact"));
                }
                let kc = self.non_negative(
                    "contact.kc",
                    c.kc.unwrap_or(0.0),
                    "the cohesive stiffness in N/m",
                )?;
                if let Some(phi) = c.phi_f {
                    if !(phi > 0.0 && phi <= 1.0) {
                        return Err(self.err("contact.phi_f", format!("phi_f = {} is outside (0, 1]", short(phi)), "phi_f is the plastic-flow depth relative to a12, typically 0.05; remove it for a constant k2"));
                    }
                    if k1 == k2 {
                        return Err(self.err(
                            "contact.phi_f",
                            "phi_f needs k1 < k2 (with k1 = k2 there is no plastic range to limit)",
                            "remove phi_f, or set k1 < k2",
                        ));
                    }
                }
                NormalModel::Luding(LudingNormal::new(k1, k2, kc, gamma, c.phi_f))
            }
        };
        let (mu_s, mu_d, mu_field) = match (c.mu, c.mu_s, c.mu_d) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                return Err(self.err(
                    "contact.mu",
                    "`mu` and `mu_s`/`mu_d` are both set",
                    "give either mu (μs = μd) or both mu_s and mu_d",
                ))
            }
            (Some(mu), None, None) => (mu, mu, "contact.mu"),
            (None, Some(s), Some(d)) => (s, d, "contact.mu_s"),
            (None, Some(_), None) => {
                return Err(self.err(
                    "contact.mu_d",
                    "mu_s is set without mu_d",
                    "add mu_d (≤ mu_s), or use mu for μs = μd",
                ))
            }
            (None, None, Some(_)) => {
                return Err(self.err(
                    "contact.mu_s",
                    "mu_d is set without mu_s",
                    "add mu_s (≥ mu_d), or use mu for μs = μd",
                ))
            }
            (None, None, None) => (0.0, 0.0, "contact.mu"),
        };
        self.non_negative(mu_field, mu_s, "the static friction coefficient")?;
        self.non_negative("contact.mu_d", mu_d, "the dynamic friction coefficient")?;
        if mu_d > mu_s {
            return Err(self.err(
                "contact.mu_d",
                format!(
                    "mu_d = {} is larger than mu_s = {}",
                    short(mu_d),
                    short(mu_s)
                ),
                "dynamic friction cannot exceed static friction: set mu_d ≤ mu_s (or mu for both)",
            ));
        }
        let gamma_t = self.non_negative(
            "contact.gamma_t",
            c.gamma_t.unwrap_or(0.0),
            "the tangential dashpot in kg/s",
        )?;
        let friction = if mu_s > 0.0 {
            let kt = self.require("contact.kt", c.kt, "friction (mu > 0) needs a tangential spring: add kt (N/m) to [contact], e.g. kt = 0.2·k2 as in Luding (2008), or kt = 0 for viscous friction with gamma_t > 0")?;
            let kt = self.non_negative("contact.kt", kt, "the tangential stiffness in N/m")?;
            if kt == 0.0 && gamma_t == 0.0 {
                return Err(self.err(
                    "contact.kt",
                    "kt = 0 and gamma_t = 0: friction is on but no tangential force can arise",
                    "set kt > 0 (a tangential spring, e.g. 0.2·k2) or gamma_t > 0",
                ));
            }
            Some(CoulombFriction {
                kt,
                gamma_t,
                mu_s,
                mu_d,
                load: c.friction_load.unwrap_or_default(),
            })
        } else {
            if let Some(kt) = c.kt {
                self.non_negative("contact.kt", kt, "the tangential stiffness in N/m")?;
            }
            None
        };
        Ok(ContactLaw { normal, friction })
    }

    fn particles(&self, p: &ParticlesSpec) -> Res<Particles> {
        let density = match p.density {
            Some(d) => Some(self.positive("particles.density", d, "the areal density in kg/m²")?),
            None => None,
        };
        let mut out = Particles::default();
        match (&p.generate, p.list.is_empty()) {
            (Some(_), false) => return Err(self.err("particles.generate", "both `particles.list` and `particles.generate` are given", "use one of them")),
            (None, true) => return Err(self.err("particles", "no particles: neither `[[particles.list]]` nor `[particles.generate]` is given", "add [particles.generate] with count, radius, seed, region, or [[particles.list]] entries")),
            (None, false) => {
                for (k, q) in p.list.iter().enumerate() {
                    let f = |name: &str| format!("particles.list[{k}].{name}");
                    for (name, v) in [("x", q.x), ("y", q.y), ("vx", q.vx), ("vy", q.vy), ("omega", q.omega)] {
                        if !v.is_finite() {
                            return Err(self.err(&f(name), format!("{name} must be finite, got {}", short(v)), "give a finite number"));
                        }
                    }
                    let a = self.positive(&f("radius"), q.radius, "the radius in metres")?;
                    let m = match (q.mass, density) {
                        (Some(m), _) => self.positive(&f("mass"), m, "the mass in kg")?,
                        (None, Some(rho)) => rho * std::f64::consts::PI * a * a,
                        (None, None) => return Err(self.err(&f("mass"), format!("particle {k} has no mass and `particles.density` is not set"), "set particles.density (kg/m², mass = ρπa²) or give this particle a mass")),
                    };
                    out.push(DVec2::new(q.x, q.y), DVec2::new(q.vx, q.vy), q.omega, a, m);
                }
            }
            (Some(g), true) => {
                let rho = density.ok_or_else(|| self.err("particles.density", "generated particles need `particles.density`", "add density = … (kg/m²) to [particles]; the paper's 1950 disks of 0.02 kg total have ρ ≈ 3.0 kg/m²"))?;
                if g.count == 0 {
                    return Err(self.err("particles.generate.count", "count = 0", "generate at least one particle"));
                }
                // Particles are indexed by u32 in the pair list; a world takes 210–440 B per disk
                // with its contact history (`dem bench`, column B/p, 10⁴–10⁶ disks): 512 B is
                // assumed: a world refused here would not fit, or only just.
                if g.count > u32::MAX as usize {
                    return Err(self.err("particles.generate.count", format!("count = {} is beyond the {} particles a world can index", g.count, u32::MAX), "generate fewer particles"));
                }
                if let Some(available) = available_memory() {
                    let needed = g.count as f64 * 512.0;
                    if needed > available as f64 {
                        return Err(self.err("particles.generate.count", format!("count = {} needs about {:.1} GiB (about 0.5 KiB per disk with its contacts), more than the {:.1} GiB this machine has free", g.count, needed / GIB, available as f64 / GIB), "generate fewer particles, or run on a machine with more memory"));
                    }
                }
                let r0 = self.positive("particles.generate.radius", g.radius[0], "the smallest radius in metres")?;
                let r1 = self.positive("particles.generate.radius", g.radius[1], "the largest radius in metres")?;
                if r0 > r1 {
                    return Err(self.err("particles.generate.radius", format!("radius = [{}, {}] is not [min, max]", short(r0), short(r1)), "write the smaller radius first"));
                }
                let [x0, y0, x1, y1] = g.region;
                if !(x1 > x0 && y1 > y0 && g.region.iter().all(|v| v.is_finite())) {
                    return Err(self.err("particles.generate.region", format!("region {:?} is not [xmin, ymin, xmax, ymax] with xmax > xmin, ymax > ymin", g.region), "give the region as [xmin, ymin, xmax, ymax] in metres"));
                }
                let speed = self.non_negative("particles.generate.speed", g.speed, "the speed in m/s")?;
                let (pos, rad) = generate::random_disks(g.count, r0, r1, DVec2::new(x0, y0), DVec2::new(x1, y1), g.seed).map_err(|placed| {
                    let area = (x1 - x0) * (y1 - y0);
                    let mean_a2 = (r0 * r0 + r0 * r1 + r1 * r1) / 3.0;
                    let fraction = g.count as f64 * std::f64::consts::PI * mean_a2 / area;
                    self.err("particles.generate.region", format!("only {placed} of {} particles fit without overlap (the disks would cover {} of the region; random placement stops near 0.5)", g.count, short(fraction)), format!("enlarge the region (to at least {:.3e} m² for an area fraction of 0.4) or generate fewer particles; compress them afterwards with walls", g.count as f64 * std::f64::consts::PI * mean_a2 / 0.4))
                })?;
                let mut rng = generate::Rng::new(g.seed ^ 0xA5A5_A5A5);
                for (x, a) in pos.into_iter().zip(rad) {
                    let phi = rng.range(0.0, std::f64::consts::TAU);
                    let v = speed * DVec2::new(phi.cos(), phi.sin());
                    out.push(x, v, 0.0, a, rho * std::f64::consts::PI * a * a);
                }
            }
        }
        Ok(out)
    }

    /// Every particle's mass, radius, 1/m and 1/I must be normal positive numbers: a density of
    /// 1e-300 or a radius of 1e-300 m had given an infinite 1/I, and `check` had printed NaN.
    fn particle_numbers(&self, p: &Particles, spec: &ParticlesSpec) -> Res<()> {
        let normal = |v: f64| v.is_normal() && v > 0.0;
        for i in 0..p.len() {
            let (a, m) = (p.radius[i], p.mass[i]);
            if normal(a) && normal(m) && normal(p.inv_mass[i]) && normal(p.inv_inertia[i]) {
                continue;
            }
            let listed = !spec.list.is_empty();
            let field = match (listed, normal(a)) {
                (true, false) => format!("particles.list[{i}].radius"),
                (true, true) if spec.list[i].mass.is_some() => format!("particles.list[{i}].mass"),
                (false, false) => "particles.generate.radius".into(),
                // A density a user would give, on disks whose mass still degenerates: the radius.
                (false, true) if spec.density.is_some_and(|d| (1e-100..1e100).contains(&d)) => {
                    "particles.generate.radius".into()
                }
                _ => "particles.density".into(),
            };
            let which = [
                ("its radius", a),
                ("its mass", m),
                ("1/m", p.inv_mass[i]),
                ("1/I = 2/(m a²)", p.inv_inertia[i]),
            ]
            .into_iter()
            .find(|(_, v)| !normal(*v))
            .map_or("", |(w, _)| w);
            return Err(self.err(&field, format!("particle {i} (radius {} m): {which} is beyond what a double holds (1e-308 to 1e308)", short(a)), "give the radius in metres and the mass (or density, kg/m²) in SI units, within 1e-100 and 1e100"));
        }
        Ok(())
    }

    fn walls(&self, specs: &[WallSpec], law: &ContactLaw) -> Res<Vec<Wall>> {
        let mut walls: Vec<Wall> = Vec::new();
        for (k, w) in specs.iter().enumerate() {
            let f = |name: &str| format!("walls[{k}].{name}");
            if w.name.is_empty()
                || !w
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_')
            {
                return Err(self.err(
                    &f("name"),
                    format!(
                        "wall name \"{}\" is empty or has characters other than letters, digits, _",
                        w.name
                    ),
                    "name walls like left, right, bottom, top (the names become CSV columns)",
                ));
            }
            if specs[..k].iter().any(|o| o.name == w.name) {
                return Err(self.err(
                    &f("name"),
                    format!("two walls are named \"{}\"", w.name),
                    "give each wall its own name",
                ));
            }
            let n = DVec2::from(w.normal);
            if !(n.is_finite() && n.length() > 0.0) {
                return Err(self.err(
                    &f("normal"),
                    "the normal is zero or not finite",
                    "give the unit normal pointing into the domain, e.g. [0.0, 1.0] for a floor",
                ));
            }
            let p = DVec2::from(w.point);
            if !p.is_finite() {
                return Err(self.err(
                    &f("point"),
                    "the point is not finite",
                    "give a point of the wall line in metres",
                ));
            }
            let mut wall_law = *law;
            if !w.friction {
                wall_law.friction = None;
            }
            if !w.cohesion {
                wall_law.normal = wall_law.normal.without_cohesion();
            }
            let m = |name: &str| format!("walls[{k}].motion.{name}");
            let control = match &w.motion {
                MotionSpec::Fixed {} => WallControl::Fixed,
                MotionSpec::Velocity { velocity } => {
                    if !velocity.is_finite() {
                        return Err(self.err(
                            &m("velocity"),
                            "velocity must be finite",
                            "give the wall speed in m/s",
                        ));
                    }
                    WallControl::Velocity {
                        velocity: *velocity,
                    }
                }
                MotionSpec::Cosine {
                    travel,
                    period,
                    start,
                } => {
                    if !travel.is_finite() {
                        return Err(self.err(
                            &m("travel"),
                            "travel must be finite",
                            "give the total travel in metres (positive into the domain)",
                        ));
                    }
                    WallControl::Cosine {
                        travel: *travel,
                        period: self.positive(&m("period"), *period, "the period T in seconds")?,
                        start: self.non_negative(
                            &m("start"),
                            *start,
                            "the start time in seconds",
                        )?,
                    }
                }
                MotionSpec::Stress {
                    pressure,
                    mass,
                    damping,
                    length,
                    length_between,
                } => {
                    let length = match (length, length_between) {
                        (Some(l), None) => WallLength::Fixed(self.positive(&m("length"), *l, "the wall length in metres")?),
                        (None, Some([a, b])) => {
                            let find = |name: &String| specs.iter().position(|o| &o.name == name);
                            match (find(a), find(b)) {
                                (Some(ia), Some(ib)) if ia != k && ib != k && ia != ib => {
                                    let (na, nb) = (DVec2::from(specs[ia].normal).normalize(), DVec2::from(specs[ib].normal).normalize());
                                    if na.dot(nb) > -0.999_999 {
                                        return Err(self.err(&m("length_between"), format!("walls \"{a}\" and \"{b}\" are not parallel and facing each other"), "name two opposite walls, e.g. length_between = [\"bottom\", \"top\"]"));
                                    }
                                    WallLength::Between(ia, ib)
                                }
                                _ => return Err(self.err(&m("length_between"), format!("length_between = [\"{a}\", \"{b}\"] must name two other walls of this scenario"), "name two opposite walls, e.g. [\"bottom\", \"top\"]")),
                            }
                        }
                        _ => return Err(self.err(&m("length"), "a stress-controlled wall needs exactly one of `length` (m) and `length_between` (two wall names)", "add length_between = [\"bottom\", \"top\"] (the pressure then acts on the current box height), or length = … in metres")),
                    };
                    WallControl::Stress {
                        pressure: self.non_negative(
                            &m("pressure"),
                            *pressure,
                            "the pressure in N/m",
                        )?,
                        mass: self.positive(&m("mass"), *mass, "the wall mass in kg")?,
                        damping: self.non_negative(
                            &m("damping"),
                            *damping,
                            "the wall damping in kg/s",
                        )?,
                        length,
                    }
                }
            };
            walls.push(Wall::new(&w.name, p, n, wall_law).with_control(control));
        }
        Ok(walls)
    }

    /// The biaxial box: four frictionless, cohesionless walls on the generation region.
    fn biaxial_walls(
        &self,
        b: &BiaxialSpec,
        spec: &ScenarioSpec,
        law: &ContactLaw,
    ) -> Res<Vec<Wall>> {
        if !spec.walls.is_empty() {
            return Err(self.err(
                "walls",
                "a [biaxial] scenario makes its own four walls from particles.generate.region",
                "remove the [[walls]] tables",
            ));
        }
        let Some(g) = &spec.particles.generate else {
            return Err(self.err("particles", "a [biaxial] scenario needs [particles.generate]: its region is the initial box", "replace [[particles.list]] by [particles.generate] with count, radius, seed, region"));
        };
        let f = |name: &str| format!("biaxial.{name}");
        self.positive(&f("pressure"), b.pressure, "the side pressure in N/m")?;
        self.positive(&f("period"), b.period, "the cosine period T in seconds")?;
        self.positive(&f("wall_mass"), b.wall_mass, "the wall mass in kg")?;
        self.non_negative(
            &f("wall_damping"),
            b.wall_damping,
            "the wall damping in kg/s",
        )?;
        self.positive(
            &f("relaxed_kinetic_ratio"),
            b.relaxed_kinetic_ratio,
            "the kinetic/elastic energy ratio that counts as relaxed",
        )?;
        self.positive(
            &f("preparation_max_time"),
            b.preparation_max_time,
            "the longest preparation in seconds",
        )?;
        if !(b.final_strain > 0.0 && b.final_strain < 0.5) {
            return Err(self.err(
                &f("final_strain"),
                format!(
                    "final_strain = {} is outside (0, 0.5)",
                    short(b.final_strain)
                ),
                "give the vertical compression at the end as a fraction, e.g. 0.15 for 15 %",
            ));
        }
        let [x0, y0, x1, y1] = g.region;
        let mut wall_law = *law;
        wall_law.friction = None;
        wall_law.normal = wall_law.normal.without_cohesion();
        Ok(vec![
            Wall::new("left", DVec2::new(x0, y0), DVec2::X, wall_law),
            Wall::new("right", DVec2::new(x1, y0), -DVec2::X, wall_law),
            Wall::new("bottom", DVec2::new(x0, y0), DVec2::Y, wall_law),
            Wall::new("top", DVec2::new(x0, y1), -DVec2::Y, wall_law),
        ])
    }

    /// A stress-controlled wall's damping γ on a wall of `mass`, integrated explicitly: stable
    /// for γ Δt/m_w < 2. `(wall, heavier)` name the wall and what to make heavier in the messages.
    fn explicit_damping(
        &self,
        field: &str,
        (wall, heavier): (String, &str),
        damping: f64,
        mass: f64,
        dt: f64,
    ) -> Res<()> {
        let c = damping * dt / mass;
        if c < 2.0 {
            return Ok(());
        }
        Err(self.err(
            field,
            format!("{wall}damping·dt/mass = {damping:e}·{dt:.4e}/{mass:e} = {} ≥ 2: its explicit damping is unstable", ratio(c)),
            format!("make {heavier} ≥ {:.2e} kg) or the damping lighter (≤ {:.2e} kg/s)", damping * dt, 2.0 * mass / dt),
        ))
    }

    /// The biaxial walls' explicit damping, stable for γ Δt/m_w < 2: the loading's
    /// `wall_damping`, and the preparation's γ = p·L/speed (both on walls of `wall_mass`).
    fn biaxial_wall_stability(&self, b: &BiaxialSpec, dt: f64, particle_area: f64) -> Res<()> {
        if let Some(v) = b.preparation_speed {
            self.positive(
                "biaxial.preparation_speed",
                v,
                "the preparation's closing speed in m/s",
            )?;
        }
        let m = b.wall_mass;
        let wall = (
            "the side wall's ".to_owned(),
            "the walls heavier (biaxial.wall_mass",
        );
        self.explicit_damping("biaxial.wall_damping", wall, b.wall_damping, m, dt)?;
        let speed = b.closing_speed();
        let damping = b.preparation_damping(particle_area);
        let c = damping * dt / m;
        if c >= 2.0 {
            return Err(self.err(
                "biaxial.preparation_speed",
                format!("the preparation's wall damping p·L/speed = {damping:.3e} kg/s (speed {speed} m/s) on walls of {m:e} kg is unstable at dt = {dt:.4e} s (damping·dt/mass = {} ≥ 2)", ratio(c)),
                format!("raise biaxial.wall_mass to at least {} kg or preparation_speed to at least {} m/s", short(m * c / 1.9), short(speed * c / 1.9)),
            ));
        }
        Ok(())
    }

    fn check_initial_overlaps(&self, p: &Particles, walls: &[Wall], limit: f64) -> Res<()> {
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

const GIB: f64 = (1u64 << 30) as f64;

/// A ratio for a message: two decimals, or three significant digits when large (1e299 had
/// printed with 300 digits).
fn ratio(c: f64) -> String {
    if c.abs() < 1e4 {
        format!("{c:.2}")
    } else {
        format!("{c:.3e}")
    }
}

/// The memory free for a new world, bytes (Linux `/proc/meminfo` `MemAvailable`; None elsewhere).
fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

fn join(table: &str, key: &str) -> String {
    match (table.is_empty(), key.is_empty()) {
        (true, _) => key.to_string(),
        (false, true) => table.to_string(),
        (false, false) => format!("{table}.{key}"),
    }
}
