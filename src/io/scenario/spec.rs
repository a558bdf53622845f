//! The scenario file format: TOML, SI units, unknown keys refused.
//!
//! Every field's doc gives its unit, default and effect. See `scenarios/*.toml` for examples
//! and README.md for the full reference.

use serde::{Deserialize, Serialize};

use crate::model::contact::FrictionLoad;

/// A scenario file.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Free text shown by `dem check` and in recordings.
    #[serde(default)]
    pub title: String,
    /// Time stepping and outputs.
    pub simulation: SimulationSpec,
    /// The contact law (particle–particle; walls use it too unless switched off per wall).
    pub contact: ContactSpec,
    /// The particles: an explicit list or generated.
    pub particles: ParticlesSpec,
    /// The walls (none by default).
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    /// The paper's biaxial test (preparation, then loading). With it, the four walls are made
    /// from `particles.generate.region` and `[[walls]]` must be absent.
    pub biaxial: Option<BiaxialSpec>,
    /// What a recording (`dem run … --save/--spawn/--connect`, `dem view`) shows; optional.
    #[serde(default)]
    pub recording: RecordingSpec,
}

/// `[recording]`: the frames of a Rerun recording. Used only when a recording is asked for.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RecordingSpec {
    /// Steps between frames. Default: one frame per `output_interval`, but at least 1/400 of the
    /// run's steps apart and at least 200 steps apart (about 2 % of the step time at N = 1950).
    pub every_steps: Option<u64>,
    /// Simulated time between frames, s (instead of `every_steps`).
    pub every_time: Option<f64>,
    /// The field the disks are coloured by: "non-affine" (displacement minus the box's affine
    /// motion, the default), "shear-strain" (local, coarse-grained), "rotation" (angle),
    /// "spin" (angular velocity), "coordination" (contacts per disk).
    #[serde(default)]
    pub colour: ColourField,
    /// Draw the contact network (force chains). Default true.
    #[serde(default = "default_true")]
    pub contacts: bool,
    /// Draw only contacts whose |f^n| is at least this multiple of the frame's mean |f^n|.
    /// Default 0 (all contacts); 1 shows the strong network.
    #[serde(default)]
    pub contact_force_min: f64,
    /// Coarse-graining radius of the local strain field, in mean disk diameters. Default 3.
    #[serde(default = "default_strain_radius")]
    pub strain_radius: f64,
    /// Frames held for the logger before new ones are dropped (the step loop never waits on
    /// it). Default 4; a larger queue rides out a busy machine (a held frame takes 32 bytes
    /// per disk and 16 per touching contact).
    #[serde(default = "default_queue")]
    pub queue: usize,
}

impl Default for RecordingSpec {
    fn default() -> Self {
        RecordingSpec {
            every_steps: None,
            every_time: None,
            colour: ColourField::default(),
            contacts: true,
            contact_force_min: 0.0,
            strain_radius: default_strain_radius(),
            queue: default_queue(),
        }
    }
}

fn default_true() -> bool {
    true
}
fn default_strain_radius() -> f64 {
    3.0
}
fn default_queue() -> usize {
    4
}

/// The per-disk field a recording colours the disks by.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ColourField {
    /// |displacement − affine displacement of the box| since the phase began, in mean diameters.
    #[default]
    NonAffine,
    /// Maximum engineering shear strain of the coarse-grained displacement field since the
    /// phase began.
    ShearStrain,
    /// Rotation angle since the phase began, rad.
    Rotation,
    /// Angular velocity, rad/s.
    Spin,
    /// Contacts per disk.
    Coordination,
}

impl ColourField {
    /// All fields, in menu order.
    pub const ALL: [ColourField; 5] = [
        ColourField::NonAffine,
        ColourField::ShearStrain,
        ColourField::Rotation,
        ColourField::Spin,
        ColourField::Coordination,
    ];

    /// The name used in scenario files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ColourField::NonAffine => "non-affine",
            ColourField::ShearStrain => "shear-strain",
            ColourField::Rotation => "rotation",
            ColourField::Spin => "spin",
            ColourField::Coordination => "coordination",
        }
    }
}

