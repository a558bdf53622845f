//! The contact law, composed from a normal part and a tangential part (MercuryDPM-style, without
//! its hidden data flow: the normal force is passed to the friction part as an argument).
//!
//! [`ContactLaw`] is the runtime description; [`dispatch_law!`](crate::dispatch_law) turns it into
//! a call of a function generic over `(N: NormalLaw, T: TangentialLaw)`, so each of the four
//! combinations compiles to its own loop and a scene pays only for the parts it uses.

pub mod friction;
pub mod normal;

pub use friction::{
    CoulombFriction, FrictionLoad, Frictionless, TangentialForce, TangentialHistory, TangentialLaw,
};
pub use normal::{LinearNormal, LudingNormal, NormalForce, NormalLaw};

use glam::DVec2;

/// The normal part of a contact law.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum NormalModel {
    /// Linear spring-dashpot.
    Linear(LinearNormal),
    /// Luding's elasto-plastic adhesive law.
    Luding(LudingNormal),
}

impl NormalModel {
    /// The stiffest normal spring, N/m.
    pub fn stiffest(&self) -> f64 {
        match self {
            NormalModel::Linear(l) => l.stiffest(),
            NormalModel::Luding(l) => l.stiffest(),
        }
    }
    /// The spring of first loading (k, or k1), N/m: it sets how deep an impact goes.
    pub fn loading_stiffness(&self) -> f64 {
        match self {
            NormalModel::Linear(l) => l.k,
            NormalModel::Luding(l) => l.k1,
        }
    }
    /// Normal dashpot, kg/s.
    pub fn damping(&self) -> f64 {
        match self {
            NormalModel::Linear(l) => l.damping(),
            NormalModel::Luding(l) => l.damping(),
        }
    }
    /// Elastic energy of one contact, J (see [`NormalLaw::elastic_energy`]).
    pub fn elastic_energy(&self, delta: f64, delta_max: f64, a12: f64) -> f64 {
        match self {
            NormalModel::Linear(l) => l.elastic_energy(delta, delta_max, a12),
            NormalModel::Luding(l) => l.elastic_energy(delta, delta_max, a12),
        }
    }
    /// The cohesive stiffness kc, N/m (0 for the linear law, which has no cohesion).
    pub fn kc(&self) -> f64 {
        match self {
            NormalModel::Linear(_) => 0.0,
            NormalModel::Luding(l) => l.kc,
        }
    }
    /// kc/k2 (0 for the linear law, which has no cohesion).
    pub fn cohesion_ratio(&self) -> f64 {
        match self {
            NormalModel::Linear(_) => 0.0,
            NormalModel::Luding(l) => l.kc / l.k2,
        }
    }
    /// The same law without cohesion (kc = 0), e.g. for frictionless, cohesionless preparation.
    pub fn without_cohesion(&self) -> Self {
        match *self {
            NormalModel::Luding(l) => {
                NormalModel::Luding(LudingNormal::new(l.k1, l.k2, 0.0, l.gamma, l.phi_f))
            }
            other => other,
        }
    }
}

/// A full contact law: normal part plus optional friction.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw {
    /// Normal force law.
    pub normal: NormalModel,
    /// Tangential law; `None` = frictionless (no tangential work at all).
    pub friction: Option<CoulombFriction>,
}

/// A contact parameter that cannot be: which one (its scenario field), what is wrong, how to fix
/// it. The one check of each parameter, shared by the scenario loader (which names the file and
/// line) and the debugger's session (which refuses the command).
#[derive(Clone, Debug, PartialEq)]
pub struct LawError {
    /// The scenario field, e.g. `contact.kc`.
    pub field: &'static str,
    /// What is wrong.
    pub problem: String,
    /// How to fix it.
    pub fix: String,
}

impl std::fmt::Display for LawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {} ({})", self.field, self.problem, self.fix)
    }
}

impl ContactLaw {
    /// The law with the cohesive stiffness `kc` (N/m, ≥ 0; 0 switches cohesion off): Luding's
    /// law only.
    pub fn with_cohesion(&self, kc: f64) -> Result<ContactLaw, LawError> {
        let NormalModel::Luding(n) = self.normal else {
            return Err(LawError {
                field: "contact.kc",
                problem: "cohesion belongs to Luding's law, but law = \"linear\"".into(),
                fix: "set law = \"luding\" with k1, k2 to use kc".into(),
            });
        };
        let kc = check_cohesion(kc)?;
        Ok(ContactLaw {
            normal: NormalModel::Luding(LudingNormal::new(n.k1, n.k2, kc, n.gamma, n.phi_f)),
            ..*self
        })
    }

