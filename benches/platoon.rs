//! Single-platoon throughput: one N = 16 sinusoidal run (Plexe communication), reported
//! as vehicle-updates per second (one vehicle advanced one control step = one element).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
use vehicles::Configuration;

fn sinusoidal_n16(c: &mut Criterion) {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    // a seeded mix of every follower kind
    let config: Configuration = "-PLGPLGPPLLGGPLG".parse().expect("valid configuration");
    let probe = PlatoonSimulation::new(&setup, &config)
        .expect("valid set-up")
        .run();
    let updates = probe.summary.steps * config.len() as u64;
    let mut group = c.benchmark_group("platoon");
    group.throughput(Throughput::Elements(updates));
    group.bench_function("sinusoidal_n16_plexe", |b| {
        b.iter_batched(
            || PlatoonSimulation::new(&setup, &config).expect("valid set-up"),
            |sim| sim.run().summary.max_total_gap,
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

criterion_group!(benches, sinusoidal_n16);
criterion_main!(benches);
