//! Protocols on a world: the preparation and the paper's biaxial test, sweeps of it and `dem
//! paper`, the accuracy and stability studies, and the benchmark scene.

pub mod bench;
pub mod biaxial;
pub mod paper;
pub mod prepare;
pub mod runner;
pub mod study;
pub mod sweep;
pub mod sweep_figures;
pub mod sweep_runs;
