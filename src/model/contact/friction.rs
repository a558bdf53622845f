//! Tangential force: spring kt and dashpot γt with static μs and dynamic μd Coulomb limits
//! ([L08] §2.4, the paper's eqs. 2–4).
//!
//! In 2D the tangential plane of a contact is the line along t = ẑ × n, so the spring ξ is
//! stored as one signed length along t. The paper projects the old spring into the current
//! tangential plane and keeps its length ([L08] eq. 17); in 2D that projection is exactly
//! "keep the scalar, use the new t", so storing the scalar *is* the projection, at no cost and
//! with no drift of ξ out of the plane.

use super::normal::NormalForce;
#[cfg(target_arch = "x86_64")]
use crate::simd::lanes::{M8, V8};

/// [`TangentialLaw::force`] lane by lane, for [`TangentialLaw::force_v8`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lane_by_lane<T: TangentialLaw + ?Sized>(
    law: &T,
    (total, adhesion): (V8, V8),
    vt: V8,
    dt: f64,
    xi: &mut V8,
    sliding: &mut M8,
) -> V8 {
    let (n, a, v) = (total.to_array(), adhesion.to_array(), vt.to_array());
    let mut x = xi.to_array();
    let (mut ft, mut s) = ([0.0; 8], 0u8);
    for k in 0..8 {
        let normal = NormalForce {
            total: n[k],
            adhesion: a[k],
        };
        let mut h = TangentialHistory {
            xi: x[k],
            sliding: sliding.get(k),
        };
        ft[k] = law.force(normal, v[k], dt, &mut h).ft;
        x[k] = h.xi;
        s |= (h.sliding as u8) << k;
    }
    *xi = vt.like(x);
    *sliding = M8(s);
    vt.like(ft)
}

/// Which normal load bounds friction when the contact is cohesive (§3.1, §7.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionLoad {
    /// f^n + kc·δ, clamped at zero: Luding 2008 (the law's author), WooDEM, LAMMPS epa_linear.
    /// The adhesive force presses the surfaces together (Derjaguin), so a contact held by
    /// cohesion at zero net force still resists sliding, and a contact pulled to its maximum
    /// tension (where f^n + kc δ = 0) slides freely. This is the default: it is the reading of
    /// the model that the paper's own author uses, and it keeps friction non-negative and
    /// continuous across the branches.
    #[default]
    NetPlusAdhesion,
    /// |f^n|, the absolute total normal force (dashpot included): MercuryDPM. Offered to compare
    /// with MercuryDPM results; it lets a contact in tension resist sliding by its tension.
    AbsoluteNet,
}

/// Per-contact tangential history.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TangentialHistory {
    /// Spring length ξ along t, m.
    pub xi: f64,
    /// Whether the contact slid on the last step (selects the dynamic limit).
    pub sliding: bool,
}

/// The tangential force of one contact along t, N, and whether it slides.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TangentialForce {
    /// Force on particle i along t, N.
    pub ft: f64,
    /// True when the Coulomb limit was applied.
    pub sliding: bool,
}

/// A tangential force law. `ACTIVE = false` lets the force loop skip the tangential
/// kinematics and torques entirely in a frictionless scene.
pub trait TangentialLaw: Sync + Send {
    /// False for the frictionless law: the caller does no tangential work at all.
    const ACTIVE: bool;
    /// Force for tangential slip velocity `vt` (m/s, of i's surface relative to j's along t)
    /// with the normal force `normal` of the same contact and step, time step `dt` (s).
    fn force(
        &self,
        normal: NormalForce,
        vt: f64,
        dt: f64,
        h: &mut TangentialHistory,
    ) -> TangentialForce;
    /// [`TangentialLaw::force`] of eight contacts at once (the lanes of the vector pair loop),
    /// with the normal force as its two parts `total` and `adhesion`; returns f_t. The default
    /// calls `force` lane by lane; a law may override it with a branch-free form of the same
    /// operations (the same results bit for bit).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force_v8(&self, normal: (V8, V8), vt: V8, dt: f64, xi: &mut V8, sliding: &mut M8) -> V8 {
        lane_by_lane(self, normal, vt, dt, xi, sliding)
    }
    /// Spring stiffness kt, N/m (0 when absent).
    fn stiffness(&self) -> f64;
}

/// No tangential force (μ = 0): costs nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Frictionless;

impl TangentialLaw for Frictionless {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force(&self, _: NormalForce, _: f64, _: f64, _: &mut TangentialHistory) -> TangentialForce {
        TangentialForce::default()
    }
    fn stiffness(&self) -> f64 {
        0.0
    }
}

