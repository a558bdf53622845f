//! One integration-test binary (keeps link time down); each module tests one area against
//! analytic answers (docs/contact-model.md) or exact identities.

mod support;

mod analysis;
mod architecture;
mod bands;
mod biaxial;
mod cli;
mod collisions;
mod determinism;
mod energy;
mod ensemble;
mod faults;
mod fields;
mod friction;
mod fuzz;
mod keys;
mod lanes;
mod locality;
mod luding_law;
mod mohr;
mod neighbour_search;
#[cfg(feature = "recording")]
mod recording;
mod restart;
mod session;
mod studies;
mod walls;
