//! The paper's figures, live: the stresses and the volumetric strain against the compression
//! −ε_zz (Figs. 3, 4, 6, 8), with the peak marked once it is found, and the Mohr plane with the
//! current stress state's circles against the paper's and a sweep's yield lines (Figs. 5, 7).
//!
//! Entities (N/m and percent, compression positive):
//! * `figures/stress/…` — σzz, σxx (the walls) and the deviator q = σzz − σxx against −ε_zz.
//! * `figures/volume/…` — ε_v against −ε_zz.
//! * `figures/mohr/…` — the circles of now (walls, and the contacts' box-averaged tensor) and of
//!   the peak, the mobilised friction line, the paper's line for the current μ, a sweep's fit.
//!
//! The peak is the one [`crate::measure::analysis::summarize`] reports, on the recorded frames:
//! the maximum of q averaged over a strain window of [`PEAK_WINDOW`]. It counts as found once
//! the compression has gone a whole window past it (a later, higher maximum moves it).

use rerun::{Boxes2D, LineStrip2D, LineStrips2D, RecordingStream};

use super::figure::{crosses, labels, legend_row, range_of, rgb, ui, Axis, Figure, HEIGHT, WIDTH};
use crate::measure::analysis::{window_average, window_mean, PEAK_WINDOW};
use crate::measure::box_state::Tensor2;
use crate::measure::mohr::{paper_line, MohrCircle, YieldLine};

const SZZ: [u8; 3] = [214, 39, 40];
const SXX: [u8; 3] = [31, 119, 180];
const DEVIATOR: [u8; 3] = [255, 160, 40];
const VOLUME: [u8; 3] = [44, 160, 44];
const PEAK: [u8; 3] = [230, 230, 230];
const CONTACTS: [u8; 3] = [240, 140, 140];
const MOBILISED: [u8; 3] = [170, 170, 170];
const PAPER: [u8; 3] = [255, 215, 0];
const FIT: [u8; 3] = [80, 220, 120];
/// Samples kept per loading (every other one is dropped beyond).
const MAX_SAMPLES: usize = 4000;

/// One frame of a loading.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sample {
    /// Compression −ε_zz.
    pub e: f64,
    /// ε_v.
    pub ev: f64,
    /// σzz and σxx of the walls, N/m.
    pub szz: f64,
    pub sxx: f64,
    /// The box-averaged stress of the contacts and velocities, N/m.
    pub tensor: Tensor2,
}

/// The contact law of the frame, as the Mohr plane names it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LawNow {
    pub mu: f64,
    pub kc_over_k2: f64,
}

/// The peak of a loading: its compression and the window averages of the walls' stresses there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Peak {
    pub e: f64,
    pub szz: f64,
    pub sxx: f64,
    pub ev: f64,
}

/// A loading's figures.
#[derive(Default)]
pub(crate) struct Curves {
    samples: Vec<Sample>,
    /// The largest σ1 so far: the Mohr plane's σ axis only grows.
    sigma_max: f64,
    /// The axes last logged, per figure (stress, volume, Mohr): axes are logged again only when
    /// their ranges change (in round steps, seldom), and a frame shows the latest ones logged.
    axes: [Option<Figure>; 3],
}

impl Curves {
    /// Starts a new loading.
    pub fn clear(&mut self) {
        self.samples.clear();
        self.sigma_max = 0.0;
        self.axes = Default::default();
    }

    /// Adds a frame.
    pub fn push(&mut self, s: Sample) {
        self.sigma_max = (self.sigma_max)
            .max(s.szz)
            .max(s.sxx)
            .max(s.tensor.principal().0);
        self.samples.push(s);
        if self.samples.len() > MAX_SAMPLES {
            self.samples = self.samples.iter().copied().step_by(2).collect();
        }
    }

    /// The peak, once the compression has passed it by a whole window.
    pub fn peak(&self) -> Option<Peak> {
        let s = &self.samples;
        let last = s.last()?.e;
        let e: Vec<f64> = s.iter().map(|s| s.e).collect();
        let q: Vec<f64> = s.iter().map(|s| s.szz - s.sxx).collect();
        let smooth = window_average(&e, &q, PEAK_WINDOW);
        // Only rows whose window the frames already cover.
        let (i, _) = (0..s.len())
            .filter(|&i| e[i] + 0.5 * PEAK_WINDOW <= last)
            .map(|i| (i, smooth[i]))
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        if last - e[i] < PEAK_WINDOW {
            return None;
        }
        let at = |y: Vec<f64>| window_mean(&e, &y, i, PEAK_WINDOW);
        Some(Peak {
            e: e[i],
            szz: at(s.iter().map(|s| s.szz).collect()),
            sxx: at(s.iter().map(|s| s.sxx).collect()),
            ev: at(s.iter().map(|s| s.ev).collect()),
        })
    }

