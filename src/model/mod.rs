//! The physics: particles ([`particles`]), walls ([`walls`]), contact laws ([`contact`]) and the
//! analytic collision and stability formulas ([`timestep`]). No threads, no I/O.

pub mod contact;
pub mod particles;
pub mod timestep;
pub mod units;
pub mod walls;
