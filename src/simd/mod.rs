//! Eight f64 lanes in a vector register ([`lanes`]).

pub mod lanes;
