//! The one run loop. A plain run, the biaxial test's loading and the debugger's session all step
//! a world the same way: at each row the health check (energy growth, overlaps, NaN: a
//! [`Diagnosis`]) and, once, the multi-contact warning; between rows the steps, handed to the
//! watcher at its frames and ended at the first step boundary after a stop. What a row is and
//! when the run is done is the [`Protocol`]'s.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::engine::diagnostics::Diagnosis;
use crate::engine::world::health::multi_contact_warning;
use crate::engine::world::{Energies, World};
use crate::watch::{self, Context, Level, Monitor};

/// Energy may not grow by more than this fraction of the energy scale beyond the work put in
/// (the one tolerance of every run's health check).
pub const ENERGY_TOLERANCE: f64 = 0.05;

/// What a run does besides stepping: its rows, its end, the context its frames are taken with.
pub trait Protocol {
    /// The phase and reference of the frames.
    fn context(&self) -> Context;
    /// True when the run is at its end.
    fn done(&self, w: &World) -> bool;
    /// True when a row is due at this step boundary.
    fn row_due(&self, w: &World) -> bool;
    /// Steps from now to the next row or the end, whichever comes first (≥ 1 unless done).
    fn steps_to_row(&self, w: &World) -> u64;
    /// The row of the state now; `e` are its energies from the health check.
    fn row(&mut self, w: &World, e: &Energies) -> anyhow::Result<()>;
}

/// How a run ended.
#[derive(Debug)]
pub enum End {
    /// At its end.
    Done,
    /// Stopped by the user (Ctrl-C, SIGTERM, the window closing); outputs complete up to here.
    Interrupted,
    /// Blew up.
    BlewUp(Diagnosis),
}

/// What one [`Runner::advance`] did.
#[derive(Debug)]
pub enum Advance {
    /// Stepped this many steps (0 when asked for none); the run goes on.
    Ran(u64),
    /// The run ended.
    Ended(End),
}

/// The run loop's own state: the time-step bound the multi-contact warning compares with, and
/// whether it has warned; an optional progress bar.
pub struct Runner {
    /// The two-body stability bound Δt_pair of the scenario, s.
    pub dt_pair_bound: f64,
    warned: bool,
    bar: Option<indicatif::ProgressBar>,
    first: u64,
}

impl Runner {
    /// A runner for a scenario whose two-body stability bound is `dt_pair_bound` (s).
    pub fn new(dt_pair_bound: f64) -> Self {
        Runner {
            dt_pair_bound,
            warned: false,
            bar: None,
            first: 0,
        }
    }

    /// The same with a progress bar on stderr: `steps` steps from step `first`.
    pub fn with_progress(self, steps: u64, first: u64) -> Self {
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(steps),
            indicatif::ProgressDrawTarget::stderr(),
        );
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps  {per_sec}  eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        Runner {
            bar: Some(bar),
            first,
            ..self
        }
    }

    /// One turn of the loop: the row due now (after the health check), then at most `max` steps,
    /// to the next row or the end, ended early by `stop`.
    pub fn advance(
        &mut self,
        w: &mut World,
        protocol: &mut dyn Protocol,
        watch: &mut dyn Monitor,
        stop: &AtomicBool,
        max: u64,
    ) -> anyhow::Result<Advance> {
        if protocol.row_due(w) {
            let e = match w.check_health(ENERGY_TOLERANCE) {
                Ok(e) => e,
                Err(d) => return Ok(Advance::Ended(End::BlewUp(d))),
            };
            if !self.warned {
                if let Some(text) = multi_contact_warning(w, self.dt_pair_bound) {
                    match &self.bar {
                        Some(bar) => bar.suspend(|| eprintln!("warning: {text}")),
                        None => eprintln!("warning: {text}"),
                    }
                    watch.event(w, Level::Warning, &text);
                    self.warned = true;
                }
            }
            protocol.row(w, &e)?;
        }
        if protocol.done(w) {
            return Ok(Advance::Ended(End::Done));
        }
        if stop.load(Ordering::SeqCst) {
            return Ok(Advance::Ended(End::Interrupted));
        }
        let chunk = protocol.steps_to_row(w).min(max);
        if chunk == 0 {
            return Ok(Advance::Ran(0));
        }
        let before = w.step;
        let ended = match watch::run(w, chunk, watch, &protocol.context(), stop) {
            Ok(true) => None,
            Ok(false) => Some(End::Interrupted),
            Err(d) => Some(End::BlewUp(d)),
        };
        if let Some(bar) = &self.bar {
            bar.set_position(w.step - self.first);
        }
        Ok(match ended {
            Some(end) => Advance::Ended(end),
            None => Advance::Ran(w.step - before),
        })
    }

    /// The loop to the end: [`Runner::advance`] until the run ends.
    pub fn run(
        &mut self,
        w: &mut World,
        protocol: &mut dyn Protocol,
        watch: &mut dyn Monitor,
        stop: &AtomicBool,
    ) -> anyhow::Result<End> {
        loop {
            if let Advance::Ended(end) = self.advance(w, protocol, watch, stop, u64::MAX)? {
                if let Some(bar) = &self.bar {
                    bar.finish_and_clear();
                }
                return Ok(end);
            }
        }
    }
}

/// The rows of a plain run: one every `every` steps from step 0, and one at the end (step
/// `steps`), each handed to `write`.
pub struct Rows<F> {
    /// Steps between rows.
    pub every: u64,
    /// The step of the end.
    pub steps: u64,
    /// The context of the frames.
    pub context: Context,
    /// Writes a row.
    pub write: F,
}

impl<F: FnMut(&World, &Energies) -> anyhow::Result<()>> Protocol for Rows<F> {
    fn context(&self) -> Context {
        self.context
    }
    fn done(&self, w: &World) -> bool {
        w.step >= self.steps
    }
    fn row_due(&self, w: &World) -> bool {
        w.step % self.every == 0 || w.step >= self.steps
    }
    fn steps_to_row(&self, w: &World) -> u64 {
        (self.every - w.step % self.every).min(self.steps.saturating_sub(w.step))
    }
    fn row(&mut self, w: &World, e: &Energies) -> anyhow::Result<()> {
        (self.write)(w, e)
    }
}