    /// The law with static and dynamic friction `mu_s`, `mu_d` (0 ≤ μd ≤ μs; μs = 0 switches
    /// friction off, no tangential work). A law without friction so far takes `fallback`'s
    /// spring and dashpot, or kt = 0.2·k2 (Luding 2008) without one.
    pub fn with_friction(
        &self,
        mu_s: f64,
        mu_d: f64,
        fallback: Option<CoulombFriction>,
    ) -> Result<ContactLaw, LawError> {
        let (mu_s, mu_d) = check_friction(mu_s, mu_d)?;
        let friction = (mu_s > 0.0).then(|| {
            let base = self.friction.or(fallback).unwrap_or(CoulombFriction {
                kt: 0.2 * self.normal.stiffest(),
                gamma_t: 0.0,
                mu_s,
                mu_d,
                load: FrictionLoad::NetPlusAdhesion,
            });
            CoulombFriction { mu_s, mu_d, ..base }
        });
        Ok(ContactLaw { friction, ..*self })
    }
}

/// Checks a cohesive stiffness kc, N/m: finite and ≥ 0.
pub fn check_cohesion(kc: f64) -> Result<f64, LawError> {
    if kc.is_finite() && kc >= 0.0 {
        return Ok(kc);
    }
    Err(LawError {
        field: "contact.kc",
        problem: format!(
            "the cohesive stiffness must be zero or positive, got {}",
            crate::model::units::short(kc)
        ),
        fix: "set `contact.kc` to a value ≥ 0 N/m (0: no cohesion)".into(),
    })
}

/// Checks static and dynamic friction coefficients: finite, ≥ 0, μd ≤ μs.
pub fn check_friction(mu_s: f64, mu_d: f64) -> Result<(f64, f64), LawError> {
    use crate::model::units::short;
    for (field, v, what) in [
        ("contact.mu_s", mu_s, "static"),
        ("contact.mu_d", mu_d, "dynamic"),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(LawError {
                field,
                problem: format!(
                    "the {what} friction coefficient must be zero or positive, got {}",
                    short(v)
                ),
                fix: format!("set `{field}` to a value ≥ 0"),
            });
        }
    }
    if mu_d > mu_s {
        return Err(LawError {
            field: "contact.mu_d",
            problem: format!(
                "mu_d = {} is larger than mu_s = {}",
                short(mu_d),
                short(mu_s)
            ),
            fix: "dynamic friction cannot exceed static friction: set mu_d ≤ mu_s (or mu for both)"
                .into(),
        });
    }
    Ok((mu_s, mu_d))
}

/// Runs `$body` with `$n` bound to the concrete normal law and `$t` to the concrete tangential
/// law of `$law` (a [`ContactLaw`]), monomorphising the body for each combination.
#[macro_export]
macro_rules! dispatch_law {
    ($law:expr, |$n:ident, $t:ident| $body:expr) => {{
        use $crate::model::contact::{Frictionless, NormalModel};
        match (&$law.normal, &$law.friction) {
            (NormalModel::Linear($n), None) => {
                let $t = &Frictionless;
                $body
            }
            (NormalModel::Linear($n), Some($t)) => $body,
            (NormalModel::Luding($n), None) => {
                let $t = &Frictionless;
                $body
            }
            (NormalModel::Luding($n), Some($t)) => $body,
        }
    }};
}

/// History of one contact: created (zeroed) at first touch, deleted when the overlap returns to
/// zero (§2.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactHistory {
    /// Largest overlap of this contact δmax (as rewritten by the adhesive branch), m.
    pub delta_max: f64,
    /// Tangential spring and sliding state.
    pub tangential: TangentialHistory,
}

/// [`ContactHistory`] in 16 bytes, as the pair list stores it (a third less memory traffic per
/// pair than the 24 bytes of the plain form, which pads its flag to 8): δmax with the sliding
/// flag in its sign bit (δmax ≥ 0, so the sign is free; `-0.0` is δmax = 0 and sliding), then
/// ξ. `pack`/`unpack` are exact; files and comparisons see the plain form.
#[derive(Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
#[serde(from = "ContactHistory", into = "ContactHistory")]
#[repr(C)]
pub struct PackedHistory {
    /// δmax, m, negated (sign bit set) when the contact slid on the last step.
    delta_max_sliding: f64,
    /// Tangential spring ξ, m.
    xi: f64,
}

