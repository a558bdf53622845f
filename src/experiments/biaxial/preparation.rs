//! The biaxial test's preparation (the paper's §2.3): the generated disks compressed
//! frictionless and cohesionless by the box's right and top walls until relaxed, and cached by a
//! key of everything it reads.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use serde::Serialize;

use crate::engine::world::{Settings, World};
use crate::experiments::prepare::{self, Compression};
use crate::io::restart;
use crate::io::scenario::Scenario;
use crate::model::contact::ContactLaw;
use crate::model::particles::Particles;
use crate::model::walls::{BoxWalls, Wall};
use crate::watch::{Level, Monitor, Unwatched};

use super::spec;

/// Everything a preparation reads, and nothing else: [`prepared`] builds the world and the
/// compression from this value alone, and the cache key is the hash of it, so two scenarios
/// share a preparation exactly when they would compute the same one (gravity had been left out
/// of a hand-written key, and two runs that differed in it shared one packing).
#[derive(Clone, Debug, Serialize)]
pub struct PreparationInputs {
    /// The generated disks in the large box, at rest or with the gas speed of the scenario.
    pub particles: Particles,
    /// The box's four walls (frictionless, cohesionless), as the scenario builds them.
    pub walls: Vec<Wall>,
    /// Which wall is which.
    pub box_walls: BoxWalls,
    /// The preparation's law: the scenario's normal law, without cohesion unless
    /// `preparation_cohesion`, no friction.
    pub law: ContactLaw,
    /// Time step, gravity, skin, overlap limit (and the time step a diagnosis suggests).
    pub settings: Settings,
    /// The compression protocol: pressure, wall mass and damping, stages, relaxation criterion.
    pub compression: Compression,
    /// After a pre-load at another pressure: the pressure the walls then bring the packing to
    /// (the run's), N/m. (Absent from the key when `None`, so that the keys of the preparations
    /// made before it existed still hold.)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub then_pressure: Option<f64>,
}

/// The inputs of `s`'s preparation.
pub fn preparation_inputs(s: &Scenario) -> PreparationInputs {
    let b = spec(s);
    PreparationInputs {
        particles: s.particles.clone(),
        walls: s.walls.clone(),
        box_walls: s.box_walls.unwrap_or_default(),
        law: preparation_law(&s.law, b.preparation_cohesion),
        settings: s.settings.clone(),
        compression: Compression {
            pressure: b.preload(),
            wall_mass: b.preparation_mass(),
            wall_damping: b.preparation_damping(s.particles.total_area()),
            fast_speed: 2.0,
            switch_fraction: 0.75,
            kinetic_ratio: b.relaxed_kinetic_ratio,
            stress_tolerance: 0.01,
            check_every: ((1e-3 / s.dt).round() as u64).max(1),
            max_steps: (b.preparation_max_time / s.dt).round() as u64,
        },
        then_pressure: (b.preload() != b.pressure).then_some(b.pressure),
    }
}

/// A stable key of everything the preparation depends on: FNV-1a of the canonical JSON of its
/// [`PreparationInputs`], so runs that differ only in friction, cohesion or loading rate share
/// one preparation, and runs that differ in anything the preparation reads do not.
pub fn preparation_key(s: &Scenario) -> String {
    key_of(&preparation_inputs(s))
}

/// A stable key of everything a loading's trajectory depends on but its length: the
/// preparation, the law, the loading (pressure, period, final strain, the side wall's mass and
/// damping), the settings (time step, gravity, skin, overlap limit) and the rows' interval. A
/// restart file is resumed only by a scenario of the same key (a longer `duration` continues
/// the loading).
pub fn loading_key(s: &Scenario) -> String {
    let b = spec(s);
    key_of(&serde_json::json!({
        "preparation": preparation_key(s),
        "law": s.law,
        "pressure": b.pressure, "period": b.period, "final_strain": b.final_strain,
        "wall_mass": b.wall_mass, "wall_damping": b.wall_damping,
        "settings": s.settings, "output_every": s.output_every,
    }))
}

