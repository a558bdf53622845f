//! The search for a band's line, width and extent in the coarse-grained shear field (steps 2–4
//! of the module docs).

use glam::DVec2;

use super::{Band, Field};

/// The unit normal of a line at `angle` degrees.
pub(super) fn normal_of(angle: f64) -> DVec2 {
    let t = angle.to_radians();
    DVec2::new(-t.sin(), t.cos())
}

/// The strip `⌊q⌋` of a position `q` in strip widths, if it is one of `bins` (the test on `q`
/// and a truncation: the same strips as `floor`, which is a library call on the baseline
/// x86-64 and had been a tenth of the search's time).
fn strip(q: f64, bins: usize) -> Option<usize> {
    (q >= 0.0 && q < bins as f64).then(|| q as usize)
}

/// Every particle's strip (`None` outside the profile or not in `use_`).
fn strips(
    f: &Field,
    use_: &[bool],
    normal: DVec2,
    s_lo: f64,
    bin: f64,
    bins: usize,
) -> Vec<Option<usize>> {
    (0..f.pos.len())
        .map(|i| {
            use_[i]
                .then(|| strip((f.pos[i].dot(normal) - s_lo) / bin, bins))
                .flatten()
        })
        .collect()
}

/// The area-weighted mean γ in strips of the particles' strips `ks` (from [`strips`]); strips
/// holding less than a quarter of the median strip's area are empty (`None`).
fn profile_of(f: &Field, ks: &[Option<usize>], bins: usize) -> Vec<Option<f64>> {
    let (mut ag, mut a) = (vec![0.0; bins], vec![0.0; bins]);
    for (i, k) in ks.iter().enumerate() {
        if let Some(k) = *k {
            ag[k] += f.area[i] * f.gamma[i];
            a[k] += f.area[i];
        }
    }
    let mut filled: Vec<f64> = a.iter().copied().filter(|&v| v > 0.0).collect();
    let median_area = median(&mut filled).unwrap_or(0.0);
    ag.iter()
        .zip(&a)
        .map(|(&g, &w)| (w > 0.25 * median_area).then(|| g / w))
        .collect()
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    // A selection, not a sort: the same middle values (the search takes hundreds of medians).
    let (m, odd) = (v.len() / 2, v.len() % 2 == 1);
    let (lower, &mut mid, _) = v.select_nth_unstable_by(m, f64::total_cmp);
    Some(if odd {
        mid
    } else {
        let below = lower.iter().copied().max_by(f64::total_cmp).expect("m ≥ 1");
        0.5 * (below + mid)
    })
}

/// The range of s = p·normal over the domain's corners.
fn span(f: &Field, normal: DVec2) -> (f64, f64) {
    let corners = [
        f.lo,
        f.hi,
        DVec2::new(f.lo.x, f.hi.y),
        DVec2::new(f.hi.x, f.lo.y),
    ];
    corners
        .iter()
        .map(|c| c.dot(normal))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), s| {
            (a.min(s), b.max(s))
        })
}

/// A profile's peak: (its strip, its value, the median, the robust spread).
struct Peak {
    k: usize,
    value: f64,
    median: f64,
    spread: f64,
}

fn peak_of(p: &[Option<f64>]) -> Option<Peak> {
    let mut vals: Vec<f64> = p.iter().flatten().copied().collect();
    let med = median(&mut vals)?;
    let mut dev: Vec<f64> = vals.iter().map(|v| (v - med).abs()).collect();
    let spread = 1.4826 * median(&mut dev)?;
    let (k, value) = p
        .iter()
        .enumerate()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
    Some(Peak {
        k,
        value,
        median: med,
        spread,
    })
}

