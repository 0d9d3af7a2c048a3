//! What a run shows to its observers: metric reductions, writers, user probes.
//!
//! A kernel calls every observer it holds at each sample instant ([`Observer::on_sample`]),
//! after the laws of each control tick ([`Observer::on_tick`]) and once when the run ends
//! ([`Observer::on_finish`]). Observers only read: nothing they do changes the run. Every
//! method has a no-op default, so an observer implements only what it needs; `()` is the
//! observer that does nothing, a pair or a `Vec` of observers is one observer calling
//! each in order.
//!
//! ```
//! use mixplat::kernel::{Observer, StepView};
//! use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
//! use std::sync::{Arc, Mutex};
//!
//! /// The smallest speed any vehicle had at any sample.
//! #[derive(Clone, Default)]
//! struct MinSpeed(Arc<Mutex<f64>>);
//! impl Observer for MinSpeed {
//!     fn on_sample(&mut self, view: &StepView<'_>) {
//!         let mut m = self.0.lock().unwrap();
//!         for s in view.states {
//!             *m = m.min(s.speed);
//!         }
//!     }
//! }
//!
//! let probe = MinSpeed(Arc::new(Mutex::new(f64::INFINITY)));
//! let mut sim = PlatoonSimulation::new(&PlatoonSetup::new(ScenarioKind::Braking), &"-AA".parse()?)?;
//! sim.add_observer(Box::new(probe.clone()));
//! let outcome = sim.run();
//! assert!(outcome.summary.collision.is_none());
//! assert!(*probe.0.lock().unwrap() < 0.5, "the braking scenario brakes to a stop");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use sim_core::SimTime;
use vehicles::VehicleState;

use super::ControllerFailure;

/// The state of every vehicle at one instant.
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a> {
    /// The instant.
    pub time: SimTime,
    /// `states[i]`: vehicle i (platoon: V0 first; ring: by id, `position` in `[0, L)`).
    pub states: &'a [VehicleState],
    /// `gaps[i]`: bumper-to-bumper gap of vehicle i to the vehicle ahead of it \[m\]
    /// (NaN: none, e.g. V0 or a vehicle alone in its lane).
    pub gaps: &'a [f64],
    /// `lanes[i]`: the lane of vehicle i (empty: every vehicle in lane 0).
    pub lanes: &'a [usize],
}

/// What the laws decided at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct Tick<'a> {
    /// `commands[i]`: the bounded command of vehicle i for the step \[m/s²\] (for a
    /// human driver, the acceleration it applies).
    pub commands: &'a [f64],
    /// GSBL's communication disturbance δ_i \[m/s²\] per vehicle, when the kernel
    /// computed it at this tick (0 for vehicles that do not run the built-in GSBL law);
    /// `None` otherwise.
    pub delta: Option<&'a [f64]>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finish {
    /// The last simulated instant (of the end rule, the collision or the failure).
    pub time: SimTime,
    /// The run stopped at a collision.
    pub collided: bool,
    /// The run stopped because a law returned a non-finite value.
    pub failure: Option<ControllerFailure>,
}

/// Reads a run as it goes (see the module docs). Every method has a no-op default.
pub trait Observer {
    /// Every sample instant (platoon: every step from t = 0 to the end; ring: every
    /// control step, on the start-of-step state), with the state at that instant.
    fn on_sample(&mut self, _view: &StepView<'_>) {}
    /// After the laws of a control tick, before anybody moves: `view` is the
    /// start-of-step state the laws read (the one of this instant's
    /// [`Observer::on_sample`]), `tick` what they decided.
    fn on_tick(&mut self, _view: &StepView<'_>, _tick: &Tick<'_>) {}
    /// Once, when the run ends (end rule, collision or failure).
    fn on_finish(&mut self, _end: &Finish) {}
}

/// The observer that observes nothing.
impl Observer for () {}

/// Both, first `A`.
impl<A: Observer, B: Observer> Observer for (A, B) {
    #[inline]
    fn on_sample(&mut self, view: &StepView<'_>) {
        self.0.on_sample(view);
        self.1.on_sample(view);
    }
    #[inline]
    fn on_tick(&mut self, view: &StepView<'_>, tick: &Tick<'_>) {
        self.0.on_tick(view, tick);
        self.1.on_tick(view, tick);
    }
    fn on_finish(&mut self, end: &Finish) {
        self.0.on_finish(end);
        self.1.on_finish(end);
    }
}

impl<T: Observer + ?Sized> Observer for Box<T> {
    #[inline]
    fn on_sample(&mut self, view: &StepView<'_>) {
        (**self).on_sample(view);
    }
    #[inline]
    fn on_tick(&mut self, view: &StepView<'_>, tick: &Tick<'_>) {
        (**self).on_tick(view, tick);
    }
    fn on_finish(&mut self, end: &Finish) {
        (**self).on_finish(end);
    }
}

/// Each, in order.
impl<T: Observer> Observer for Vec<T> {
    #[inline]
    fn on_sample(&mut self, view: &StepView<'_>) {
        for o in self {
            o.on_sample(view);
        }
    }
    #[inline]
    fn on_tick(&mut self, view: &StepView<'_>, tick: &Tick<'_>) {
        for o in self {
            o.on_tick(view, tick);
        }
    }
    fn on_finish(&mut self, end: &Finish) {
        for o in self {
            o.on_finish(end);
        }
    }
}
