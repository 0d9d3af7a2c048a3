//! Model-based tests of [`EventQueue`]: random operation sequences are applied
//! both to the queue and to a `BTreeMap` keyed by `(time, phase, sequence)`,
//! which is the ordering contract written out, and every observable result
//! must agree.

use std::collections::{BTreeMap, HashMap};

use proptest::prelude::*;
use sim_core::rand::RngExt;
use sim_core::{EventKey, EventQueue, Phase, RngStreams, ScheduleError, SimDuration, SimTime};

/// One operation of a test sequence.
#[derive(Debug, Clone)]
enum Op {
    /// Schedule at `now + delay` (nanoseconds) in `phase`.
    Schedule { delay: u64, phase: u8 },
    /// Try to schedule `back` nanoseconds before now (must fail once now > 0).
    ScheduleInPast { back: u64 },
    /// Pop the next event.
    Pop,
    /// Cancel the live event at `pick % live.len()`.
    CancelLive { pick: usize },
    /// Cancel the key with sequence `pick % issued` (live, popped or cancelled).
    CancelAny { pick: u64 },
}

/// The queue under test, its shadow, and bookkeeping to pick live keys.
struct Harness {
    queue: EventQueue<u64>,
    shadow: BTreeMap<(SimTime, Phase, u64), u64>,
    /// Where each live key's order key is, for cancelling in the shadow.
    meta: HashMap<u64, (SimTime, Phase)>,
    /// Live keys, with `live_pos` giving each one's index for O(1) removal.
    live: Vec<EventKey>,
    live_pos: HashMap<u64, usize>,
    /// Every key ever issued, indexed by sequence number.
    all_keys: Vec<EventKey>,
    issued: u64,
    shadow_now: SimTime,
    pops: usize,
}

impl Harness {
    fn new() -> Self {
        Harness {
            queue: EventQueue::new(),
            shadow: BTreeMap::new(),
            meta: HashMap::new(),
            live: Vec::new(),
            live_pos: HashMap::new(),
            all_keys: Vec::new(),
            issued: 0,
            shadow_now: SimTime::ZERO,
            pops: 0,
        }
    }

    fn forget_live(&mut self, seq: u64) {
        let pos = self.live_pos.remove(&seq).expect("key was live");
        self.live.swap_remove(pos);
        if let Some(moved) = self.live.get(pos) {
            self.live_pos.insert(moved.sequence(), pos);
        }
    }

    fn apply(&mut self, op: &Op) {
        match *op {
            Op::Schedule { delay, phase } => {
                let phase = Phase(phase);
                let payload = self.issued.wrapping_mul(0x9e37_79b9_7f4a_7c15);
                let key = self
                    .queue
                    .schedule_in(SimDuration::from_nanos(delay), phase, payload)
                    .expect("future schedule succeeds");
                assert_eq!(
                    key.sequence(),
                    self.issued,
                    "keys are insertion sequence numbers"
                );
                self.issued += 1;
                let time = self.shadow_now + SimDuration::from_nanos(delay);
                self.shadow.insert((time, phase, key.sequence()), payload);
                self.meta.insert(key.sequence(), (time, phase));
                self.live_pos.insert(key.sequence(), self.live.len());
                self.live.push(key);
                self.all_keys.push(key);
            }
            Op::ScheduleInPast { back } => {
                let now = self.queue.now();
                let Some(requested) = now.checked_sub(SimDuration::from_nanos(back.max(1))) else {
                    return;
                };
                assert_eq!(
                    self.queue.schedule(requested, Phase(0), 0),
                    Err(ScheduleError::InPast { now, requested })
                );
            }
            Op::Pop => {
                let expected = self.shadow.pop_first();
                let got = self.queue.pop();
                match (expected, got) {
                    (None, None) => {}
                    (Some(((time, phase, seq), payload)), Some(s)) => {
                        assert_eq!(
                            (s.time, s.phase, s.key.sequence(), s.event),
                            (time, phase, seq, payload),
                            "pop #{}",
                            self.pops
                        );
                        self.shadow_now = time;
                        self.meta.remove(&seq);
                        self.forget_live(seq);
                    }
                    (e, g) => panic!("pop #{}: shadow {e:?}, queue {g:?}", self.pops),
                }
                self.pops += 1;
            }
            Op::CancelLive { pick } => {
                if self.live.is_empty() {
                    return;
                }
                let key = self.live[pick % self.live.len()];
                let (time, phase) = self.meta.remove(&key.sequence()).expect("live key");
                let expected = self.shadow.remove(&(time, phase, key.sequence()));
                assert!(expected.is_some());
                assert_eq!(self.queue.cancel(key), expected);
                assert_eq!(self.queue.cancel(key), None, "second cancel");
                self.forget_live(key.sequence());
            }
            Op::CancelAny { pick } => {
                if self.all_keys.is_empty() {
                    return;
                }
                let key = self.all_keys[(pick % self.issued) as usize];
                let expected = match self.meta.remove(&key.sequence()) {
                    Some((time, phase)) => {
                        self.forget_live(key.sequence());
                        self.shadow.remove(&(time, phase, key.sequence()))
                    }
                    // Already popped or cancelled: a stale key cancels nothing.
                    None => None,
                };
                assert_eq!(self.queue.cancel(key), expected);
            }
        }
        self.check();
    }

