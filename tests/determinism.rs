//! Same scenario, same results, bit for bit, whatever the number of threads.

use dem::engine::world::{Settings, World};
use dem::io::scenario::generate::{random_disks, Rng};
use dem::model::contact::{ContactLaw, CoulombFriction, FrictionLoad, LudingNormal, NormalModel};
use dem::model::particles::Particles;
use dem::model::walls::{Wall, WallControl, WallLength};
use dem::DVec2;

/// 12 000 disks (enough that every parallel loop splits), Luding with cohesion and friction,
/// gravity, a stress-controlled lid, random velocities.
fn scene() -> World {
    scene_with(ContactLaw {
        normal: NormalModel::Luding(LudingNormal::new(5e4, 1e5, 2e4, 0.1, Some(0.05))),
        friction: Some(crate::support::coulomb(2e4, 0.5, 0.4)),
    })
}

/// The scene of [`scene`] with another contact law.
fn scene_with(law: ContactLaw) -> World {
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
        integrator: Default::default(),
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
fn one_two_and_three_threads_give_bit_identical_results() {
    // On several threads each sweeps its own range of blocks and takes blocks from the others'
    // when done (`block_pass`): three threads over six blocks put a range boundary between
    // every other pair of blocks.
    let a = run_with_threads(1);
    let b = run_with_threads(2);
    let c = run_with_threads(3);
    assert!(
        a.contact_count() > 100,
        "the scene has contacts ({})",
        a.contact_count()
    );
    assert!(a.neighbour_builds > 1, "the neighbour list was rebuilt");
    // Both sweep kick, drift and pair forces block by block on most steps (the sweep against
    // the separate passes: the next test).
    assert!(
        a.swept_steps > 1000 && b.swept_steps == a.swept_steps,
        "one thread swept {} steps, two {} of 1500",
        a.swept_steps,
        b.swept_steps
    );
    let bits = crate::support::state_bits;
    assert!(bits(&a) == bits(&b), "1 and 2 threads differ");
    assert!(bits(&a) == bits(&c), "1 and 3 threads differ");
    assert_eq!(a.pairs.history, b.pairs.history);
    assert_eq!(a.pairs.history, c.pairs.history);
}

#[test]
fn a_run_of_many_steps_equals_as_many_single_steps_bit_for_bit() {
    // `World::run` applies one step's second half kick and the next one's first in one pass,
    // and sweeps kick, drift and pair forces block by block on the steps that need no
    // neighbour rebuild; `World::step` does each stage over all particles in turn.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (a, b, builds) = pool.install(|| {
        let mut a = scene();
        let mut b = a.clone();
        let builds = a.neighbour_builds;
        a.run(1200).unwrap();
        for _ in 0..1200 {
            b.step().unwrap();
        }
        (a, b, builds)
    });
    assert!(
        a.neighbour_builds > builds,
        "the run rebuilt its neighbour list"
    );
    assert_eq!(a.neighbour_builds, b.neighbour_builds, "at the same steps");
    assert!(
        a.swept_steps > 1000 && b.swept_steps == 0,
        "the run swept ({} of 1200 steps), single steps did not ({})",
        a.swept_steps,
        b.swept_steps
    );
    let bits = crate::support::state_bits;
    assert!(bits(&a) == bits(&b), "run(1200) and 1200 × step() differ");
    assert_eq!(a.pairs.history, b.pairs.history);
}

