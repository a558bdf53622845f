//! Restart files: a run stopped and resumed continues bit-identically.

use dem::engine::world::World;
use dem::experiments::bench::{bench_world, BenchLaw};
use dem::io::scenario::generate::Rng;
use dem::model::walls::{WallControl, WallLength};
use dem::DVec2;

/// The jammed benchmark packing, cohesive and frictional, with random velocities, a cosine
/// top wall and a stress-controlled right wall.
fn scene(n: usize) -> World {
    let mut w =
        bench_world(n, BenchLaw::LudingCohesionFriction).expect("the benchmark world builds");
    let mut rng = Rng::new(9);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.2;
    }
    w.set_wall_control(
        1,
        WallControl::Stress {
            pressure: 100.0,
            mass: 1e-3,
            damping: 5.0,
            length: WallLength::Between(2, 3),
        },
    );
    w.set_wall_control(
        3,
        WallControl::Cosine {
            travel: 0.01,
            period: 0.05,
            start: 0.0,
        },
    );
    w
}

#[test]
fn a_run_resumed_from_a_restart_file_continues_bit_identically() {
    resumes_bit_identically(1950, "small");
}

#[test]
fn a_large_reordered_world_resumes_bit_identically() {
    // 6000 disks: three blocks of the pair loop, reordered along space at the first build, so
    // the file carries particle ids, the locality state and renumbered pairs.
    resumes_bit_identically(6000, "large");
}

fn resumes_bit_identically(n: usize, name: &str) {
    let mut whole = scene(n);
    whole.run(3000).unwrap();
    let mut first = scene(n);
    first.run(1500).unwrap();
    if n > dem::engine::blocks::BLOCK {
        assert!(first.locality().reorders >= 1 && !first.particles.in_input_order());
    }
    let path = std::env::temp_dir().join(format!(
        "dem-restart-test-{}-{name}.json",
        std::process::id()
    ));
    dem::io::restart::save(&first, &path).unwrap();
    drop(first);
    let mut resumed = dem::io::restart::load(&path).unwrap();
    resumed.run(1500).unwrap();
    assert!(whole.contact_count() > 100 && whole.neighbour_builds > 1);
    let bits = crate::support::state_bits;
    assert!(bits(&whole) == bits(&resumed), "the resumed run differs");
    assert_eq!(whole.pairs, resumed.pairs);
    let _ = std::fs::remove_file(path);
}
