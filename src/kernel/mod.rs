//! The discrete-event layer shared by the single-platoon kernel ([`crate::platoon`]) and
//! the ring kernel ([`crate::ring::kernel`]).
//!
//! - [`Event`]: the closed set of events both kernels schedule, with one slot
//!   ([`Event::Own`]) for the events only one kernel knows (V0's instructions in a
//!   platoon, lane-change evaluations on the ring).
//! - [`phase`]: the order of events at one instant. Events at equal time run by
//!   (time, phase, insertion sequence), the order of [`sim_core::EventQueue`].
//! - `Kernel` and `run_until`: the one run loop.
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

/// Schedules `event` at `time` in its phase. The kernels only schedule at or after the
/// current instant, by construction; a violation is a bug, caught in debug builds and
/// otherwise dropped rather than panicking.
pub(crate) fn schedule<K>(queue: &mut EventQueue<Event<K>>, time: SimTime, event: Event<K>) {
    let phase = event.phase();
    if let Err(e) = queue.schedule(time, phase, event) {
        debug_assert!(false, "kernel scheduled into the past: {e}");
    }
}

/// A kernel the shared run loop can drive.
pub(crate) trait Kernel {
    /// What only this kernel schedules.
    type Own;
    /// Its event queue.
    fn queue(&mut self) -> &mut EventQueue<Event<Self::Own>>;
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
        let Some(item) = kernel.queue().pop_at_or_before(horizon) else {
            break;
        };
        kernel.dispatch(item.time, item.event);
    }
}
