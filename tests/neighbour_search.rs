//! The cell-list neighbour search finds exactly the pairs a brute-force search finds, and the
//! Verlet list never misses a contact.

use dem::engine::neighbours::{candidate_pairs, candidate_pairs_brute_force};
use dem::DVec2;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn cell_lists_find_exactly_the_brute_force_pairs(
        points in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.005f64..0.05), 2..400),
        stretch in 0.2f64..5.0,
        skin in 0.0f64..0.02,
    ) {
        let pos: Vec<DVec2> = points.iter().map(|&(x, y, _)| DVec2::new(x * stretch, y)).collect();
        let radius: Vec<f64> = points.iter().map(|p| p.2).collect();
        prop_assert_eq!(candidate_pairs(&pos, &radius, skin), candidate_pairs_brute_force(&pos, &radius, skin));
    }
}

#[test]
fn cell_lists_handle_a_sparse_far_flung_scene() {
    // Two clusters 1 km apart must not allocate a grid of 1 km / 1 mm cells.
    let mut pos = vec![DVec2::ZERO, DVec2::new(1.5e-3, 0.0)];
    pos.push(DVec2::new(1000.0, 1000.0));
    pos.push(DVec2::new(1000.0, 1000.0015));
    let radius = vec![1e-3; 4];
    assert_eq!(candidate_pairs(&pos, &radius, 0.0), vec![[0, 1], [2, 3]]);
}

#[test]
fn the_verlet_list_sees_every_contact_a_fresh_search_would() {
    use dem::experiments::bench::{bench_world, BenchLaw};
    let mut w = bench_world(1950, BenchLaw::LudingFriction).expect("the benchmark world builds");
    // Shake it: give every particle a random velocity so the list must be rebuilt.
    let mut rng = dem::io::scenario::generate::Rng::new(5);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.5;
    }
    let builds = w.neighbour_builds;
    for _ in 0..20 {
        w.run(100).unwrap();
        let p = &w.particles;
        let touching = candidate_pairs(&p.pos, &p.radius, 0.0);
        // The list holds each block's touching pairs first: compare as sorted sets.
        let mut listed: Vec<[u32; 2]> = w
            .pairs
            .pairs
            .iter()
            .zip(&w.outcomes())
            .filter(|(_, o)| o.overlap > 0.0)
            .map(|(p, _)| *p)
            .collect();
        listed.sort_unstable();
        assert_eq!(listed, touching);
    }
    assert!(
        w.neighbour_builds > builds,
        "the list was rebuilt during the test"
    );
}

/// A shaken 6000-disk packing (three blocks of the pair loop) with friction.
fn shaken(seed: u64) -> dem::engine::world::World {
    use dem::experiments::bench::{bench_world, BenchLaw};
    let mut w = bench_world(6000, BenchLaw::LudingFriction).expect("the benchmark world builds");
    let mut rng = dem::io::scenario::generate::Rng::new(seed);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.5;
    }
    w
}

/// Every group of eight pairs that holds a history that is not zero is marked live.
fn assert_live_groups_cover_the_history(w: &dem::engine::world::World) {
    let pl = &w.pairs;
    for b in 0..pl.block_start.len() - 1 {
        let own = &pl.history[pl.block_start[b]..pl.block_start[b + 1]];
        for (g, group) in own.chunks(8).enumerate() {
            if group.iter().any(|h| !h.is_zero()) {
                assert_eq!(pl.live[pl.group_start(b) + g], 1, "block {b} group {g}");
            }
        }
    }
}

#[test]
fn a_rebuild_puts_each_blocks_touching_pairs_first_and_keeps_every_history() {
    use std::collections::HashMap;
    let mut w = shaken(9);
    w.run(300).unwrap();
    let before: HashMap<[u32; 2], _> = w
        .pairs
        .pairs
        .iter()
        .zip(w.pairs.history.iter().zip(&w.pairs.force))
        .map(|(&p, (&h, &f))| (p, (h.unpack(), f)))
        .collect();
    let springs = before
        .values()
        .filter(|(h, _)| h.tangential.xi != 0.0)
        .count();
    assert!(springs > 1000, "a loaded packing ({springs} springs)");
    w.rebuild_neighbours();
    let p = &w.particles;
    let pl = &w.pairs;
    // The same set of pairs as a fresh search, each block's touching ones first, both runs sorted.
    let mut all = pl.pairs.clone();
    all.sort_unstable();
    assert_eq!(all, candidate_pairs(&p.pos, &p.radius, w.settings.skin));
    let touching = |&[i, j]: &[u32; 2]| {
        let (i, j) = (i as usize, j as usize);
        (p.pos[i] - p.pos[j]).length() < p.radius[i] + p.radius[j]
    };
    let mut split_blocks = 0;
    for b in 0..pl.block_start.len() - 1 {
        let own = &pl.pairs[pl.block_start[b]..pl.block_start[b + 1]];
        assert!(own
            .iter()
            .all(|&[i, _]| i as usize / dem::engine::blocks::BLOCK == b));
        let first_apart = own.partition_point(touching);
        let (near, apart) = own.split_at(first_apart);
        assert!(
            apart.iter().all(|pair| !touching(pair)),
            "block {b}: touching first"
        );
        assert!(
            near.is_sorted() && apart.is_sorted(),
            "block {b}: runs sorted"
        );
        split_blocks += (!near.is_empty() && !apart.is_empty()) as usize;
    }
    assert_eq!(split_blocks, 3, "every block has both runs");
    // Every pair kept from the old list kept its history and last force.
    let mut kept = 0;
    for (pair, (h, f)) in pl.pairs.iter().zip(pl.history.iter().zip(&pl.force)) {
        if let Some((h0, f0)) = before.get(pair) {
            assert_eq!((h.unpack(), *f), (*h0, *f0), "pair {pair:?}");
            kept += 1;
        }
    }
    assert!(kept > 10_000, "most pairs stay ({kept})");
    assert_live_groups_cover_the_history(&w);
}

#[test]
fn groups_of_pairs_apart_at_the_build_that_come_into_contact_are_marked_live() {
    // The pair loop reads a group's histories only where it is marked live; contacts that form
    // between two builds among pairs that were apart must mark their group. (The scalar loop
    // marks every group it writes a history in, so the check is about the vector loop, which a
    // world runs by default where the CPU has it.)
    let mut w = shaken(4);
    w.run(200).unwrap();
    w.rebuild_neighbours();
    let p = &w.particles;
    let apart_at_build: Vec<bool> = w
        .pairs
        .pairs
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            (p.pos[i] - p.pos[j]).length() >= p.radius[i] + p.radius[j]
        })
        .collect();
    let builds = w.neighbour_builds;
    let mut formed = 0;
    for _ in 0..400 {
        w.run(1).unwrap();
        if w.neighbour_builds > builds {
            break;
        }
        assert_live_groups_cover_the_history(&w);
        formed = w
            .pairs
            .history
            .iter()
            .zip(&apart_at_build)
            .filter(|(h, &apart)| apart && !h.is_zero())
            .count();
    }
    assert!(
        formed > 20,
        "contacts formed among pairs apart at the build ({formed})"
    );
}
