//! Criterion benchmark of one time step on the jammed benchmark packing (see `dem bench` for the
//! ns-per-particle-step table).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dem::bench::{bench_world, BenchLaw};

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(20);
    for (n, law) in [
        (1950, BenchLaw::LudingFriction),
        (1950, BenchLaw::LinearFrictionless),
        (50_000, BenchLaw::LudingFriction),
    ] {
        let mut world = bench_world(n, law);
        world.run(200).unwrap();
        group.throughput(Throughput::Elements(world.particles.len() as u64));
        group.bench_function(format!("{law:?}/{n}"), |b| b.iter(|| world.step().unwrap()));
    }
    group.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
