//! Hold-model benchmark of [`sim_core::EventQueue`].
//!
//! The queue is filled with `n` pending events; every measured operation then
//! pops the next event and schedules a new one at the popped time plus a
//! seeded random delay (in a random phase), so the queue size stays at `n`.
//! One element of throughput is one pop plus one schedule.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sim_core::rand::RngExt;
use sim_core::{EventQueue, Phase, RngStreams, SimDuration, SimRng};

/// Pop + schedule operations per measured iteration.
const OPS_PER_ITER: u64 = 10_000;

/// Pre-drawn delays and phases (a power of two, cycled through).
const TABLE_LEN: usize = 1 << 16;

/// Mean delay is 0.5 ms; delays include zero.
const MAX_DELAY_NS: u64 = 1_000_000;

struct Draws {
    delays: Vec<SimDuration>,
    phases: Vec<Phase>,
}

impl Draws {
    fn new(rng: &mut SimRng) -> Self {
        Draws {
            delays: (0..TABLE_LEN)
                .map(|_| SimDuration::from_nanos(rng.random_range(0..MAX_DELAY_NS)))
                .collect(),
            phases: (0..TABLE_LEN)
                .map(|_| Phase(rng.random_range(0..4u8)))
                .collect(),
        }
    }
}

fn hold_model(c: &mut Criterion) {
    let mut group = c.benchmark_group("event_queue_hold");
    group.throughput(Throughput::Elements(OPS_PER_ITER));
    for &pending in &[1_000usize, 10_000, 100_000, 1_000_000] {
        if pending >= 100_000 {
            group.sample_size(20);
        }
        let mut rng = RngStreams::new(7).substream("bench-hold", pending as u64);
        let draws = Draws::new(&mut rng);
        let mut queue = EventQueue::with_capacity(pending);
        for i in 0..pending {
            let delay = draws.delays[i % TABLE_LEN];
            let phase = draws.phases[i % TABLE_LEN];
            queue.schedule_in(delay, phase, i as u64).unwrap();
        }
        let mut cursor = 0usize;
        group.bench_with_input(BenchmarkId::from_parameter(pending), &pending, |b, _| {
            b.iter(|| {
                for _ in 0..OPS_PER_ITER {
                    let popped = queue.pop().expect("hold model never empties");
                    let slot = cursor & (TABLE_LEN - 1);
                    cursor = cursor.wrapping_add(1);
                    let key = queue
                        .schedule_in(draws.delays[slot], draws.phases[slot], popped.event)
                        .unwrap();
                    black_box(key);
                }
            });
        });
        assert_eq!(queue.len(), pending);
    }
    group.finish();
}

criterion_group!(benches, hold_model);
criterion_main!(benches);
