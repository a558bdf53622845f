//! Same scenario, same results, bit for bit, whatever the number of threads.

use dem::contact::{ContactLaw, CoulombFriction, FrictionLoad, LudingNormal, NormalModel};
use dem::particles::Particles;
use dem::scenario::generate::{random_disks, Rng};
use dem::walls::{Wall, WallControl, WallLength};
use dem::world::{Settings, World};
use dem::DVec2;

/// 12 000 disks (enough that every parallel loop splits), Luding with cohesion and friction,
/// gravity, a stress-controlled lid, random velocities.
fn scene() -> World {
    let side = 0.35;
    let (pos, rad) =
        random_disks(12_000, 0.5e-3, 1.5e-3, DVec2::ZERO, DVec2::splat(side), 11).unwrap();
    let mut rng = Rng::new(3);
    let mut p = Particles::default();
    for (x, a) in pos.into_iter().zip(rad) {
        let v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        p.push(
            x,
            v,
            rng.range(-100.0, 100.0),
            a,
            3.0 * std::f64::consts::PI * a * a,
        );
    }
    let law = ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(5e4, 1e5, 2e4, 0.1, Some(0.05))),
        friction: Some(CoulombFriction {
            kt: 2e4,
            gamma_t: 0.01,
            mu_s: 0.5,
            mu_d: 0.4,
            load: FrictionLoad::NetPlusAdhesion,
        }),
    };
    let walls = vec![
        Wall::new("left", DVec2::ZERO, DVec2::X, law),
        Wall::new("right", DVec2::new(side, 0.0), -DVec2::X, law),
        Wall::new("bottom", DVec2::ZERO, DVec2::Y, law),
        Wall::new("top", DVec2::new(0.0, side), -DVec2::Y, law).with_control(WallControl::Stress {
            pressure: 50.0,
            mass: 1e-2,
            damping: 1.0,
            length: WallLength::Between(0, 1),
        }),
    ];
    let settings = Settings {
        dt: 2e-7,
        gravity: DVec2::new(0.0, -9.81),
        skin: 0.15e-3,
        max_overlap: 0.2,
        suggested_dt: 1e-7,
    };
    World::new(p, walls, law, settings)
}

fn run_with_threads(threads: usize) -> World {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut w = scene();
        w.run(1500).unwrap();
        w
    })
}

#[test]
fn one_and_two_threads_give_bit_identical_results() {
    let a = run_with_threads(1);
    let b = run_with_threads(2);
    assert!(
        a.contact_count() > 100,
        "the scene has contacts ({})",
        a.contact_count()
    );
    assert!(a.neighbour_builds > 1, "the neighbour list was rebuilt");
    let bits = crate::support::state_bits;
    assert!(bits(&a) == bits(&b), "1 and 2 threads differ");
    assert_eq!(a.pairs.history, b.pairs.history);
}

#[test]
fn a_run_of_many_steps_equals_as_many_single_steps_bit_for_bit() {
    // `World::run` applies one step's second half kick and the next one's first in one pass.
    let mut a = scene();
    let mut b = a.clone();
    a.run(300).unwrap();
    for _ in 0..300 {
        b.step().unwrap();
    }
    let bits = crate::support::state_bits;
    assert!(bits(&a) == bits(&b), "run(300) and 300 × step() differ");
}

#[test]
fn the_avx2_and_baseline_pair_loops_give_bit_identical_results() {
    // The AVX2 copy is only a different encoding of the same operations (no fused
    // multiply-adds), so a machine with AVX2 and one without follow the same trajectories.
    use dem::forces::Encoding;
    Encoding::set_baseline(false);
    if Encoding::current() != Encoding::Avx2 {
        eprintln!("this CPU has no AVX2: only the baseline pair loop exists here");
        return;
    }
    let run = |baseline: bool| {
        Encoding::set_baseline(baseline);
        let mut w = scene();
        let used = Encoding::current();
        w.run(600).unwrap();
        (w, used)
    };
    let (a, used_a) = run(true);
    let (b, used_b) = run(false);
    Encoding::set_baseline(false);
    assert_eq!((used_a, used_b), (Encoding::Baseline, Encoding::Avx2));
    assert!(a.contact_count() > 100, "the scene has contacts");
    let bits = crate::support::state_bits;
    assert!(bits(&a) == bits(&b), "the two encodings differ");
    assert_eq!(a.pairs.history, b.pairs.history);
}