    fn check(&self) {
        assert_eq!(self.queue.len(), self.shadow.len());
        assert_eq!(self.queue.is_empty(), self.shadow.is_empty());
        assert_eq!(self.queue.now(), self.shadow_now);
        let expected_peek = self
            .shadow
            .keys()
            .next()
            .map(|&(time, phase, seq)| (time, phase, seq));
        let got_peek = self
            .queue
            .peek()
            .map(|(time, phase, key)| (time, phase, key.sequence()));
        assert_eq!(got_peek, expected_peek);
    }

    /// Pops everything left and checks it against the shadow.
    fn drain(&mut self) {
        while !self.shadow.is_empty() {
            self.apply(&Op::Pop);
        }
        assert!(self.queue.pop().is_none());
    }
}

/// Draws one operation. Delays are often zero or tiny so that many events
/// share an instant and the phase and FIFO tie-breaks are exercised.
fn random_op(rng: &mut sim_core::SimRng) -> Op {
    match rng.random_range(0..100u32) {
        0..=44 => {
            let delay = match rng.random_range(0..4u32) {
                0 => 0,
                1 => rng.random_range(0..4),
                2 => rng.random_range(0..1_000),
                _ => rng.random_range(0..1_000_000),
            };
            Op::Schedule {
                delay,
                phase: rng.random_range(0..4),
            }
        }
        45..=79 => Op::Pop,
        80..=93 => Op::CancelLive {
            pick: rng.random_range(0..usize::MAX),
        },
        94..=97 => Op::CancelAny { pick: rng.random() },
        _ => Op::ScheduleInPast {
            back: rng.random_range(0..1_000),
        },
    }
}

#[test]
fn seeded_model_fuzz_50k_ops() {
    let mut rng = RngStreams::new(0x5eed).stream("queue-model-fuzz");
    let mut h = Harness::new();
    let mut max_len = 0;
    for _ in 0..50_000 {
        let op = random_op(&mut rng);
        h.apply(&op);
        max_len = max_len.max(h.queue.len());
    }
    // The mix must actually exercise a non-trivial queue.
    assert!(max_len > 50, "queue only reached {max_len} events");
    assert!(h.pops > 10_000);
    h.drain();
}

#[test]
fn seeded_model_fuzz_bursts() {
    // Alternating fill and drain phases reach larger sizes than the steady mix.
    let mut rng = RngStreams::new(0x5eed).stream("queue-model-bursts");
    let mut h = Harness::new();
    for round in 0..10 {
        for _ in 0..2_000 {
            let op = if rng.random_bool(0.8) {
                Op::Schedule {
                    delay: rng.random_range(0..20),
                    phase: rng.random_range(0..4),
                }
            } else {
                Op::CancelLive {
                    pick: rng.random_range(0..usize::MAX),
                }
            };
            h.apply(&op);
        }
        assert!(h.queue.len() > 1_000, "round {round}");
        for _ in 0..1_500 {
            h.apply(&Op::Pop);
        }
    }
    h.drain();
}

/// Proptest strategy for one operation.
fn op_strategy() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (prop_oneof![Just(0u64), 0..5u64, 0..1_000u64], 0..4u8)
            .prop_map(|(delay, phase)| Op::Schedule { delay, phase }),
        3 => Just(Op::Pop),
        1 => any::<usize>().prop_map(|pick| Op::CancelLive { pick }),
        1 => any::<u64>().prop_map(|pick| Op::CancelAny { pick }),
        1 => (0..100u64).prop_map(|back| Op::ScheduleInPast { back }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn queue_matches_btreemap_model(ops in prop::collection::vec(op_strategy(), 0..300)) {
        let mut h = Harness::new();
        for op in &ops {
            h.apply(op);
        }
        h.drain();
    }
}
