//! Normal force laws: the linear spring-dashpot and Luding's elasto-plastic adhesive law.
//!
//! Each law is a type implementing [`NormalLaw`]; the force loop is generic over it, so a scene
//! with the linear law compiles to a loop without any history or branch logic of Luding's law.
//! Symbols and sections (§) refer to docs/contact-model.md.

#[cfg(target_arch = "x86_64")]
use crate::simd::lanes::V8;

/// [`NormalLaw::force`] lane by lane, for [`NormalLaw::force_v8`].
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn lane_by_lane<N: NormalLaw + ?Sized>(
    law: &N,
    delta: V8,
    vn: V8,
    a12: V8,
    delta_max: &mut V8,
) -> (V8, V8) {
    let (d, v, a) = (delta.to_array(), vn.to_array(), a12.to_array());
    let mut m = delta_max.to_array();
    let (mut total, mut adhesion) = ([0.0; 8], [0.0; 8]);
    for k in 0..8 {
        let f = law.force(d[k], v[k], a[k], &mut m[k]);
        (total[k], adhesion[k]) = (f.total, f.adhesion);
    }
    *delta_max = delta.like(m);
    (delta.like(total), delta.like(adhesion))
}

/// The normal force of one contact, split so the friction part can be given the load it needs
/// explicitly (no hidden data flow between the parts).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NormalForce {
    /// Total normal force f^n = f^hys + γn·v_n, N, positive when repulsive. The dashpot can make
    /// it negative (attractive) near the end of a contact; it is applied as it is, which is what
    /// the analytic solution of §4.1 assumes.
    pub total: f64,
    /// The adhesive load kc·δ, N (zero for laws without cohesion). Friction bounded by the
    /// Derjaguin-type load f^n + kc·δ uses it (§3.1).
    pub adhesion: f64,
}

/// A normal force law. `delta_max` is the per-contact history variable (δmax); laws without
/// history ignore it.
pub trait NormalLaw: Sync + Send {
    /// False for laws without per-contact history (δmax): the pair loop then never touches it.
    const HISTORY: bool;

    /// Whether [`NormalLaw::force`] uses the reduced radius `a12` (the pair loop computes it,
    /// a division, only then).
    fn needs_a12(&self) -> bool;

    /// Force for overlap `delta > 0` (m) and normal approach speed `vn = dδ/dt` (m/s), for a
    /// contact with reduced radius `a12 = 2 a_i a_j/(a_i + a_j)` (m, `2a` for a wall).
    fn force(&self, delta: f64, vn: f64, a12: f64, delta_max: &mut f64) -> NormalForce;

    /// [`NormalLaw::force`] of eight contacts at once, one per lane of the vector pair loop:
    /// (total, adhesion). Lanes whose pair does not touch carry meaningless values and are
    /// discarded by the caller. The default calls `force` lane by lane; a law may override it
    /// with a branch-free form of the same operations, which gives the same results bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force_v8(&self, delta: V8, vn: V8, a12: V8, delta_max: &mut V8) -> (V8, V8) {
        lane_by_lane(self, delta, vn, a12, delta_max)
    }

    /// The kink of the hysteretic force f^hys(δ) that a contact crosses when its overlap goes
    /// from `d0` to `d1` (both > 0) in one step with history `delta_max` at the start: (s, f_k),
    /// the fraction of the step at the crossing (δ taken linear in t) and f^hys there, N. `None`
    /// when the step stays on one branch (the default: laws without branches). The predicted
    /// scheme ([`crate::engine::predicted`]) integrates the step's impulse piecewise around it.
    #[inline(always)]
    fn kink(&self, _d0: f64, _d1: f64, _a12: f64, _delta_max: f64) -> Option<(f64, f64)> {
        None
    }

    /// Recoverable elastic energy stored in a contact at overlap `delta` with history
    /// `delta_max`, J. Used for energy bookkeeping and blow-up detection, not in the step.
    fn elastic_energy(&self, delta: f64, delta_max: f64, a12: f64) -> f64;

    /// The stiffest normal spring of the law (k, or k̂2), N/m: the one that bounds the time step.
    fn stiffest(&self) -> f64;

    /// Normal dashpot γn, kg/s.
    fn damping(&self) -> f64;
}

/// Linear spring-dashpot: f^n = k δ + γn v_n ([L08] eq. 3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearNormal {
    /// Spring stiffness k, N/m.
    pub k: f64,
    /// Dashpot γn, kg/s.
    pub gamma: f64,
}

