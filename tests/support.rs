//! Small builders shared by the tests.

use dem::engine::world::{Settings, World};
use dem::model::contact::{
    ContactLaw, CoulombFriction, FrictionLoad, LinearNormal, LudingNormal, NormalModel,
};
use dem::model::walls::Wall;
use dem::DVec2;

pub fn linear(k: f64, gamma: f64) -> ContactLaw {
    ContactLaw {
        normal: NormalModel::Linear(LinearNormal { k, gamma }),
        friction: None,
    }
}

pub fn luding(k1: f64, k2: f64, kc: f64, gamma: f64, phi_f: Option<f64>) -> ContactLaw {
    ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(k1, k2, kc, gamma, phi_f)),
        friction: None,
    }
}

pub fn with_friction(mut law: ContactLaw, kt: f64, mu_s: f64, mu_d: f64) -> ContactLaw {
    law.friction = Some(CoulombFriction {
        gamma_t: 0.0,
        ..coulomb(kt, mu_s, mu_d)
    });
    law
}

/// Coulomb friction bounded by f^n + kc·δ with a small tangential dashpot (γt = 0.01 kg/s).
pub fn coulomb(kt: f64, mu_s: f64, mu_d: f64) -> CoulombFriction {
    CoulombFriction {
        kt,
        gamma_t: 0.01,
        mu_s,
        mu_d,
        load: FrictionLoad::NetPlusAdhesion,
    }
}

pub fn settings(dt: f64) -> Settings {
    Settings {
        dt,
        gravity: DVec2::ZERO,
        skin: 0.05,
        max_overlap: 0.5,
        suggested_dt: dt / 2.0,
        integrator: Default::default(),
    }
}

/// Two disks of radius `a` and mass `m` approaching head-on along x with relative speed `v0`,
/// just out of contact.
pub fn head_on(a: f64, m: f64, v0: f64, law: ContactLaw, dt: f64) -> World {
    // The study's scene, with this file's overlap limit and suggested step.
    let mut w = dem::experiments::study::accuracy::head_on(a, m, v0, law, dt);
    w.settings.max_overlap = settings(dt).max_overlap;
    w.settings.suggested_dt = settings(dt).suggested_dt;
    w
}

/// The `dem` program the tests run.
pub fn dem() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_dem"))
}

/// Sends Ctrl-C (SIGINT) to a child process.
pub fn interrupt(child: &std::process::Child) {
    let status = std::process::Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(status.success());
}

/// Steps a two-body collision until the pair separates; returns (contact duration, restitution
/// = −v_rel,out/v_rel,in, largest overlap).
pub fn collide(world: &mut World) -> (f64, f64, f64) {
    let v_in = (world.particles.vel[0] - world.particles.vel[1]).x;
    let mut t_start = None;
    let mut max_overlap: f64 = 0.0;
    for _ in 0..100_000_000u64 {
        world.step().expect("collision runs");
        let delta = world.outcomes().first().map_or(0.0, |o| o.overlap);
        match (t_start, delta > 0.0) {
            (None, true) => t_start = Some(world.time - world.settings.dt),
            (Some(t0), false) => {
                let v_out = (world.particles.vel[0] - world.particles.vel[1]).x;
                return (
                    world.time - world.settings.dt - t0,
                    -v_out / v_in,
                    max_overlap,
                );
            }
            _ => {}
        }
        max_overlap = max_overlap.max(delta);
    }
    panic!("the collision did not end");
}

/// A disk resting on a floor (wall through the origin, normal +y).
pub fn floor(law: ContactLaw) -> Wall {
    Wall::new("floor", DVec2::ZERO, DVec2::Y, law)
}

pub fn rel_err(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Every number of the dynamic state as bits: positions, velocities, angles, the walls (motion,
/// force, virial), clock.
pub fn state_bits(w: &World) -> Vec<u64> {
    let p = &w.particles;
    (0..p.len())
        .flat_map(|i| {
            [
                p.pos[i].x, p.pos[i].y, p.vel[i].x, p.vel[i].y, p.omega[i], p.angle[i],
            ]
        })
        .chain(
            w.walls
                .iter()
                .flat_map(|w| [w.offset, w.velocity, w.force.x, w.force.y])
                .chain(w.walls.iter().flat_map(|w| w.virial)),
        )
        .chain([w.time, w.work_in])
        .map(f64::to_bits)
        .collect()
}
