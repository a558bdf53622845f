//! Restart files: the whole state of a [`World`] (particles, walls and their control, contact
//! history, neighbour list, clock, energy bookkeeping) as JSON. Floating-point numbers are
//! written in their shortest exact form, so a run resumed from a restart continues bit for bit
//! as if it had never stopped.

use std::path::Path;

use anyhow::Context;

use crate::world::World;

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
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Reads a world from a restart file.
pub fn load(path: &Path) -> anyhow::Result<World> {
    Ok(load_with(path)?.0)
}

/// Reads a world and the experiment state saved with it.
pub fn load_with(path: &Path) -> anyhow::Result<(World, Option<serde_json::Value>)> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the restart file {}", path.display()))?;
    let file: RestartFile = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a dem restart file ({FORMAT}); `dem run SCENARIO --out OUT` writes one (OUT/restart.json)",
            path.display()
        )
    })?;
    anyhow::ensure!(
        file.format == FORMAT,
        "{} has format {}, this dem reads {FORMAT}",
        path.display(),
        file.format
    );
    let mut world = file.world;
    let n = world.particles.len();
    world.pairs.repair(n);
    world.particles.repair_ids();
    Ok((world, file.experiment))
}
