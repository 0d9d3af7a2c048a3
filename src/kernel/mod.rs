//! The discrete-event layer shared by the single-platoon kernel ([`crate::platoon`]) and
//! the ring kernel ([`crate::ring::kernel`]).
//!
//! - [`Event`]: the closed set of events both kernels schedule, with one slot
//!   ([`Event::Own`]) for the events only one kernel knows (V0's instructions in a
//!   platoon, lane-change evaluations on the ring).
//! - [`phase`]: the order of events at one instant. Events at equal time run by
//!   (time, phase, insertion sequence), the order of [`sim_core::EventQueue`].
//! - [`Agenda`]: what is due next: the event queue plus the two once-per-step events
//!   (sample, control tick) kept beside it, and `Kernel` / `run_until`, the one run loop.
//! - [`Beacons`]: the beacon component (router, per-link channel streams, counters,
//!   subscriptions from the controllers' data needs, send, delayed delivery).
//! - [`Observer`]: what a run shows to metric reductions and writers, at every sample,
//!   every control tick and once at the end.
//!
//! See `docs/model.md`, *Communication*, for what a beacon carries and when it is used.

mod beacons;
mod observer;

pub use beacons::Beacons;
pub use observer::{Finish, Observer, StepView, Tick};

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use net_models::Beacon;
use sim_core::{EventQueue, Phase, SimTime, VehicleId};

/// The largest control and integration step either kernel accepts \[s\] (`dt_s` of a
/// platoon or ring set-up is in (0, `MAX_STEP_S`]): one law evaluation per step and no
/// sub-stepping, so a coarser step reacts too late to be a model of the vehicles
/// (docs/model.md, *Time*).
pub const MAX_STEP_S: f64 = 0.25;

/// Checks a set-up's `dt_s`: finite, > 0 and at most [`MAX_STEP_S`].
pub fn check_step(dt_s: f64) -> Result<(), sim_core::FieldError> {
    sim_core::error::ensure(
        dt_s.is_finite() && dt_s > 0.0 && dt_s <= MAX_STEP_S,
        "dt_s",
        dt_s,
        "in (0, 0.25] s",
    )
}

/// The phases of one instant, in the order they run.
///
/// | phase | event | what it does |
/// |---|---|---|
/// | [`SAMPLE`](phase::SAMPLE) | [`Event::Sample`] | records the state at t |
/// | [`BEACON_SEND`](phase::BEACON_SEND) | [`Event::BeaconSend`] | a vehicle broadcasts its state at t |
/// | [`BEACON_DELIVERY`](phase::BEACON_DELIVERY) | [`Event::BeaconDelivery`] | a delayed beacon arrives |
/// | [`OWN`](phase::OWN) | [`Event::Own`] | the kernel's own events (V0's instructions, lane changes) |
/// | [`CONTROL_TICK`](phase::CONTROL_TICK) | [`Event::ControlTick`] | every law on the start-of-step state → t + dt |
///
/// So a beacon sent at t is used by the control tick at t, and every vehicle is updated
/// from the same start-of-step state.
pub mod phase {
    use sim_core::Phase;

    /// Record the state.
    pub const SAMPLE: Phase = Phase(0);
    /// Broadcast a beacon.
    pub const BEACON_SEND: Phase = Phase(1);
    /// Deliver a delayed beacon.
    pub const BEACON_DELIVERY: Phase = Phase(2);
    /// The kernel's own events.
    pub const OWN: Phase = Phase(3);
    /// Advance every vehicle one step.
    pub const CONTROL_TICK: Phase = Phase(4);
}

/// The closed set of things that happen in a run; `K` is what only one kernel schedules.
#[derive(Debug, Clone, PartialEq)]
pub enum Event<K> {
    /// Record the state (and, in a platoon, check whether the run is over).
    Sample,
    /// A vehicle broadcasts a beacon.
    BeaconSend(VehicleId),
    /// A delayed beacon arrives.
    BeaconDelivery {
        /// Receiving vehicle.
        receiver: VehicleId,
        /// The beacon.
        beacon: Beacon,
    },
    /// An event of the kernel's own (phase [`phase::OWN`]).
    Own(K),
    /// All vehicles advance one step.
    ControlTick,
}

impl<K> Event<K> {
    /// The phase the event runs in.
    pub fn phase(&self) -> Phase {
        match self {
            Self::Sample => phase::SAMPLE,
            Self::BeaconSend(_) => phase::BEACON_SEND,
            Self::BeaconDelivery { .. } => phase::BEACON_DELIVERY,
            Self::Own(_) => phase::OWN,
            Self::ControlTick => phase::CONTROL_TICK,
        }
    }
}

