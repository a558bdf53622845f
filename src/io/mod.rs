//! What `dem` reads and writes: scenario files ([`scenario`]), CSV outputs and output folders
//! ([`output`]), restart files ([`restart`]) and PNG charts ([`plots`]).

pub mod error;
pub mod output;
pub mod plots;
pub mod restart;
pub mod scenario;
