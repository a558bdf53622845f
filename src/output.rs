//! CSV outputs: `series.csv` (one row per output interval) and `final.csv` (one row per
//! particle). Every row is flushed when written, so a run that stops for any reason (finished,
//! Ctrl-C, blow-up) leaves complete files.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::world::World;

/// Writer of `series.csv`.
pub struct SeriesWriter {
    out: BufWriter<File>,
}

impl SeriesWriter {
    /// Creates the file and writes the header for the walls of `world`.
    pub fn create(path: &Path, world: &World) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        write!(
            out,
            "step,time,kinetic_energy,rotational_energy,elastic_energy,total_energy,work_in,contacts,wall_contacts,max_overlap_ratio"
        )?;
        for w in &world.walls {
            let n = &w.name;
            write!(out, ",wall_{n}_x,wall_{n}_y,wall_{n}_fx,wall_{n}_fy")?;
        }
        writeln!(out)?;
        out.flush()?;
        Ok(Self { out })
    }

    /// Appends the row of the current state; `energies` from [`World::check_health`].
    pub fn row(&mut self, world: &World, e: &crate::world::Energies) -> std::io::Result<()> {
        let max_ratio = world.worst_pair_overlap().0;
        write!(
            self.out,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e}",
            world.step,
            world.time,
            e.kinetic,
            e.rotational,
            e.elastic,
            e.total(),
            world.work_in,
            world.contact_count(),
            world.wall_contact_count(),
            max_ratio
        )?;
        for w in &world.walls {
            let p = w.point();
            write!(
                self.out,
                ",{:e},{:e},{:e},{:e}",
                p.x, p.y, w.force.x, w.force.y
            )?;
        }
        writeln!(self.out)?;
        self.out.flush()
    }
}

/// Writes `final.csv`: `id,x,y,vx,vy,omega,radius`, one row per particle.
pub fn write_final(path: &Path, world: &World) -> std::io::Result<()> {
    let mut out = BufWriter::new(File::create(path)?);
    writeln!(out, "id,x,y,vx,vy,omega,radius")?;
    let p = &world.particles;
    let mut by_id: Vec<usize> = (0..p.len()).collect();
    by_id.sort_unstable_by_key(|&k| p.id_of(k));
    for i in by_id {
        writeln!(
            out,
            "{},{:e},{:e},{:e},{:e},{:e},{:e}",
            p.id_of(i),
            p.pos[i].x,
            p.pos[i].y,
            p.vel[i].x,
            p.vel[i].y,
            p.omega[i],
            p.radius[i]
        )?;
    }
    out.flush()
}

/// Creates a command's output folder (`--out`), or says which and how to mend it: before the
/// work, so that nothing is computed that cannot be written.
pub fn create_out(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).map_err(|e| {
        anyhow::anyhow!(
            "cannot create {}: {e}\n  fix: give --out a folder that can be written",
            out.display()
        )
    })
}
