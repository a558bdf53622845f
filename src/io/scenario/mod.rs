//! Scenarios: reading a TOML file, checking it, and building the [`World`] it describes.
//!
//! Loading is all-or-nothing: a scenario that would not run correctly (unknown key, missing
//! field, non-physical parameter, a time step beyond the stability bound, particles overlapping
//! at the start) gives a [`ScenarioError`] that names the file, the field and the fix.

mod build;
mod error;
pub mod generate;
mod parse;
mod parts;
pub mod spec;

use std::path::{Path, PathBuf};

pub use error::{line_of, ScenarioError};

use crate::model::units::short;
pub use spec::*;

use crate::engine::world::{Settings, World};
use crate::model::contact::{ContactLaw, LawError};
use crate::model::particles::Particles;
use crate::model::walls::{BoxWalls, Wall};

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
    /// Which of the walls is which, for a biaxial box (its builder says).
    pub box_walls: Option<BoxWalls>,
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
            integrator: Default::default(),
        };
        let spec: ScenarioSpec = toml::from_str(text).map_err(|e| cx.parse_error(&e))?;
        cx.build(spec)
    }

    /// Checks an already parsed (e.g. modified) scenario; `text` is used for error lines.
    pub fn from_spec(path: impl AsRef<Path>, text: &str, spec: ScenarioSpec) -> Res<Self> {
        let cx = Ctx {
            file: path.as_ref().to_path_buf(),
            text: text.to_string(),
            integrator: Default::default(),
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

/// The file being read: its path and text, for messages that name the file, the field, its line
/// and the fix.
struct Ctx {
    file: PathBuf,
    text: String,
    /// The scenario's integration scheme (read first: the stability checks depend on it).
    integrator: crate::model::timestep::Integrator,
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

    /// A contact parameter's refusal ([`LawError`]) as this file's error, at `field` when given
    /// (the key the user wrote) or at the law's own field.
    fn law_error(&self, e: LawError, field: Option<&str>) -> ScenarioError {
        self.err(field.unwrap_or(e.field), e.problem, e.fix)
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
}