    /// Logs the three figures.
    pub fn log(
        &mut self,
        rec: &RecordingStream,
        law: LawNow,
        fit: Option<&YieldLine>,
    ) -> anyhow::Result<()> {
        let Some(&now) = self.samples.last() else {
            return Ok(());
        };
        if self.samples.len() == 1 {
            for f in FIGURES {
                rec.log(format!("{f}/note"), &Boxes2D::clear_fields())?;
                rec.log(format!("{f}/note/room"), &Boxes2D::clear_fields())?;
            }
        }
        let peak = self.peak();
        self.log_stress(rec, peak)?;
        self.log_volume(rec, peak)?;
        self.log_mohr(rec, &now, peak, law, fit)
    }

    fn strain_axis(&self) -> Axis {
        let (_, hi) = range_of(self.samples.iter().map(|s| 100.0 * s.e), &[1.0]);
        Axis {
            lo: 0.0,
            hi,
            title: "compression −ε_zz (%)".into(),
        }
    }

    fn log_stress(&mut self, rec: &RecordingStream, peak: Option<Peak>) -> anyhow::Result<()> {
        let s = &self.samples;
        let values = s.iter().flat_map(|s| [s.szz, s.sxx, s.szz - s.sxx]);
        let (lo, hi) = range_of(values, &[]);
        let fig = Figure {
            x: self.strain_axis(),
            y: Axis {
                lo,
                hi,
                title: "σ (N/m), walls".into(),
            },
        };
        let new_axes = axes_if_new(&mut self.axes[0], &fig, rec, "figures/stress")?;
        let series: [(&str, &str, [u8; 3], fn(&Sample) -> f64); 3] = [
            ("sigma_zz", "σzz", SZZ, |s| s.szz),
            ("sigma_xx", "σxx", SXX, |s| s.sxx),
            ("deviator", "q = σzz − σxx", DEVIATOR, |s| s.szz - s.sxx),
        ];
        for (name, _, colour, f) in series {
            curve(
                rec,
                &fig,
                &format!("figures/stress/{name}"),
                s.iter().map(|s| (100.0 * s.e, f(s))),
                colour,
            )?;
        }
        if new_axes {
            let names: Vec<(&str, [u8; 3])> = series.iter().map(|s| (s.1, s.2)).collect();
            legend_row(rec, &fig, "figures/stress/legend", &names)?;
        }
        let marks = peak.map(|p| {
            let q = p.szz - p.sxx;
            (
                100.0 * p.e,
                vec![q, p.szz],
                format!("peak: q = {q:.1} N/m at {:.2} %", 100.0 * p.e),
            )
        });
        mark_peak(rec, &fig, "figures/stress/peak", marks)
    }

    fn log_volume(&mut self, rec: &RecordingStream, peak: Option<Peak>) -> anyhow::Result<()> {
        let s = &self.samples;
        let (lo, hi) = range_of(s.iter().map(|s| 100.0 * s.ev), &[0.5, -0.5]);
        let fig = Figure {
            x: self.strain_axis(),
            y: Axis {
                lo,
                hi,
                title: "volumetric strain ε_v (%)".into(),
            },
        };
        axes_if_new(&mut self.axes[1], &fig, rec, "figures/volume")?;
        curve(
            rec,
            &fig,
            "figures/volume/volumetric",
            s.iter().map(|s| (100.0 * s.e, 100.0 * s.ev)),
            VOLUME,
        )?;
        let marks = peak.map(|p| {
            (
                100.0 * p.e,
                vec![100.0 * p.ev],
                format!("peak: ε_v = {:.2} %", 100.0 * p.ev),
            )
        });
        mark_peak(rec, &fig, "figures/volume/peak", marks)
    }

