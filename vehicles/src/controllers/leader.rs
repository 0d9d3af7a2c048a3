//! The independent driver of V0 (`-`): an ACC-type vehicle with nobody ahead, driven by a
//! speed profile (Plexe scenarios: a CC set point, or a fixed acceleration command that
//! bypasses the controller, SUMO's `ccfa`).

use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::acc::{Acc, AccParams};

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
    /// `u(t) = amplitude·ω·cos(ω(t − start))` from `start_s` on, 0 before (SPEC §5).
    Sinusoid {
        /// Start of the oscillation \[s\].
        start_s: f64,
        /// Speed amplitude A [m/s].
        amplitude: f64,
        /// Angular frequency ω [rad/s].
        omega: f64,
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
        '-'
    }
}