/// Coulomb friction with a tangential spring-dashpot and static/dynamic limits.
///
/// The static/dynamic switch follows the paper's text: a sticking contact starts to slide when
/// the trial force exceeds μs·N; a sliding contact keeps sliding as long as the trial force is at
/// least μd·N and sticks again below that. (Reclassifying every step against μs alone, as
/// MercuryDPM does, makes steady sliding a sawtooth with mean ≈ (μs + μd)/2, §3.3; the
/// hysteresis here gives μd in steady sliding.) With μs = μd both are the same.
///
/// Order of the update: the spring is advanced by this step's slip, ξ += v_t Δt, *before* the
/// trial force is formed (as MercuryDPM does), rather than after it as the paper writes. The
/// spring then holds the tangential displacement at the same instant as the positions (a
/// midpoint rule with the half-step v_t, consistent with velocity Verlet), and, importantly,
/// after a sliding reset the next trial force sees the new slip: when the slip reverses the
/// trial force drops below μd·N and the contact sticks. With the paper's order the trial force
/// after a reset equals the dynamic limit exactly, so a sliding contact never returns to
/// sticking when it should (a sliding disk would never start rolling).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CoulombFriction {
    /// Tangential spring kt, N/m. 0 = purely viscous friction capped at μd·N.
    pub kt: f64,
    /// Tangential dashpot γt, kg/s.
    pub gamma_t: f64,
    /// Static friction coefficient μs.
    pub mu_s: f64,
    /// Dynamic friction coefficient μd ≤ μs.
    pub mu_d: f64,
    /// Normal load that bounds friction.
    pub load: FrictionLoad,
}

impl CoulombFriction {
    /// Normal load N ≥ 0 that multiplies μ, from the normal force of the same contact.
    #[inline(always)]
    pub fn normal_load(&self, normal: NormalForce) -> f64 {
        match self.load {
            FrictionLoad::NetPlusAdhesion => (normal.total + normal.adhesion).max(0.0),
            FrictionLoad::AbsoluteNet => normal.total.abs(),
        }
    }
}

impl TangentialLaw for CoulombFriction {
    const ACTIVE: bool = true;

    #[inline(always)]
    fn force(
        &self,
        normal: NormalForce,
        vt: f64,
        dt: f64,
        h: &mut TangentialHistory,
    ) -> TangentialForce {
        let load = self.normal_load(normal);
        let dynamic_limit = self.mu_d * load;
        if self.kt == 0.0 {
            // Viscous friction, capped.
            let f = -self.gamma_t * vt;
            let sliding = f.abs() > dynamic_limit;
            let ft = if sliding {
                dynamic_limit.copysign(f)
            } else {
                f
            };
            h.sliding = sliding;
            return TangentialForce { ft, sliding };
        }
        // The spring first takes up the slip of this step, then gives the trial force, eq. (3).
        h.xi += vt * dt;
        let trial = -self.kt * h.xi - self.gamma_t * vt;
        let slides = if h.sliding {
            trial.abs() >= dynamic_limit
        } else {
            trial.abs() > self.mu_s * load
        };
        if slides {
            // Sliding, eq. (4): the spring is reset to be consistent with the dynamic limit.
            let ft = dynamic_limit.copysign(trial);
            h.xi = -(ft + self.gamma_t * vt) / self.kt;
            h.sliding = true;
            TangentialForce { ft, sliding: true }
        } else {
            h.sliding = false;
            TangentialForce {
                ft: trial,
                sliding: false,
            }
        }
    }

    /// With a spring (kt > 0) branch-free: both the sticking and the sliding force are formed
    /// and the Coulomb test selects; the same operations as [`CoulombFriction::force`].
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force_v8(&self, normal: (V8, V8), vt: V8, dt: f64, xi: &mut V8, sliding: &mut M8) -> V8 {
        if self.kt == 0.0 {
            return lane_by_lane(self, normal, vt, dt, xi, sliding);
        }
        let (total, adhesion) = normal;
        let load = match self.load {
            FrictionLoad::NetPlusAdhesion => (total + adhesion).max(vt.splat(0.0)),
            FrictionLoad::AbsoluteNet => total.abs(),
        };
        let dynamic_limit = self.mu_d * load;
        let spring = *xi + vt * dt;
        let trial = -self.kt * spring - self.gamma_t * vt;
        let size = trial.abs();
        let slides = sliding.select_mask(size.ge(dynamic_limit), size.gt(self.mu_s * load));
        let reset = dynamic_limit.copysign(trial);
        // Only when some lane slides: the division is the dearest operation here.
        if slides.any() {
            let spring_reset = -(reset + self.gamma_t * vt) / self.kt;
            *xi = slides.select(spring_reset, spring);
        } else {
            *xi = spring;
        }
        *sliding = slides;
        slides.select(reset, trial)
    }

    fn stiffness(&self) -> f64 {
        self.kt
    }
}
