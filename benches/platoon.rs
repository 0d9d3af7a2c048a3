//! Single-platoon throughput, reported as vehicle-updates per second (one vehicle advanced
//! one control step = one element), for a seeded mix of every follower kind under Plexe
//! communication (10 Hz beacons, seeded phases):
//!
//! - `platoon/sinusoidal_n16_plexe`: one whole N = 16 sinusoidal run (build, 5 s
//!   transient, 60 s sinusoid, metrics).
//! - `platoon_step/sinusoidal_n16_plexe`: ONE control tick of that platoon (the sample,
//!   the beacons due, every law, bounds, lag and integration), advanced with
//!   `run_until(t + dt)` on a run warmed past the manoeuvre start and made long enough
//!   never to end during the bench.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mixplat::{PlatoonSetup, PlatoonSimulation, Scenario, ScenarioKind};
use vehicles::Configuration;

/// A seeded mix of every follower kind.
const MIX16: &str = "-PLGPLGPPLLGGPLG";

fn sinusoidal_n16(c: &mut Criterion) {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    let config: Configuration = MIX16.parse().expect("valid configuration");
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

fn sinusoidal_n16_step(c: &mut Criterion) {
    let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    if let Scenario::Sinusoidal(p) = &mut setup.scenario {
        p.duration_s = 1e7;
    }
    let config: Configuration = MIX16.parse().expect("valid configuration");
    let mut sim = PlatoonSimulation::new(&setup, &config).expect("valid set-up");
    let dt = setup.dt_s;
    // past the manoeuvre start: every vehicle in the metric window, δ recorded
    let warm = setup.start_s + 1.0;
    sim.run_until(warm);
    let mut ticks = 0u32;
    let mut group = c.benchmark_group("platoon_step");
    group.throughput(Throughput::Elements(config.len() as u64));
    group.bench_function("sinusoidal_n16_plexe", |b| {
        b.iter(|| {
            ticks += 1;
            sim.run_until(warm + f64::from(ticks) * dt);
            sim.states()[15].speed
        })
    });
    group.finish();
    assert!(!sim.is_finished(), "the stepped run ended during the bench");
}

criterion_group!(benches, sinusoidal_n16, sinusoidal_n16_step);
criterion_main!(benches);
