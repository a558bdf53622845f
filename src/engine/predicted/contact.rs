//! One contact over one step of the predicted scheme: its force at t + Δt with the dissipative
//! parts on the predicted velocity, and the switches inside the step located and integrated
//! piecewise (the module doc of [`crate::engine::predicted`]).
//!
//! The step's impulse of a contact is taken as the trapezoid rule of each piece between the
//! located switches. With F(t), F⁻ and F⁺ the force just before and after a switch at s·Δt,
//! and F(t + Δt),
//!
//!   J = (F(t) + F⁻)·sΔt/2 + (F⁺ + F(t + Δt))·(1 − s)Δt/2,
//!
//! and what it differs from the two half kicks' Δt/2·(F(t) + F(t + Δt)) is the switch's
//! correction. A contact that closes has F(t) = F⁻ = 0 and F⁺ the law at δ = 0 (its dashpot,
//! and friction's); one that opens has F⁺ = F(t + Δt) = 0; a Luding kink has F⁻ = F⁺ (f^hys
//! is continuous there, its slope is not; the dashpot is smooth and left to the plain rule).

use glam::DVec2;

use crate::model::contact::{self, ContactHistory, ContactOutcome, NormalLaw, TangentialLaw};

/// A contact's kinematics at the two ends of a step (index 0: t, 1: t + Δt) and, for the
/// velocities, at its middle (index 1 of three: t + Δt/2; index 2: predicted at t + Δt).
#[derive(Clone, Copy, Debug)]
pub struct Ends {
    /// Overlap, m.
    pub delta: [f64; 2],
    /// Unit normal from j to i.
    pub normal: [DVec2; 2],
    /// v_i − v_j at t, t + Δt/2 and predicted at t + Δt, m/s.
    pub v_rel: [DVec2; 3],
    /// (ω_i, ω_j) at the same three times, rad/s.
    pub omega: [(f64, f64); 3],
    /// Radii (a_i, a_j), m; for a wall a_j is unused.
    pub radii: (f64, f64),
    /// True for a particle–wall contact (lever arms: the distance to the wall, and 0).
    pub wall: bool,
    /// Reduced radius a12, m (2a for a wall).
    pub a12: f64,
}

impl Ends {
    /// Lever arms from each centre to the contact point at overlap `delta`, m.
    #[inline(always)]
    fn levers(&self, delta: f64) -> (f64, f64) {
        match self.wall {
            true => (self.radii.0 - delta, 0.0),
            false => (self.radii.0 - 0.5 * delta, self.radii.1 - 0.5 * delta),
        }
    }

    /// Velocities at the fraction `s` of the step, linear between t and the predicted t + Δt.
    #[inline(always)]
    fn at(&self, s: f64) -> (DVec2, (f64, f64)) {
        let (v0, v1) = (self.v_rel[0], self.v_rel[2]);
        let (w0, w1) = (self.omega[0], self.omega[2]);
        let w = (w0.0 + s * (w1.0 - w0.0), w0.1 + s * (w1.1 - w0.1));
        (v0 + s * (v1 - v0), w)
    }
}

/// What a switch changes in the step's impulse, divided by Δt/2 (a force on i), with where it
/// was and the normal force there.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Located {
    /// Fraction of the step.
    pub at: f64,
    /// Force on i, N.
    pub force: DVec2,
    /// Torques on i and j, N m.
    pub torque: (f64, f64),
    /// Normal force at the switch, N.
    pub normal: f64,
}

/// The law at overlap `delta` (≥ 0), normal `n`, relative velocity `v` and spins `w`, the
/// tangential spring first taking up `slip` (m): the reference composition
/// ([`contact::resolve`]) called with Δt = 0, so the slip the spring takes up is exactly
/// `slip`, while its dashpot and its Coulomb test see `v`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn eval<N: NormalLaw, T: TangentialLaw>(
    nl: &N,
    tl: &T,
    e: &Ends,
    delta: f64,
    n: DVec2,
    v: DVec2,
    w: (f64, f64),
    slip: f64,
    h: &mut ContactHistory,
) -> ContactOutcome {
    if T::ACTIVE && tl.stiffness() > 0.0 {
        h.tangential.xi += slip;
    }
    let (li, lj) = e.levers(delta);
    contact::resolve(nl, tl, delta, n, v, w.0, w.1, li, lj, e.a12, 0.0, h)
}

/// The slip of the contact point over the whole step at the half-step velocities, v_t·Δt, m
/// (what velocity Verlet's spring takes up; the midpoint rule of ∫v_t dt).
#[inline(always)]
fn half_step_slip(e: &Ends, dt: f64) -> f64 {
    let n = e.normal[1];
    let (li, lj) = e.levers(e.delta[1]);
    let (v, w) = (e.v_rel[1], e.omega[1]);
    (v.dot(n.perp()) - (li * w.0 + lj * w.1)) * dt
}

/// `a·x + b·y` of two outcomes' force and torques.
#[inline(always)]
fn combine(a: f64, x: &ContactOutcome, b: f64, y: &ContactOutcome) -> (DVec2, (f64, f64)) {
    (
        a * x.force + b * y.force,
        (
            a * x.torque_i + b * y.torque_i,
            a * x.torque_j + b * y.torque_j,
        ),
    )
}