/// A control law returned a non-finite acceleration (NaN or ±∞): the run stopped at that
/// control tick, before anybody moved, and its results must not be used as if it had
/// ended normally (a platoon study reports it as an error; see
/// [`crate::RunOutcome::failure`] and [`crate::ring::RingOutcome::failure`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{vehicle} commanded a non-finite acceleration ({value}) at t = {time_s} s")]
pub struct ControllerFailure {
    /// The vehicle whose law failed.
    pub vehicle: VehicleId,
    /// The control tick \[s\].
    pub time_s: f64,
    /// The value it returned.
    pub value: f64,
}

impl ControllerFailure {
    /// `Err` naming `vehicle` and `now` if `value` is not finite.
    #[inline]
    pub(crate) fn check(vehicle: usize, now: SimTime, value: f64) -> Result<f64, Self> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(Self {
                vehicle: VehicleId::from_index(vehicle),
                time_s: now.as_secs_f64(),
                value,
            })
        }
    }
}

/// What a kernel has scheduled: an [`EventQueue`] for the events that come and go
/// (deliveries, the kernel's own), a binary heap of beacon sends, and one slot each for
/// the two events that recur once per step, [`Event::Sample`] and [`Event::ControlTick`].
///
/// None of this changes the order anything runs in. Each of the two per-step events is
/// the only event of its phase at any instant (a kernel keeps at most one of each
/// pending), and every [`Event::BeaconSend`] is in the send heap, the only place that
/// holds its phase: so "(time, phase, insertion sequence)" never has to compare
/// sequences across the three places, and comparing (time, phase) of their heads gives
/// the order one queue would have given. Among themselves the sends pop by (time,
/// insertion order), as in the queue. The sends are the bulk of a ring's events (every
/// platoon member, every beacon interval) and never need cancelling, so a plain
/// [`BinaryHeap`] holds them, far cheaper per push and pop than the indexed heap the
/// queue needs for cancellation.
pub struct Agenda<K> {
    queue: EventQueue<Event<K>>,
    /// Pending [`Event::BeaconSend`]s as (time, insertion sequence, sender), earliest
    /// first.
    sends: BinaryHeap<Reverse<(SimTime, u64, VehicleId)>>,
    /// The insertion sequence of the next beacon send.
    next_send: u64,
    /// When the next [`Event::Sample`] is due, if one is scheduled.
    sample: Option<SimTime>,
    /// When the next [`Event::ControlTick`] is due, if one is scheduled.
    tick: Option<SimTime>,
    /// The time of the latest event popped.
    now: SimTime,
}

impl<K> Agenda<K> {
    /// Nothing scheduled; room for `n` queued events before the queue reallocates.
    pub fn with_capacity(n: usize) -> Self {
        Self {
            queue: EventQueue::with_capacity(n),
            sends: BinaryHeap::with_capacity(n),
            next_send: 0,
            sample: None,
            tick: None,
            now: SimTime::ZERO,
        }
    }

    /// Schedules `event` at `time` in its phase. The kernels only schedule at or after
    /// the current instant and keep at most one sample and one tick pending, by
    /// construction; a violation is a bug, caught in debug builds (a past event is then
    /// dropped rather than panicking).
    pub fn schedule(&mut self, time: SimTime, event: Event<K>) {
        match event {
            Event::Sample => {
                debug_assert!(self.sample.is_none(), "two samples pending");
                self.sample = Some(time);
            }
            Event::ControlTick => {
                debug_assert!(self.tick.is_none(), "two control ticks pending");
                self.tick = Some(time);
            }
            Event::BeaconSend(sender) => {
                if time < self.now {
                    debug_assert!(false, "kernel scheduled a beacon send into the past");
                    return;
                }
                self.sends.push(Reverse((time, self.next_send, sender)));
                self.next_send += 1;
            }
            other => {
                let phase = other.phase();
                if let Err(e) = self.queue.schedule(time, phase, other) {
                    debug_assert!(false, "kernel scheduled into the past: {e}");
                }
            }
        }
    }