/// FNV-1a of `value`'s JSON with the key format's version, as 16 hex digits.
fn key_of(value: &impl Serialize) -> String {
    let text = serde_json::json!({ "inputs": value, "version": 3 }).to_string();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.bytes() {
        h ^= byte as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The preparation's law: the scenario's normal law (without cohesion unless `cohesion`), no
/// friction.
fn preparation_law(law: &ContactLaw, cohesion: bool) -> ContactLaw {
    ContactLaw {
        normal: if cohesion {
            law.normal
        } else {
            law.normal.without_cohesion()
        },
        friction: None,
    }
}

/// The prepared (relaxed) packing: from `cache/prep-<key>.json` when present, else made by
/// frictionless (and by default cohesionless) isotropic compression at p, or at the pre-load and
/// then at p, and saved there. A set `stop` ends it
/// early with the error [`crate::engine::diagnostics::Interrupted`] (nothing is cached).
pub fn prepared(s: &Scenario, cache: &Path, stop: &AtomicBool) -> anyhow::Result<World> {
    prepared_watched(s, cache, &mut Unwatched, stop)
}

/// [`prepared`], with a monitor that sees the preparation (when it is not cached).
pub fn prepared_watched(
    s: &Scenario,
    cache: &Path,
    watch: &mut dyn Monitor,
    stop: &AtomicBool,
) -> anyhow::Result<World> {
    let path = cache.join(format!("prep-{}.json", preparation_key(s)));
    if path.exists() {
        let w = restart::load(&path)?;
        watch.event(
            &w,
            Level::Info,
            &format!("preparation: relaxed packing read from {}", path.display()),
        );
        return Ok(w);
    }
    let b = spec(s);
    // (The walls' explicit damping, γ Δt/m_w < 2, is checked with the scenario.)
    let inputs = preparation_inputs(s);
    let stress_tolerance = inputs.compression.stress_tolerance;
    let blew_up = |w: &World, watch: &mut dyn Monitor, d: crate::engine::diagnostics::Diagnosis| {
        watch.event(w, Level::Error, &format!("the preparation blew up: {d}"));
        // The diagnosis stays in the error, so that `dem` exits with 3 for it as for a loading's.
        anyhow::Error::new(d).context("the preparation blew up")
    };
    let (w, relaxed) = match inputs.then_pressure {
        // Pre-loaded at another pressure: the pre-load's packing is a preparation of its own
        // (cached under its key, so every run pre-loaded alike starts from it), then the walls are
        // held at the run's pressure and the packing relaxed again by the same criterion (no fast
        // stage: the packing is dense).
        Some(p) => {
            let mut pre = s.clone();
            let pb = pre.spec.biaxial.as_mut().expect("a biaxial scenario");
            pb.pressure = b.preload();
            pb.preparation_pressure = None;
            let mut w = prepared_watched(&pre, cache, watch, stop)?;
            watch.event(
                &w,
                Level::Info,
                &format!(
                    "preparation: pre-loaded at {} N/m, now brought to p = {p} N/m",
                    b.preload()
                ),
            );
            let stage = Compression {
                pressure: p,
                wall_damping: b.stage_damping(p, w.particles.total_area()),
                fast_speed: 0.0,
                ..inputs.compression.clone()
            };
            let relaxed = prepare::compress_box(&mut w, inputs.box_walls, &stage, watch, stop)
                .map_err(|d| blew_up(&w, watch, d))?;
            (w, relaxed)
        }
        None => {
            let mut w = World::new(inputs.particles, inputs.walls, inputs.law, inputs.settings);
            watch.event(
                &w,
                Level::Info,
                &format!(
                    "preparation: frictionless{} isotropic compression to p = {} N/m",
                    if b.preparation_cohesion {
                        ", cohesive"
                    } else {
                        ", cohesionless"
                    },
                    b.pressure
                ),
            );
            let relaxed =
                prepare::compress_box(&mut w, inputs.box_walls, &inputs.compression, watch, stop)
                    .map_err(|d| blew_up(&w, watch, d))?;
            (w, relaxed)
        }
    };
    if relaxed.interrupted {
        watch.event(&w, Level::Warning, "preparation: interrupted (Ctrl-C)");
        return Err(crate::engine::diagnostics::Interrupted.into());
    }
    watch.event(
        &w,
        Level::Info,
        &format!(
            "preparation: relaxed after {} steps (kinetic/elastic energy {:.1e})",
            relaxed.steps, relaxed.kinetic_ratio
        ),
    );
    anyhow::ensure!(
        relaxed.converged,
        "{}: the preparation did not relax within biaxial.preparation_max_time = {} s: kinetic/elastic energy {:.2e} (wanted < {:.2e}), stresses {:.2} % off p (wanted < {} %)\n  fix: raise preparation_max_time",
        s.path.display(),
        b.preparation_max_time,
        relaxed.kinetic_ratio,
        b.relaxed_kinetic_ratio,
        100.0 * relaxed.stress_error,
        100.0 * stress_tolerance
    );
    crate::io::output::check_writable_dir(cache, "--prep-cache")?;
    restart::save(&w, &path)?;
    Ok(w)
}