#[test]
fn every_encoding_of_the_pair_loop_and_the_kick_gives_bit_identical_results() {
    // The AVX2 loop is the scalar loop VEX-encoded; the AVX-512 loop evaluates eight pairs per
    // instruction, and the AVX-512 kick four disks. All use the scalar loops' operations in
    // their order (no fused multiply-adds: one in the AVX-512 drift fails this test), so
    // machines with and without them follow the same trajectories. Each law takes its own
    // path through the vector loop (branch-free forms, or lane by lane for φf and kt = 0).
    use dem::engine::fast::encoding::Encoding;
    use dem::model::contact::LinearNormal;
    let friction = crate::support::coulomb(2e4, 0.5, 0.4);
    let luding = LudingNormal::new(5e4, 1e5, 2e4, 0.1, None);
    let laws = [
        ("Luding, φf, cohesion, friction", scene().law),
        (
            "Luding, cohesion, friction",
            ContactLaw {
                normal: NormalModel::Luding(luding),
                friction: Some(friction),
            },
        ),
        (
            "Luding, frictionless",
            ContactLaw {
                normal: NormalModel::Luding(luding),
                friction: None,
            },
        ),
        (
            "linear, friction on |f_n|",
            ContactLaw {
                normal: NormalModel::Linear(LinearNormal { k: 1e5, gamma: 0.1 }),
                friction: Some(CoulombFriction {
                    load: FrictionLoad::AbsoluteNet,
                    ..friction
                }),
            },
        ),
        (
            "Luding, viscous friction (kt = 0)",
            ContactLaw {
                normal: NormalModel::Luding(luding),
                friction: Some(CoulombFriction {
                    kt: 0.0,
                    ..friction
                }),
            },
        ),
    ];
    // Each world runs the kernels it is given: no process-wide switch, no lock between tests.
    let best = Encoding::best();
    if best == Encoding::Baseline {
        eprintln!("this CPU has neither AVX2 nor AVX-512: only the baseline pair loop exists here");
        return;
    }
    let encodings: Vec<Encoding> = [Encoding::Baseline, Encoding::Avx2, Encoding::Avx512]
        .into_iter()
        .filter(|&e| e <= best)
        .collect();
    for (name, law) in laws {
        let run = |e: Encoding| {
            let mut w = scene_with(law);
            w.kernels = dem::engine::fast::Kernels::at_most(e);
            assert_eq!(w.kernels.encoding, e);
            w.run(600).unwrap();
            w
        };
        let worlds: Vec<World> = encodings.iter().map(|&e| run(e)).collect();
        let a = &worlds[0];
        assert!(a.contact_count() > 100, "{name}: the scene has contacts");
        let bits = crate::support::state_bits;
        for (e, b) in encodings.iter().zip(&worlds).skip(1) {
            assert!(
                bits(a) == bits(b),
                "{name}: {e:?} differs from the baseline"
            );
            assert_eq!(a.pairs.history, b.pairs.history, "{name}: {e:?} history");
        }
    }
}

#[test]
fn a_world_of_many_blocks_without_walls_or_gravity_keeps_its_momentum() {
    // Pairs between blocks leave their j's share for the deferred pass after the parallel
    // loop (or the sweep): a share lost or added twice would show as a change of the total
    // momentum, which only rounding may change here (checked: dropping one share per source
    // block and target changes it by 5 % of Σ m|v|).
    // A jammed packing of six blocks set free: it expands and its disks collide.
    let mut w = dem::experiments::bench::bench_world(
        12_000,
        dem::experiments::bench::BenchLaw::LudingFriction,
    )
    .expect("the benchmark world builds");
    w.walls.clear();
    w.settings.gravity = DVec2::ZERO;
    let mut rng = Rng::new(8);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.1;
    }
    w.rebuild_neighbours();
    let cross = w.pairs.cross_block_fraction() * w.pairs.len() as f64;
    assert!(cross > 500.0, "pairs between blocks ({cross})");
    let momentum = |w: &World| {
        let p = &w.particles;
        let total: DVec2 = p.vel.iter().zip(&p.mass).map(|(v, m)| *v * *m).sum();
        let scale: f64 = p.vel.iter().zip(&p.mass).map(|(v, m)| v.length() * m).sum();
        (total, scale)
    };
    // The stored forces still hold the walls' pushes: one step replaces them.
    w.step().unwrap();
    let (before, scale) = momentum(&w);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| w.run(1500)).unwrap();
    assert!(w.contact_count() > 100, "the disks collide");
    let (after, _) = momentum(&w);
    let drift = (after - before).length() / scale;
    assert!(drift < 1e-13, "momentum changed by {drift:e} of Σ m|v|");
}