    /// The next event if it is due at or before `horizon`, removed from the agenda.
    #[inline]
    pub fn pop_at_or_before(&mut self, horizon: SimTime) -> Option<(SimTime, Event<K>)> {
        // the earliest (time, phase) of the four heads; no two share a phase
        let stepped = match (self.sample, self.tick) {
            (Some(s), Some(t)) if t < s => Some((t, phase::CONTROL_TICK)),
            (Some(s), _) => Some((s, phase::SAMPLE)),
            (None, Some(t)) => Some((t, phase::CONTROL_TICK)),
            (None, None) => None,
        };
        let send = self
            .sends
            .peek()
            .map(|&Reverse((time, _, _))| (time, phase::BEACON_SEND));
        let queued = self.queue.peek().map(|(time, phase, _)| (time, phase));
        let next = [stepped, send, queued].into_iter().flatten().min()?;
        if next.0 > horizon {
            return None;
        }
        self.now = next.0;
        // each phase lives in one place only: the phase names where the event is
        let event = match next.1 {
            phase::SAMPLE => {
                self.sample = None;
                Event::Sample
            }
            phase::CONTROL_TICK => {
                self.tick = None;
                Event::ControlTick
            }
            phase::BEACON_SEND => {
                let Reverse((_, _, sender)) = self.sends.pop()?;
                Event::BeaconSend(sender)
            }
            _ => self.queue.pop()?.event,
        };
        Some((next.0, event))
    }
}

/// A kernel the shared run loop can drive.
pub(crate) trait Kernel {
    /// What only this kernel schedules.
    type Own;
    /// What it has scheduled.
    fn agenda(&mut self) -> &mut Agenda<Self::Own>;
    /// Whether the run is over (no further event may run).
    fn is_finished(&self) -> bool;
    /// Runs one event at `now`.
    fn dispatch(&mut self, now: SimTime, event: Event<Self::Own>);
}

/// The instant `t_s` \[s\] as a run-loop horizon: a NaN or negative horizon counts as 0
/// (`max` drops NaN), one beyond the representable range as the end of time.
pub(crate) fn horizon(t_s: f64) -> SimTime {
    SimTime::from_secs_f64(t_s.max(0.0)).unwrap_or(SimTime::MAX)
}

/// Runs every event of `kernel` up to and including the instant `t_s` \[s\], or until it
/// is finished.
pub(crate) fn run_until<K: Kernel>(kernel: &mut K, t_s: f64) {
    let horizon = horizon(t_s);
    while !kernel.is_finished() {
        let Some((time, event)) = kernel.agenda().pop_at_or_before(horizon) else {
            break;
        };
        kernel.dispatch(time, event);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// One scheduling step of a kernel: at the instant of the last event run, schedule
    /// `event` `delay` nanoseconds later (a sample or tick only when none is pending, as
    /// the kernels do).
    fn event_of(kind: u8, n: u32) -> Event<u32> {
        match kind % 5 {
            0 => Event::Sample,
            1 => Event::BeaconSend(VehicleId::from_index(n as usize % 4)),
            2 => Event::Own(n),
            3 => Event::ControlTick,
            _ => Event::BeaconSend(VehicleId::from_index(7)),
        }
    }

    proptest! {
        /// The agenda runs events in exactly the order one event queue holding all of
        /// them would (time, phase, insertion sequence), whatever the interleaving.
        #[test]
        fn agenda_runs_in_event_queue_order(
            steps in proptest::collection::vec((0u8..5, 0u64..4, 0u32..1000, any::<bool>()), 1..200)
        ) {
            let mut agenda: Agenda<u32> = Agenda::with_capacity(0);
            let mut reference: EventQueue<Event<u32>> = EventQueue::new();
            let (mut sample_pending, mut tick_pending) = (false, false);
            let mut now = SimTime::ZERO;
            let mut ran = Vec::new();
            let mut expected = Vec::new();
            for (kind, delay, n, pop) in steps {
                let event = event_of(kind, n);
                let pending = match event {
                    Event::Sample => &mut sample_pending,
                    Event::ControlTick => &mut tick_pending,
                    _ => &mut false,
                };
                if !*pending {
                    if matches!(event, Event::Sample | Event::ControlTick) {
                        *pending = true;
                    }
                    let time = now + sim_core::SimDuration::from_nanos(delay);
                    agenda.schedule(time, event.clone());
                    reference.schedule(time, event.phase(), event).unwrap();
                }
                if pop {
                    let horizon = now + sim_core::SimDuration::from_nanos(2);
                    let got = agenda.pop_at_or_before(horizon);
                    let want = reference.pop_at_or_before(horizon).map(|s| (s.time, s.event));
                    prop_assert_eq!(&got, &want);
                    if let Some((time, event)) = got {
                        now = time;
                        match event {
                            Event::Sample => sample_pending = false,
                            Event::ControlTick => tick_pending = false,
                            _ => {}
                        }
                        ran.push((time, event));
                    }
                }
            }
            while let Some(item) = reference.pop() {
                expected.push((item.time, item.event));
            }
            let mut rest = Vec::new();
            while let Some(item) = agenda.pop_at_or_before(SimTime::MAX) {
                rest.push(item);
            }
            prop_assert_eq!(rest, expected);
            prop_assert!(ran.windows(2).all(|w| w[0].0 <= w[1].0));
        }
    }
}
