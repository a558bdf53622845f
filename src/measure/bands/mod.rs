//! Shear bands in a deformation increment: where, at what angle, how wide, and how much of the
//! deformation they carry (docs/shear-bands.md).
//!
//! The field is the local shear strain γ of the increment between two configurations (the
//! Falk–Langer displacement gradient of [`super::fields::local_strain`], over neighbourhoods of
//! 2.5 mean diameters). Of the two fields the debugger shows, it is the one a band *is*: γ is
//! large on the band and small beside it, so a band is a ridge of γ along a line. The non-affine
//! displacement of a band is a step across it (one side slides past the other): its magnitude
//! is large over a whole side and peaks at vortices, not on the band.
//!
//! The detector works on positions alone (any scene, any walls) and does not depend on the
//! particles' ids or order: it sorts them by their reference position first.
//!
//! 1. **Localisation index**: the share of Σ A_i γ_i (A_i the disk's area) carried by the most
//!    strained particles that make up [`TOP_AREA`] of the area. A homogeneous increment gives
//!    0.1, one whose tenth carries everything 1. [`LOCALISED`] is the index of independent,
//!    exponentially distributed γ, 0.1 (1 + ln 10) = 0.33: the most disordered positive field of
//!    a given mean (maximum entropy), with no spatial structure. An increment above it carries
//!    more in its top tenth than disorder can: that is localisation, and the onset is where
//!    the index crosses it for good (over a window). A band is not needed for it, nor enough:
//!    the index of a band of 7 d in the paper's box of about 40 × 55 d carrying half the shear
//!    is only 0.33–0.38 (the rest of the box deforms too).
//! 2. **The line**: for every orientation (1° steps), γ's excess over the median strip summed
//!    in strips 0.5 d wide across the domain; the orientation at which it is most concentrated
//!    (the largest Σ E², the Radon transform's energy) and its highest strip are the first
//!    estimate. It is refined three times by a weighted least-squares line through the
//!    centroids of γ's excess in pieces 3 d long of the band (the pieces a wall cuts are left
//!    out: they would pull the line inwards).
//! 3. **Width**: the full width at half maximum of the mean-γ profile across the refined line
//!    (strips 0.25 d wide, smoothed over 0.75 d), over the profile's median. For a band of
//!    uniform shear between rigid sides the half maximum lies on the band's edges whatever the
//!    coarse-graining, so the FWHM is the band's width.
//! 4. **Is it a band?** ([`Band::significant`]) It carries at least [`MIN_SHARE`] of the shear
//!    and [`CONCENTRATED`] times its share of the area, runs three widths long or more,
//!    reaches half its maximum along at least half its chord, and has material beyond both
//!    its edges (a mean depth of [`MIN_SIDE_DEPTH`] of its width; a free surface's moving layer
//!    has none above it). Otherwise the increment is
//!    [`Detection::Diffuse`] (localised, no line) or [`Detection::Homogeneous`].
//! 5. **A second band**: the search again without the particles within one width of the
//!    first; kept when it is a band too and crosses the first at 20° or more.

use glam::DVec2;

use super::fields::{local_strain, Neighbourhoods};
use search::{best_band, normal_of};

mod search;
mod series;

pub use series::{sigma1_direction, summarize, BandRow, BandSummary, Increments, WINDOW};

/// Share of the area whose most strained particles the localisation index sums.
pub const TOP_AREA: f64 = 0.1;
/// The localisation index above which the increment counts as localised: 0.1 (1 + ln 10), the
/// index of independent exponentially distributed γ (module docs, 1.).
pub const LOCALISED: f64 = 0.1 * (1.0 + std::f64::consts::LN_10);
/// Radius of the coarse-graining neighbourhoods, mean diameters.
pub const STRAIN_RADIUS: f64 = 2.5;
/// Fewest particles a band is looked for in.
pub const MIN_PARTICLES: usize = 200;
/// Narrowest domain (shorter side of the particles' bounding box), mean diameters: below it a
/// band cannot be told from the coarse-graining's own width.
pub const MIN_DOMAIN: f64 = 12.0;
/// How many times its share of the area a band's share of the shear must be.
pub const CONCENTRATED: f64 = 1.5;
/// Least share of the increment's shear a band carries.
pub const MIN_SHARE: f64 = 0.2;
/// Least mean depth of material beyond each edge of a band, in band widths: a band is shear
/// between two blocks of material, so each side must hold some. A ridge of γ with (almost)
/// nothing beyond it is the edge of the material moving: the last disks settling on a free
/// surface (a tenth of a width above it in the test's layer), a layer running down a heap's
/// face. A quarter of a width keeps every band of the paper sweeps' runs: the 10 483 bands of
/// their series.csv (2026-12-23) keep at least 0.52 widths on their thinner side, counted over
/// the box; a band from corner to corner a third of the box wide keeps 0.46.
pub const MIN_SIDE_DEPTH: f64 = 0.25;

/// One band: a line through the domain with a width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// Orientation of the centre line against the horizontal (+x), degrees in [0, 180),
    /// counter-clockwise.
    pub angle: f64,
    /// A point of the centre line: the middle of its chord through the domain, m.
    pub centre: DVec2,
    /// Where the centre line leaves the domain (the particles' bounding box), m.
    pub ends: [DVec2; 2],
    /// Full width at half maximum of γ across the band, m.
    pub width: f64,
    /// The width in mean diameters.
    pub width_diameters: f64,
    /// Share of Σ A γ carried by the particles within half a width of the centre line.
    pub share: f64,
    /// Share of the chord along which the band's γ exceeds its half maximum (1: wall to wall).
    pub coverage: f64,
    /// Peak of the mean-γ profile over its median, in robust standard deviations.
    pub standout: f64,
    /// The band's share of the shear over its share of the area.
    pub concentration: f64,
    /// Mean depth of the material beyond the band's edges on its thinner side, m: the area of
    /// the particles there over the chord's length and the domain's area fraction.
    pub side_depth: f64,
}