impl PackedHistory {
    /// The packed form of `h` (δmax ≥ 0).
    #[inline(always)]
    pub fn pack(h: ContactHistory) -> Self {
        let sign = (h.tangential.sliding as u64) << 63;
        PackedHistory {
            delta_max_sliding: f64::from_bits(h.delta_max.to_bits() | sign),
            xi: h.tangential.xi,
        }
    }

    /// True for the history of a pair that does not touch (all bits zero, as `default()`).
    #[inline(always)]
    pub fn is_zero(self) -> bool {
        self.delta_max_sliding.to_bits() | self.xi.to_bits() == 0
    }

    /// The plain form.
    #[inline(always)]
    pub fn unpack(self) -> ContactHistory {
        let bits = self.delta_max_sliding.to_bits();
        ContactHistory {
            delta_max: f64::from_bits(bits & !(1 << 63)),
            tangential: TangentialHistory {
                xi: self.xi,
                sliding: bits >> 63 == 1,
            },
        }
    }
}

impl From<ContactHistory> for PackedHistory {
    fn from(h: ContactHistory) -> Self {
        PackedHistory::pack(h)
    }
}

impl From<PackedHistory> for ContactHistory {
    fn from(h: PackedHistory) -> Self {
        h.unpack()
    }
}

impl PartialEq for PackedHistory {
    fn eq(&self, o: &Self) -> bool {
        self.unpack() == o.unpack()
    }
}

impl std::fmt::Debug for PackedHistory {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.unpack().fmt(f)
    }
}

/// What one contact computes in one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOutcome {
    /// Force on particle i (on the particle, for a wall contact), N.
    pub force: DVec2,
    /// Torque on i, N m.
    pub torque_i: f64,
    /// Torque on j, N m (unused for walls).
    pub torque_j: f64,
    /// Total normal force f^n, N (positive repulsive).
    pub normal: f64,
    /// Tangential force along t, N.
    pub tangential: f64,
    /// Whether the contact slid.
    pub sliding: bool,
}

/// The contact between two bodies, given its geometry and kinematics:
/// overlap `delta` > 0 (m), normal `n` from j to i, relative velocity `v_rel = v_i − v_j` of the
/// centres (m/s), angular velocities `w_i`, `w_j` (rad/s), lever arms `l_i`, `l_j` from each
/// centre to the contact point (m), reduced radius `a12` (m), step `dt` (s).
///
/// The tangential slip is v_t = (v_i − v_j)·t − (l_i ω_i + l_j ω_j) with t = ẑ × n (the paper's
/// eq. 2 in 2D). Torques are τ_i = −l_i f_t and τ_j = −l_j f_t: the force acts at one contact
/// point for both bodies, so angular momentum is conserved exactly.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn resolve<N: NormalLaw, T: TangentialLaw>(
    normal_law: &N,
    tangential_law: &T,
    delta: f64,
    n: DVec2,
    v_rel: DVec2,
    w_i: f64,
    w_j: f64,
    l_i: f64,
    l_j: f64,
    a12: f64,
    dt: f64,
    h: &mut ContactHistory,
) -> ContactOutcome {
    let vn = -v_rel.dot(n);
    let normal = normal_law.force(delta, vn, a12, &mut h.delta_max);
    if !T::ACTIVE {
        return ContactOutcome {
            force: normal.total * n,
            normal: normal.total,
            ..Default::default()
        };
    }
    let t = n.perp();
    let vt = v_rel.dot(t) - (l_i * w_i + l_j * w_j);
    let tang = tangential_law.force(normal, vt, dt, &mut h.tangential);
    ContactOutcome {
        force: normal.total * n + tang.ft * t,
        torque_i: -l_i * tang.ft,
        torque_j: -l_j * tang.ft,
        normal: normal.total,
        tangential: tang.ft,
        sliding: tang.sliding,
    }
}

/// Reduced radius a12 = 2 a_i a_j/(a_i + a_j) (harmonic mean), m.
#[inline(always)]
pub fn reduced_radius(a_i: f64, a_j: f64) -> f64 {
    2.0 * a_i * a_j / (a_i + a_j)
}
