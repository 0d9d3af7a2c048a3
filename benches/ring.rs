//! Ring throughput (SPEC §7): vehicle-updates per second (one vehicle advanced one control
//! step = one element), lane-change evaluations and beacons included.
//!
//! - `acc_d180`: all-ACC, D = 180 (1800 vehicles), moving start, 10 s at dt = 0.01 s.
//! - `mix8_d60`: ACC traffic with N = 8 mixed platoons at R = 0.5 (beacons every 0.1 s,
//!   MOBIL every 0.5 s per non-platoon vehicle), D = 60, 10 s at dt = 0.01 s.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mixplat::ring::{Composition, Followers, RingSetup, RingSimulation, Start};

fn setup(composition: Composition, density: f64) -> RingSetup {
    RingSetup {
        composition,
        density_per_km: density,
        start: Start::Moving,
        warmup_s: 0.0,
        measure_s: 10.0,
        dt_s: 0.01,
        ..RingSetup::default()
    }
}

fn ring(c: &mut Criterion) {
    let mut group = c.benchmark_group("ring");
    group.sample_size(10);
    for (name, s) in [
        ("acc_d180", setup(Composition::Acc, 180.0)),
        (
            "mix8_d60",
            setup(
                Composition::Platoons {
                    n: 8,
                    r: 0.5,
                    followers: Followers::Mix,
                },
                60.0,
            ),
        ),
    ] {
        let probe = RingSimulation::new(&s).expect("valid set-up").run();
        group.throughput(Throughput::Elements(probe.vehicle_updates));
        group.bench_function(name, |b| {
            b.iter_batched(
                || RingSimulation::new(&s).expect("valid set-up"),
                |sim| sim.run().vehicle_updates,
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, ring);
criterion_main!(benches);