    fn log_mohr(
        &mut self,
        rec: &RecordingStream,
        now: &Sample,
        peak: Option<Peak>,
        law: LawNow,
        fit: Option<&YieldLine>,
    ) -> anyhow::Result<()> {
        let walls = MohrCircle::of_principal(now.szz, now.sxx);
        let contacts = MohrCircle::of_tensor(&now.tensor);
        let paper = paper_line(law.mu);
        // σ from 0 (or from where a cohesive line meets τ = 0) to past the largest σ1 so far;
        // τ at the same scale, so that circles are round.
        let intercepts = [paper.as_ref(), fit]
            .into_iter()
            .flatten()
            .map(|l| -l.cohesion / l.friction_angle_deg.to_radians().tan().max(1e-6))
            .filter(|&s| s > -0.5 * self.sigma_max);
        let (lo, hi) = range_of(intercepts, &[self.sigma_max]);
        let tau_hi = (hi - lo) * HEIGHT / WIDTH;
        let fig = Figure {
            x: Axis {
                lo,
                hi,
                title: "normal stress σ (N/m)".into(),
            },
            y: Axis {
                lo: 0.0,
                hi: tau_hi,
                title: "shear stress τ (N/m)".into(),
            },
        };
        axes_if_new(&mut self.axes[2], &fig, rec, "figures/mohr")?;
        // The circles, each named at a point of its own on its arc (the walls' and the
        // contacts' nearly coincide: their names sit at different angles).
        // Circles whose names would overlap share one name (the names hang at 0.62π on the
        // walls' arc and 0.38π on the contacts').
        let anchor = |c: &MohrCircle, t: f64| {
            let t = std::f64::consts::PI * t;
            fig.map(c.centre + c.radius * t.cos(), c.radius * t.sin())
        };
        let (a, b) = (anchor(&walls, 0.62), anchor(&contacts, 0.38));
        let close = (a[0] - b[0]).hypot(a[1] - b[1]) < 0.6;
        let (walls_name, contacts_name) = if close {
            ("now: walls (red), contacts (pink)", "")
        } else {
            ("now (walls)", "now (contacts)")
        };
        let mut circles = vec![
            (walls, SZZ, 1.5, walls_name, 0.62),
            (contacts, CONTACTS, 1.0, contacts_name, 0.38),
        ];
        if let Some(p) = peak {
            circles.push((
                MohrCircle::of_principal(p.szz, p.sxx),
                PEAK,
                1.0,
                "peak",
                0.5,
            ));
        }
        // A circle that leaves the frame (a tensile σ2) is cut into pieces, each styled alike.
        let mut pieces = Vec::new();
        let mut names = Vec::new();
        for &(c, colour, width, name, at) in &circles {
            let arc = |t: f64| {
                let t = std::f64::consts::PI * t;
                (c.centre + c.radius * t.cos(), c.radius * t.sin())
            };
            for strip in fig.strips((0..=96).map(|k| arc(k as f64 / 96.0))) {
                pieces.push((strip, colour, width));
            }
            let (x, y) = arc(at);
            if fig.contains(x, y) && !name.is_empty() {
                let [u, v] = fig.map(x, y);
                names.push(([u, v - 0.05], name.to_owned(), colour));
            }
        }
        rec.log(
            "figures/mohr/circles",
            &LineStrips2D::new(pieces.iter().map(|p| p.0.clone()))
                .with_radii(pieces.iter().map(|p| ui(p.2)))
                .with_colors(pieces.iter().map(|p| rgb(p.1)))
                .with_draw_order(20.0),
        )?;
        // The lines through the frame, each named near its far end (at staggered places, so
        // that lines of nearly one slope keep their names apart).
        let mut lines: Vec<(YieldLine, [u8; 3], String)> = Vec::new();
        if let Some(phi) = walls.mobilised_angle_deg() {
            let line = YieldLine {
                friction_angle_deg: phi,
                cohesion: 0.0,
                label: String::new(),
            };
            lines.push((line, MOBILISED, format!("mobilised φ = {phi:.1}°")));
        }
        if let Some(p) = &paper {
            let name = format!("paper: φ = {:.1}°", p.friction_angle_deg);
            lines.push((p.clone(), PAPER, name));
        }
        if let Some(f) = fit {
            let name = format!(
                "fit: φ = {:.1}°, c = {:.1} N/m",
                f.friction_angle_deg, f.cohesion
            );
            lines.push((f.clone(), FIT, name));
        }
        let mut strips = Vec::new();
        for (i, (l, colour, name)) in lines.iter().enumerate() {
            let inside: Vec<(f64, f64)> = (0..=400)
                .map(|k| lo + (hi - lo) * k as f64 / 400.0)
                .map(|s| (s, l.tau(s)))
                .filter(|&(s, t)| fig.contains(s, t))
                .collect();
            // A straight line: its first and last points in the frame.
            strips.push(LineStrip2D::from_iter(
                inside
                    .first()
                    .into_iter()
                    .chain(inside.last())
                    .map(|&(s, t)| fig.map(s, t)),
            ));
            if let (Some(first), Some(last)) = (inside.first(), inside.last()) {
                let f = [0.82, 0.64, 0.46][i % 3];
                let (s, t) = (
                    first.0 + f * (last.0 - first.0),
                    first.1 + f * (last.1 - first.1),
                );
                let [u, v] = fig.map(s, t);
                names.push(([u - 0.1, v - 0.04], name.clone(), *colour));
            }
        }
        rec.log(
            "figures/mohr/lines",
            &LineStrips2D::new(strips)
                .with_radii(lines.iter().map(|_| ui(1.0)))
                .with_colors(lines.iter().map(|l| rgb(l.1)))
                .with_draw_order(15.0),
        )?;
        // Below the axis title: the law now, and how far the circle is from the paper's line.
        let [u, v] = fig.map(0.5 * (lo + hi), 0.0);
        let note = match &paper {
            Some(p) => {
                let m = walls.margin_to(p);
                let side = if m >= 0.0 { "below" } else { "above" };
                format!(
                    "μ = {}, kc/k2 = {:.3}: {:.1} N/m of shear {side} the paper's line",
                    law.mu,
                    law.kc_over_k2,
                    m.abs()
                )
            }
            None => format!(
                "μ = {}, kc/k2 = {:.3} (the paper: μ = 0 and 0.5 only)",
                law.mu, law.kc_over_k2
            ),
        };
        names.push(([u, v + 0.23], note, MOBILISED));
        labels(rec, "figures/mohr/names", &names)
    }
}

