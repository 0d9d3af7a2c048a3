//! Core building blocks of the mixplat mixed-platoon simulator.
//!
//! This crate holds what every other part of the simulator shares and what
//! decides whether a run is reproducible:
//!
//! * [`SimTime`] and [`SimDuration`]: simulated time as integer nanoseconds,
//!   so that ten 10 ms steps are exactly 100 ms on every machine;
//! * [`EventQueue`]: a discrete-event queue with phases and cancellation,
//!   whose pop order is fully specified (see below);
//! * [`RngStreams`] and [`SimRng`]: named random streams derived from one
//!   master seed, independent of each other;
//! * [`VehicleId`]: the index of a vehicle in a scenario;
//! * [`FieldError`]: a parameter outside its range, named by its key path
//!   ([`FieldPath`]), the one validation error of every crate (see [`error`]).
//!
//! # A guided tour
//!
//! ```
//! use sim_core::rand::RngExt;
//! use sim_core::{EventQueue, Phase, RngStreams, SimDuration, SimTime, VehicleId};
//!
//! #[derive(Debug, PartialEq)]
//! enum Ev {
//!     Sense(VehicleId),
//!     Control(VehicleId),
//!     Beacon(VehicleId),
//! }
//!
//! // Phases order events that share an instant: sensing before control.
//! const SENSE: Phase = Phase(0);
//! const CONTROL: Phase = Phase(1);
//!
//! let step = SimDuration::from_millis(10);
//! let t1 = SimTime::ZERO + step;
//! let mut queue = EventQueue::new();
//!
//! // Scheduled out of order on purpose: the queue sorts by (time, phase).
//! queue.schedule(t1, CONTROL, Ev::Control(VehicleId(0))).unwrap();
//! queue.schedule(t1, SENSE, Ev::Sense(VehicleId(0))).unwrap();
//! queue.schedule(t1, SENSE, Ev::Sense(VehicleId(1))).unwrap();
//! let beacon = queue.schedule(t1, CONTROL, Ev::Beacon(VehicleId(1))).unwrap();
//!
//! // A cancelled event hands back its payload and never pops.
//! assert_eq!(queue.cancel(beacon), Some(Ev::Beacon(VehicleId(1))));
//!
//! let mut popped = Vec::new();
//! while let Some(s) = queue.pop() {
//!     assert_eq!(s.time, t1);
//!     popped.push(s.event);
//! }
//! assert_eq!(
//!     popped,
//!     [
//!         Ev::Sense(VehicleId(0)), // phase 0, scheduled first
//!         Ev::Sense(VehicleId(1)), // phase 0, scheduled second
//!         Ev::Control(VehicleId(0)), // phase 1
//!     ]
//! );
//! assert_eq!(queue.now().to_string(), "0.01s");
//!
//! // Scheduling before the current time is an error, not a panic.
//! assert!(queue.schedule(SimTime::ZERO, SENSE, Ev::Sense(VehicleId(0))).is_err());
//!
//! // Random streams: one per consumer, all derived from the master seed.
//! let streams = RngStreams::new(2024);
//! let mut loss = streams.stream("packet-loss");
//! let mut phase_v1 = streams.substream("beacon-phase", VehicleId(1).index() as u64);
//! let lost: bool = loss.random_bool(0.05);
//! let offset = SimDuration::from_micros(phase_v1.random_range(0..100_000));
//! # let _ = (lost, offset);
//! // A new consumer elsewhere would not change `loss` or `phase_v1`.
//! ```
//!
//! # Event ordering guarantees
//!
//! [`EventQueue::pop`] returns events in ascending order of the triple
//! `(time, phase, insertion sequence)`:
//!
//! 1. an event at an earlier [`SimTime`] pops before one at a later time;
//! 2. among events at the same time, the lower [`Phase`] pops first;
//! 3. among events at the same time and phase, the one scheduled first pops
//!    first (FIFO). The insertion sequence is the number returned by
//!    [`EventKey::sequence`]; it counts every successful `schedule` call of
//!    the queue, including those of events later cancelled.
//!
//! The order is total, so it never depends on the heap's internal layout,
//! on hashing, or on the platform. Further guarantees:
//!
//! * [`EventQueue::now`] is the time of the last popped event and never
//!   decreases. Scheduling at `now()` is allowed (the event joins the current
//!   instant, after everything already pending there in the same or a lower
//!   phase); scheduling before it returns [`ScheduleError::InPast`].
//! * A cancelled event never pops, and cancelling it again, or cancelling an
//!   event that already popped, returns `None`.
//! * Keys are never reused, so a stale key cannot cancel another event.
//!
//! # Determinism
//!
//! Nothing in this crate reads a clock, an OS random source or a randomly
//! seeded hasher: given the same calls in the same order, the queue pops the
//! same events and every [`RngStreams`] stream yields the same numbers, on
//! any platform. The seed derivation is spelled out in the [`rng`] module
//! documentation, and a golden test pins it.
//!
//! The crate re-exports [`rand`], so dependents use the same version of its
//! traits ([`rand::Rng`], [`rand::RngExt`], distributions) as [`SimRng`].

#![forbid(unsafe_code)]

pub mod error;
pub mod ids;
pub mod queue;
pub mod rng;
pub mod time;

pub use error::{FieldError, FieldPath, PathSegment};
pub use ids::VehicleId;
pub use queue::{EventKey, EventQueue, Phase, ScheduleError, Scheduled};
pub use rand;
pub use rng::{RngStreams, SimRng};
pub use time::{SimDuration, SimTime, TimeError};
