//! The predicted scheme (`[simulation] integrator = "predicted"`): velocity Verlet that stays
//! second order when forces depend on the velocity, and Luding's branch switches located inside
//! the step. A room of its own behind the reference stages' interface: the world runs these
//! stages instead of the reference ones when its settings ask for the scheme
//! ([`crate::engine::world`]), and velocity Verlet's kernels are untouched (its trajectories
//! stay bit for bit).
//!
//! # Why velocity Verlet is first order with a dashpot
//! Velocity Verlet evaluates F(t + Δt) with the half-step velocity v(t + Δt/2), which lags
//! v(t + Δt) by a(t)·Δt/2: a dashpot γ·v is off by γ a Δt/2 on every step, always in the same
//! direction, so the restitution is off by O(Δt). And a dashpot's force jumps at a contact's
//! first and last touch (γ v at δ = 0): the trapezoid rule that the two half kicks form,
//! Δt/2·(F(t) + F(t + Δt)), misses O(γ v Δt) of impulse when the jump falls inside a step.
//!
//! # What this scheme does
//! 1. **Predicted velocities** ([`kick`]): the first half kick also writes
//!    ṽ(t + Δt) = v(t + Δt/2) + F(t)/m·Δt/2 (and ω̃ with τ/I), an O(Δt²) estimate of
//!    v(t + Δt). The dissipative forces see it: the normal and tangential dashpots, friction's
//!    slip velocity, and a stress wall's damping (with its own ṽ_w). The tangential spring
//!    still takes up the slip of the half-step velocity, v_t(t + Δt/2)·Δt, which is its exact
//!    midpoint rule. This is Groot and Warren's modified velocity Verlet with λ = 1 (λ = ½ is
//!    plain velocity Verlet), chosen over an exact or implicit dashpot because it leaves the
//!    contact laws as they are (any law, any branch), costs one more array write per particle,
//!    and was measured second order (docs/accuracy-and-stability.md).
//! 2. **Both ends of the step** ([`contact`]): x(t) = x(t + Δt) − v(t + Δt/2)·Δt and
//!    v(t) = 2 v(t + Δt/2) − ṽ(t + Δt) are exact, so every contact knows δ, n and the
//!    velocities at both ends without storing anything.
//! 3. **Located switches** ([`contact`]): a contact that closes or opens inside the step is
//!    split at the zero of the linearly interpolated δ; a Luding contact whose f^hys crosses a
//!    kink (reloading onto k1, unloading onto the adhesive limit, the zero-force overlap) is
//!    split there ([`crate::model::contact::NormalLaw::kink`]); a turning point of δ inside
//!    the step (the true δmax between two samples, or the deepest point of the adhesive
//!    branch) is located by the cubic through δ and dδ/dt at both ends, and the law's history
//!    is walked through it. The step's impulse is then the trapezoid rule of each piece, and
//!    what it differs from Δt/2·(F(t) + F(t + Δt)) is applied to the velocities as an impulse
//!    at the end of the force stage ([`Switch`]): the next step's first half kick still uses
//!    F(t + Δt) as it is.
//!
//! # What it costs and where it stands
//! Its stability bound is ω0Δt < 2(√(1 + 4ζ²) − 2ζ) instead of 2(√(1 + ζ²) − ζ)
//! ([`crate::model::timestep::Integrator::bound`]; the same for ζ = 0, 9 % lower at ζ = 0.1),
//! and a stress wall's damping needs γ_wΔt/m_w < 1 instead of 2. Its pair loop is the reference
//! (scalar) form only: no vector lanes, no fused sweep (`dem bench` prints both schemes).

pub mod contact;
pub mod kick;
pub mod pairs;
pub mod walls;

use glam::DVec2;

use crate::engine::blocks::Deferred;

/// A located switch of one contact in the last step, and the impulse it added.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Switch {
    /// Particle i.
    pub i: u32,
    /// Particle j, or [`Switch::WALL`] + the wall's index for a wall contact.
    pub j: u32,
    /// Where in the step, as a fraction of Δt from its start.
    pub at: f64,
    /// The piecewise trapezoid's impulse minus the plain one's, divided by Δt/2, on i: a force,
    /// N (j gets its negative).
    pub force: DVec2,
    /// The same for the torques on i and j, N m.
    pub torque: (f64, f64),
    /// The normal force at the switch, N (for Luding's adhesive switch: the most attractive
    /// force of the contact, located instead of sampled).
    pub normal: f64,
}

impl Switch {
    /// `j` from here on names a wall (`j − WALL` is its index).
    pub const WALL: u32 = u32::MAX - 1024;

    /// The switch `l` of the contact of i with j (a particle, or [`Switch::WALL`] + a wall).
    pub(crate) fn new(i: u32, j: u32, l: contact::Located) -> Self {
        Switch {
            i,
            j,
            at: l.at,
            force: l.force,
            torque: l.torque,
            normal: l.normal,
        }
    }
}

/// The scheme's working memory: the predicted velocities of the step, the pair loop's deferred
/// lists and the switches found. Rebuilt every step (never part of a world's state).
#[derive(Clone, Debug, Default)]
pub struct Work {
    /// ṽ(t + Δt) per particle, m/s.
    pub vel: Vec<DVec2>,
    /// ω̃(t + Δt) per particle, rad/s.
    pub omega: Vec<f64>,
    /// Each wall's predicted velocity along its normal, m/s.
    pub wall_velocity: Vec<f64>,
    pub(crate) deferred: Vec<Vec<Deferred>>,
    /// The pairs' switches of the last step, one list per block of the pair loop.
    pub(crate) switches: Vec<Vec<Switch>>,
    /// The walls' switches of the last step.
    pub(crate) wall_switches: Vec<Switch>,
}

impl Work {
    /// Every switch of the last step: the pairs' in block order, then the walls'.
    pub fn switches(&self) -> impl Iterator<Item = &Switch> {
        self.switches.iter().flatten().chain(&self.wall_switches)
    }
}