impl Band {
    /// A band, not a streak: it carries at least [`MIN_SHARE`] of the shear and
    /// [`CONCENTRATED`] times its share of the area, runs at least three widths long, and
    /// along half its chord or more, with material beyond both edges ([`MIN_SIDE_DEPTH`]).
    pub fn significant(&self) -> bool {
        self.share >= MIN_SHARE
            && self.concentration >= CONCENTRATED
            && (self.ends[1] - self.ends[0]).length() >= 3.0 * self.width
            && self.coverage >= 0.5
            && self.side_depth >= MIN_SIDE_DEPTH * self.width
    }

    /// The acute angle between the band and a direction at `angle` degrees, in [0, 90].
    pub fn angle_to(&self, angle: f64) -> f64 {
        let d = (self.angle - angle).rem_euclid(180.0);
        d.min(180.0 - d)
    }
}

/// What the detector finds in one increment.
#[derive(Clone, Debug, PartialEq)]
pub enum Detection {
    /// A band would mean nothing here (too few particles, a domain too narrow, no deformation):
    /// the reason.
    Undetermined(&'static str),
    /// The deformation is not localised: its localisation index is below [`LOCALISED`].
    Homogeneous {
        /// The localisation index.
        index: f64,
    },
    /// Localised, but not along a line through the domain (a patch, a vortex).
    Diffuse {
        /// The localisation index.
        index: f64,
    },
    /// One band or two, the strongest first.
    Bands {
        /// The localisation index.
        index: f64,
        /// The bands.
        bands: Vec<Band>,
    },
}

impl Detection {
    /// The localisation index, when there is one.
    pub fn index(&self) -> Option<f64> {
        match self {
            Detection::Undetermined(_) => None,
            Detection::Homogeneous { index }
            | Detection::Diffuse { index }
            | Detection::Bands { index, .. } => Some(*index),
        }
    }

    /// The bands found (none unless [`Detection::Bands`]).
    pub fn bands(&self) -> &[Band] {
        match self {
            Detection::Bands { bands, .. } => bands,
            _ => &[],
        }
    }
}

/// The particles in canonical order (by reference position), with what the search needs.
struct Field {
    pos: Vec<DVec2>,
    area: Vec<f64>,
    gamma: Vec<f64>,
    lo: DVec2,
    hi: DVec2,
    diameter: f64,
}

/// The bands of the increment from `reference` to `now` (positions of the same particles in
/// the same order), disks of radii `radius`.
pub fn detect(reference: &[DVec2], now: &[DVec2], radius: &[f64]) -> Detection {
    let n = reference.len();
    if n < MIN_PARTICLES || now.len() != n || radius.len() != n {
        return Detection::Undetermined("fewer than 200 particles");
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let (p, q) = (reference[a], reference[b]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
    });
    let pos: Vec<DVec2> = order.iter().map(|&k| reference[k]).collect();
    let moved: Vec<DVec2> = order.iter().map(|&k| now[k]).collect();
    let area: Vec<f64> = order
        .iter()
        .map(|&k| std::f64::consts::PI * radius[k] * radius[k])
        .collect();
    let diameter = 2.0 * order.iter().map(|&k| radius[k]).sum::<f64>() / n as f64;
    let (lo, hi) = pos.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let size = hi - lo;
    if !(diameter > 0.0 && size.min_element() >= MIN_DOMAIN * diameter) {
        return Detection::Undetermined("a domain narrower than 12 mean diameters");
    }
    let hoods = Neighbourhoods::new(&pos, STRAIN_RADIUS * diameter);
    let gamma: Vec<f64> = local_strain(&pos, &moved, &hoods)
        .iter()
        .map(|e| e.shear())
        .collect();
    let total: f64 = gamma.iter().zip(&area).map(|(g, a)| g * a).sum();
    if !(total > 0.0 && total.is_finite()) {
        return Detection::Undetermined("no deformation in the increment");
    }
    let field = Field {
        pos,
        area,
        gamma,
        lo,
        hi,
        diameter,
    };
    let index = localisation_index(&field.gamma, &field.area);
    let all = vec![true; n];
    let first = best_band(&field, &all, total).filter(Band::significant);
    let Some(first) = first else {
        return if index >= LOCALISED {
            Detection::Diffuse { index }
        } else {
            Detection::Homogeneous { index }
        };
    };
    let mut bands = vec![first];
    let (normal, c) = (normal_of(first.angle), first.centre);
    let rest: Vec<bool> = field
        .pos
        .iter()
        .map(|&p| ((p - c).dot(normal)).abs() > first.width)
        .collect();
    if let Some(second) = best_band(&field, &rest, total) {
        if second.significant() && first.angle_to(second.angle) >= 20.0 {
            bands.push(second);
        }
    }
    Detection::Bands { index, bands }
}

/// The share of Σ A γ carried by the most strained particles making up [`TOP_AREA`] of the
/// area (the last one counted by the part of its area that fits).
pub fn localisation_index(gamma: &[f64], area: &[f64]) -> f64 {
    let mut k: Vec<usize> = (0..gamma.len()).collect();
    k.sort_by(|&a, &b| gamma[b].total_cmp(&gamma[a]).then(a.cmp(&b)));
    let total: f64 = gamma.iter().zip(area).map(|(g, a)| g * a).sum();
    let mut room = TOP_AREA * area.iter().sum::<f64>();
    let mut carried = 0.0;
    for i in k {
        let take = area[i].min(room);
        carried += take * gamma[i];
        room -= take;
        if room <= 0.0 {
            break;
        }
    }
    carried / total
}