/// `[biaxial]`: frictionless isotropic preparation at `pressure`, then loading with the
/// `[contact]` law: left and bottom walls fixed, top wall on the cosine down to `final_strain`,
/// right wall held at `pressure`. Walls are frictionless and cohesionless (as in the paper).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BiaxialSpec {
    /// Side pressure p, N/m: the preparation pressure and the right wall's pressure in loading.
    pub pressure: f64,
    /// Vertical strain at the end of loading, |ε_zz| (0.15 = 15 % compression). Default 0.15.
    #[serde(default = "default_final_strain")]
    pub final_strain: f64,
    /// Period T of the cosine, s; the top wall moves for T/2. The peak strain rate is
    /// final_strain·π/T; choose T so the inertial number I = ε̇ d √(ρ/p) stays ≲ 1e-3
    /// (`dem check` prints it).
    pub period: f64,
    /// Mass of each moving wall, kg. Default 2e-5 (about two large disks): light enough that
    /// the wall follows the packing (relaxation time √(m_w/K_w) ≈ 60 µs ≪ T for a packing
    /// stiffness K_w ≈ 5000 N/m), heavy enough not to limit the time step.
    #[serde(default = "default_wall_mass")]
    pub wall_mass: f64,
    /// Damping of the right wall during loading, kg/s. Default 0.5: near-critical,
    /// 2√(m_w K_w) ≈ 0.6, so the wall follows without ringing. The damping force γ_w ẋ adds to
    /// the measured σxx = F/z by γ_w ẋ/z: about 1 % of p = 100 N/m at the default rates
    /// (reported as `side_wall_damping_bias` in summary.json). A heavier wall needs more damping
    /// and pays a larger bias.
    #[serde(default = "default_wall_damping")]
    pub wall_damping: f64,
    /// Closing speed of the walls in the last stage of the preparation, m/s (the walls first
    /// cross the dilute gas at 2 m/s up to an area fraction of 0.75, then the pressure takes
    /// over with a damping γ = p·L/speed). Default 0.1 m/s × p/(100 N/m), within [0.02, 0.5]:
    /// the stress wave of a front arriving at speed v, ρ c v (c ≈ 140 m/s), stays a fraction of p,
    /// so the packing is not over-compacted (Luding's law keeps plastic overlaps for good).
    pub preparation_speed: Option<f64>,
    /// Mass of each moving wall during the preparation, kg. Default: `wall_mass`. A heavier
    /// preparation wall arrives with more momentum and compacts the packing more: with
    /// `preparation_speed = 0.1` and 1e-4 kg the paper's packings come out (bulk area fraction
    /// 0.849 at p = 20 N/m, 0.864 at 500 N/m: docs/biaxial-test.md, "The paper's packings").
    pub preparation_wall_mass: Option<f64>,
    /// Pressure of the isotropic pre-load, N/m. Default: `pressure` (the paper: each run is
    /// prepared at its own side pressure). With another value the packing is compressed and
    /// relaxed at this pressure, then brought isotropically to `pressure` (the walls held at it)
    /// and relaxed again before the shear: the runs of a sweep then share one plastic history,
    /// and with it Luding's adhesion, which grows with the largest overlap a contact has had.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preparation_pressure: Option<f64>,
    /// Cohesion (`contact.kc`) acts during the preparation too. Default false: the paper's
    /// preparation is frictionless and adds cohesion only for the shear ("now with cohesive and
    /// frictional particles"), and a cohesionless preparation is shared by every kc.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub preparation_cohesion: bool,
    /// The preparation is relaxed when kinetic energy < this × elastic energy and both the wall
    /// stresses and the contact-averaged stresses σxx, σzz are within 1 % of p (static
    /// equilibrium). Default 1e-2.
    #[serde(default = "default_kinetic_ratio")]
    pub relaxed_kinetic_ratio: f64,
    /// Longest preparation, s, before giving up. Default 0.5.
    #[serde(default = "default_prep_time")]
    pub preparation_max_time: f64,
}

impl BiaxialSpec {
    /// The closing speed of the preparation's last stage, m/s: `preparation_speed`, or by default
    /// 0.1 m/s × p/(100 N/m) within [0.02, 0.5].
    pub fn closing_speed(&self) -> f64 {
        self.closing_speed_at(self.pressure)
    }

    /// The closing speed of a stage held at `pressure`: `preparation_speed`, or by default
    /// 0.1 m/s × pressure/(100 N/m) within [0.02, 0.5].
    pub fn closing_speed_at(&self, pressure: f64) -> f64 {
        self.preparation_speed
            .unwrap_or((0.1 * pressure / 100.0).clamp(0.02, 0.5))
    }

    /// The mass of each moving wall during the preparation, kg: `preparation_wall_mass`, or
    /// `wall_mass`.
    pub fn preparation_mass(&self) -> f64 {
        self.preparation_wall_mass.unwrap_or(self.wall_mass)
    }

    /// The pre-load pressure, N/m: `preparation_pressure`, or `pressure`.
    pub fn preload(&self) -> f64 {
        self.preparation_pressure.unwrap_or(self.pressure)
    }

    /// The preparation's wall damping γ = p·L/speed at the pre-load p, kg/s, with L the side of
    /// the square box that holds disks of total area `particle_area` (m²) at an area fraction of
    /// 0.75.
    pub fn preparation_damping(&self, particle_area: f64) -> f64 {
        self.stage_damping(self.preload(), particle_area)
    }

