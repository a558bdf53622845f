//! The benchmark scene: a dense, jammed packing of polydisperse disks (radii 0.5–1.5 mm, area
//! fraction ≈ 0.85, k2 = 1e5 N/m, μ = 0.5, Δt = 2e-7 s), and its timing in ns per
//! particle-step. Used by `dem bench` and `benches/step.rs`.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use glam::DVec2;

use crate::engine::world::{Settings, World};
use crate::experiments::prepare;
use crate::io::scenario::generate;
use crate::model::contact::{
    ContactLaw, CoulombFriction, FrictionLoad, LinearNormal, LudingNormal, NormalModel,
};
use crate::model::particles::Particles;
use crate::model::walls::box_walls;

/// Time step of the benchmark, s.
pub const DT: f64 = 2e-7;
/// Areal density, kg/m² (the paper's 1950 disks weigh ≈ 0.02 kg).
pub const DENSITY: f64 = 3.0;
/// Radius range, m.
pub const RADII: [f64; 2] = [0.5e-3, 1.5e-3];
/// Area fraction of the packing.
pub const AREA_FRACTION: f64 = 0.85;
/// Largest tile prepared by compression; larger packings are tiled from it.
const MAX_TILE: usize = 4000;

/// Which contact law the benchmark runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchLaw {
    /// Luding's law (k1 = k2/2, k2 = 1e5 N/m, γn = 0.1 kg/s) with friction μ = 0.5, kt = 0.2·k2.
    LudingFriction,
    /// Luding's law with cohesion kc = 0.5·k2 and friction μ = 0.5.
    LudingCohesionFriction,
    /// Linear spring k = 1e5 N/m with friction μ = 0.5 (LAMMPS gran/hooke/history's model).
    LinearFriction,
    /// Linear spring, frictionless, cohesionless: the cheapest scene.
    LinearFrictionless,
}

impl BenchLaw {
    /// The contact law.
    pub fn law(self) -> ContactLaw {
        let friction = Some(CoulombFriction {
            kt: 2e4,
            gamma_t: 0.0,
            mu_s: 0.5,
            mu_d: 0.5,
            load: FrictionLoad::NetPlusAdhesion,
        });
        let luding = |kc| NormalModel::Luding(LudingNormal::new(5e4, 1e5, kc, 0.1, None));
        let linear = NormalModel::Linear(LinearNormal { k: 1e5, gamma: 0.1 });
        match self {
            BenchLaw::LudingFriction => ContactLaw {
                normal: luding(0.0),
                friction,
            },
            BenchLaw::LudingCohesionFriction => ContactLaw {
                normal: luding(5e4),
                friction,
            },
            BenchLaw::LinearFriction => ContactLaw {
                normal: linear,
                friction,
            },
            BenchLaw::LinearFrictionless => ContactLaw {
                normal: linear,
                friction: None,
            },
        }
    }
}

fn settings() -> Settings {
    Settings {
        dt: DT,
        gravity: DVec2::ZERO,
        skin: 0.3 * RADII[0],
        max_overlap: 0.2,
        suggested_dt: DT / 2.0,
        integrator: Default::default(),
    }
}

/// A jammed packing of `n` disks in a box, returned with the box size (m). Packings up to
/// 4000 disks are made by the paper's preparation (frictionless isotropic compression at
/// p = 100 N/m until relaxed); larger ones tile such a packing. The result is cached in the
/// system's temporary folder (it costs some seconds to make). Fails for `n` = 0, and names the
/// size if its preparation does not relax.
pub fn jammed_packing(
    n: usize,
    seed: u64,
    stop: &AtomicBool,
) -> anyhow::Result<(Particles, DVec2)> {
    anyhow::ensure!(
        n > 0,
        "a benchmark packing needs at least one disk (got --n 0): give --n 1 or more"
    );
    if n <= MAX_TILE {
        return compressed_tile(n, seed, stop);
    }
    let k = (n as f64 / 2000.0).sqrt().ceil() as usize;
    let tile_n = (n as f64 / (k * k) as f64).round() as usize;
    let (tile, size) = compressed_tile(tile_n, seed, stop)?;
    let mut out = Particles::default();
    for ty in 0..k {
        for tx in 0..k {
            let shift = DVec2::new(tx as f64 * size.x, ty as f64 * size.y);
            for i in 0..tile.len() {
                out.push(
                    tile.pos[i] + shift,
                    tile.vel[i],
                    tile.omega[i],
                    tile.radius[i],
                    tile.mass[i],
                );
            }
        }
    }
    Ok((out, size * k as f64))
}

/// Area fractions at which the disks are placed before the compression, the first that holds
/// them all: 0.38, the packing every size above a few hundred disks gets; random sequential
/// addition into the small boxes of some small `n` (a few tens of disks, the last ones large)
/// runs out of room there, and those start looser.
const PLACEMENT_FRACTIONS: [f64; 5] = [0.38, 0.34, 0.30, 0.26, 0.22];