/// Logs `fig`'s axes at `path` unless they are those of `last`; true when logged.
fn axes_if_new(
    last: &mut Option<Figure>,
    fig: &Figure,
    rec: &RecordingStream,
    path: &str,
) -> anyhow::Result<bool> {
    if last.as_ref() == Some(fig) {
        return Ok(false);
    }
    fig.log_axes(rec, path)?;
    *last = Some(fig.clone());
    Ok(true)
}

/// The three figures' entity roots.
const FIGURES: [&str; 3] = ["figures/stress", "figures/volume", "figures/mohr"];

/// Says in each figure that it fills during a biaxial loading (logged at the start of any other
/// phase, cleared by the loading's first frame).
pub(crate) fn log_waiting(rec: &RecordingStream) -> anyhow::Result<()> {
    for f in FIGURES {
        let text = "drawn during a biaxial loading (against its compression)";
        let at = [0.5 * WIDTH as f32, -0.5 * HEIGHT as f32];
        labels(
            rec,
            &format!("{f}/note"),
            &[(at, text.to_owned(), MOBILISED)],
        )?;
        // The frame's room, invisible: a text alone has no extent for the view to fit.
        rec.log(
            format!("{f}/note/room"),
            &Boxes2D::from_centers_and_half_sizes(
                [at],
                [[0.5 * WIDTH as f32, 0.5 * HEIGHT as f32]],
            )
            .with_radii([ui(0.0)])
            .with_colors([rerun::Color::from_unmultiplied_rgba(0, 0, 0, 0)]),
        )?;
    }
    Ok(())
}

/// Logs a series as a polyline.
fn curve(
    rec: &RecordingStream,
    fig: &Figure,
    path: &str,
    points: impl Iterator<Item = (f64, f64)>,
    colour: [u8; 3],
) -> anyhow::Result<()> {
    let strips = fig.strips(points);
    let n = strips.len();
    rec.log(
        path,
        &LineStrips2D::new(strips)
            .with_radii((0..n).map(|_| ui(1.5)))
            .with_colors((0..n).map(|_| rgb(colour)))
            .with_draw_order(20.0),
    )?;
    Ok(())
}

/// The peak: a vertical line at its compression `x`, a dot on each curve at (x, y) for the `y`
/// given, and the text. Cleared while no peak is found.
fn mark_peak(
    rec: &RecordingStream,
    fig: &Figure,
    path: &str,
    marks: Option<(f64, Vec<f64>, String)>,
) -> anyhow::Result<()> {
    let Some((x, dots, text)) = marks else {
        rec.log(path, &Boxes2D::clear_fields())?;
        rec.log(format!("{path}/dots"), &LineStrips2D::clear_fields())?;
        rec.log(format!("{path}/line"), &LineStrips2D::clear_fields())?;
        return Ok(());
    };
    rec.log(
        format!("{path}/line"),
        &LineStrips2D::new(fig.strips([(x, fig.y.lo), (x, fig.y.hi)]))
            .with_radii([ui(0.75)])
            .with_colors([rgb(PEAK)])
            .with_draw_order(10.0),
    )?;
    let at: Vec<[f32; 2]> = dots.iter().map(|&y| fig.map(x, y)).collect();
    let marks = crosses(&at);
    let n = marks.len();
    rec.log(
        format!("{path}/dots"),
        &LineStrips2D::new(marks)
            .with_radii((0..n).map(|_| ui(2.0)))
            .with_colors((0..n).map(|_| rgb(PEAK)))
            .with_draw_order(30.0),
    )?;
    // The text inside the frame, under its top, beside the line where there is room.
    let [u, v] = fig.map(x, fig.y.hi);
    let u = (u + 0.25 * WIDTH as f32).clamp(0.3 * WIDTH as f32, 0.7 * WIDTH as f32);
    labels(rec, path, &[([u, v + 0.03], text, PEAK)])?;
    Ok(())
}
