//! Ring throughput (docs/model.md, *Ring road*): vehicle-updates per second (one vehicle advanced one control
//! step = one element), lane-change evaluations and beacons included.
//!
//! - `acc_d180`: all-ACC, D = 180 (1800 vehicles), moving start, 10 s at dt = 0.01 s,
//!   MOBIL every 0.5 s per vehicle (as measured before LC2013 became the default).
//! - `mix8_d60`: ACC traffic with N = 8 mixed platoons at R = 0.5 (beacons every 0.1 s,
//!   MOBIL every 0.5 s per non-platoon vehicle), D = 60, 10 s at dt = 0.01 s.
//! - `eidm_d60_lc2013` / `eidm_d60_off`: all-EIDM, D = 60 (600 vehicles), moving start,
//!   60 s at dt = 0.1 s (the step of the comparison with SUMO), with LC2013 (every vehicle
//!   evaluated every step) and without lane changes: their difference is what the LC2013
//!   evaluation costs.
//! - `eidm_d60_dt001_lc2013` / `eidm_d60_dt001_off`: the same pair for 20 s at the ring
//!   campaign's default dt = 0.01 s, where LC2013 evaluates every 0.1 s (its default
//!   period, one evaluation per 10 steps).
//! - `ring_step/acc_d180`: ONE control step (radar pass, every law, integration) of the
//!   1800-vehicle all-ACC ring, advanced with `run_until(t + dt)` from a simulation
//!   rebuilt and pre-warmed (0.1 s) in the untimed setup; one element = one vehicle.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use mixplat::ring::{Composition, Followers, LaneChangeSpec, RingSetup, RingSimulation, Start};

fn setup(composition: Composition, density: f64) -> RingSetup {
    RingSetup {
        composition,
        density_per_km: density,
        start: Start::Moving,
        warmup_s: 0.0,
        measure_s: 10.0,
        dt_s: 0.01,
        lane_change: LaneChangeSpec::Mobil(Default::default()),
        ..RingSetup::default()
    }
}

fn eidm_d60(lane_change: LaneChangeSpec, dt_s: f64, measure_s: f64) -> RingSetup {
    RingSetup {
        composition: Composition::Eidm,
        density_per_km: 60.0,
        start: Start::Moving,
        warmup_s: 0.0,
        measure_s,
        dt_s,
        lane_change,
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
        (
            "eidm_d60_lc2013",
            eidm_d60(LaneChangeSpec::default(), 0.1, 60.0),
        ),
        ("eidm_d60_off", eidm_d60(LaneChangeSpec::Off, 0.1, 60.0)),
        (
            "eidm_d60_dt001_lc2013",
            eidm_d60(LaneChangeSpec::default(), 0.01, 20.0),
        ),
        (
            "eidm_d60_dt001_off",
            eidm_d60(LaneChangeSpec::Off, 0.01, 20.0),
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

fn ring_step(c: &mut Criterion) {
    let s = setup(Composition::Acc, 180.0);
    let warm = 0.1;
    let warmed = || {
        let mut sim = RingSimulation::new(&s).expect("valid set-up");
        sim.run_until(warm);
        sim
    };
    let n = warmed().vehicle_count();
    assert_eq!(n, 1800);
    let mut group = c.benchmark_group("ring_step");
    group.sample_size(10);
    group.warm_up_time(std::time::Duration::from_millis(500));
    group.measurement_time(std::time::Duration::from_secs(2));
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("acc_d180", |b| {
        b.iter_batched(
            warmed,
            |mut sim| {
                sim.run_until(warm + s.dt_s);
                sim
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, ring, ring_step);
criterion_main!(benches);
