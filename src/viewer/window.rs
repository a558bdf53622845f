//! The interactive debugger: one native window with the Rerun viewer embedded and a control
//! panel beside it (only this module and `record` import rerun / egui).
//!
//! Three threads: the simulation ([`Session`] stepping, on its own thread), the recorder
//! (snapshots → Rerun data, started by [`Recorder`]) and the UI (the main thread: eframe with
//! `re_viewer::App` and the panel). The recording feeds the embedded viewer in-process through a
//! log channel and, when asked, an .rrd file at the same time. The panel talks to the
//! simulation only through the session's command channel and reads its published status.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use rerun::external::{eframe, egui, re_log_channel, re_viewer, tokio};

use crate::io::scenario::Scenario;
use crate::viewer::panel;
use crate::viewer::session::{Command, Session, Status};
use crate::watch::record::{Options, Recorder, Sink};

/// What `dem view` opens.
pub enum Source {
    /// A scenario to run and steer.
    Scenario {
        /// The scenario.
        scenario: Box<Scenario>,
        /// Cached preparations.
        cache: PathBuf,
        /// Also record to this .rrd file.
        save: Option<PathBuf>,
        /// A sweep's flow function for the Mohr plane.
        fit: Option<crate::watch::record::YieldLine>,
    },
    /// A saved recording, for review (no simulation).
    Recording(PathBuf),
}

/// A screenshot of the window to take, then quit (for CI and the README's screenshots).
#[derive(Clone, Debug)]
pub struct Screenshot {
    /// PNG to write.
    pub path: PathBuf,
    /// Wall-clock seconds after the window opens.
    pub after: f64,
}

/// True when a window can open (an X11 or Wayland display is set).
pub fn has_display() -> bool {
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Opens the window on `source`; returns when it is closed, true when Ctrl-C (or SIGTERM)
/// closed it: the first interrupt closes the window as its close button does (the simulation
/// stops at a step boundary, the recording is flushed), a second exits at once.
/// `interrupted` is the process's stop flag (set by Ctrl-C or SIGTERM).
pub fn view(
    source: Source,
    screenshot: Option<Screenshot>,
    interrupted: Arc<std::sync::atomic::AtomicBool>,
) -> anyhow::Result<bool> {
    let main_thread = re_viewer::MainThreadToken::i_promise_i_am_on_the_main_thread();
    let runtime = tokio::runtime::Runtime::new().context("cannot start the viewer's runtime")?;
    let (title, rx, sim) = match source {
        Source::Recording(path) => (format!("dem — {}", path.display()), replay(&path)?, None),
        Source::Scenario {
            scenario,
            cache,
            save,
            fit,
        } => {
            let (tx, rx) = re_log_channel::log_channel(re_log_channel::LogSource::Sdk);
            let title = format!("dem — {}", scenario.path.display());
            let mut sinks = vec![Sink::Viewer(tx)];
            if let Some(p) = &save {
                sinks.push(Sink::Save(p.clone()));
            }
            let mut options = Options::from_scenario(&scenario, sinks);
            options.fit = fit;
            let display = options.display;
            let cadence = options.cadence;
            let recorder = Recorder::start(&options, &scenario, &scenario.world())?;
            let (cmd_tx, cmd_rx) = mpsc::channel();
            let status = Arc::new(Mutex::new(Status {
                phase: "starting".into(),
                ..Status::default()
            }));
            let shared = status.clone();
            let stop = interrupted.clone();
            let thread = std::thread::Builder::new()
                .name("dem-simulation".into())
                .spawn(move || simulate(*scenario, cache, recorder, cmd_rx, shared, stop))
                .context("cannot start the simulation thread")?;
            let controls = panel::Controls::new(display, cadence);
            (
                title,
                rx,
                Some(Simulation {
                    commands: cmd_tx,
                    status,
                    thread: Some(thread),
                    controls,
                }),
            )
        }
    };
    let mut options = re_viewer::native::eframe_options(None);
    options.viewport = options
        .viewport
        .with_title(title.clone())
        .with_inner_size([1600.0, 1000.0]);
    // A window that only takes a screenshot starts from no saved viewer state: a layout the
    // viewer kept from an earlier session (its app.ron, shared with the stock `rerun` viewer)
    // would otherwise replace the recording's default blueprint in the picture.
    let scratch = match &screenshot {
        Some(_) => {
            let dir = std::env::temp_dir().join(format!("dem-view-state-{}", std::process::id()));
            options.persistence_path = Some(dir.clone());
            options.persist_window = false;
            Some(dir)
        }
        None => None,
    };
    let handle = runtime.handle().clone();
    let closing = interrupted.clone();
    let result = eframe::run_native(
        &title,
        options,
        Box::new(move |cc| {
            re_viewer::customize_eframe_and_setup_renderer(cc)?;
            let startup = re_viewer::StartupOptions {
                hide_welcome_screen: true,
                persist_state: false,
                ..Default::default()
            };
            let mut app = re_viewer::App::new(
                main_thread,
                re_viewer::build_info(),
                re_viewer::AppEnvironment::Custom("dem".into()),
                startup,
                cc,
                None,
                re_viewer::AsyncRuntimeHandle::new_native(handle),
            );
            app.add_log_receiver(rx);
            Ok(Box::new(DemApp {
                viewer: app,
                sim,
                screenshot,
                opened: Instant::now(),
                screenshot_sent: false,
                interrupted: closing,
            }))
        }),
    );
    if let Some(dir) = scratch {
        let _ = std::fs::remove_dir_all(dir);
    }
    result.map_err(|e| anyhow::anyhow!("the window failed: {e}"))?;
    Ok(interrupted.load(std::sync::atomic::Ordering::SeqCst))
}

/// The simulation thread: prepares (when needed), then steps the session under commands.
fn simulate(
    scenario: Scenario,
    cache: PathBuf,
    mut recorder: Recorder,
    commands: mpsc::Receiver<Command>,
    status: Arc<Mutex<Status>>,
    stop: Arc<std::sync::atomic::AtomicBool>,
) {
    use crate::watch::Level;
    let session = match Session::new(scenario, &cache, &mut recorder, stop) {
        Ok(s) => s,
        Err(e) => {
            recorder.note(Level::Error, &format!("{e:#}"));
            if let Ok(mut s) = status.lock() {
                s.message = format!("{e:#}");
                s.ended = true;
            }
            return;
        }
    };
    session.run(commands, &mut recorder, status);
    if let Err(e) = recorder.finish() {
        eprintln!("warning: the recording may be incomplete: {e:#}");
    }
}

/// Refuses a file that is not a Rerun recording before a window opens on nothing: an empty one,
/// or one that does not start as an .rrd does (`RRF`, then the format's version). A recording
/// cut off (by a kill) opens: it is read up to where it ends, with a warning.
pub fn check_recording(path: &Path) -> anyhow::Result<()> {
    use std::io::Read;
    let mut head = [0u8; 4];
    let mut file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let read = file.read(&mut head).unwrap_or(0);
    anyhow::ensure!(
        read > 0,
        "{} is empty: nothing was recorded in it\n  fix: record again, e.g. `dem run SCENARIO --save {}`",
        path.display(),
        path.display()
    );
    anyhow::ensure!(
        read == 4 && head.starts_with(b"RRF"),
        "{} is not a Rerun recording (an .rrd starts with RRF2)\n  fix: give `dem view` a recording made with --save, or a scenario (.toml)",
        path.display()
    );
    Ok(())
}

/// Feeds a saved recording to the viewer.
fn replay(path: &Path) -> anyhow::Result<re_log_channel::LogReceiver> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let (tx, rx) = re_log_channel::log_channel(re_log_channel::LogSource::File {
        path: path.to_owned(),
    });
    let shown = path.display().to_string();
    std::thread::Builder::new()
        .name("dem-replay".into())
        .spawn(move || {
            use rerun::external::re_log_encoding::DecoderApp;
            for msg in DecoderApp::decode_lazy(std::io::BufReader::new(file)) {
                match msg {
                    Ok(m) => {
                        if tx
                            .send(re_log_channel::DataSourceMessage::LogMsg(m))
                            .is_err()
                        {
                            return;
                        }
                    }
                    Err(e) => {
                        eprintln!("warning: {shown} ends early: {e}");
                        break;
                    }
                }
            }
        })?;
    Ok(rx)
}

