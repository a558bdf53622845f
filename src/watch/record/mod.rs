//! Rerun recordings: the only module (with the viewer UI) that imports `rerun`.
//!
//! The simulation thread hands the [`Recorder`] the world at its frames ([`Monitor`]); the
//! recorder copies what a frame shows into a [`Snapshot`] (positions, angles, spins, the
//! touching contacts, walls, box stresses) and offers it to a bounded channel. The logger
//! thread turns snapshots into Rerun data ([`logger`]). When the logger falls behind, the
//! channel is full and the frame is dropped (counted, reported, and plotted as
//! `plots/recorder/dropped`): the step loop never waits on logging. Events (phase changes,
//! warnings, parameter changes) are never dropped.
//!
//! Recordings are flushed when the recorder is finished or dropped: on a normal exit, after
//! Ctrl-C (the run loop stops at a step boundary) and on an error. The file sink writes as it
//! goes, so a killed run leaves a readable prefix.

mod bands;
mod colour;
mod curves;
pub mod figure;
mod layout;
mod logger;
pub mod read;

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::thread::JoinHandle;

use anyhow::Context as _;
use glam::DVec2;

use crate::engine::world::World;
use crate::io::scenario::Cadence;
pub use crate::io::scenario::Display;
use crate::io::scenario::Scenario;
use crate::measure::box_state::{self as measure, BoxState};
pub use crate::measure::mohr::YieldLine;
use crate::model::walls::BoxWalls;
use crate::watch::{Context, Level, Monitor, Phase};

pub use read::{read_rrd, RrdSummary};

/// Where a recording goes.
#[derive(Clone)]
pub enum Sink {
    /// An .rrd file (headless; the CI case).
    Save(PathBuf),
    /// A new Rerun viewer process (`rerun` must be on PATH), fed live.
    Spawn,
    /// A running viewer at this gRPC URL (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
    /// The embedded viewer of `dem view`, in-process.
    #[cfg(feature = "viewer")]
    Viewer(rerun::external::re_log_channel::LogSender),
}

impl std::fmt::Debug for Sink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Sink::Save(p) => write!(f, "Save({})", p.display()),
            Sink::Spawn => write!(f, "Spawn"),
            Sink::Connect(u) => write!(f, "Connect({u})"),
            #[cfg(feature = "viewer")]
            Sink::Viewer(_) => write!(f, "Viewer"),
        }
    }
}

/// Settings of a recording.
#[derive(Clone, Debug)]
pub struct Options {
    /// Where it goes.
    pub sinks: Vec<Sink>,
    /// Frame rate.
    pub cadence: Cadence,
    /// Looks.
    pub display: Display,
    /// Frames the channel holds before new ones are dropped. Default 4.
    pub queue: usize,
    /// A sweep's flow function for the Mohr plane (`--fit`), beside the paper's line.
    pub fit: Option<YieldLine>,
}

impl Options {
    /// The scenario's `[recording]` settings, going to `sinks`.
    pub fn from_scenario(s: &Scenario, sinks: Vec<Sink>) -> Self {
        let r = &s.spec.recording;
        Options {
            sinks,
            cadence: s.recording_cadence(),
            display: Display {
                colour: r.colour,
                contacts: r.contacts,
                contact_force_min: r.contact_force_min,
                strain_radius: r.strain_radius,
            },
            queue: r.queue,
            fit: None,
        }
    }
}

/// What a finished recording did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Frames handed to the logger.
    pub frames_sent: u64,
    /// Frames dropped because the logger was behind.
    pub frames_dropped: u64,
}

/// A touching contact in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ContactSnap {
    pub i: u32,
    pub j: u32,
    /// Normal force f^n, N (negative: tensile, cohesive).
    pub normal: f32,
    pub sliding: bool,
}

/// A wall in a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WallSnap {
    pub point: DVec2,
    pub normal: DVec2,
    /// Force of the particles on the wall, N.
    pub force: DVec2,
}

