//! Preparation: isotropic compression of a loose random packing by its walls, without friction
//! or cohesion, until it is relaxed (the paper's §2.3).

use std::sync::atomic::AtomicBool;

use crate::engine::diagnostics::Diagnosis;
use crate::engine::world::World;
use crate::model::walls::{BoxWalls, WallControl, WallLength};
use crate::watch::{self as monitor, Context, Level, Monitor, Phase};

/// Settings of an isotropic compression.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Compression {
    /// External pressure p on the moving walls, N/m.
    pub pressure: f64,
    /// Mass of each moving wall, kg.
    pub wall_mass: f64,
    /// Damping of each moving wall once the pressure takes over, kg/s.
    pub wall_damping: f64,
    /// Stage 1: the right and top walls move in at this speed (m/s) until the area fraction
    /// reaches `switch_fraction`; then stage 2 holds them at the pressure. 0 = no stage 1.
    pub fast_speed: f64,
    /// Area fraction at which stage 1 ends (well below jamming, ≈ 0.84 for these disks).
    pub switch_fraction: f64,
    /// Relaxed when (kinetic + rotational energy) < this × elastic energy (`biaxial.relaxed_kinetic_ratio`, default 1e-2).
    pub kinetic_ratio: f64,
    /// ... and both wall stresses and both normal components of the contact-averaged stress are
    /// within this fraction of p. Default 1e-2.
    pub stress_tolerance: f64,
    /// Steps between checks of the criterion.
    pub check_every: u64,
    /// Give up after this many steps.
    pub max_steps: u64,
}

/// Why a compression ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Relaxed {
    /// Steps it took.
    pub steps: u64,
    /// Whether the relaxation criterion was met (false: `max_steps` reached).
    pub converged: bool,
    /// Kinetic / elastic energy at the end.
    pub kinetic_ratio: f64,
    /// The largest |σ − p|/p of the wall and contact stresses at the end.
    pub stress_error: f64,
    /// True when the stop flag ended it before it relaxed (the walls are fixed where they are).
    pub interrupted: bool,
}

/// Compresses the box of `walls`: left and bottom stay fixed, right and top are held at
/// `c.pressure`. At the end all walls are
/// fixed where they are. The contact law of `world` is used as it is: pass a frictionless,
/// cohesionless law for the paper's preparation. `watch` sees the frames it asks for.
pub fn compress_box(
    world: &mut World,
    walls: BoxWalls,
    c: &Compression,
    watch: &mut dyn Monitor,
    stop: &AtomicBool,
) -> Result<Relaxed, Diagnosis> {
    let context = Context {
        phase: Phase::Preparation,
        reference: None,
    };
    // Stage 1: close in fast through the dilute gas, where nothing resists.
    let mut steps = 0;
    if c.fast_speed > 0.0 {
        let area = world.particles.total_area();
        let fast = WallControl::Velocity {
            velocity: c.fast_speed,
        };
        world.set_wall_control(walls.right, fast.clone());
        world.set_wall_control(walls.top, fast);
        let check = (c.check_every / 10).max(1);
        while area / walls.area(&world.walls) < c.switch_fraction && steps < c.max_steps {
            if !monitor::run(world, check, watch, &context, stop)? {
                return Ok(fixed(world, steps, (f64::NAN, f64::NAN), false, true));
            }
            steps += check;
        }
        world.walls[walls.right].velocity = 0.0;
        world.walls[walls.top].velocity = 0.0;
        watch.event(
            world,
            Level::Info,
            &format!(
                "preparation: area fraction {} reached, walls now held at p = {} N/m",
                c.switch_fraction, c.pressure
            ),
        );
    }
    // Stage 2: the pressure takes over, the damping sets a gentle closing speed.
    let stress = |length| WallControl::Stress {
        pressure: c.pressure,
        mass: c.wall_mass,
        damping: c.wall_damping,
        length,
    };
    world.set_wall_control(
        walls.right,
        stress(WallLength::Between(walls.bottom, walls.top)),
    );
    world.set_wall_control(
        walls.top,
        stress(WallLength::Between(walls.left, walls.right)),
    );
    let (mut ratio, mut stress_error);
    let converged = loop {
        if !monitor::run(world, c.check_every, watch, &context, stop)? {
            return Ok(fixed(world, steps, (f64::NAN, f64::NAN), false, true));
        }
        steps += c.check_every;
        let e = world.energies();
        ratio = (e.kinetic + e.rotational) / e.elastic.max(f64::MIN_POSITIVE);
        // Static equilibrium: the wall stresses equal p, and so does the stress averaged over
        // the box from the contacts (which differs from the walls' while the packing breathes),
        // but for the weight it carries (`overburden`: 0 without gravity).
        let b = crate::measure::box_state::measure_box(world, walls);
        let (wxx, wzz) = overburden(world, walls, b.width * b.height);
        let off = [
            (b.wall_xx, 0.0),
            (b.wall_zz, 0.0),
            (b.stress.xx, wxx),
            (b.stress.zz, wzz),
        ]
        .map(|(v, w)| (v - c.pressure - w).abs());
        stress_error = off.iter().map(|d| d / c.pressure).fold(0.0, f64::max);
        // (v − p − 0) is v − p to the bit: without gravity the test is the one before it.
        let ok_stress = off.iter().all(|&d| d < c.stress_tolerance * c.pressure);
        if ratio < c.kinetic_ratio && ok_stress {
            break true;
        }
        if steps >= c.max_steps {
            break false;
        }
    };
    Ok(fixed(world, steps, (ratio, stress_error), converged, false))
}

/// Fixes every wall where it is and says how the compression ended.
fn fixed(
    world: &mut World,
    steps: u64,
    (ratio, stress_error): (f64, f64),
    converged: bool,
    interrupted: bool,
) -> Relaxed {
    for k in 0..world.walls.len() {
        world.set_wall_control(k, WallControl::Fixed);
        world.walls[k].velocity = 0.0;
    }
    Relaxed {
        steps,
        converged,
        kinetic_ratio: ratio,
        stress_error,
        interrupted,
    }
}

/// What the disks' weight adds to the box-averaged stress in static equilibrium, (xx, zz), N/m.
/// Each disk's forces balance m_i g; summing r_i ⊗ (forces) over the disks turns the contacts
/// into the box's virial and leaves the walls' moments and −Σ m_i r_i ⊗ g. With the stress
/// walls (right, top) at p and the fixed ones (left, bottom) at the origin of the moments,
/// σ̄zz = p − Σ m_i (z_i − z0) g_z / A and σ̄xx = p − Σ m_i (x_i − x0) g_x / A: under g = −9.81 ẑ
/// a column of the paper's 0.02 kg in a box 0.088 m wide carries half its weight per width,
/// about 1.1 N/m, on average (5 % of p = 20 N/m, which the 1 % tolerance would never meet).
fn overburden(world: &World, walls: BoxWalls, area: f64) -> (f64, f64) {
    let g = world.settings.gravity;
    if g == glam::DVec2::ZERO {
        return (0.0, 0.0);
    }
    let origin = glam::DVec2::new(
        world.walls[walls.left].point().x,
        world.walls[walls.bottom].point().y,
    );
    let p = &world.particles;
    let moment = (p.pos.iter().zip(&p.mass))
        .fold(glam::DVec2::ZERO, |m, (r, &mass)| m + mass * (*r - origin));
    (-moment.x * g.x / area, -moment.y * g.y / area)
}
