//! Blow-up detection: a run that goes wrong stops with a diagnosis (what, where, when, and what
//! to change) instead of writing garbage.

use std::fmt;

/// What went wrong.
#[derive(Clone, Debug, PartialEq)]
pub enum Failure {
    /// Two particles overlap by more than the allowed fraction of the smaller radius.
    PairOverlap {
        /// Particle ids.
        i: u32,
        /// Particle ids.
        j: u32,
        /// Overlap δ, m.
        overlap: f64,
        /// δ / min(a_i, a_j).
        ratio: f64,
        /// Normal approach speed of the pair, m/s (positive approaching).
        approach_speed: f64,
        /// The overlap a collision at `approach_speed` would reach by itself on the loading
        /// spring, v·√(m12/k_load), m: when it is near the limit, the impact (the loading) is too
        /// violent, not the time step too large.
        impact_overlap: f64,
    },
    /// A particle overlaps a wall by more than the allowed fraction of its radius (or has
    /// crossed it).
    WallOverlap {
        /// Particle id.
        particle: u32,
        /// Wall name.
        wall: String,
        /// Overlap δ, m.
        overlap: f64,
        /// δ / a.
        ratio: f64,
        /// Approach speed of particle and wall, m/s.
        approach_speed: f64,
        /// Overlap a collision at that speed reaches by itself, v·√(m/k_load), m.
        impact_overlap: f64,
    },
    /// A position or velocity became NaN or infinite.
    NotFinite {
        /// First particle with a non-finite state.
        particle: u32,
    },
    /// The mechanical energy is infinite or NaN while every state is finite: a speed or a load
    /// beyond what f64 holds squared (e.g. gravity of 1e300 m/s²).
    EnergyNotFinite {
        /// The fastest particle.
        particle: u32,
        /// Its speed, m/s.
        speed: f64,
    },
    /// The energy rose although nothing put it in.
    EnergyGrowth {
        /// Mechanical energy now minus at the start minus the work put in, J.
        excess: f64,
        /// The energy scale it is compared with, J.
        scale: f64,
    },
}

/// A failed run: the failure with the step, time and a suggested time step.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// Step at which it was detected.
    pub step: u64,
    /// Simulation time, s.
    pub time: f64,
    /// What went wrong.
    pub failure: Failure,
    /// Overlap limit (fraction of the smaller radius) in force.
    pub overlap_limit: f64,
    /// The time step used, s.
    pub dt: f64,
    /// A time step that should be stable, s.
    pub suggested_dt: f64,
    /// The collision time of the stiffest contact / 50, s: a time step at or below it is not
    /// the cause of a blow-up.
    pub recommended_dt: f64,
}

impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "simulation stopped at step {} (t = {:.6e} s): ",
            self.step, self.time
        )?;
        match &self.failure {
            Failure::PairOverlap { i, j, overlap, ratio, approach_speed, impact_overlap } => {
                write!(
                    f,
                    "particles {i} and {j} overlap by {overlap:.3e} m = {ratio:.3} of the smaller radius (limit {}); \
                     they approach at {approach_speed:.3e} m/s, and a collision at that speed alone overlaps by about {impact_overlap:.3e} m",
                    crate::model::units::short(self.overlap_limit)
                )?;
                if *impact_overlap > 0.5 * overlap {
                    return impact_fix(f, self.dt);
                }
            }
            Failure::WallOverlap { particle, wall, overlap, ratio, approach_speed, impact_overlap } => {
                write!(
                    f,
                    "particle {particle} overlaps wall '{wall}' by {overlap:.3e} m = {ratio:.3} of its radius (limit {}); \
                     they approach at {approach_speed:.3e} m/s, and a collision at that speed alone overlaps by about {impact_overlap:.3e} m",
                    crate::model::units::short(self.overlap_limit)
                )?;
                if *impact_overlap > 0.5 * overlap {
                    return impact_fix(f, self.dt);
                }
            }
            Failure::NotFinite { particle } => {
                write!(f, "particle {particle} has a non-finite position or velocity (NaN/inf)")?
            }
            Failure::EnergyNotFinite { particle, speed } => {
                return write!(
                    f,
                    "the mechanical energy is not finite (its terms overflow f64); the fastest particle, {particle}, \
                     moves at {speed:.3e} m/s.\n  fix: look for an absurd load or speed in the scenario (gravity, \
                     pressures, wall speeds, initial velocities and spins) and give it a physical value"
                )
            }
            Failure::EnergyGrowth { excess, scale } => write!(
                f,
                "the mechanical energy grew by {excess:.3e} J more than the walls and loads put in (energy scale {scale:.3e} J)"
            )?,
        }
        if self.dt <= 1.01 * self.recommended_dt
            && !matches!(
                self.failure,
                Failure::NotFinite { .. } | Failure::EnergyGrowth { .. }
            )
        {
            return write!(
                f,
                ".\n  fix: the time step {:.3e} s is within t_c/50 and the approach is slow: the contact is overloaded, \
                 the load (pressure, gravity, cohesion) needs this overlap at this stiffness. Lower the load, stiffen the \
                 contacts (k1, k2), or raise simulation.max_overlap if overlaps of this size are acceptable",
                self.dt
            );
        }
        write!(
            f,
            ".\n  fix: the time step {:.3e} s is probably too large for this contact stiffness; try dt = {:.3e} s \
             (or dt = \"auto\"). If the loads are large, a stiffer contact (k2) or a lower pressure keeps overlaps small; \
             the limit is simulation.max_overlap.",
            self.dt, self.suggested_dt
        )
    }
}

impl std::error::Error for Diagnosis {}

fn impact_fix(f: &mut fmt::Formatter<'_>, dt: f64) -> fmt::Result {
    write!(
        f,
        ".\n  fix: the impact is too fast for this stiffness (the time step {dt:.3e} s is not the cause): \
         slow the loading (lower wall speed or pressure, more wall damping, for a biaxial preparation a lower \
         preparation_speed), give particles lower speeds, or use stiffer contacts; the limit is simulation.max_overlap"
    )
}

/// A stop flag that nobody sets, for runs that cannot be interrupted.
pub static NEVER: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A run stopped by the user (Ctrl-C, SIGTERM, the debugger's window closing) before it was
/// done. Its outputs are complete up to the stop; `dem` exits with 130 for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted (Ctrl-C or SIGTERM)")
    }
}

impl std::error::Error for Interrupted {}
