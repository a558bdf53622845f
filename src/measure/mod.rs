//! What is measured of a box of disks: wall and contact stresses, strains, area fraction
//! ([`box_state`]), local kinematic fields ([`fields`]), and the material parameters of a biaxial
//! test with their fits ([`analysis`]), and their statistics over realisations ([`ensemble`]).

pub mod analysis;
pub mod box_state;
pub mod ensemble;
pub mod fields;