/// The strongest band among the particles in `use_`, or `None` when no line stands out.
pub(super) fn best_band(f: &Field, use_: &[bool], total: f64) -> Option<Band> {
    let d = f.diameter;
    // 1. Coarse: every degree, strips of 0.5 d. The orientation is the one at which γ's
    // excess over the median strip, summed per strip, is most concentrated (the largest
    // Σ_k E_k²: the Radon transform's energy), and the strip is that orientation's highest. (The
    // highest strip alone would not choose: every line within a band's width of its own, over
    // the band's length, stays inside it.)
    let mut best: Option<(f64, f64, f64, f64)> = None; // (energy, standout, angle, s of the strip)
    for deg in 0..180 {
        let angle = deg as f64;
        let normal = normal_of(angle);
        let (s_lo, s_hi) = span(f, normal);
        let bin = 0.5 * d;
        let bins = ((s_hi - s_lo) / bin).ceil() as usize + 1;
        let ks = strips(f, use_, normal, s_lo, bin, bins);
        let p = profile_of(f, &ks, bins);
        let Some(pk) = peak_of(&p) else { continue };
        let mut e = vec![0.0; bins];
        for (i, k) in ks.iter().enumerate() {
            if let Some(k) = *k {
                e[k] += f.area[i] * (f.gamma[i] - pk.median);
            }
        }
        let energy: f64 = e.iter().map(|v| v * v).sum();
        // (A noiseless field has no spread: a hundredth of the peak stands for it.)
        let standout = (pk.value - pk.median) / pk.spread.max(0.01 * pk.value.abs());
        if best.is_none_or(|b| energy > b.0) {
            best = Some((energy, standout, angle, s_lo + (pk.k as f64 + 0.5) * bin));
        }
    }
    let (_, standout, mut angle, s0) = best?;
    // 2. Refine, three times: the centre line fitted (weighted least squares) through the
    // centroids of γ's excess over the median in pieces 3 d long of the band, the pieces whose
    // cross-section lies wholly inside the domain (a wall cutting a piece would pull its
    // centroid inwards).
    let mut centre = f.lo + (s0 - f.lo.dot(normal_of(angle))) * normal_of(angle);
    for _ in 0..3 {
        let normal = normal_of(angle);
        let (w, pk) = cross_profile(f, use_, normal, centre)?;
        centre = w.centre;
        let Some(ends) = chord(f, centre, angle) else {
            break;
        };
        let dir = DVec2::new(normal.y, -normal.x);
        let half = 0.5 * w.width + d;
        let piece = 3.0 * d;
        let pieces = ((ends[1] - ends[0]).length() / piece).ceil() as usize;
        let mut sums = vec![[0.0f64; 3]; pieces];
        for i in (0..f.pos.len()).filter(|&i| use_[i]) {
            let r = f.pos[i] - ends[0];
            let (t, s) = (r.dot(dir), r.dot(normal));
            let weight = f.area[i] * (f.gamma[i] - pk.median).max(0.0);
            let k = strip(t / piece, pieces).filter(|_| s.abs() <= half && weight > 0.0);
            if let Some(k) = k {
                let e = &mut sums[k];
                e[0] += weight;
                e[1] += weight * t;
                e[2] += weight * s;
            }
        }
        let inside = |p: DVec2| p.cmpge(f.lo).all() && p.cmple(f.hi).all();
        let points: Vec<[f64; 3]> = sums
            .iter()
            .enumerate()
            .filter(|(k, e)| {
                let (t0, t1) = (*k as f64 * piece, (*k as f64 + 1.0) * piece);
                e[0] > 0.0
                    && [(t0, -half), (t0, half), (t1, -half), (t1, half)]
                        .iter()
                        .all(|&(t, s)| inside(ends[0] + t * dir + s * normal))
            })
            .map(|(_, e)| [e[0], e[1] / e[0], e[2] / e[0]])
            .collect();
        if points.len() < 3 {
            break;
        }
        // s = a + b t, weighted.
        let sw: f64 = points.iter().map(|p| p[0]).sum();
        let mt = points.iter().map(|p| p[0] * p[1]).sum::<f64>() / sw;
        let ms = points.iter().map(|p| p[0] * p[2]).sum::<f64>() / sw;
        let stt: f64 = points.iter().map(|p| p[0] * (p[1] - mt).powi(2)).sum();
        let sts: f64 = points
            .iter()
            .map(|p| p[0] * (p[1] - mt) * (p[2] - ms))
            .sum();
        if stt <= 0.0 {
            break;
        }
        let slope = sts / stt;
        centre = ends[0] + mt * dir + ms * normal;
        angle = (angle + slope.atan().to_degrees()).rem_euclid(180.0);
    }
    let normal = normal_of(angle);
    let (w, pk) = cross_profile(f, use_, normal, centre)?;
    let (width, centre) = (w.width, w.centre);
    let ends = chord(f, centre, angle)?;
    let mid = 0.5 * (ends[0] + ends[1]);
    let inside = |p: DVec2| ((p - mid).dot(normal)).abs() <= 0.5 * width;
    let carried: f64 = (0..f.pos.len())
        .filter(|&i| inside(f.pos[i]))
        .map(|i| f.area[i] * f.gamma[i])
        .sum();
    let band_area: f64 = (0..f.pos.len())
        .filter(|&i| inside(f.pos[i]))
        .map(|i| f.area[i])
        .sum();
    let all_area: f64 = f.area.iter().sum();
    let coverage = coverage(
        f,
        use_,
        &ends,
        normal,
        width,
        pk.median + 0.5 * (pk.value - pk.median),
    );
    // The material beyond each edge, as a mean depth along the chord: its particles' area over
    // the chord and the domain's area fraction (the particles' area over their centres' box).
    let (mut above, mut below) = (0.0f64, 0.0f64);
    for (p, a) in f.pos.iter().zip(&f.area) {
        let s = (*p - mid).dot(normal);
        if s > 0.5 * width {
            above += a;
        } else if s < -0.5 * width {
            below += a;
        }
    }
    let span = f.hi - f.lo;
    let fill = all_area / (span.x * span.y).max(1e-300);
    let chord = (ends[1] - ends[0]).length().max(1e-300);
    Some(Band {
        angle,
        centre: mid,
        ends,
        width,
        width_diameters: width / d,
        share: carried / total,
        coverage,
        standout,
        concentration: (carried / total) / (band_area / all_area).max(1e-300),
        side_depth: above.min(below) / (chord * fill),
    })
}

