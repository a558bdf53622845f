//! Figures with real axes in a Rerun 2D view: a frame, ticks, tick labels in the data's units
//! and axis titles, drawn as line strips and labelled points.
//!
//! Rerun's 2D views keep one scale for both directions and point y down, and the pinned version
//! has no plot of y against anything but a timeline. A [`Figure`] therefore maps its data into a
//! frame of fixed size in scene units (wider than high, y up), whatever the data's units: the
//! view's automatic bounds are the frame and its labels, and a curve fills the frame instead of a
//! corner of it. Line widths are in UI points, so they stay thin at any zoom. Nothing is drawn
//! as a point cloud: the view would widen its bounds to the cloud's mean ± 2σ (texts are the
//! labels of boxes of no size, markers are crosses of lines).

use rerun::components::Radius;
use rerun::{Boxes2D, Color, LineStrip2D, LineStrips2D, RecordingStream};

/// Frame width in scene units.
pub(crate) const WIDTH: f64 = 1.6;
/// Frame height in scene units.
pub(crate) const HEIGHT: f64 = 1.0;
const AXIS: [u8; 3] = [150, 150, 150];
const GRID: [u8; 3] = [55, 55, 55];

/// One axis: its range in data units and its title (with the unit).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub title: String,
}

/// A frame of [`WIDTH`] × [`HEIGHT`] scene units showing `x` horizontally and `y` vertically.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Figure {
    pub x: Axis,
    pub y: Axis,
}

/// `rgb` as a Rerun colour.
pub(crate) fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

/// A line width in UI points (constant on screen at any zoom).
pub(crate) fn ui(points: f32) -> Radius {
    Radius::new_ui_points(points)
}

impl Figure {
    /// The scene point of data point (x, y). Rerun's 2D y points down: the frame's is flipped.
    pub fn map(&self, x: f64, y: f64) -> [f32; 2] {
        let u = (x - self.x.lo) / (self.x.hi - self.x.lo) * WIDTH;
        let v = (y - self.y.lo) / (self.y.hi - self.y.lo) * HEIGHT;
        [u as f32, -v as f32]
    }

