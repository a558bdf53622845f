//! Large worlds are reordered along space for cache locality: a reorder changes indices only,
//! never the physics, and what users see stays by particle id.

use std::collections::HashMap;

use dem::engine::blocks::BLOCK;
use dem::engine::world::World;
use dem::DVec2;

/// A shaken 6000-disk packing (three blocks of the pair loop) with friction, so contacts have
/// tangential springs and some slide.
fn shaken() -> World {
    use dem::experiments::bench::{bench_world, BenchLaw};
    let mut w = bench_world(6000, BenchLaw::LudingFriction).expect("the benchmark world builds");
    let mut rng = dem::io::scenario::generate::Rng::new(7);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.05;
    }
    w.run(2000).unwrap();
    w
}

/// Every touching pair by the ids of its ends (smaller first): overlap, δmax, the tangential
/// spring ξ (the same whichever end is first: it and the slip both flip with n) and the force
/// on the smaller id.
fn contacts_by_id(w: &World) -> HashMap<(u32, u32), [f64; 5]> {
    let p = &w.particles;
    w.outcomes()
        .iter()
        .zip(&w.pairs.pairs)
        .zip(&w.pairs.history)
        .filter(|((o, _), _)| o.overlap > 0.0)
        .map(|((o, &[i, j]), h)| {
            let (a, b) = (p.id[i as usize], p.id[j as usize]);
            let s = if a < b { 1.0 } else { -1.0 };
            (
                (a.min(b), a.max(b)),
                [
                    o.overlap,
                    h.unpack().delta_max,
                    h.unpack().tangential.xi,
                    s * o.force.x,
                    s * o.force.y,
                ],
            )
        })
        .collect()
}

#[test]
fn reordering_along_space_keeps_every_contact_its_history_and_force() {
    let mut w = shaken();
    let before = contacts_by_id(&w);
    let sliding_springs = before.values().filter(|c| c[2] != 0.0).count();
    assert!(
        before.len() > 5000 && sliding_springs > 1000,
        "a loaded packing"
    );
    // Scramble the order first (so the reorder must move nearly everything), then reorder.
    let n = w.particles.len() as u32;
    let scramble: Vec<u32> = (0..n).map(|k| (k * 7919) % n).collect();
    w.renumber(&scramble);
    assert_eq!(contacts_by_id(&w), before);
    let pos_by_id = w.particles.by_id(&w.particles.pos);
    w.reorder_along_space();
    assert!(!w.particles.in_input_order());
    assert_eq!(w.particles.by_id(&w.particles.pos), pos_by_id);
    assert_eq!(contacts_by_id(&w), before);
}

#[test]
fn a_run_with_a_reorder_in_the_middle_follows_the_same_physics_by_id() {
    // Reordering changes the order of additions in the force sums, so the runs agree to
    // rounding, not bit for bit: positions within 1e-9 of a radius after 2000 steps.
    let mut a = shaken();
    let mut b = a.clone();
    b.reorder_along_space();
    a.run(2000).unwrap();
    b.run(2000).unwrap();
    let (pa, pb) = (
        a.particles.by_id(&a.particles.pos),
        b.particles.by_id(&b.particles.pos),
    );
    let worst = pa
        .iter()
        .zip(&pb)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f64::max);
    assert!(worst < 0.5e-12, "largest difference {worst:e} m");
    assert_eq!(contacts_by_id(&a).len(), contacts_by_id(&b).len());
}

#[test]
fn a_large_world_is_kept_ordered_in_space() {
    // Generated in random order, 6000 disks have most pairs across blocks; the first build
    // reorders them so that only a few per cent are.
    let w = shaken();
    assert!(w.particles.len() > 2 * BLOCK);
    let loc = w.locality();
    assert!(loc.reorders >= 1);
    assert!(loc.now < 0.08, "cross-block pairs: {:.3}", loc.now);
}

#[test]
fn final_csv_lists_particles_by_id() {
    let mut w = shaken();
    w.reorder_along_space();
    let path = std::env::temp_dir().join(format!("dem-locality-{}-final.csv", std::process::id()));
    dem::io::output::write_final(&path, &w).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let pos = w.particles.by_id(&w.particles.pos);
    for (k, line) in text.lines().skip(1).enumerate() {
        let v: Vec<&str> = line.split(',').collect();
        assert_eq!(v[0].parse::<usize>().unwrap(), k);
        assert_eq!(v[1].parse::<f64>().unwrap(), pos[k].x);
    }
    let _ = std::fs::remove_file(path);
}
