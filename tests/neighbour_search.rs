//! The cell-list neighbour search finds exactly the pairs a brute-force search finds, and the
//! Verlet list never misses a contact.

use dem::neighbours::{candidate_pairs, candidate_pairs_brute_force};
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
    use dem::bench::{bench_world, BenchLaw};
    let mut w = bench_world(1950, BenchLaw::LudingFriction);
    // Shake it: give every particle a random velocity so the list must be rebuilt.
    let mut rng = dem::scenario::generate::Rng::new(5);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.5;
    }
    let builds = w.neighbour_builds;
    for _ in 0..20 {
        w.run(100).unwrap();
        let p = &w.particles;
        let touching = candidate_pairs(&p.pos, &p.radius, 0.0);
        let listed: Vec<[u32; 2]> = w
            .pairs
            .pairs
            .iter()
            .zip(&w.outcomes())
            .filter(|(_, o)| o.overlap > 0.0)
            .map(|(p, _)| *p)
            .collect();
        assert_eq!(listed, touching);
    }
    assert!(
        w.neighbour_builds > builds,
        "the list was rebuilt during the test"
    );
}