struct Simulation {
    commands: mpsc::Sender<Command>,
    status: Arc<Mutex<Status>>,
    thread: Option<std::thread::JoinHandle<()>>,
    controls: panel::Controls,
}

impl Drop for Simulation {
    fn drop(&mut self) {
        let _ = self.commands.send(Command::Quit);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct DemApp {
    viewer: re_viewer::App,
    sim: Option<Simulation>,
    screenshot: Option<Screenshot>,
    opened: Instant,
    screenshot_sent: bool,
    /// Set by Ctrl-C: the window closes.
    interrupted: Arc<std::sync::atomic::AtomicBool>,
}

impl eframe::App for DemApp {
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        eframe::App::clear_color(&self.viewer, visuals)
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.viewer.save(storage);
    }

    fn logic(&mut self, ctx: &egui::Context, frame: &mut eframe::Frame) {
        self.viewer.logic(ctx, frame);
    }

    /// A window that only takes a screenshot has no user: the pointer is gone, so no hover
    /// tooltip (a virtual display starts it in the window's middle) lands in the picture.
    fn raw_input_hook(&mut self, ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        self.viewer.raw_input_hook(ctx, raw_input);
        if self.screenshot.is_some() {
            raw_input.events.push(egui::Event::PointerGone);
        }
    }

    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        if self.interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
        ui.ctx().request_repaint_after(Duration::from_millis(200)); // sees an interrupt
        if let Some(sim) = &mut self.sim {
            let status = sim.status.lock().map(|s| s.clone()).unwrap_or_default();
            egui::Panel::right("dem-controls")
                .resizable(true)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        for cmd in sim.controls.ui(ui, &status) {
                            let _ = sim.commands.send(cmd);
                        }
                    });
                });
            ui.ctx().request_repaint_after(Duration::from_millis(100));
        }
        self.viewer.ui(ui, frame);
        self.take_screenshot(ui.ctx());
    }
}

impl DemApp {
    fn take_screenshot(&mut self, ctx: &egui::Context) {
        let Some(shot) = &self.screenshot else { return };
        if !self.screenshot_sent && self.opened.elapsed().as_secs_f64() >= shot.after {
            ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::UserData::default()));
            self.screenshot_sent = true;
        }
        ctx.request_repaint_after(Duration::from_millis(100));
        let image = ctx.input(|i| {
            i.raw.events.iter().find_map(|e| match e {
                egui::Event::Screenshot { image, .. } => Some(image.clone()),
                _ => None,
            })
        });
        if let Some(image) = image {
            let [w, h] = image.size;
            let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
            match image::save_buffer(
                &shot.path,
                &rgba,
                w as u32,
                h as u32,
                image::ColorType::Rgba8,
            ) {
                Ok(()) => eprintln!("wrote the screenshot {}", shot.path.display()),
                Err(e) => eprintln!("error: cannot write {}: {e}", shot.path.display()),
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}