#[test]
fn shares_from_several_blocks_reach_their_particle_in_one_order_swept_or_not() {
    // A disk touched by disks of two lower blocks gets both their deferred shares; rounding
    // makes their order visible, so the sweep (which adds the lists as soon as their turn
    // comes, while other blocks are still in their pair loops) and the separate passes must
    // add them in the same fixed order, on one thread or several (four threads over six
    // blocks: ranges of one or two blocks, so many lists reach into ranges above their own).
    let mut w = dem::experiments::bench::bench_world(
        12_000,
        dem::experiments::bench::BenchLaw::LudingFriction,
    )
    .expect("the benchmark world builds");
    stir(&mut w, 5);
    let block = |k: u32| k as usize / dem::engine::blocks::BLOCK;
    let p = &w.particles;
    let mut sources: std::collections::BTreeMap<u32, std::collections::BTreeSet<usize>> =
        Default::default();
    for &[i, j] in &w.pairs.pairs {
        let (a, b) = (i as usize, j as usize);
        let touching = (p.pos[a] - p.pos[b]).length() < p.radius[a] + p.radius[b];
        if touching && block(i) != block(j) {
            sources.entry(j).or_default().insert(block(i));
        }
    }
    let several = sources.values().filter(|s| s.len() >= 2).count();
    assert!(
        several >= 5,
        "disks touched from two lower blocks ({several})"
    );
    let steps = 400;
    let (runs, single) = runs_and_single_steps(&w, steps, [1, 2, 4]);
    let [one, two, four] = runs;
    assert!(
        one.swept_steps > steps / 2 && single.swept_steps == w.swept_steps,
        "the runs swept ({} of {steps} steps), single steps did not",
        one.swept_steps - w.swept_steps
    );
    same_bits_on_1_2_4_threads_and_single_steps(&one, &two, &four, &single);
}

#[test]
fn a_world_where_every_thread_prefetches_its_next_block_gives_bit_identical_results() {
    // From `AHEAD_ON_THREADS_FROM` disks every owner thread's pair loop asks its next block's
    // kick state into L2 while thieves take blocks from the bottom of its range (`block_pass`):
    // the same results, bit for bit, on any number of threads (four on two cores: threads
    // preempted mid-sweep) and as single steps, which do not sweep.
    let n = dem::engine::fast::sweep::AHEAD_ON_THREADS_FROM + 20_000;
    let mut w = dem::experiments::bench::bench_world(
        n,
        dem::experiments::bench::BenchLaw::LudingCohesionFriction,
    )
    .expect("the benchmark world builds");
    assert!(w.particles.len() > dem::engine::fast::sweep::AHEAD_ON_THREADS_FROM);
    stir(&mut w, 9);
    let steps = 60;
    let (runs, single) = runs_and_single_steps(&w, steps, [1, 2, 4]);
    let [one, two, four] = runs;
    assert!(
        two.swept_steps - w.swept_steps > steps / 2,
        "the run swept ({} of {steps} steps)",
        two.swept_steps - w.swept_steps
    );
    same_bits_on_1_2_4_threads_and_single_steps(&one, &two, &four, &single);
    assert_eq!(one.pairs.history, two.pairs.history);
}

/// Asserts that the runs on 1, 2 and 4 threads and the single steps end in the same state, bit
/// for bit.
fn same_bits_on_1_2_4_threads_and_single_steps(
    one: &World,
    two: &World,
    four: &World,
    single: &World,
) {
    let bits = crate::support::state_bits;
    assert!(bits(one) == bits(two), "1 and 2 threads differ");
    assert!(bits(one) == bits(four), "1 and 4 threads differ");
    assert!(bits(two) == bits(single), "run and single steps differ");
}

/// Random velocities of up to 0.05 m/s per component (seed `seed`), and the list rebuilt.
fn stir(w: &mut World, seed: u64) {
    let mut rng = Rng::new(seed);
    for v in &mut w.particles.vel {
        *v = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)) * 0.05;
    }
    w.rebuild_neighbours();
}

/// `w` run for `steps` steps on each of `threads` threads (a copy each), and a copy advanced
/// by as many single steps (which do not sweep) on two threads.
fn runs_and_single_steps<const K: usize>(
    w: &World,
    steps: u64,
    threads: [usize; K],
) -> ([World; K], World) {
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    let runs = threads.map(|t| {
        let mut a = w.clone();
        pool(t).install(|| a.run(steps)).unwrap();
        a
    });
    let mut single = w.clone();
    pool(2)
        .install(|| (0..steps).try_for_each(|_| single.step()))
        .unwrap();
    (runs, single)
}

