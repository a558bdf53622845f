//! The world and its time step: the state ([`world`]), the neighbour list ([`neighbours`]), the
//! reference kernels of the stages ([`integrate`], [`wall_contacts`], [`forces`]), what a run that
//! goes wrong reports ([`diagnostics`]); the optimised kernels behind one door ([`fast`]).

pub mod blocks;
pub mod diagnostics;
pub mod fast;
pub mod forces;
pub mod integrate;
pub mod neighbours;
pub mod predicted;
pub mod wall_contacts;
pub mod world;