impl NormalLaw for LinearNormal {
    const HISTORY: bool = false;

    #[inline(always)]
    fn needs_a12(&self) -> bool {
        false
    }

    #[inline(always)]
    fn force(&self, delta: f64, vn: f64, _a12: f64, _delta_max: &mut f64) -> NormalForce {
        NormalForce {
            total: self.k * delta + self.gamma * vn,
            adhesion: 0.0,
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force_v8(&self, delta: V8, vn: V8, _a12: V8, _delta_max: &mut V8) -> (V8, V8) {
        (self.k * delta + self.gamma * vn, delta.splat(0.0))
    }

    fn elastic_energy(&self, delta: f64, _delta_max: f64, _a12: f64) -> f64 {
        0.5 * self.k * delta * delta
    }

    fn stiffest(&self) -> f64 {
        self.k
    }

    fn damping(&self) -> f64 {
        self.gamma
    }
}

/// Luding's hysteretic law (§2): loading on k1, un-/reloading on k2 through δ0, the adhesive
/// limit −kc·δ, and the dashpot γn.
///
/// Choices where the paper leaves it open (§7), and why:
/// * **Above the plastic-flow limit δ*max: the capped reading** (§2.3), as MercuryDPM,
///   LIGGGHTS and Yade: δmax never exceeds δ*max, so the plastic overlap δ0 never exceeds
///   φf·a12 and strong compression continues elastically on k̂2(δ − φf a12). This is the
///   meaning of φf as a plasticity depth; the literal (WooDEM) reading lets δ0 grow without
///   bound.
/// * **k2 is always a function of δmax** when φf is given ([L08] eq. 8), never a stored
///   value, so history rewrites stay consistent (§2.4). Without φf, k2 is constant (= k̂2) and
///   nothing is capped; this is the paper's own setting.
/// * **δmax on the adhesive branch: the consistent update** (§2.4): δmax is reduced to the exact
///   root that puts the point (δ, −kc δ) on the new k2(δmax) line (LIGGGHTS' quadratic). The
///   frozen-k2 update of MercuryDPM converges to the same root with a lag of one step's Δδ;
///   the exact root has no lag and no dependence on Δt. With constant k2 both are the same
///   formula δmax = (k2 + kc)/(k2 − k1)·δ.
/// * With kc = 0 the adhesive branch is f^hys = 0 and the same update moves δ0 to the current
///   overlap, so a pair that separates in the zero-force window and comes back reloads from
///   where it is (§2.5).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "LudingParams", into = "LudingParams")]
pub struct LudingNormal {
    /// Loading (plastic) stiffness k1, N/m.
    pub k1: f64,
    /// Un-/reloading stiffness k2, N/m: the constant k2, or its maximum k̂2 when `phi_f` is set.
    pub k2: f64,
    /// Cohesive stiffness kc, N/m (0: no adhesion).
    pub kc: f64,
    /// Dashpot γn, kg/s.
    pub gamma: f64,
    /// Plastic-flow depth φf (dimensionless, (0, 1]); `None` = constant k2.
    pub phi_f: Option<f64>,
    /// k̂2/(k̂2 − k1)·φf: δ*max per unit a12 ([L08] eq. 7). Derived in [`LudingNormal::new`].
    dstar_per_a12: f64,
    /// 1 − k1/k̂2: δ0/δmax for the constant k2 (no φf, or δmax at δ*max). Derived.
    plastic_fraction: f64,
    /// (k̂2 + kc)/(k̂2 − k1): δmax/δ on the adhesive branch with constant k2. Derived.
    adhesive_ratio: f64,
    /// (k̂2 − k1)/(k̂2 + kc): δ/δmax where unloading meets the adhesive limit. Derived.
    inverse_adhesive_ratio: f64,
}

/// The parameters of [`LudingNormal`] as stored (restart files): the derived constants are
/// recomputed on reading, so files stay valid when they change.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct LudingParams {
    k1: f64,
    k2: f64,
    kc: f64,
    gamma: f64,
    phi_f: Option<f64>,
}

impl From<LudingParams> for LudingNormal {
    fn from(p: LudingParams) -> Self {
        LudingNormal::new(p.k1, p.k2, p.kc, p.gamma, p.phi_f)
    }
}

impl From<LudingNormal> for LudingParams {
    fn from(l: LudingNormal) -> Self {
        LudingParams {
            k1: l.k1,
            k2: l.k2,
            kc: l.kc,
            gamma: l.gamma,
            phi_f: l.phi_f,
        }
    }
}

impl LudingNormal {
    /// Builds the law; the parameters must already be validated (k1 ≤ k2, k1 < k2 if φf set).
    pub fn new(k1: f64, k2: f64, kc: f64, gamma: f64, phi_f: Option<f64>) -> Self {
        let dstar_per_a12 = match phi_f {
            Some(phi) => k2 / (k2 - k1) * phi,
            // No limit (f64::MAX rather than ∞ so that restart files stay valid JSON).
            None => f64::MAX,
        };
        Self {
            k1,
            k2,
            kc,
            gamma,
            phi_f,
            dstar_per_a12,
            plastic_fraction: 1.0 - k1 / k2,
            adhesive_ratio: (k2 + kc) / (k2 - k1),
            inverse_adhesive_ratio: (k2 - k1) / (k2 + kc),
        }
    }