fn compressed_tile(n: usize, seed: u64, stop: &AtomicBool) -> anyhow::Result<(Particles, DVec2)> {
    let cache = std::env::temp_dir().join(format!("dem-bench-packing-{n}-{seed}-v7.csv"));
    if let Some(found) = read_cache(&cache) {
        return Ok(found);
    }
    let mean_a2 = (RADII[0] * RADII[0] + RADII[0] * RADII[1] + RADII[1] * RADII[1]) / 3.0;
    let placed = PLACEMENT_FRACTIONS.iter().find_map(|&fraction| {
        let side = (n as f64 * std::f64::consts::PI * mean_a2 / fraction).sqrt();
        let lo_hi = (DVec2::ZERO, DVec2::splat(side));
        let disks = generate::random_disks(n, RADII[0], RADII[1], lo_hi.0, lo_hi.1, seed);
        disks.ok().map(|d| (side, d))
    });
    let Some((side, (pos, rad))) = placed else {
        anyhow::bail!(
            "could not place {n} disks for the benchmark packing at area fraction {} or less: \
             give another --n",
            PLACEMENT_FRACTIONS[PLACEMENT_FRACTIONS.len() - 1]
        );
    };
    let mut p = Particles::default();
    for (x, a) in pos.into_iter().zip(rad) {
        p.push(
            x,
            DVec2::ZERO,
            0.0,
            a,
            DENSITY * std::f64::consts::PI * a * a,
        );
    }
    // Frictionless, cohesionless compression at p = 100 N/m (area fraction ≈ 0.85, as the
    // paper's preparation): the right and top walls held at p from the start, with a damping
    // that caps their closing speed at 0.5 m/s. Walls at p push with at most p·L whatever is in
    // front of them; driven walls (2 m/s, as the biaxial preparation of 1950 disks) pushed the
    // disks of larger tiles ahead of them to 5 m/s, and a light damping (terminal speed 2 m/s)
    // let the walls crash in at 1.2 m/s: both beyond the overlap limit for some tile sizes.
    let (pressure, closing_speed) = (100.0, 0.5);
    let law = ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(5e4, 1e5, 0.0, 0.1, None)),
        friction: None,
    };
    let (walls, roles) = box_walls(DVec2::ZERO, DVec2::splat(side), law);
    let mut world = World::new(p, walls, law, settings());
    let compression = prepare::Compression {
        pressure,
        wall_mass: 1e-3,
        wall_damping: pressure * side / closing_speed,
        fast_speed: 0.0,
        switch_fraction: 0.0,
        kinetic_ratio: 1e-2,
        stress_tolerance: 0.02,
        check_every: 2_000,
        max_steps: 2_000_000,
    };
    let relaxed = prepare::compress_box(
        &mut world,
        roles,
        &compression,
        &mut crate::watch::Unwatched,
        stop,
    )
    .map_err(|d| anyhow::anyhow!("the benchmark packing of {n} disks blew up: {d}"))?;
    if relaxed.interrupted {
        return Err(crate::engine::diagnostics::Interrupted.into());
    }
    anyhow::ensure!(
        relaxed.converged,
        "the benchmark packing of {n} disks did not relax in {} steps (kinetic ratio {:e}): \
         give another --n",
        relaxed.steps,
        relaxed.kinetic_ratio
    );
    let s = roles.corners(&world.walls).1;
    // Always hand out the packing as the cache holds it (positions, radii, masses; at rest), so
    // a fresh and a cached packing are the same.
    let p = &world.particles;
    let mut rest = Particles::default();
    for i in 0..p.len() {
        rest.push(p.pos[i], DVec2::ZERO, 0.0, p.radius[i], p.mass[i]);
    }
    write_cache(&cache, &rest, s);
    Ok((rest, s))
}

fn read_cache(path: &std::path::Path) -> Option<(Particles, DVec2)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let numbers = |l: &str| -> Option<Vec<f64>> { l.split(',').map(|v| v.parse().ok()).collect() };
    // A cache that does not read as one (another version's, a damaged one) is made anew.
    let head = numbers(lines.next()?).filter(|h| h.len() == 2)?;
    let mut p = Particles::default();
    for l in lines {
        let v = numbers(l).filter(|v| v.len() == 4)?;
        p.push(DVec2::new(v[0], v[1]), DVec2::ZERO, 0.0, v[2], v[3]);
    }
    Some((p, DVec2::new(head[0], head[1])))
}

fn packing_text(p: &Particles, size: DVec2) -> String {
    let mut s = format!("{:e},{:e}\n", size.x, size.y);
    for i in 0..p.len() {
        s += &format!(
            "{:e},{:e},{:e},{:e}\n",
            p.pos[i].x, p.pos[i].y, p.radius[i], p.mass[i]
        );
    }
    s
}