/// A job's result that counts one run when merged ([`merge_outcomes`] sums the speeds).
fn one_run() -> dem::engine::blocks::SweepOutcome {
    dem::engine::blocks::SweepOutcome {
        max_speed2: 1.0,
        ..Default::default()
    }
}

fn merge_outcomes(
    a: dem::engine::blocks::SweepOutcome,
    b: dem::engine::blocks::SweepOutcome,
) -> dem::engine::blocks::SweepOutcome {
    dem::engine::blocks::SweepOutcome {
        flagged: a.flagged || b.flagged,
        max_speed2: a.max_speed2 + b.max_speed2,
        max_force2: a.max_force2.max(b.max_force2),
    }
}

#[test]
fn a_team_runs_each_published_sweep_once_on_the_caller_and_on_every_helper_that_joins() {
    // `team`: every helper that joins a published job runs it once, and the results come back
    // merged (summed here, so a lost or doubled run shows). The caller waits (up to 10 s) until
    // its three helpers have joined, so here all four run every job.
    use std::sync::atomic::{AtomicUsize, Ordering};
    let main = std::thread::current().id();
    let (calls, this_job) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let job = || {
        calls.fetch_add(1, Ordering::Relaxed);
        this_job.fetch_add(1, Ordering::AcqRel);
        if std::thread::current().id() == main {
            let start = std::time::Instant::now();
            while this_job.load(Ordering::Acquire) < 4 && start.elapsed().as_secs() < 10 {
                std::thread::yield_now();
            }
        }
        one_run()
    };
    let sums = dem::engine::fast::team::with_team(3, || {
        (0..50)
            .map(|_| {
                this_job.store(0, Ordering::Release);
                dem::engine::fast::team::run_on_team(&job, merge_outcomes, 4).map(|o| o.max_speed2)
            })
            .collect::<Vec<_>>()
    });
    assert!(sums.iter().all(|&s| s == Some(4.0)), "{sums:?}");
    assert_eq!(calls.load(Ordering::Relaxed), 200);
    // Without a team, or with a team of another size, the caller is told to run them itself.
    assert!(dem::engine::fast::team::run_on_team(&job, merge_outcomes, 4).is_none());
    assert!(
        dem::engine::fast::team::with_team(1, || dem::engine::fast::team::run_on_team(
            &job,
            merge_outcomes,
            4
        ))
        .is_none()
    );
}

#[test]
fn a_team_merges_exactly_the_runs_of_each_job_when_helpers_join_late_or_not_at_all() {
    // The caller does not wait for helpers that have not joined by the time its own share is
    // done (a helper whose core the kernel gave to another program): whoever ran the job,
    // the merged result counts each run once and the caller's is always in it.
    use std::sync::atomic::{AtomicUsize, Ordering};
    let main = std::thread::current().id();
    let (this_job, caller_share) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let job = || {
        this_job.fetch_add(1, Ordering::AcqRel);
        let share = match std::thread::current().id() == main {
            // The caller's share: 0–400 µs, so that none, some or all helpers join in time.
            true => caller_share.load(Ordering::Relaxed) as u64,
            // A helper: slow enough that the next job is often published before it is back.
            false => 200,
        };
        let start = std::time::Instant::now();
        while start.elapsed() < std::time::Duration::from_micros(share) {
            std::hint::spin_loop();
        }
        one_run()
    };
    let runs = dem::engine::fast::team::with_team(3, || {
        (0..300)
            .map(|k| {
                this_job.store(0, Ordering::Release);
                caller_share.store(k % 5 * 100, Ordering::Relaxed);
                let merged = dem::engine::fast::team::run_on_team(&job, merge_outcomes, 4)
                    .expect("a team of three helpers")
                    .max_speed2;
                (merged, this_job.load(Ordering::Acquire))
            })
            .collect::<Vec<_>>()
    });
    for (k, &(merged, ran)) in runs.iter().enumerate() {
        assert!(
            merged == ran as f64 && (1..=4).contains(&ran),
            "job {k}: merged {merged}, ran {ran} times"
        );
    }
}

