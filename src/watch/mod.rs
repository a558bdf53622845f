//! Watching a run at step boundaries: what a recorder (or the interactive debugger) needs from
//! the run loops, without the loops knowing who watches.
//!
//! A run loop calls [`run`] instead of `World::run`: it splits the steps at the monitor's
//! frames and hands it the world there. [`Unwatched`] is the monitor of a run nobody watches:
//! it never asks for a frame, so the loop pays one branch per chunk of steps and builds nothing.

#[cfg(feature = "recording")]
pub mod record;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::engine::diagnostics::Diagnosis;
use crate::engine::world::World;
use crate::io::scenario::{Cadence, Display};

/// The phase of a run, as shown in a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// A plain scenario run.
    Run,
    /// The biaxial test's isotropic, frictionless preparation.
    Preparation,
    /// The biaxial test's loading.
    Loading,
}

impl Phase {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Run => "run",
            Phase::Preparation => "preparation",
            Phase::Loading => "loading",
        }
    }
}

/// The reference of the loading: box size and time at its start (strains are measured from it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// Box width at the start, m.
    pub x0: f64,
    /// Box height at the start, m.
    pub z0: f64,
    /// Time at the start, s.
    pub t0: f64,
}

/// What the run loop knows about the frame beyond the world itself.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Context {
    /// The phase.
    pub phase: Phase,
    /// The loading's reference box, when there is one.
    pub reference: Option<Reference>,
}

/// How severe a logged event is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// A phase change, a parameter change, progress.
    Info,
    /// Something the user should look at.
    Warning,
    /// The run stopped on an error.
    Error,
}

/// Something that watches a run.
pub trait Monitor {
    /// Steps from now to the next frame it wants (≥ 1), or `u64::MAX` for none.
    fn steps_to_frame(&self, world: &World) -> u64;
    /// The world at a step boundary where a frame is due.
    fn frame(&mut self, world: &World, context: &Context);
    /// A text event (phase change, warning, the reason a run stopped).
    fn event(&mut self, world: &World, level: Level, text: &str);
    /// A parameter changed by the user (logged as an event and a series by a recorder).
    fn parameter(&mut self, world: &World, name: &str, value: f64) {
        self.event(world, Level::Info, &format!("parameter: {name} = {value}"));
    }
    /// A new frame rate, from the next frame on.
    fn set_cadence(&mut self, _cadence: Cadence) {}
    /// New looks, from the next frame on.
    fn set_display(&mut self, _display: Display) {}
    /// Frames sent and dropped so far.
    fn frames(&self) -> (u64, u64) {
        (0, 0)
    }
}

/// The monitor of a run nobody watches.
pub struct Unwatched;

impl Monitor for Unwatched {
    fn steps_to_frame(&self, _: &World) -> u64 {
        u64::MAX
    }
    fn frame(&mut self, _: &World, _: &Context) {}
    fn event(&mut self, _: &World, _: Level, _: &str) {}
}

/// Runs `steps` steps of `world`, stopping at each frame the monitor wants to hand it the world,
/// and at the first step boundary after `stop` is set: Ok(true) when every step ran, Ok(false)
/// when `stop` ended it early.
pub fn run(
    world: &mut World,
    steps: u64,
    monitor: &mut dyn Monitor,
    context: &Context,
    stop: &AtomicBool,
) -> Result<bool, Diagnosis> {
    let mut left = steps;
    while left > 0 {
        let to_frame = monitor.steps_to_frame(world);
        let chunk = left.min(to_frame);
        let ran = world.run_until(chunk, stop)?;
        left -= ran;
        if ran == to_frame {
            monitor.frame(world, context);
        }
        if ran < chunk || (left > 0 && stop.load(Ordering::Relaxed)) {
            return Ok(false);
        }
    }
    Ok(true)
}