fn write_cache(path: &std::path::Path, p: &Particles, size: DVec2) {
    let s = packing_text(p, size);
    let tmp = path.with_extension("tmp");
    if std::fs::write(&tmp, s).is_ok() {
        let _ = std::fs::rename(tmp, path);
    }
}

/// Writes the jammed packing of `n` disks that [`bench_world`] steps (tiles included) to `path`:
/// a first line `width,height` (m), then one line `x,y,radius,mass` (m, m, m, kg) per disk. The
/// LAMMPS comparison (`benches/lammps/compare.py`) reads it, so both codes run the same disks.
pub fn write_packing(n: usize, path: &std::path::Path, stop: &AtomicBool) -> anyhow::Result<()> {
    use anyhow::Context;
    let (p, size) = jammed_packing(n, 1, stop)?;
    std::fs::write(path, packing_text(&p, size)).with_context(|| {
        format!(
            "could not write the packing to {} (--packing-out): give a path in a writable folder",
            path.display()
        )
    })
}

/// The benchmark world: the jammed packing of `n` disks between fixed walls, with `law`
/// (errors as [`jammed_packing`]).
pub fn bench_world(n: usize, law: BenchLaw) -> anyhow::Result<World> {
    bench_world_until(n, law, &crate::engine::diagnostics::NEVER)
}

/// [`bench_world`], its preparation (when the packing is not cached) ended early with the error
/// [`crate::engine::diagnostics::Interrupted`] when `stop` is set.
pub fn bench_world_until(n: usize, law: BenchLaw, stop: &AtomicBool) -> anyhow::Result<World> {
    let (p, size) = jammed_packing(n, 1, stop)?;
    let law = law.law();
    Ok(World::new(
        p,
        box_walls(DVec2::ZERO, size, law).0,
        law,
        settings(),
    ))
}

/// Result of one timing.
#[derive(Clone, Debug)]
pub struct Timing {
    /// Particles.
    pub particles: usize,
    /// Steps timed.
    pub steps: u64,
    /// Threads used.
    pub threads: usize,
    /// Wall time per particle-step, ns (the fastest of the repeats).
    pub ns_per_particle_step: f64,
    /// Median over the repeats, ns.
    pub ns_median: f64,
    /// Touching pairs per particle at the end (half the coordination number).
    pub contacts_per_particle: f64,
    /// Neighbour-list builds during the timing (per run).
    pub neighbour_builds: u64,
    /// Wall time of one neighbour-list build, ns per particle (the mean over the timed runs'
    /// builds; NaN when there was none): a build costs about this over the step's cost in
    /// steps.
    pub ns_per_particle_rebuild: f64,
}

/// Times `repeat` consecutive runs of `steps` steps (after `steps/10` warm-up steps) and reports
/// the fastest as `ns_per_particle_step` and the median as `ns_median`: on a shared machine the
/// fastest run is the one least disturbed by other work, the median says how much there was.
/// A run that blows up (a defect: the scene is stable) ends it with the diagnosis.
pub fn time_steps_repeated(
    world: &mut World,
    steps: u64,
    repeat: usize,
    watch: &mut dyn crate::watch::Monitor,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<Timing> {
    let n = world.particles.len();
    let blew_up = |d: crate::engine::diagnostics::Diagnosis| {
        anyhow::anyhow!(
            "the benchmark scene of {n} disks blew up (a defect: please report it): {d}"
        )
    };
    if world.run_until(steps / 10, stop).map_err(blew_up)? < steps / 10 {
        return Err(crate::engine::diagnostics::Interrupted.into());
    }
    let (builds, build_seconds) = (world.neighbour_builds, world.neighbour_build_seconds);
    let context = crate::watch::Context {
        phase: crate::watch::Phase::Run,
        reference: None,
    };
    let per = |secs: f64| secs * 1e9 / (steps as f64 * n as f64);
    let mut times: Vec<f64> = (0..repeat.max(1))
        .map(|_| {
            let start = Instant::now();
            if !crate::watch::run(world, steps, watch, &context, stop).map_err(blew_up)? {
                return Err(crate::engine::diagnostics::Interrupted.into());
            }
            Ok(start.elapsed().as_secs_f64())
        })
        .collect::<anyhow::Result<_>>()?;
    times.sort_by(f64::total_cmp);
    let timed_builds = world.neighbour_builds - builds;
    let seconds_per_build = (world.neighbour_build_seconds - build_seconds) / timed_builds as f64;
    Ok(Timing {
        particles: n,
        steps,
        threads: rayon::current_num_threads(),
        ns_per_particle_step: per(times[0]),
        ns_median: per(times[times.len() / 2]),
        contacts_per_particle: world.contact_count() as f64 / n as f64,
        neighbour_builds: timed_builds / times.len() as u64,
        ns_per_particle_rebuild: seconds_per_build * 1e9 / n as f64,
    })
}