    /// δ*max for a contact of reduced radius `a12`, m (infinite without φf).
    pub fn delta_star(&self, a12: f64) -> f64 {
        self.dstar_per_a12 * a12
    }

    /// Un-/reloading stiffness k2(δmax), N/m ([L08] eq. 8).
    #[inline(always)]
    pub fn k2_of(&self, delta_max: f64, delta_star: f64) -> f64 {
        if self.phi_f.is_none() || delta_max >= delta_star {
            self.k2
        } else {
            self.k1 + (self.k2 - self.k1) * delta_max / delta_star
        }
    }

    /// The hysteretic force f^hys (without dashpot) and the updated δmax, for overlap `delta`.
    /// This is the state machine of §2.2 / pseudo-code §2.8. `a12` is read only with φf set.
    #[inline(always)]
    pub fn hysteretic(&self, delta: f64, a12: f64, delta_max: &mut f64) -> f64 {
        if self.phi_f.is_none() {
            return self.hysteretic_constant_k2(delta, delta_max);
        }
        let delta_star = self.delta_star(a12);
        // Virgin loading: the overlap passes anything reached before (capped at δ*max).
        if delta > *delta_max {
            *delta_max = delta.min(delta_star);
        }
        let (k2, delta0) = if *delta_max >= delta_star {
            (self.k2, self.plastic_fraction * *delta_max)
        } else {
            let k2 = self.k2_of(*delta_max, delta_star);
            (k2, (1.0 - self.k1 / k2) * *delta_max)
        };
        let f = k2 * (delta - delta0); // = k1·δ on virgin loading
        let f_adhesive = -self.kc * delta;
        if f >= f_adhesive {
            return f;
        }
        // Adhesive branch: rewrite δmax so the k2 line passes through (δ, −kc δ).
        *delta_max = self.adhesive_delta_max(delta, delta_star);
        f_adhesive
    }

    /// [`LudingNormal::hysteretic`] for the paper's constant k2 (no φf): the same state machine
    /// with nothing capped and the adhesive root linear, δmax = (k2 + kc)/(k2 − k1)·δ (§2.4).
    #[inline(always)]
    fn hysteretic_constant_k2(&self, delta: f64, delta_max: &mut f64) -> f64 {
        // δmax = max(δ, δmax) as a select and an unconditional store, not a branch: whether a
        // contact is loading or unloading changes from step to step (≈ 13 % mispredicted).
        // The same value as `if δ > δmax { δmax = δ }` (δ is finite here).
        *delta_max = if delta > *delta_max {
            delta
        } else {
            *delta_max
        };
        let f = self.k2 * (delta - self.plastic_fraction * *delta_max);
        let f_adhesive = -self.kc * delta;
        if f >= f_adhesive {
            return f;
        }
        *delta_max = self.adhesive_ratio * delta;
        f_adhesive
    }

    /// δmax' such that k2(δmax')·(δ − δ0(δmax')) = −kc δ (§2.4, consistent update).
    #[inline(never)]
    fn adhesive_delta_max(&self, delta: f64, delta_star: f64) -> f64 {
        // With k2 = k̂2 (constant, or δmax' at or above δ*max) the condition is linear.
        let constant = (self.k2 + self.kc) / (self.k2 - self.k1) * delta;
        if self.phi_f.is_none() || constant >= delta_star {
            return constant;
        }
        // k2 = k1 + α δmax' with α = (k̂2 − k1)/δ*max: δmax'² − δ δmax' − (k1 + kc) δ/α = 0.
        let c = (self.k1 + self.kc) * delta * delta_star / (self.k2 - self.k1);
        0.5 * (delta + (delta * delta + 4.0 * c).sqrt())
    }
}

impl NormalLaw for LudingNormal {
    const HISTORY: bool = true;