/// The overlap at the turning point of δ inside the step, when dδ/dt changes sign between its
/// ends: the extremum of the cubic Hermite through (δ0, δ̇0 Δt) and (δ1, δ̇1 Δt). `None`
/// without a sign change.
#[inline(always)]
pub fn turning_point(d: [f64; 2], rates: [f64; 2], dt: f64) -> Option<f64> {
    let (p0, p1) = (d[0], d[1]);
    let (m0, m1) = (rates[0] * dt, rates[1] * dt);
    if !(m0 * m1 < 0.0) {
        return None;
    }
    // p'(τ) = aτ² + bτ + c, with p'(0) = m0 and p'(1) = m1 of opposite signs: one root in (0, 1).
    let a = 6.0 * (p0 - p1) + 3.0 * (m0 + m1);
    let b = 6.0 * (p1 - p0) - 4.0 * m0 - 2.0 * m1;
    let c = m0;
    let tau = if a.abs() < 1e-12 * (b.abs() + c.abs()) {
        -c / b
    } else {
        let root = (b * b - 4.0 * a * c).max(0.0).sqrt();
        // The root where p' changes sign the way it does between the ends.
        let q = -0.5 * (b + root.copysign(b));
        let (r1, r2) = (q / a, c / q);
        if (0.0..=1.0).contains(&r1) {
            r1
        } else {
            r2
        }
    }
    .clamp(0.0, 1.0);
    let (t2, t3) = (tau * tau, tau * tau * tau);
    Some(
        (2.0 * t3 - 3.0 * t2 + 1.0) * p0
            + (t3 - 2.0 * t2 + tau) * m0
            + (-2.0 * t3 + 3.0 * t2) * p1
            + (t3 - t2) * m1,
    )
}

/// One contact over the step: its force at t + Δt (zero when apart then; the caller clears the
/// history) and the switch located inside the step, if any. `h` is the history at t on entry
/// and at t + Δt on return.
#[inline(always)]
pub fn advance<N: NormalLaw, T: TangentialLaw>(
    nl: &N,
    tl: &T,
    e: &Ends,
    dt: f64,
    h: &mut ContactHistory,
) -> (ContactOutcome, Option<Located>) {
    let [d0, d1] = e.delta;
    let (n0, n1) = (e.normal[0], e.normal[1]);
    if !(d1 > 0.0) {
        if !(d0 > 0.0) {
            return (ContactOutcome::default(), None);
        }
        // Opens at s: F(t) then F⁻ at δ = 0, nothing after.
        let s = d0 / (d0 - d1);
        let mut path = *h;
        let start = eval(nl, tl, e, d0, n0, e.v_rel[0], e.omega[0], 0.0, &mut path);
        let (v, w) = e.at(s);
        let minus = eval(nl, tl, e, 0.0, n0, v, w, 0.0, &mut path);
        let (force, torque) = combine(s, &minus, s - 1.0, &start);
        let located = Located {
            at: s,
            force,
            torque,
            normal: minus.normal,
        };
        return (ContactOutcome::default(), Some(located));
    }
    if !(d0 > 0.0) {
        // Closes at s: nothing before, F⁺ at δ = 0, then F(t + Δt). The spring takes up only
        // the slip after the touch.
        let s = d0 / (d0 - d1);
        *h = ContactHistory::default();
        let (v, w) = e.at(s);
        let mut fresh = *h;
        let plus = eval(nl, tl, e, 0.0, n1, v, w, 0.0, &mut fresh);
        let slip = half_step_slip(e, dt) * (1.0 - s);
        let end = eval(nl, tl, e, d1, n1, e.v_rel[2], e.omega[2], slip, h);
        let (force, torque) = combine(1.0 - s, &plus, -s, &end);
        let located = Located {
            at: s,
            force,
            torque,
            normal: plus.normal,
        };
        return (end, Some(located));
    }
    let mut located = None;
    if N::HISTORY {
        let rates = [-e.v_rel[0].dot(n0), -e.v_rel[2].dot(n1)];
        match turning_point(e.delta, rates, dt) {
            // The history walks the turning point (a new δmax, or the adhesive branch's
            // deepest point); f^hys is smooth in time there (dδ/dt = 0), so no impulse changes.
            Some(extremum) if extremum > 0.0 => {
                nl.force(extremum, 0.0, e.a12, &mut h.delta_max);
            }
            Some(_) => {}
            None => {
                if let Some((s, f_k)) = nl.kink(d0, d1, e.a12, h.delta_max) {
                    let mut path = h.delta_max;
                    let f0 = nl.force(d0, 0.0, e.a12, &mut path).total;
                    let f1 = nl.force(d1, 0.0, e.a12, &mut path).total;
                    let c = f_k - (1.0 - s) * f0 - s * f1;
                    let (v, _) = e.at(s);
                    located = Some(Located {
                        at: s,
                        force: c * n1,
                        torque: (0.0, 0.0),
                        normal: f_k - nl.damping() * v.dot(n1),
                    });
                }
            }
        }
    }
    let slip = half_step_slip(e, dt);
    let end = eval(nl, tl, e, d1, n1, e.v_rel[2], e.omega[2], slip, h);
    (end, located)
}
