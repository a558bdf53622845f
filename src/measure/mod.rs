//! What is measured of a box of disks: wall and contact stresses, strains, area fraction
//! ([`box_state`]), local kinematic fields ([`fields`]) and the shear bands in them ([`bands`]), and the material parameters of a biaxial
//! test with their fits ([`analysis`]), their statistics over realisations ([`ensemble`]) and
//! differences between groups of runs ([`sensitivity`]).

pub mod analysis;
pub mod bands;
pub mod box_state;
pub mod ensemble;
pub mod fields;
pub mod mohr;
pub mod sensitivity;