#[test]
fn a_team_maps_every_item_once_and_returns_the_results_in_the_items_order() {
    // `team::map` (the neighbour rebuild's parallel passes inside a run): each item is taken
    // by whichever worker comes free, the results come back in the items' order, with a team
    // of helpers (some items slow, so that the helpers take some) and without one.
    use std::sync::atomic::{AtomicUsize, Ordering};
    let main = std::thread::current().id();
    let (calls, by_helpers) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let f = |k: usize| {
        calls.fetch_add(1, Ordering::Relaxed);
        if std::thread::current().id() != main {
            by_helpers.fetch_add(1, Ordering::Relaxed);
        }
        let start = std::time::Instant::now();
        while start.elapsed() < std::time::Duration::from_micros(50 * (k % 3) as u64) {
            std::hint::spin_loop();
        }
        vec![k; k % 4]
    };
    let expected: Vec<Vec<usize>> = (0..200).map(|k| vec![k; k % 4]).collect();
    let mapped = dem::engine::fast::team::with_team(2, || {
        (0..20)
            .map(|_| dem::engine::fast::team::map((0..200).collect(), f))
            .collect::<Vec<_>>()
    });
    assert!(mapped.iter().all(|m| *m == expected));
    assert_eq!(calls.load(Ordering::Relaxed), 20 * 200, "each item once");
    assert!(
        by_helpers.load(Ordering::Relaxed) > 0,
        "the helpers took some of 4000 items"
    );
    // Without a team: rayon's threads or this one, the same results.
    assert_eq!(
        dem::engine::fast::team::map((0..200).collect(), f),
        expected
    );
    let empty: Vec<Vec<usize>> =
        dem::engine::fast::team::with_team(1, || dem::engine::fast::team::map(Vec::new(), f));
    assert!(empty.is_empty());
}

#[test]
fn a_panic_on_a_helper_reaches_the_caller_and_ends_the_run() {
    // (The caller waits, up to 10 s, until the helper has joined: one that has not joined by
    // the end of the caller's share skips the job.)
    use std::sync::atomic::{AtomicBool, Ordering};
    let main = std::thread::current().id();
    let joined = AtomicBool::new(false);
    let job = || {
        if std::thread::current().id() != main {
            joined.store(true, Ordering::Release);
            panic!("a helper's sweep failed");
        }
        let start = std::time::Instant::now();
        while !joined.load(Ordering::Acquire) && start.elapsed().as_secs() < 10 {
            std::thread::yield_now();
        }
        dem::engine::blocks::SweepOutcome::default()
    };
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        dem::engine::fast::team::with_team(1, || {
            dem::engine::fast::team::run_on_team(&job, merge_outcomes, 2)
        })
    }));
    let message = caught
        .expect_err("the helper's panic is raised on the caller")
        .downcast::<&str>()
        .map(|m| m.to_string())
        .unwrap_or_default();
    assert_eq!(message, "a helper's sweep failed");
}

#[test]
fn the_predicted_scheme_gives_bit_identical_results_on_any_thread_count_and_in_single_steps() {
    // Its own pair loop adds in the reference order and applies the located switches' impulses
    // list by list in block order, so neither the split over threads nor the joined kicks of
    // `run` may change a bit. 12 000 Luding disks with cohesion, friction, gravity and a
    // stress-controlled lid: every kind of switch happens.
    let mut w = scene();
    w.settings.integrator = dem::model::timestep::Integrator::Predicted;
    let mut plain = scene();
    let ([one, two, four], single) = runs_and_single_steps(&w, 300, [1, 2, 4]);
    same_bits_on_1_2_4_threads_and_single_steps(&one, &two, &four, &single);
    assert_eq!(one.pairs.history, two.pairs.history);
    assert!(one.swept_steps == 0, "the predicted scheme never sweeps");
    // It is another scheme: the same 300 steps under velocity Verlet end elsewhere.
    plain.run(300).unwrap();
    let bits = crate::support::state_bits;
    assert!(
        bits(&plain) != bits(&one),
        "the predicted scheme ran velocity Verlet"
    );
}
