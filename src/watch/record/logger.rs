//! The logger thread: snapshots in, Rerun data out.
//!
//! Entities (SI units, stresses N/m compression positive):
//! * `world` — a static flip of z: Rerun's 2D views point y down, the box's z points up.
//! * `world/particles` — one Points2D batch: radii logged once (static), positions and
//!   colours every frame.
//! * `world/contacts/compressive`, `world/contacts/tensile` — line strips between touching
//!   centres, width ∝ |f^n|; `world/contacts/sliding` — a marker on each sliding contact.
//! * `world/walls` — the walls; `world/walls/forces` — the force of the disks on each wall.
//! * `plots/…` — scalar series against `step` and `sim_time`, and in a loading also against
//!   `compression_1e-4` (−ε_zz in units of 10⁻⁴).
//! * `figures/stress`, `figures/volume`, `figures/mohr` — the paper's figures with axes: the
//!   stresses and ε_v against the compression −ε_zz, and the Mohr plane ([`super::curves`]).
//! * `world/bands`, `plots/bands/…` — the shear bands of the last increment ([`super::bands`]).
//! * `scenario` — the scenario file; `log` — events.

use std::sync::mpsc::Receiver;

use glam::DVec2;
use rerun::{
    Arrows2D, Color, LineStrip2D, LineStrips2D, Points2D, RecordingStream, Scalars, TextDocument,
    TextLog, Transform3D,
};

use super::{colour, mean_diameter, Display, Message, Snapshot};
use crate::measure::fields::{self, BoxFrame, Neighbourhoods};
use crate::measure::mohr::YieldLine;

use crate::engine::world::World;
use crate::io::scenario::ColourField;
use crate::watch::{Level, Phase};

const COMPRESSIVE: [u8; 3] = [200, 40, 30];
/// The timeline of a loading's frames by compression −ε_zz, in units of 10⁻⁴.
pub(crate) const COMPRESSION_TIMELINE: &str = "compression_1e-4";
const TENSILE: [u8; 3] = [30, 110, 230];
const SLIDING: [u8; 3] = [255, 200, 0];

/// The reference a phase's displacement fields are measured from.
struct PhaseReference {
    phase: Phase,
    pos: Vec<DVec2>,
    angle: Vec<f64>,
    frame: Option<BoxFrame>,
    /// Built when the strain field is first shown.
    hoods: Option<(f64, Neighbourhoods)>,
}

pub(crate) struct Logger {
    rec: RecordingStream,
    display: Display,
    diameter: f64,
    reference: Option<PhaseReference>,
    curves: super::curves::Curves,
    /// A sweep's flow function, drawn in the Mohr plane.
    fit: Option<YieldLine>,
    force_scale: f64,
    bands: super::bands::BandLayer,
    /// The recording streams to a viewer (`--connect`, `--spawn`): its last flush waits at
    /// most [`LIVE_FLUSH`].
    live: bool,
}

/// How long the last flush waits for a viewer to take the frames. Rerun's gRPC client waits
/// forever for a viewer that went away (or never answered): the run had ended, its files
/// written, and the process hung.
const LIVE_FLUSH: std::time::Duration = std::time::Duration::from_secs(10);

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgb(c[0], c[1], c[2])
}

fn v2(p: DVec2) -> [f32; 2] {
    [p.x as f32, p.y as f32]
}