    /// Whether (x, y) lies in the frame.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.x.lo..=self.x.hi).contains(&x) && (self.y.lo..=self.y.hi).contains(&y)
    }

    /// A polyline of data points, cut where it leaves the frame (so that nothing is drawn
    /// outside the axes).
    pub fn strips(&self, points: impl IntoIterator<Item = (f64, f64)>) -> Vec<LineStrip2D> {
        let mut out = Vec::new();
        let mut current: Vec<[f32; 2]> = Vec::new();
        for (x, y) in points {
            if x.is_finite() && y.is_finite() && self.contains(x, y) {
                current.push(self.map(x, y));
            } else if !current.is_empty() {
                out.push(LineStrip2D::from_iter(std::mem::take(&mut current)));
            }
        }
        if current.len() > 1 {
            out.push(LineStrip2D::from_iter(current));
        }
        out.retain(|s| s.0.len() > 1);
        out
    }

    /// Logs the frame, a faint grid, the ticks and their labels, and the axis titles, under
    /// `path/axes` and `path/ticks`.
    pub fn log_axes(&self, rec: &RecordingStream, path: &str) -> anyhow::Result<()> {
        let xt = ticks(self.x.lo, self.x.hi, 6);
        let yt = ticks(self.y.lo, self.y.hi, 5);
        let (x0, x1, y0, y1) = (self.x.lo, self.x.hi, self.y.lo, self.y.hi);
        let mut grid = Vec::new();
        for &x in &xt {
            grid.push(LineStrip2D::from_iter([self.map(x, y0), self.map(x, y1)]));
        }
        for &y in &yt {
            grid.push(LineStrip2D::from_iter([self.map(x0, y), self.map(x1, y)]));
        }
        let n = grid.len();
        let mut frame = vec![LineStrip2D::from_iter([
            self.map(x0, y0),
            self.map(x1, y0),
            self.map(x1, y1),
            self.map(x0, y1),
            self.map(x0, y0),
        ])];
        // The zero lines, where zero is inside the range.
        if y0 < 0.0 && y1 > 0.0 {
            frame.push(LineStrip2D::from_iter([
                self.map(x0, 0.0),
                self.map(x1, 0.0),
            ]));
        }
        if x0 < 0.0 && x1 > 0.0 {
            frame.push(LineStrip2D::from_iter([
                self.map(0.0, y0),
                self.map(0.0, y1),
            ]));
        }
        let m = frame.len();
        rec.log(
            format!("{path}/axes"),
            &LineStrips2D::new(grid.into_iter().chain(frame))
                .with_radii((0..n).map(|_| ui(0.5)).chain((0..m).map(|_| ui(1.0))))
                .with_colors((0..n).map(|_| rgb(GRID)).chain((0..m).map(|_| rgb(AXIS))))
                .with_draw_order(5.0),
        )?;
        // Tick labels sit outside the frame; the titles below the x axis and above the y axis.
        let (dx, dy) = (0.09 * HEIGHT, 0.06 * HEIGHT);
        let mut at = Vec::new();
        let mut text = Vec::new();
        let sx = step_of(&xt);
        for &x in &xt {
            let [u, v] = self.map(x, y0);
            at.push([u, v + dy as f32]);
            text.push(tick_label(x, sx));
        }
        let sy = step_of(&yt);
        for &y in &yt {
            let [u, v] = self.map(x0, y);
            // A text hangs from its point: half a line up centres it on the tick.
            at.push([u - dx as f32, v - 0.025]);
            text.push(tick_label(y, sy));
        }
        let [u, v] = self.map(0.5 * (x0 + x1), y0);
        at.push([u, v + 2.4 * dy as f32]);
        text.push(self.x.title.clone());
        let [u, v] = self.map(x0, y1);
        at.push([u + 0.12 * WIDTH as f32, v - 2.0 * dy as f32]);
        text.push(self.y.title.clone());
        // Room for the labels: the view's bounds hold these two invisible corners too.
        let [u0, v0] = self.map(x0, y0);
        let [u1, v1] = self.map(x1, y1);
        rec.log(
            format!("{path}/room"),
            &Boxes2D::from_centers_and_half_sizes(
                [
                    [u0 - 0.16 * WIDTH as f32, v1 - 2.2 * dy as f32],
                    [u1 + 0.06 * WIDTH as f32, v0 + 5.6 * dy as f32],
                ],
                [[0.0, 0.0], [0.0, 0.0]],
            )
            .with_radii([ui(0.0), ui(0.0)]),
        )?;
        let items: Vec<([f32; 2], String, [u8; 3])> = at
            .into_iter()
            .zip(text)
            .map(|(a, t)| (a, t, AXIS))
            .collect();
        labels(rec, &format!("{path}/ticks"), &items)?;
        Ok(())
    }
}

/// A row of coloured names above the frame's right half (a legend), logged at `path`.
pub(crate) fn legend_row(
    rec: &RecordingStream,
    fig: &Figure,
    path: &str,
    items: &[(&str, [u8; 3])],
) -> anyhow::Result<()> {
    let n = items.len();
    let [_, top] = fig.map(fig.x.lo, fig.y.hi);
    let placed: Vec<([f32; 2], String, [u8; 3])> = (items.iter().enumerate())
        .map(|(i, (name, colour))| {
            let u = WIDTH * (0.5 + 0.5 * (i as f64 + 0.5) / n as f64);
            (
                [u as f32, top - (0.12 * HEIGHT) as f32],
                (*name).to_owned(),
                *colour,
            )
        })
        .collect();
    labels(rec, path, &placed)
}