/// The plain data of one frame, built on the simulation thread at a step boundary.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    pub step: u64,
    pub time: f64,
    pub context: Context,
    pub pos: Vec<DVec2>,
    pub angle: Vec<f64>,
    pub omega: Vec<f64>,
    pub contacts: Vec<ContactSnap>,
    pub walls: Vec<WallSnap>,
    /// The box, when the walls are one.
    pub frame: Option<crate::measure::fields::BoxFrame>,
    /// Box measurements, for the biaxial box (walls in the order left, right, bottom, top).
    pub box_state: Option<BoxState>,
    pub kinetic_energy: f64,
    pub coordination: f64,
    pub dropped_so_far: u64,
    /// The contact law's μs and kc/k2 (they change when the debugger's sliders move).
    pub law: curves::LawNow,
}

static SNAPSHOTS: AtomicU64 = AtomicU64::new(0);
static LOGGER_THREADS: AtomicU64 = AtomicU64::new(0);

/// Snapshots built by this process so far (a run without a recording builds none). `dem`
/// prints it at exit when the environment variable `DEM_STATS` is set.
pub fn snapshots_built() -> u64 {
    SNAPSHOTS.load(Ordering::Relaxed)
}

/// Logger threads this process started so far.
pub fn logger_threads_started() -> u64 {
    LOGGER_THREADS.load(Ordering::Relaxed)
}

impl Snapshot {
    fn capture(w: &World, context: &Context, dropped_so_far: u64) -> Self {
        SNAPSHOTS.fetch_add(1, Ordering::Relaxed);
        let p = &w.particles;
        let contacts = w
            .outcomes()
            .iter()
            .zip(&w.pairs.pairs)
            .filter(|(o, _)| o.overlap > 0.0)
            .map(|(o, &[i, j])| ContactSnap {
                i: p.id_of(i as usize),
                j: p.id_of(j as usize),
                normal: o.normal as f32,
                sliding: o.sliding,
            })
            .collect::<Vec<_>>();
        let walls = w
            .walls
            .iter()
            .map(|wall| WallSnap {
                point: wall.point(),
                normal: wall.normal,
                force: wall.force,
            })
            .collect();
        let box_state = BoxWalls::of(&w.walls).map(|b| measure::measure_box(w, b));
        let frame = crate::measure::fields::BoxFrame::of_walls(&w.walls);
        Snapshot {
            step: w.step,
            time: w.time,
            context: *context,
            // By id: the instances of a recording keep their identity when the world reorders.
            pos: p.by_id(&p.pos),
            angle: p.by_id(&p.angle),
            omega: p.by_id(&p.omega),
            coordination: 2.0 * contacts.len() as f64 / p.len().max(1) as f64,
            contacts,
            walls,
            frame,
            box_state,
            kinetic_energy: p.kinetic_energy() + p.rotational_energy(),
            dropped_so_far,
            law: curves::LawNow {
                mu: w.law.friction.map_or(0.0, |f| f.mu_s),
                kc_over_k2: w.law.normal.cohesion_ratio(),
            },
        }
    }
}

/// Messages from the simulation thread to the logger.
pub(crate) enum Message {
    Frame(Box<Snapshot>),
    Event {
        step: u64,
        time: f64,
        level: Level,
        text: String,
    },
    Parameter {
        step: u64,
        time: f64,
        name: String,
        value: f64,
    },
    Display(Display),
}

/// A recording in progress: the sending end on the simulation thread, the logger thread behind.
pub struct Recorder {
    tx: Option<SyncSender<Message>>,
    logger: Option<JoinHandle<anyhow::Result<()>>>,
    cadence: Cadence,
    /// Step and phase of the last frame (a frame is taken once per step and phase).
    last_frame: Option<(u64, Phase)>,
    /// Step frames are counted from the first frame of the current phase.
    origin: u64,
    report: Report,
}

