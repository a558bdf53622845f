//! Walls: infinite straight lines that particles touch with the same contact law, as a body of
//! infinite mass and radius (m12 = m_i, a12 = 2 a_i), each fixed, driven on a path, or held at a
//! pressure.

use glam::DVec2;

use crate::model::contact::{ContactHistory, ContactLaw};

/// How a wall moves. Motion is along the wall's normal; the displacement `u` is measured from
/// its initial line, positive into the domain (so a top wall moving down has u > 0).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum WallControl {
    /// Stays where it is.
    Fixed,
    /// Constant speed along the normal, m/s (positive = into the domain).
    Velocity {
        /// Speed, m/s.
        velocity: f64,
    },
    /// The paper's smooth strain control z(t) = z_f + (z_0 − z_f)(1 + cos ωt)/2 for
    /// 0 ≤ ωt ≤ π, ω = 2π/T: here u(t) = travel·(1 − cos ω(t − start))/2, then at rest at u = travel.
    Cosine {
        /// Total displacement z_0 − z_f, m.
        travel: f64,
        /// Period T, s (the motion itself lasts T/2).
        period: f64,
        /// Start time, s.
        start: f64,
    },
    /// Stress control: m_w ü = p·L + F·n − γ_w u̇, i.e. m_w ẍ = F − p·L − γ_w ẋ with x outward.
    Stress {
        /// External pressure p, N/m (2D), pushing the wall into the domain.
        pressure: f64,
        /// Wall mass m_w, kg.
        mass: f64,
        /// Wall damping γ_w, kg/s.
        damping: f64,
        /// Length L of the wall the pressure acts on.
        length: WallLength,
    },
}

/// The length over which a stress-controlled wall carries its pressure.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum WallLength {
    /// A fixed length, m.
    Fixed(f64),
    /// The current distance between two other (parallel) walls, by index: e.g. the right wall of
    /// a biaxial box carries p·z with z the distance between bottom and top.
    Between(usize, usize),
}

/// One wall and its measured state.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    /// Name used in outputs (`wall_<name>_x` …).
    pub name: String,
    /// A point of the initial line, m.
    pub origin: DVec2,
    /// Unit normal pointing into the domain.
    pub normal: DVec2,
    /// Displacement along `normal` from the initial line, m.
    pub offset: f64,
    /// Speed along `normal`, m/s (half-step value inside a step).
    pub velocity: f64,
    /// Acceleration of a stress-controlled wall from the last force evaluation, m/s².
    pub acceleration: f64,
    /// How it moves.
    pub control: WallControl,
    /// Contact law between this wall and particles.
    pub law: ContactLaw,
    /// Force of the particles on the wall in the last step, N.
    pub force: DVec2,
    /// Σ over this wall's contacts of (r_p − c) ⊗ f_p (xx, zz, xz), N m: the wall contacts'
    /// part of the stress virial, c the contact point on the wall, f_p the force on the particle.
    pub virial: [f64; 3],
    /// The deepest contact of the last step: (δ/a, particle); NaN when a state was not finite.
    #[serde(default)]
    pub worst_overlap: (f64, u32),
    /// Candidate particles (sorted) and their contact history with this wall.
    pub candidates: Vec<u32>,
    /// History per candidate.
    pub history: Vec<ContactHistory>,
}

impl Wall {
    /// A fixed wall through `origin` with inward `normal` (normalised here).
    pub fn new(name: &str, origin: DVec2, normal: DVec2, law: ContactLaw) -> Self {
        Self {
            name: name.to_string(),
            origin,
            normal: normal.normalize(),
            offset: 0.0,
            velocity: 0.0,
            acceleration: 0.0,
            control: WallControl::Fixed,
            law,
            force: DVec2::ZERO,
            virial: [0.0; 3],
            worst_overlap: (0.0, 0),
            candidates: Vec::new(),
            history: Vec::new(),
        }
    }

    /// The wall with a given control.
    pub fn with_control(mut self, control: WallControl) -> Self {
        self.control = control;
        self
    }

    /// A point of the current line, m.
    pub fn point(&self) -> DVec2 {
        self.origin + self.offset * self.normal
    }

    /// Signed distance of `p` from the wall, positive on the domain side, m.
    #[inline(always)]
    pub fn distance(&self, p: DVec2) -> f64 {
        (p - self.origin).dot(self.normal) - self.offset
    }

    /// For a prescribed wall: its displacement at time `t` (s), given the displacement
    /// `path_origin` at which its current control took over at time `t0`. `None` for stress
    /// control.
    pub fn prescribed_offset(&self, t: f64, path_origin: f64, t0: f64) -> Option<f64> {
        let initial_offset = path_origin;
        match self.control {
            WallControl::Fixed => Some(initial_offset),
            WallControl::Velocity { velocity } => Some(initial_offset + velocity * (t - t0)),
            WallControl::Cosine {
                travel,
                period,
                start,
            } => {
                let phase = (2.0 * std::f64::consts::PI * (t - start) / period)
                    .clamp(0.0, std::f64::consts::PI);
                Some(initial_offset + travel * 0.5 * (1.0 - phase.cos()))
            }
            WallControl::Stress { .. } => None,
        }
    }

