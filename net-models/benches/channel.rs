//! Channel sampling: beacons decided per second for each model (one element = one
//! `transmit` call on one link), over 16 links with seeded beacons.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use net_models::{Beacon, ChannelModel, ChannelSpec, Link};
use sim_core::{RngStreams, SimTime, VehicleId};

const BEACONS: u64 = 10_000;

fn specs() -> Vec<(&'static str, ChannelSpec)> {
    let parse = |json: &str| serde_json::from_str::<ChannelSpec>(json).expect("valid spec");
    vec![
        ("ideal", ChannelSpec::default()),
        (
            "bernoulli",
            parse(r#"{"loss": {"model": "bernoulli", "loss": 0.3}}"#),
        ),
        (
            "gilbert_elliott",
            parse(r#"{"loss": {"model": "gilbert_elliott"}}"#),
        ),
        (
            "distance_pdr+jitter",
            parse(r#"{"loss": {"model": "distance_pdr"}, "delay": {"model": "uniform_jitter"}}"#),
        ),
    ]
}

fn channel_sampling(c: &mut Criterion) {
    let mut group = c.benchmark_group("channel");
    group.throughput(Throughput::Elements(BEACONS));
    for (name, spec) in specs() {
        group.bench_function(name, |b| {
            let mut channel = spec.build().expect("valid spec");
            let mut rng = RngStreams::new(1).stream("channel");
            b.iter(|| {
                let mut delivered = 0u64;
                for k in 0..BEACONS {
                    let sender = VehicleId((k % 16) as u32);
                    let receiver = VehicleId(((k + 1) % 16) as u32);
                    let beacon = Beacon {
                        sender,
                        sent_at: SimTime::from_nanos(k * 100_000_000),
                        sequence: k,
                        ..Beacon::default()
                    };
                    let link = Link {
                        sender,
                        receiver,
                        distance_m: 20.0 + (k % 400) as f64,
                    };
                    if matches!(
                        channel.transmit(&link, &beacon, &mut rng),
                        net_models::Delivery::Delivered { .. }
                    ) {
                        delivered += 1;
                    }
                }
                delivered
            })
        });
    }
    group.finish();
}

criterion_group!(benches, channel_sampling);
criterion_main!(benches);
