//! `dem`: a 2D discrete element simulator for cohesive, frictional fine powders.
//!
//! The physics is S. Luding, "Shear flow modeling of cohesive and frictional fine powder"
//! (Powder Technology 2005) with the contact model written out in `contact-model.md`:
//! disks, Luding's elasto-plastic adhesive normal law, a tangential spring-dashpot with
//! static and dynamic Coulomb friction, and straight walls that are fixed, driven on a path,
//! or held at a pressure.
//!
//! # Conventions (stated once, used everywhere)
//! * SI units: m, kg, s, N. In 2D a "pressure" or stress is a force per length, **N/m**, and a
//!   density is a mass per area, **kg/m²**. Stiffnesses are N/m, dashpots kg/s.
//! * Stresses are **positive in compression** (the soil-mechanics convention). Strains are
//!   engineering strains of the box, `(L - L0)/L0`, negative in compression.
//! * The contact normal `n` points from particle `j` to particle `i`; the overlap `δ > 0` when
//!   they touch; the normal force `f^n` is positive when repulsive.
//! * Angles and angular velocities are counter-clockwise positive (about +z out of the plane).
//!
//! # Pipeline
//! The top-level modules are the stages of one time step, in the order [`world::World::step`]
//! runs them: [`integrate`] (half kick and drift in one pass), [`walls`] (wall motion),
//! [`neighbours`] (Verlet list on a cell grid, spatial order), [`wall_contacts`] and [`forces`]
//! (the walls' contacts and the pair loop, in blocks with a fixed order of additions) using
//! [`contact`] (the force law, history per pair), [`integrate`] again (second half kick) and
//! [`diagnostics`] (blow-up detection). [`scenario`] reads and checks the TOML input, [`output`]
//! writes CSV, [`timestep`] holds the analytic collision and stability formulas, [`cli`] is the
//! `dem` program.

pub mod analysis;
pub mod bench;
pub mod biaxial;
pub mod block_pass;
pub mod cli;
pub mod contact;
pub mod diagnostics;
pub mod fields;
pub mod forces;
pub mod integrate;
pub mod lanes;
pub mod measure;
pub mod monitor;
pub mod neighbours;
pub mod output;
pub mod paper;
pub mod particles;
pub mod plots;
pub mod prepare;
#[cfg(feature = "recording")]
pub mod record;
pub mod restart;
pub mod scenario;
pub mod session;
pub mod study;
pub mod sweep;
pub mod team;
pub mod timestep;
#[cfg(feature = "viewer")]
pub mod ui;
pub mod wall_contacts;
pub mod walls;
pub mod world;

pub use glam::DVec2;