/// The band's width and centre from the profile across a line.
struct Cross {
    width: f64,
    centre: DVec2,
}

/// The FWHM of the mean-γ profile across the line through `centre` with normal `normal`, and
/// the centre moved to the middle of the half-maximum crossings.
fn cross_profile(f: &Field, use_: &[bool], normal: DVec2, centre: DVec2) -> Option<(Cross, Peak)> {
    let d = f.diameter;
    let bin = 0.25 * d;
    let (s_lo, s_hi) = span(f, normal);
    let bins = ((s_hi - s_lo) / bin).ceil() as usize + 1;
    let raw = profile_of(f, &strips(f, use_, normal, s_lo, bin, bins), bins);
    // Smoothed over three strips (0.75 d).
    let p: Vec<Option<f64>> = (0..bins)
        .map(|k| {
            let near: Vec<f64> = (k.saturating_sub(1)..(k + 2).min(bins))
                .filter_map(|j| raw[j])
                .collect();
            raw[k].map(|_| near.iter().sum::<f64>() / near.len() as f64)
        })
        .collect();
    let mut all = peak_of(&p)?;
    // The peak nearest the line: within 3 d of it.
    let s_c = centre.dot(normal);
    let k_c = ((s_c - s_lo) / bin).floor().max(0.0) as usize;
    let reach = (3.0 * d / bin).ceil() as usize;
    let (k, value) = (k_c.saturating_sub(reach)..(k_c + reach + 1).min(bins))
        .filter_map(|k| p[k].map(|v| (k, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
    all.k = k;
    all.value = value;
    let half = all.median + 0.5 * (value - all.median);
    // Walk out from the peak to the first strip below half (empty strips are skipped).
    let crossing = |step: isize| -> f64 {
        let (mut j, mut last) = (k as isize, (k, value));
        loop {
            j += step;
            if j < 0 || j as usize >= bins {
                return s_lo + (last.0 as f64 + 0.5) * bin;
            }
            if let Some(v) = p[j as usize] {
                if v < half {
                    let t = (last.1 - half) / (last.1 - v);
                    let s_last = last.0 as f64 + 0.5;
                    return s_lo + (s_last + t * (j as f64 + 0.5 - s_last)) * bin;
                }
                last = (j as usize, v);
            }
        }
    };
    let (a, b) = (crossing(-1), crossing(1));
    let mid = 0.5 * (a + b);
    Some((
        Cross {
            width: b - a,
            centre: centre + (mid - s_c) * normal,
        },
        all,
    ))
}

/// The chord of the line through `centre` at `angle` across the domain's bounding box.
fn chord(f: &Field, centre: DVec2, angle: f64) -> Option<[DVec2; 2]> {
    let t = angle.to_radians();
    let dir = DVec2::new(t.cos(), t.sin());
    let (mut a, mut b) = (f64::NEG_INFINITY, f64::INFINITY);
    for (c, d, lo, hi) in [
        (centre.x, dir.x, f.lo.x, f.hi.x),
        (centre.y, dir.y, f.lo.y, f.hi.y),
    ] {
        if d.abs() < 1e-12 {
            if c < lo || c > hi {
                return None;
            }
            continue;
        }
        let (t1, t2) = ((lo - c) / d, (hi - c) / d);
        a = a.max(t1.min(t2));
        b = b.min(t1.max(t2));
    }
    (b > a).then(|| [centre + a * dir, centre + b * dir])
}

/// The share of the chord, in pieces of 2 d, along which the mean γ within half a width of the
/// centre line reaches `half`.
fn coverage(
    f: &Field,
    use_: &[bool],
    ends: &[DVec2; 2],
    normal: DVec2,
    width: f64,
    half: f64,
) -> f64 {
    let d = f.diameter;
    let dir = (ends[1] - ends[0]).normalize_or_zero();
    let length = (ends[1] - ends[0]).length();
    let pieces = ((length / (2.0 * d)).floor() as usize).max(1);
    let (mut ag, mut a) = (vec![0.0; pieces], vec![0.0; pieces]);
    for i in 0..f.pos.len() {
        let r = f.pos[i] - ends[0];
        if !use_[i] || r.dot(normal).abs() > 0.5 * width.max(d) {
            continue;
        }
        if let Some(k) = strip(r.dot(dir) / length * pieces as f64, pieces) {
            ag[k] += f.area[i] * f.gamma[i];
            a[k] += f.area[i];
        }
    }
    let filled = a.iter().filter(|&&v| v > 0.0).count();
    let strong = ag
        .iter()
        .zip(&a)
        .filter(|(&g, &w)| w > 0.0 && g / w >= half)
        .count();
    if filled == 0 {
        0.0
    } else {
        strong as f64 / filled as f64
    }
}