    /// True when the wall moves under force (stress control).
    pub fn is_stress_controlled(&self) -> bool {
        matches!(self.control, WallControl::Stress { .. })
    }

    /// Mass of a stress-controlled wall (kg), 0 otherwise.
    pub fn mass(&self) -> f64 {
        match self.control {
            WallControl::Stress { mass, .. } => mass,
            _ => 0.0,
        }
    }
}

/// Distance between two parallel walls (m), measured along the first one's normal.
pub fn distance_between(a: &Wall, b: &Wall) -> f64 {
    (b.point() - a.point()).dot(a.normal).abs()
}

/// Length a stress-controlled wall carries its pressure on, m.
pub fn wall_length(walls: &[Wall], length: &WallLength) -> f64 {
    match *length {
        WallLength::Fixed(l) => l,
        WallLength::Between(a, b) => distance_between(&walls[a], &walls[b]),
    }
}

/// The four walls of an axis-aligned box by role, as indices into a world's walls. Whoever builds
/// a box says which wall is which ([`box_walls`]); a box found in a world is read off the walls'
/// inward normals ([`BoxWalls::of`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BoxWalls {
    /// Inward normal +x.
    pub left: usize,
    /// Inward normal −x.
    pub right: usize,
    /// Inward normal +y.
    pub bottom: usize,
    /// Inward normal −y.
    pub top: usize,
}

impl Default for BoxWalls {
    /// The order [`box_walls`] builds them in (and restart files written before the roles were
    /// kept hold).
    fn default() -> Self {
        BoxWalls {
            left: 0,
            right: 1,
            bottom: 2,
            top: 3,
        }
    }
}

impl BoxWalls {
    /// The box of `walls` when exactly four axis-aligned walls face inward, one per side.
    pub fn of(walls: &[Wall]) -> Option<BoxWalls> {
        let find = |n: DVec2| {
            let mut found = walls
                .iter()
                .enumerate()
                .filter(|(_, w)| w.normal.abs_diff_eq(n, 1e-9));
            match (found.next(), found.next()) {
                (Some((k, _)), None) => Some(k),
                _ => None,
            }
        };
        let b = BoxWalls {
            left: find(DVec2::X)?,
            right: find(-DVec2::X)?,
            bottom: find(DVec2::Y)?,
            top: find(-DVec2::Y)?,
        };
        (walls.len() == 4).then_some(b)
    }

    /// The corners `(min, max)` of the box, m.
    pub fn corners(&self, walls: &[Wall]) -> (DVec2, DVec2) {
        (
            DVec2::new(walls[self.left].point().x, walls[self.bottom].point().y),
            DVec2::new(walls[self.right].point().x, walls[self.top].point().y),
        )
    }

    /// Width × height of the box, m².
    pub fn area(&self, walls: &[Wall]) -> f64 {
        let (lo, hi) = self.corners(walls);
        (hi - lo).element_product()
    }
}

/// Four walls facing into the box `[lo, hi]` with `law`, named left, right, bottom, top, and
/// their roles.
pub fn box_walls(lo: DVec2, hi: DVec2, law: ContactLaw) -> (Vec<Wall>, BoxWalls) {
    let walls = vec![
        Wall::new("left", lo, DVec2::X, law),
        Wall::new("right", DVec2::new(hi.x, lo.y), -DVec2::X, law),
        Wall::new("bottom", lo, DVec2::Y, law),
        Wall::new("top", DVec2::new(lo.x, hi.y), -DVec2::Y, law),
    ];
    (walls, BoxWalls::default())
}

/// The rectangle enclosed by the walls when they are four axis-aligned walls facing inward
/// (left, right, bottom, top in any order): `(min, max)` corners, m.
pub fn enclosed_box(walls: &[Wall]) -> Option<(DVec2, DVec2)> {
    let (mut x0, mut x1, mut y0, mut y1) = (None, None, None, None);
    for w in walls {
        let p = w.point();
        let n = w.normal;
        if n.abs_diff_eq(DVec2::X, 1e-12) {
            x0 = Some(p.x);
        } else if n.abs_diff_eq(-DVec2::X, 1e-12) {
            x1 = Some(p.x);
        } else if n.abs_diff_eq(DVec2::Y, 1e-12) {
            y0 = Some(p.y);
        } else if n.abs_diff_eq(-DVec2::Y, 1e-12) {
            y1 = Some(p.y);
        }
    }
    match (x0, x1, y0, y1) {
        (Some(x0), Some(x1), Some(y0), Some(y1)) if x1 > x0 && y1 > y0 => {
            Some((DVec2::new(x0, y0), DVec2::new(x1, y1)))
        }
        _ => None,
    }
}