impl Logger {
    /// Logs the constant data (the scenario document, radii, series styles).
    pub fn new(
        rec: RecordingStream,
        document: &str,
        world: &World,
        display: Display,
        fit: Option<YieldLine>,
        live: bool,
    ) -> anyhow::Result<Self> {
        let radius = world.particles.by_id(&world.particles.radius);
        rec.log_static(
            "scenario",
            &TextDocument::new(document).with_media_type(rerun::MediaType::markdown()),
        )?;
        // The box's z up on screen: Rerun's 2D views point y down. The packing view's origin is
        // the root, so that this transform of `world` applies to everything under it.
        rec.log_static("world", &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        rec.log_static(
            "world/particles",
            &Points2D::update_fields().with_radii(radius.iter().map(|&a| a as f32)),
        )?;
        let series = [
            (
                "plots/stress/sigma_xx_wall",
                "σxx (right wall)",
                [31, 119, 180],
            ),
            (
                "plots/stress/sigma_zz_wall",
                "σzz (top wall)",
                [214, 39, 40],
            ),
            ("plots/stress/sigma_xx", "σxx (contacts)", [120, 180, 230]),
            ("plots/stress/sigma_zz", "σzz (contacts)", [240, 140, 140]),
            ("plots/strain/volumetric", "ε_v", [44, 160, 44]),
            ("plots/strain/axial", "ε_zz", [148, 103, 189]),
            (
                "plots/energy/kinetic",
                "kinetic + rotational energy, J",
                [255, 127, 14],
            ),
            (
                "plots/contacts/coordination",
                "contacts per disk",
                [140, 86, 75],
            ),
            ("plots/recorder/dropped", "frames dropped", [127, 127, 127]),
        ];
        colour::series_styles(&rec, &series)?;
        Ok(Logger {
            bands: super::bands::BandLayer::new(&rec, radius.clone())?,
            rec,
            display,
            diameter: mean_diameter(&radius),
            reference: None,
            curves: Default::default(),
            fit,
            force_scale: 0.0,
            live,
        })
    }

    /// Logs messages until the simulation side hangs up, then flushes.
    pub fn run(&mut self, rx: Receiver<Message>) -> anyhow::Result<()> {
        let mut result = Ok(());
        for m in rx {
            let r = match m {
                Message::Frame(s) => self.frame(&s),
                Message::Event {
                    step,
                    time,
                    level,
                    text,
                } => self.event(step, time, level, &text),
                Message::Parameter {
                    step,
                    time,
                    name,
                    value,
                } => self.parameter(step, time, &name, value),
                Message::Display(d) => {
                    self.display = d;
                    Ok(())
                }
            };
            if let Err(e) = r {
                // Keep draining so the simulation never blocks; report the first error.
                if result.is_ok() {
                    result = Err(e);
                }
            }
        }
        if !self.live {
            self.rec.flush_blocking()?;
            return result;
        }
        // A live stream is flushed and dropped on a thread of its own, waited for at most
        // LIVE_FLUSH: Rerun's gRPC client can wait forever for a viewer that takes no frames, in
        // the flush or (when the flush reports success without them) in the stream's drop.
        let rec = std::mem::replace(&mut self.rec, RecordingStream::disabled());
        let (done, finished) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name("dem-viewer-flush".into())
            .spawn(move || {
                let flushed = rec.flush_blocking();
                drop(rec);
                let _ = done.send(flushed);
            })?;
        let fix = "keep a recording with --save FILE.rrd alongside --connect or --spawn";
        match finished.recv_timeout(LIVE_FLUSH) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                anyhow::bail!("the viewer did not take the last frames ({e})\n  fix: {fix}")
            }
            // The thread is left to the process's exit.
            Err(_) => anyhow::bail!(
                "the viewer did not take the last frames within {} s: they are lost\n  fix: {fix}",
                LIVE_FLUSH.as_secs()
            ),
        }
        result
    }

    fn at(&self, step: u64, time: f64) {
        self.rec.set_time_sequence("step", step as i64);
        self.rec.set_duration_secs("sim_time", time);
    }

    fn event(&mut self, step: u64, time: f64, level: Level, text: &str) -> anyhow::Result<()> {
        self.at(step, time);
        let level = match level {
            Level::Info => rerun::TextLogLevel::INFO,
            Level::Warning => rerun::TextLogLevel::WARN,
            Level::Error => rerun::TextLogLevel::ERROR,
        };
        self.rec
            .log("log", &TextLog::new(text.to_owned()).with_level(level))?;
        Ok(())
    }

    fn parameter(&mut self, step: u64, time: f64, name: &str, value: f64) -> anyhow::Result<()> {
        self.at(step, time);
        self.rec
            .log(format!("plots/parameters/{name}"), &Scalars::single(value))?;
        self.event(
            step,
            time,
            Level::Info,
            &format!("parameter: {name} = {value}"),
        )
    }

    fn frame(&mut self, s: &Snapshot) -> anyhow::Result<()> {
        self.at(s.step, s.time);
        // A loading's frames are on a strain timeline too: every plot (the bands' angle and
        // width among them) can be read against the compression −ε_zz, in units of 10⁻⁴
        // (monotonic under the cosine drive).
        if let (Some(r), Some(b)) = (s.context.reference, &s.box_state) {
            let compression = -b.strains(r.x0, r.z0).1;
            self.rec
                .set_time_sequence(COMPRESSION_TIMELINE, (compression * 1e4).round() as i64);
        }
        let new_phase = self
            .reference
            .as_ref()
            .is_none_or(|r| r.phase != s.context.phase);
        if new_phase {
            self.reference = Some(PhaseReference {
                phase: s.context.phase,
                pos: s.pos.clone(),
                angle: s.angle.clone(),
                frame: s.frame,
                hoods: None,
            });
            self.curves.clear();
            if s.context.reference.is_none() {
                super::curves::log_waiting(&self.rec)?;
            }
        }
        self.particles(s)?;
        self.contacts(s)?;
        self.walls(s)?;
        self.plots(s)?;
        self.bands.log(&self.rec, s)?;
        Ok(())
    }

    fn particles(&mut self, s: &Snapshot) -> anyhow::Result<()> {
        let colours = self.colours(s);
        self.rec.log(
            "world/particles",
            &Points2D::update_fields()
                .with_positions(s.pos.iter().map(|&p| v2(p)))
                .with_colors(colours.into_iter().map(rgb)),
        )?;
        Ok(())
    }

    fn colours(&mut self, s: &Snapshot) -> Vec<[u8; 3]> {
        let d = self.diameter;
        let reference = self.reference.as_mut().expect("set by frame()");
        match self.display.colour {
            ColourField::NonAffine => {
                let boxes = reference.frame.zip(s.frame);
                let u = fields::non_affine_displacement(&reference.pos, &s.pos, boxes);
                let m: Vec<f64> = u.iter().map(|v| v.length() / d).collect();
                colour::sequential(&m).0
            }
            ColourField::ShearStrain => {
                let radius = self.display.strain_radius * d;
                if reference.hoods.as_ref().is_none_or(|(r, _)| *r != radius) {
                    reference.hoods = Some((radius, Neighbourhoods::new(&reference.pos, radius)));
                }
                let hoods = &reference.hoods.as_ref().expect("just built").1;
                let e = fields::local_strain(&reference.pos, &s.pos, hoods);
                let g: Vec<f64> = e.iter().map(|e| e.shear()).collect();
                colour::sequential(&g).0
            }
            ColourField::Rotation => {
                let r: Vec<f64> = s
                    .angle
                    .iter()
                    .zip(&reference.angle)
                    .map(|(a, a0)| a - a0)
                    .collect();
                colour::diverging(&r).0
            }
            ColourField::Spin => colour::diverging(&s.omega).0,
            ColourField::Coordination => {
                let mut z = vec![0u32; s.pos.len()];
                for c in &s.contacts {
                    z[c.i as usize] += 1;
                    z[c.j as usize] += 1;
                }
                colour::counts(&z, 6)
            }
        }
    }

    fn contacts(&mut self, s: &Snapshot) -> anyhow::Result<()> {
        if !self.display.contacts {
            for path in ["world/contacts/compressive", "world/contacts/tensile"] {
                self.rec.log(path, &LineStrips2D::clear_fields())?;
            }
            self.rec
                .log("world/contacts/sliding", &Points2D::clear_fields())?;
            return Ok(());
        }
        let mean = s
            .contacts
            .iter()
            .map(|c| c.normal.abs() as f64)
            .sum::<f64>()
            / s.contacts.len().max(1) as f64;
        let max = s
            .contacts
            .iter()
            .map(|c| c.normal.abs() as f64)
            .fold(f64::MIN_POSITIVE, f64::max);
        let threshold = self.display.contact_force_min * mean;
        // Width: up to 0.4 of the mean radius for the strongest contact of the frame.
        let width = 0.2 * self.diameter;
        let mut sets: [(Vec<LineStrip2D>, Vec<f32>); 2] = Default::default();
        let mut sliding = Vec::new();
        for c in &s.contacts {
            let f = c.normal.abs() as f64;
            if f < threshold {
                continue;
            }
            let (a, b) = (s.pos[c.i as usize], s.pos[c.j as usize]);
            let set = &mut sets[usize::from(c.normal < 0.0)];
            set.0.push(LineStrip2D::from_iter([v2(a), v2(b)]));
            set.1.push((0.5 * width * (0.1 + 0.9 * f / max)) as f32);
            if c.sliding {
                sliding.push(v2(0.5 * (a + b)));
            }
        }
        for ((strips, radii), (path, c)) in sets.into_iter().zip([
            ("world/contacts/compressive", COMPRESSIVE),
            ("world/contacts/tensile", TENSILE),
        ]) {
            let n = strips.len();
            // Drawn over the disks (whose draw order is Points2D's default, 30).
            self.rec.log(
                path,
                &LineStrips2D::new(strips)
                    .with_radii(radii)
                    .with_colors(std::iter::repeat_n(rgb(c), n))
                    .with_draw_order(40.0),
            )?;
        }
        let n = sliding.len();
        self.rec.log(
            "world/contacts/sliding",
            &Points2D::new(sliding)
                .with_radii(std::iter::repeat_n((0.15 * self.diameter) as f32, n))
                .with_colors(std::iter::repeat_n(rgb(SLIDING), n))
                .with_draw_order(45.0),
        )?;
        Ok(())
    }

    fn walls(&mut self, s: &Snapshot) -> anyhow::Result<()> {
        if s.walls.is_empty() {
            return Ok(());
        }
        let (lo, hi) = bounds(&s.pos);
        // A box's walls are its sides; any other wall is drawn across the particles' extent.
        let half = 0.5 * (hi - lo).length().max(self.diameter);
        let segments: Vec<[DVec2; 2]> = s
            .walls
            .iter()
            .map(|w| {
                s.frame.and_then(|f| f.side(w.normal)).unwrap_or_else(|| {
                    let t = w.normal.perp();
                    let c = w.point + t * t.dot(0.5 * (lo + hi) - w.point);
                    [c - t * half, c + t * half]
                })
            })
            .collect();
        let centres: Vec<DVec2> = segments.iter().map(|s| 0.5 * (s[0] + s[1])).collect();
        let lengths: Vec<f64> = segments.iter().map(|s| (s[1] - s[0]).length()).collect();
        let n = segments.len();
        self.rec.log(
            "world/walls",
            &LineStrips2D::new(
                segments
                    .iter()
                    .map(|s| LineStrip2D::from_iter([v2(s[0]), v2(s[1])])),
            )
            .with_radii(std::iter::repeat_n((0.15 * self.diameter) as f32, n))
            .with_colors(std::iter::repeat_n(rgb([60, 60, 60]), n)),
        )?;
        // Arrows: the force of the disks on each wall, the largest so far drawn a fifth of the
        // domain long; labels give the force per length (the wall stress), N/m.
        let fmax = s.walls.iter().map(|w| w.force.length()).fold(0.0, f64::max);
        self.force_scale = self.force_scale.max(fmax);
        let extent = (hi - lo).length().max(self.diameter);
        let k = if self.force_scale > 0.0 {
            0.2 * extent / self.force_scale
        } else {
            0.0
        };
        self.rec.log(
            "world/walls/forces",
            &Arrows2D::from_vectors(s.walls.iter().map(|w| v2(w.force * k)))
                .with_origins(centres.iter().map(|&c| v2(c)))
                .with_labels(
                    s.walls
                        .iter()
                        .zip(&lengths)
                        .map(|(w, l)| format!("{:.1} N/m", w.force.length() / l)),
                ),
        )?;
        Ok(())
    }

    fn plots(&mut self, s: &Snapshot) -> anyhow::Result<()> {
        let rec = &self.rec;
        rec.log("plots/energy/kinetic", &Scalars::single(s.kinetic_energy))?;
        rec.log(
            "plots/contacts/coordination",
            &Scalars::single(s.coordination),
        )?;
        rec.log(
            "plots/recorder/dropped",
            &Scalars::single(s.dropped_so_far as f64),
        )?;
        let Some(b) = &s.box_state else {
            return Ok(());
        };
        rec.log("plots/stress/sigma_xx_wall", &Scalars::single(b.wall_xx))?;
        rec.log("plots/stress/sigma_zz_wall", &Scalars::single(b.wall_zz))?;
        rec.log("plots/stress/sigma_xx", &Scalars::single(b.stress.xx))?;
        rec.log("plots/stress/sigma_zz", &Scalars::single(b.stress.zz))?;
        let Some(r) = &s.context.reference else {
            return Ok(());
        };
        let (_, ezz, ev) = b.strains(r.x0, r.z0);
        rec.log("plots/strain/volumetric", &Scalars::single(ev))?;
        rec.log("plots/strain/axial", &Scalars::single(ezz))?;
        self.curves.push(super::curves::Sample {
            e: -ezz,
            ev,
            szz: b.wall_zz,
            sxx: b.wall_xx,
            tensor: b.stress,
        });
        self.curves.log(rec, s.law, self.fit.as_ref())?;
        Ok(())
    }
}

fn bounds(pos: &[DVec2]) -> (DVec2, DVec2) {
    pos.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    )
}