    /// The preparation's wall damping γ = p·L/speed of a stage held at `pressure`, kg/s.
    pub fn stage_damping(&self, pressure: f64, particle_area: f64) -> f64 {
        let side = (particle_area / 0.75).sqrt();
        pressure * side / self.closing_speed_at(pressure)
    }
}

fn default_final_strain() -> f64 {
    0.15
}
fn default_wall_mass() -> f64 {
    2e-5
}
fn default_wall_damping() -> f64 {
    0.5
}

fn default_kinetic_ratio() -> f64 {
    1e-2
}
fn default_prep_time() -> f64 {
    0.5
}

/// `[simulation]`
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SimulationSpec {
    /// Time step Δt, s, or `"auto"` = t_c/50 with t_c the collision time of the stiffest
    /// spring (k2) and the smallest pair mass. Required.
    pub dt: TimeStepSpec,
    /// Simulated time, s. Required, except for a biaxial test where it defaults to T/2 (the
    /// whole loading).
    pub duration: Option<f64>,
    /// Time between rows of `series.csv`, s. Required.
    pub output_interval: f64,
    /// Gravity [gx, gy], m/s². Default [0, 0].
    #[serde(default, deserialize_with = "exactly")]
    pub gravity: [f64; 2],
    /// The run stops when an overlap exceeds this fraction of the smaller radius; the same
    /// limit refuses a start with overlapping particles. Default 0.2.
    pub max_overlap: Option<f64>,
    /// Verlet skin, m: larger means fewer neighbour-list rebuilds but more candidate pairs.
    /// Default 0.3 × the smallest radius.
    pub skin: Option<f64>,
    /// The time integration scheme: `"velocity-verlet"` (default) or `"predicted"` (second
    /// order with dashpots, switches located inside the step; a lower stability bound).
    pub integrator: Option<String>,
}

/// A time step: a number of seconds or the keyword `"auto"`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum TimeStepSpec {
    /// Seconds.
    Seconds(f64),
    /// Only `"auto"` is accepted.
    Keyword(String),
}

/// The normal force law.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Linear spring-dashpot: needs `k`.
    Linear,
    /// Luding's elasto-plastic adhesive law: needs `k1`, `k2`; optional `kc`, `phi_f`.
    Luding,
}

/// `[contact]`
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// `"linear"` or `"luding"`. Required.
    pub law: LawKind,
    /// Linear law: spring stiffness k, N/m.
    pub k: Option<f64>,
    /// Luding: loading stiffness k1, N/m (k1 ≤ k2).
    pub k1: Option<f64>,
    /// Luding: un-/reloading stiffness k2, N/m (its maximum k̂2 when `phi_f` is set).
    pub k2: Option<f64>,
    /// Luding: cohesive stiffness kc, N/m. Default 0 (no adhesion).
    pub kc: Option<f64>,
    /// Luding: plastic-flow depth φf in (0, 1]; when set, k2 grows with δmax up to k̂2 = `k2`
    /// and δ0 is capped at φf·a12 ([L08] eqs. 7–8). Default: unset, constant k2.
    pub phi_f: Option<f64>,
    /// Normal dashpot γn, kg/s. Default 0.
    pub gamma_n: Option<f64>,
    /// Friction coefficient μ = μs = μd (shorthand). Default 0 (frictionless).
    pub mu: Option<f64>,
    /// Static friction μs (with `mu_d`, instead of `mu`).
    pub mu_s: Option<f64>,
    /// Dynamic friction μd ≤ μs.
    pub mu_d: Option<f64>,
    /// Tangential spring kt, N/m. Required when μ > 0 (0 = viscous friction only).
    pub kt: Option<f64>,
    /// Tangential dashpot γt, kg/s. Default 0.
    pub gamma_t: Option<f64>,
    /// Normal load bounding friction: `"net_plus_adhesion"` (f^n + kc δ, Luding; default) or
    /// `"absolute_net"` (|f^n|, MercuryDPM).
    pub friction_load: Option<FrictionLoad>,
}

/// `[particles]`
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticlesSpec {
    /// Areal density ρ, kg/m²: mass m = ρ π a². Required unless every listed particle has a mass.
    pub density: Option<f64>,
    /// Explicit particles (`[[particles.list]]`).
    #[serde(default)]
    pub list: Vec<ParticleSpec>,
    /// Generated particles (`[particles.generate]`).
    pub generate: Option<GenerateSpec>,
}

/// One explicit particle.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Velocity x, m/s. Default 0.
    #[serde(default)]
    pub vx: f64,
    /// Velocity y, m/s. Default 0.
    #[serde(default)]
    pub vy: f64,
    /// Angular velocity, rad/s (counter-clockwise). Default 0.
    #[serde(default)]
    pub omega: f64,
    /// Radius, m.
    pub radius: f64,
    /// Mass, kg. Default ρ π a² from `particles.density`.
    pub mass: Option<f64>,
}