    /// Only k2(δmax) with φf depends on a12; the paper's constant k2 does not.
    #[inline(always)]
    fn needs_a12(&self) -> bool {
        self.phi_f.is_some()
    }

    #[inline(always)]
    fn force(&self, delta: f64, vn: f64, a12: f64, delta_max: &mut f64) -> NormalForce {
        let f_hys = self.hysteretic(delta, a12, delta_max);
        NormalForce {
            total: f_hys + self.gamma * vn,
            adhesion: self.kc * delta,
        }
    }

    /// The constant-k2 law (no φf) branch-free, the same operations as
    /// [`LudingNormal::hysteretic`]; with φf lane by lane (its k2(δmax) branch is rare).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn force_v8(&self, delta: V8, vn: V8, a12: V8, delta_max: &mut V8) -> (V8, V8) {
        if self.phi_f.is_some() {
            return lane_by_lane(self, delta, vn, a12, delta_max);
        }
        let dmax = delta.gt(*delta_max).select(delta, *delta_max);
        let f = self.k2 * (delta - self.plastic_fraction * dmax);
        let f_adhesive = -self.kc * delta;
        let repulsive = f.ge(f_adhesive);
        *delta_max = repulsive.select(dmax, self.adhesive_ratio * delta);
        let f_hys = repulsive.select(f, f_adhesive);
        (f_hys + self.gamma * vn, self.kc * delta)
    }

    /// The two switches a monotone step can cross (a turning point of δ inside a step is not a
    /// kink in time, dδ/dt = 0 there; the predicted scheme walks the history through it):
    /// * reloading on the k2 line reaches the loading line k1 δ at δ = δmax (not at δ*max,
    ///   where the law goes on elastically);
    /// * unloading on the k2 line meets the adhesive limit −kc δ at δ_k = k2 δ0/(k2 + kc),
    ///   the overlap of the most attractive force −kc δ_k (with kc = 0: the zero-force overlap
    ///   δ0, where the force reaches zero).
    ///
    /// A contact already on the branch the step ends on gives s = 0 up to rounding and no kink:
    /// only crossings more than 1e-9 of a step inside count.
    #[inline(always)]
    fn kink(&self, d0: f64, d1: f64, a12: f64, delta_max: f64) -> Option<(f64, f64)> {
        const INSIDE: f64 = 1e-9;
        let delta_star = self.delta_star(a12);
        if d1 > d0 {
            if !(d0 < delta_max && delta_max < d1 && delta_max < delta_star) {
                return None;
            }
            let s = (delta_max - d0) / (d1 - d0);
            let mut m = delta_max;
            return (s > INSIDE).then(|| (s, self.hysteretic(delta_max, a12, &mut m)));
        }
        if !(d1 < d0) {
            return None;
        }
        // δ_k = k2 δ0/(k2 + kc), δ0 = (1 − k1/k2) δmax: with the constant k2 that is
        // δmax/adhesive_ratio (no division per contact).
        let dk = if self.phi_f.is_none() || delta_max >= delta_star {
            delta_max * self.inverse_adhesive_ratio
        } else {
            let k2 = self.k2_of(delta_max, delta_star);
            k2 * (1.0 - self.k1 / k2) * delta_max / (k2 + self.kc)
        };
        if !(d1 < dk && dk < d0) {
            return None;
        }
        let s = (d0 - dk) / (d0 - d1);
        (s > INSIDE).then(|| (s, -self.kc * dk))
    }

    /// The energy of the spring the contact currently sits on: the k2 line through δ0 with
    /// U = ½ k2 (δ − δ0)², for δ on either side of δ0 (below δ0 the line is in tension).
    /// Every state of the law lies on its current k2 line (virgin loading at its top end, the
    /// adhesive branch at its tension end after the δmax rewrite), so U is the exact stored
    /// energy; plastic loading and the adhesive branch only ever lose energy against it.
    fn elastic_energy(&self, delta: f64, delta_max: f64, a12: f64) -> f64 {
        let k2 = self.k2_of(delta_max, self.delta_star(a12));
        let delta0 = (1.0 - self.k1 / k2) * delta_max;
        let x = delta - delta0;
        0.5 * k2 * x * x
    }

    fn stiffest(&self) -> f64 {
        self.k2
    }

    fn damping(&self) -> f64 {
        self.gamma
    }
}
