//! Criterion benchmarks of one time step and of one neighbour rebuild on the jammed benchmark
//! packing (see `dem bench` for the ns-per-particle-step table).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem::experiments::bench::{bench_world, BenchLaw};

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(20);
    for (n, law) in [
        (1950, BenchLaw::LudingFriction),
        (1950, BenchLaw::LinearFrictionless),
        (50_000, BenchLaw::LudingFriction),
    ] {
        let mut world = bench_world(n, law).expect("the benchmark world builds");
        world.run(200).unwrap();
        group.throughput(Throughput::Elements(world.particles.len() as u64));
        group.bench_function(format!("{law:?}/{n}"), |b| b.iter(|| world.step().unwrap()));
    }
    group.finish();
}

/// One neighbour rebuild (candidate search, carry of histories, wall candidates) on the jammed
/// packing, outside a run (so on rayon's threads): `dem bench` prints what the rebuilds inside
/// the timed runs cost (`rebuild ns/p`).
fn rebuild(c: &mut Criterion) {
    let mut group = c.benchmark_group("rebuild");
    group.sample_size(20);
    for n in [1950, 50_000] {
        let mut world =
            bench_world(n, BenchLaw::LudingFriction).expect("the benchmark world builds");
        world.run(200).unwrap();
        group.throughput(Throughput::Elements(world.particles.len() as u64));
        group.bench_function(format!("LudingFriction/{n}"), |b| {
            b.iter(|| world.rebuild_neighbours())
        });
    }
    group.finish();
}

criterion_group!(benches, step, rebuild);
criterion_main!(benches);