impl Recorder {
    /// Opens the sinks, logs what is constant (the scenario text, radii, the layout) and starts
    /// the logger thread.
    pub fn start(options: &Options, scenario: &Scenario, world: &World) -> anyhow::Result<Self> {
        let name = scenario
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "dem".into());
        let title = if scenario.spec.title.is_empty() {
            "scenario"
        } else {
            &scenario.spec.title
        };
        let document = format!(
            "# {title}\n\n`{}`\n\n```toml\n{}\n```\n",
            scenario.path.display(),
            scenario.text
        );
        Self::start_named(options, &name, &document, world)
    }

    /// [`Recorder::start`] for a world that has no scenario file: `name` names the recording,
    /// `document` (markdown) is shown as its `scenario`.
    pub fn start_named(
        options: &Options,
        name: &str,
        document: &str,
        world: &World,
    ) -> anyhow::Result<Self> {
        anyhow::ensure!(!options.sinks.is_empty(), "a recording needs a sink");
        let rec = open(&options.sinks, name)?;
        let live = (options.sinks.iter()).any(|s| matches!(s, Sink::Connect(_) | Sink::Spawn));
        let mut logger = logger::Logger::new(
            rec,
            document,
            world,
            options.display,
            options.fit.clone(),
            live,
        )?;
        let (tx, rx) = mpsc::sync_channel(options.queue.max(1));
        let handle = std::thread::Builder::new()
            .name("dem-recorder".into())
            .spawn(move || logger.run(rx))
            .context("cannot start the recorder thread")?;
        LOGGER_THREADS.fetch_add(1, Ordering::Relaxed);
        let mut recorder = Recorder {
            tx: Some(tx),
            logger: Some(handle),
            cadence: options.cadence,
            last_frame: None,
            origin: 0,
            report: Report::default(),
        };
        if let Some(f) = &options.fit {
            recorder.note(Level::Info, &format!("Mohr plane: {}", f.label));
        }
        Ok(recorder)
    }

    /// Logs an event that belongs to no world state (at step 0), e.g. why a session never
    /// started.
    pub fn note(&mut self, level: Level, text: &str) {
        self.send(Message::Event {
            step: 0,
            time: 0.0,
            level,
            text: text.to_owned(),
        });
    }

    /// Frames sent and dropped so far.
    pub fn report(&self) -> &Report {
        &self.report
    }

    fn send(&mut self, m: Message) {
        if let Some(tx) = &self.tx {
            // Events block until the logger takes them: they are rare and must not be lost.
            if tx.send(m).is_err() {
                self.tx = None;
            }
        }
    }

    /// Flushes the recording and stops the logger thread.
    pub fn finish(mut self) -> anyhow::Result<Report> {
        self.stop()?;
        Ok(self.report.clone())
    }

    fn stop(&mut self) -> anyhow::Result<()> {
        self.tx = None; // closes the channel: the logger drains it, flushes and returns
        match self.logger.take() {
            Some(h) => h
                .join()
                .map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?,
            None => Ok(()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Err(e) = self.stop() {
            eprintln!("warning: the recording may be incomplete: {e:#}");
        }
    }
}

impl Monitor for Recorder {
    fn steps_to_frame(&self, world: &World) -> u64 {
        self.cadence.steps_to_next(world, self.origin)
    }

    fn frame(&mut self, world: &World, context: &Context) {
        if self.last_frame == Some((world.step, context.phase)) {
            return;
        }
        if self.last_frame.is_none_or(|(_, p)| p != context.phase) {
            self.origin = world.step;
        }
        self.last_frame = Some((world.step, context.phase));
        let Some(tx) = &self.tx else { return };
        let snap = Snapshot::capture(world, context, self.report.frames_dropped);
        match tx.try_send(Message::Frame(Box::new(snap))) {
            Ok(()) => self.report.frames_sent += 1,
            Err(TrySendError::Full(_)) => self.report.frames_dropped += 1,
            Err(TrySendError::Disconnected(_)) => self.tx = None,
        }
    }

    fn event(&mut self, world: &World, level: Level, text: &str) {
        self.send(Message::Event {
            step: world.step,
            time: world.time,
            level,
            text: text.to_owned(),
        });
    }

    /// Logs a parameter change: a text event and a point of the series `plots/parameters/NAME`.
    fn parameter(&mut self, world: &World, name: &str, value: f64) {
        self.send(Message::Parameter {
            step: world.step,
            time: world.time,
            name: name.to_owned(),
            value,
        });
    }

    fn set_cadence(&mut self, cadence: Cadence) {
        self.cadence = cadence;
    }

    fn set_display(&mut self, display: Display) {
        self.send(Message::Display(display));
    }

    fn frames(&self) -> (u64, u64) {
        (self.report.frames_sent, self.report.frames_dropped)
    }
}

/// Refuses `--connect URL` when nothing answers at the URL's host and port within two seconds
/// (a run had gone to its end and then waited forever to hand its frames over).
pub fn check_viewer(url: &str) -> anyhow::Result<()> {
    use std::net::{TcpStream, ToSocketAddrs};
    let fail = |why: String| {
        anyhow::anyhow!(
            "--connect {url}: {why}\n  fix: start a viewer there first (`rerun`, or `dem view`), or record with --save FILE.rrd and open it later"
        )
    };
    let rest = url.split_once("://").map_or(url, |(_, r)| r);
    let authority = rest.split('/').next().unwrap_or(rest);
    let addrs: Vec<_> = authority
        .to_socket_addrs()
        .map_err(|e| fail(format!("cannot resolve {authority}: {e}")))?
        .collect();
    let timeout = std::time::Duration::from_secs(2);
    if addrs
        .iter()
        .any(|a| TcpStream::connect_timeout(a, timeout).is_ok())
    {
        Ok(())
    } else {
        Err(fail(format!("no viewer answers at {authority}")))
    }
}

/// A recording file that cannot be written, found before the run (its header is written when
/// the file is opened): bad input, naming the file, the deepest cause and the fix.
fn cannot_save(path: &std::path::Path, e: &dyn std::error::Error) -> anyhow::Error {
    let mut cause: &dyn std::error::Error = e;
    while let Some(inner) = cause.source() {
        cause = inner;
    }
    crate::io::error::BadInput(format!(
        "cannot write the recording {}: {cause}\n  fix: give --save a file on a disk with free space that can be written",
        path.display()
    ))
    .into()
}

fn open(sinks: &[Sink], name: &str) -> anyhow::Result<rerun::RecordingStream> {
    let builder = rerun::RecordingStreamBuilder::new("dem")
        .recording_name(name)
        .with_default_blueprint(layout::blueprint());
    let rec = match sinks {
        [Sink::Save(path)] => builder.save(path).map_err(|e| cannot_save(path, &e))?,
        [Sink::Spawn] => builder
            .spawn()
            .context("cannot start a Rerun viewer (`rerun` on PATH: pip install rerun-sdk==0.36.3); use --save FILE.rrd to record headless")?,
        [Sink::Connect(url)] => builder
            .connect_grpc_opts(url.clone())
            .with_context(|| format!("cannot connect to a Rerun viewer at {url}"))?,
        many => {
            let mut out: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
            for s in many {
                out.push(match s {
                    Sink::Save(path) => Box::new(
                        rerun::sink::FileSink::new(path).map_err(|e| cannot_save(path, &e))?,
                    ),
                    Sink::Connect(url) => Box::new(
                        rerun::sink::GrpcSink::new(url.parse().with_context(|| format!("bad viewer URL {url}"))?),
                    ),
                    #[cfg(feature = "viewer")]
                    Sink::Viewer(tx) => {
                        let tx = std::sync::Mutex::new(tx.clone());
                        Box::new(rerun::sink::CallbackSink::new(move |msgs: &[rerun::log::LogMsg]| {
                            if let Ok(tx) = tx.lock() {
                                for m in msgs {
                                    let _ = tx.send(rerun::external::re_log_channel::DataSourceMessage::LogMsg(m.clone()));
                                }
                            }
                        }))
                    }
                    Sink::Spawn => {
                        rerun::spawn(&rerun::SpawnOptions::default()).context("cannot start a Rerun viewer (`rerun` on PATH)")?;
                        Box::new(rerun::sink::GrpcSink::new(
                            rerun::DEFAULT_CONNECT_URL.parse().context("the default viewer URL")?,
                        ))
                    }
                });
            }
            builder.set_sinks(out)?
        }
    };
    Ok(rec)
}

/// The mean disk diameter, m.
pub(crate) fn mean_diameter(radius: &[f64]) -> f64 {
    2.0 * radius.iter().sum::<f64>() / radius.len().max(1) as f64
}
