//! The independent driver of V0 (`-`): an ACC-type vehicle with nobody ahead, driven by a
//! speed profile (Plexe scenarios: a CC set point, or a fixed acceleration command that
//! bypasses the controller, SUMO's `ccfa`).

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::acc::{cruise_control, Acc, AccParams};
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// What V0 is told to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LeaderMode {
    /// ACC with CC set point `desired_speed` [m/s] (no target ahead: pure CC).
    Cruise {
        /// CC set point [m/s].
        desired_speed: f64,
    },
    /// A fixed acceleration command [m/s²] (still bounded and lagged like any command).
    FixedAcceleration(f64),
    /// `u(t) = amplitude·ω·cos(ω(t − start))` from `start_s` on, 0 before (docs/model.md, *Single-platoon scenarios*).
    Sinusoid {
        /// Start of the oscillation \[s\].
        start_s: f64,
        /// Speed amplitude A [m/s].
        amplitude: f64,
        /// Angular frequency ω [rad/s].
        omega: f64,
    },
    /// One segment of a piecewise-linear speed profile (a custom leader profile from a
    /// time/speed table): the reference speed is `v_ref(t) = speed + slope·(t − start_s)`
    /// and V0 commands the profile's acceleration plus a CC correction,
    /// `u = slope + clamp(−k_p(v − v_ref(t)), −b_cc, a_cc)` (the CC of its ACC,
    /// `acc.cc`), so it follows the profile without lag error building up and returns
    /// to it after a bound or a saturation. Scenario events switch segments at the
    /// table's breakpoints; after the last one the profile is held (`slope = 0`).
    ProfileSegment {
        /// Start of the segment \[s\].
        start_s: f64,
        /// Reference speed at `start_s` [m/s].
        speed: f64,
        /// Reference acceleration over the segment [m/s²].
        slope: f64,
    },
}

/// V0's driver.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderDriver {
    /// Parameters of its ACC (only the CC part acts: there is nobody ahead).
    pub acc: AccParams,
    /// Current instruction; changed by scenario events.
    pub mode: LeaderMode,
}

impl Controller for LeaderDriver {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        match self.mode {
            LeaderMode::Cruise { desired_speed } => Acc::command(&self.acc, desired_speed, inputs),
            LeaderMode::FixedAcceleration(a) => a,
            LeaderMode::Sinusoid {
                start_s,
                amplitude,
                omega,
            } => {
                // same time arithmetic as the manoeuvre clock: t − t0 in seconds
                let elapsed = inputs.time_s - start_s;
                if elapsed >= -1e-9 {
                    amplitude * omega * (omega * elapsed).cos()
                } else {
                    0.0
                }
            }
            LeaderMode::ProfileSegment {
                start_s,
                speed,
                slope,
            } => {
                let reference = speed + slope * (inputs.time_s - start_s);
                slope + cruise_control(&self.acc.cc, inputs.ego.speed, reference)
            }
        }
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.acc.standstill_m + self.acc.headway_s * speed)
    }

    fn letter(&self) -> char {
        ControllerKind::Independent.letter()
    }
}

impl Linearise for LeaderDriver {
    /// V0 drives by its own profile: its command is the linear model's input, and no
    /// state of the platoon enters it (no terms).
    #[inline]
    fn terms(
        &self,
        _ctx: &LinearContext,
        _push: &mut dyn FnMut(StateKind, usize, f64),
    ) -> Dynamics {
        Dynamics::Input
    }
}