/// Randomly placed particles without overlap.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GenerateSpec {
    /// Number of particles.
    pub count: usize,
    /// Radius range [min, max], m; radii are uniform in it.
    #[serde(deserialize_with = "exactly")]
    pub radius: [f64; 2],
    /// Seed of the random generator (same seed, same particles, on any machine).
    pub seed: u64,
    /// Region [xmin, ymin, xmax, ymax], m; disks lie wholly inside.
    #[serde(deserialize_with = "exactly")]
    pub region: [f64; 4],
    /// Speed of each particle in a random direction, m/s. Default 0.
    #[serde(default)]
    pub speed: f64,
}

/// `[[walls]]`
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    /// Name, unique; used in `series.csv` columns `wall_<name>_x` etc.
    pub name: String,
    /// A point of the line, m.
    #[serde(deserialize_with = "exactly")]
    pub point: [f64; 2],
    /// Normal pointing into the domain (normalised on load).
    #[serde(deserialize_with = "exactly")]
    pub normal: [f64; 2],
    /// Whether friction acts between particles and this wall. Default true.
    #[serde(default = "yes")]
    pub friction: bool,
    /// Whether cohesion (kc) acts between particles and this wall. Default true.
    #[serde(default = "yes")]
    pub cohesion: bool,
    /// How the wall moves. Default `{ type = "fixed" }`.
    #[serde(default)]
    pub motion: MotionSpec,
}

fn yes() -> bool {
    true
}

impl Default for MotionSpec {
    fn default() -> Self {
        MotionSpec::Fixed {}
    }
}

/// Wall motion, `motion = { type = "…", … }`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum MotionSpec {
    /// Never moves (the default). A struct variant, so that a key given with it is refused as
    /// unknown.
    Fixed {},
    /// Constant speed along the normal, m/s (positive into the domain).
    Velocity {
        /// m/s.
        velocity: f64,
    },
    /// The paper's cosine: u(t) = travel (1 − cos 2π(t − start)/period)/2 until t = start + period/2.
    Cosine {
        /// Total travel along the normal, m (positive into the domain).
        travel: f64,
        /// Period T, s; the motion lasts T/2.
        period: f64,
        /// Start time, s. Default 0.
        #[serde(default)]
        start: f64,
    },
    /// Stress control: m_w ẍ = F − p·L − γ_w ẋ.
    Stress {
        /// Pressure p, N/m.
        pressure: f64,
        /// Wall mass m_w, kg.
        mass: f64,
        /// Wall damping γ_w, kg/s.
        damping: f64,
        /// A fixed wall length L, m …
        length: Option<f64>,
        /// … or L = the current distance between two named parallel walls.
        #[serde(default, deserialize_with = "exactly_some")]
        length_between: Option<[String; 2]>,
    },
}

/// `[T; N]` from a list of exactly N values. Serde's arrays take the first N values of a longer
/// list and drop the rest without a word, so `gravity = [0.0, -9.81, 1.0]` would have run as
/// [0, −9.81]; here it is refused, naming the field.
fn exactly<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    let values = Vec::<T>::deserialize(d)?;
    let len = values.len();
    values.try_into().map_err(|_| {
        let expected = format!("a list of exactly {N} values");
        serde::de::Error::invalid_length(len, &expected.as_str())
    })
}

/// [`exactly`] for an optional list.
fn exactly_some<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    exactly(d).map(Some)
}

/// What a recording's frames look like; changeable while recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Display {
    /// The field the disks are coloured by.
    pub colour: ColourField,
    /// Draw the contact network.
    pub contacts: bool,
    /// Draw only contacts with |f^n| ≥ this × the frame's mean |f^n|.
    pub contact_force_min: f64,
    /// Coarse-graining radius of the local strain, mean diameters.
    pub strain_radius: f64,
}

/// How often a recorder takes a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cadence {
    /// Every k steps (k ≥ 1), counted from an origin (the start of the phase).
    Steps(u64),
    /// Every Δt of simulated time, s, on the first step at or after each multiple of Δt.
    Time(f64),
}

impl Cadence {
    /// Steps from `world`'s state to the next frame (≥ 1); step frames count from `origin`.
    pub fn steps_to_next(&self, world: &crate::engine::world::World, origin: u64) -> u64 {
        match *self {
            Cadence::Steps(k) => {
                let k = k.max(1);
                k - world.step.saturating_sub(origin) % k
            }
            Cadence::Time(dt) => {
                let next = ((world.time / dt).floor() + 1.0) * dt;
                (((next - world.time) / world.settings.dt).ceil() as u64).max(1)
            }
        }
    }
}
