//! Restart files: the whole state of a [`World`] (particles, walls and their control, contact
//! history, neighbour list, clock, energy bookkeeping) as JSON. Floating-point numbers are
//! written in their shortest exact form, so a run resumed from a restart continues bit for bit
//! as if it had never stopped.

use std::path::Path;

use anyhow::Context;

use crate::engine::world::World;
use crate::io::error::BadInput;

/// Format tag written into every restart file.
pub const FORMAT: &str = "dem-restart-1";

#[derive(serde::Serialize, serde::Deserialize)]
struct RestartFile {
    format: String,
    world: World,
    /// State of the experiment driving the world (e.g. the biaxial test's reference lengths
    /// and the rows so far), if any.
    #[serde(default)]
    experiment: Option<serde_json::Value>,
}

/// Writes `world` to `path` (atomically: a temporary file renamed into place).
pub fn save(world: &World, path: &Path) -> anyhow::Result<()> {
    save_with(world, None, path)
}

/// Writes `world` and an experiment's state to `path`.
pub fn save_with(
    world: &World,
    experiment: Option<serde_json::Value>,
    path: &Path,
) -> anyhow::Result<()> {
    let file = RestartFile {
        format: FORMAT.to_string(),
        world: world.clone(),
        experiment,
    };
    let tmp = path.with_extension("tmp");
    let text = serde_json::to_string(&file).context("cannot encode the restart state")?;
    if let Err(e) = std::fs::write(&tmp, text) {
        // (A full disk: no half-written file is left beside the last good one.)
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow::Error::new(e).context(format!(
            "cannot write {}\n  fix: free space on its disk (or give --out a folder on another one)",
            tmp.display()
        )));
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Reads a world from a restart file.
pub fn load(path: &Path) -> anyhow::Result<World> {
    Ok(load_with(path)?.0)
}

/// Reads a world and the experiment state saved with it.
pub fn load_with(path: &Path) -> anyhow::Result<(World, Option<serde_json::Value>)> {
    // Every refusal is bad input (exit 2): the file is what the user gave.
    let bad = |what: String| -> anyhow::Error { BadInput(what).into() };
    let text =
        crate::io::output::read_input(path, "restart file").map_err(|e| bad(format!("{e:#}")))?;
    let file: RestartFile = serde_json::from_str(&text).map_err(|e| {
        bad(format!(
            "{} is not a dem restart file ({FORMAT}): {e}\n  fix: resume from the restart.json that `dem run SCENARIO --out OUT` wrote (OUT/restart.json)",
            path.display()
        ))
    })?;
    if file.format != FORMAT {
        return Err(bad(format!(
            "{} has format {}, this dem reads {FORMAT}\n  fix: resume it with the dem that wrote it, or run the scenario again",
            path.display(),
            file.format
        )));
    }
    let mut world = file.world;
    world.particles.repair_ids();
    world.check_consistent().map_err(|e| {
        bad(format!(
            "{}: field `world.{e}`: the file is damaged or was edited\n  fix: resume from an unedited restart.json, or run the scenario again",
            path.display()
        ))
    })?;
    let n = world.particles.len();
    world.pairs.repair(n);
    Ok((world, file.experiment))
}
