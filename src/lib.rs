//! `dem`: a 2D discrete element simulator for cohesive, frictional fine powders.
//!
//! The physics is S. Luding, "Shear flow modeling of cohesive and frictional fine powder"
//! (Powder Technology 2005) with the contact model written out in `docs/contact-model.md`:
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
//! # Layers
//! Each folder is a layer; a module uses only the layers below its own (a test reads the
//! imports and fails on a cycle):
//!
//! | layer | what it holds |
//! |---|---|
//! | [`app`] | the `dem` program: arguments, commands, what `check` prints, the bench table |
//! | [`viewer`] | the interactive debugger: the steerable session and its window |
//! | [`experiments`] | protocols on a world: the one run loop, preparation, the biaxial test, sweeps, `dem paper`, studies, the benchmark scene |
//! | [`watch`] | who looks at a run: the monitor interface, Rerun recordings |
//! | [`io`] | scenario files, CSV outputs, restart files, charts |
//! | [`measure`] | what is measured of a box: stresses and strains, local fields, material parameters and fits |
//! | [`engine`] | the world and its time step: stages, neighbours, the reference kernels, health checks; [`engine::fast`] the optimised kernels behind one door |
//! | [`model`] | the physics: particles, walls, contact laws, the time-step bound; no threads, no I/O |
//! | [`simd`] | eight f64 lanes, a number type the vector kernels and the laws' eight-lane forms use |

pub mod app;
pub mod engine;
pub mod experiments;
pub mod io;
pub mod measure;
pub mod model;
pub mod simd;
pub mod viewer;
pub mod watch;

pub use glam::DVec2;