/// Texts at scene points, each in its colour, logged at `path`: the top centre of each text is
/// at its point. Drawn as the labels of flat, invisible boxes, because the view's automatic
/// bounds hold a box exactly, where they widen a point cloud to its mean ± 2σ. A box's label
/// wraps at the box's width: each is as wide as its text at the figures' usual zoom, at most
/// the frame's width (a longer text wraps there).
pub(crate) fn labels(
    rec: &RecordingStream,
    path: &str,
    items: &[([f32; 2], String, [u8; 3])],
) -> anyhow::Result<()> {
    let n = items.len();
    let half = |t: &str| (0.02 * t.chars().count() as f64 + 0.04).min(0.5 * WIDTH) as f32;
    rec.log(
        path,
        &Boxes2D::from_centers_and_half_sizes(
            items.iter().map(|i| i.0),
            items.iter().map(|i| [half(&i.1), 0.0]),
        )
        .with_radii((0..n).map(|_| ui(0.0)))
        .with_colors(items.iter().map(|i| rgb(i.2)))
        .with_labels(items.iter().map(|i| i.1.clone()))
        .with_show_labels(true),
    )?;
    Ok(())
}

/// A small cross at each scene point (a marker the view's bounds hold exactly).
pub(crate) fn crosses(points: &[[f32; 2]]) -> Vec<LineStrip2D> {
    let h = 0.018f32;
    points
        .iter()
        .flat_map(|&[u, v]| {
            [
                LineStrip2D::from_iter([[u - h, v], [u + h, v]]),
                LineStrip2D::from_iter([[u, v - h], [u, v + h]]),
            ]
        })
        .collect()
}

/// A round step for about `max` ticks over `span`: 1, 2, 2.5 or 5 × 10ᵏ.
pub fn nice_step(span: f64, max: usize) -> f64 {
    if !(span > 0.0) || !span.is_finite() {
        return 1.0;
    }
    let raw = span / max.max(1) as f64;
    let k = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * k)
        .find(|&s| s >= raw * (1.0 - 1e-12))
        .unwrap_or(10.0 * k)
}

/// The multiples of a round step within [lo, hi] (about `max` of them, the ends included when
/// they are multiples).
pub fn ticks(lo: f64, hi: f64, max: usize) -> Vec<f64> {
    let step = nice_step(hi - lo, max);
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|i| i as f64 * step).collect()
}

/// The step between consecutive ticks (1 when fewer than two).
fn step_of(t: &[f64]) -> f64 {
    if t.len() > 1 {
        t[1] - t[0]
    } else {
        1.0
    }
}

/// A tick's label with the decimals the step needs (2.5 → one, 0.25 → two; −0 shown as 0).
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = (0..=6)
        .find(|&d| {
            let scaled = step.abs() * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0)
        })
        .unwrap_or(6) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        s.replace('-', "−")
    }
}

/// A round upper end for a range that holds `x` > 0: the smallest of 1, 1.5, 2, 2.5, 3, 4, 5,
/// 6, 8, 10 × 10ᵏ that is ≥ x. The ends move in these steps as data comes in, so the axes
/// change seldom.
pub fn round_up(x: f64) -> f64 {
    if !(x > 0.0) || !x.is_finite() {
        return 1.0;
    }
    let k = 10f64.powf(x.log10().floor());
    [1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0]
        .iter()
        .map(|m| m * k)
        .find(|&s| s >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * k)
}

/// A range [lo, hi] with round ends that holds zero and every finite value of `values` and
/// `always`.
pub fn range_of(values: impl IntoIterator<Item = f64>, always: &[f64]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().chain(always.iter().copied()) {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    // Stresses and strains are read from zero: every range holds it.
    let hi_r = if hi > 0.0 { round_up(hi) } else { 0.0 };
    let lo_r = if lo < 0.0 { -round_up(-lo) } else { 0.0 };
    if hi_r > lo_r {
        (lo_r, hi_r)
    } else {
        (lo_r, lo_r + 1.0)
    }
}
