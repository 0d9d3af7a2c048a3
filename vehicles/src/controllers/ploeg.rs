//! PLOEG CACC (Ploeg et al., "Design and experimental evaluation of cooperative adaptive
//! cruise control", ITSC 2011; SUMO `MSCFModel_CC::_ploeg`).
//!
//! A dynamic controller: it computes u̇ and is integrated by forward Euler on its own
//! stored (bounded) output,
//! `u_k = u_{k−1} + (dt/h)[−u_{k−1} + k_p(g − s₀ − h v) + k_d(v_p − v − h a) + u~_{i−1}]`.

use serde::{Deserialize, Serialize};
use sim_core::error::{non_negative, positive};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// PLOEG parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PloegParams {
    /// Time headway h \[s\]. Default 0.5.
    pub headway_s: f64,
    /// Gap gain k_p [1/s²]. Default 0.2.
    pub kp: f64,
    /// Speed gain k_d [1/s]. Default 0.7.
    pub kd: f64,
    /// Standstill distance s₀ \[m\]. Default 2.
    pub standstill_m: f64,
}

impl Default for PloegParams {
    fn default() -> Self {
        Self {
            headway_s: 0.5,
            kp: 0.2,
            kd: 0.7,
            standstill_m: 2.0,
        }
    }
}

impl PloegParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("headway_s", self.headway_s)?;
        non_negative("kp", self.kp)?;
        non_negative("kd", self.kd)?;
        non_negative("standstill_m", self.standstill_m)
    }
}

/// PLOEG vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Ploeg {
    /// Parameters.
    pub params: PloegParams,
}

impl Controller for Ploeg {
    #[inline]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        // no decision before the first beacon of the predecessor (SUMO `frontInitialized`)
        let Some(front) = inputs.predecessor else {
            return 0.0;
        };
        let p = &self.params;
        let ego = &inputs.ego;
        let (gap, predecessor_speed) = radar_or_far(inputs);
        let u_dot = (-ego.command
            + p.kp * (gap - (p.standstill_m + p.headway_s * ego.speed))
            + p.kd * (predecessor_speed - ego.speed - p.headway_s * ego.acceleration)
            + front.command)
            / p.headway_s;
        ego.command + inputs.dt_s * u_dot
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            predecessor_beacon: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.params.standstill_m + self.params.headway_s * speed)
    }

    fn letter(&self) -> char {
        ControllerKind::Ploeg.letter()
    }
}

impl Linearise for Ploeg {
    /// The controller state equation of Ploeg et al. 2011 (SUMO `_ploeg`), linear as is:
    /// `u̇ = (1/h)[−u + k_p(g − s₀ − h v) + k_d(v_p − v − h a) + u~_{i−1}]`.
    #[inline]
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics {
        let (p, i, pred) = (&self.params, ctx.vehicle, ctx.predecessor());
        let c = 1.0 / p.headway_s;
        push(StateKind::Command, i, -c);
        push(StateKind::Gap, i, c * p.kp);
        push(StateKind::Speed, i, -c * (p.kp * p.headway_s + p.kd));
        push(StateKind::Speed, pred, c * p.kd);
        push(StateKind::Accel, i, -c * p.kd * p.headway_s);
        push(StateKind::Command, pred, c);
        Dynamics::Integrating
    }
}

/// Radar gap and speed; with no target, SUMO's free-road call: an unbounded gap and the
/// ego's own speed.
pub(crate) fn radar_or_far(inputs: &ControlInputs<'_>) -> (f64, f64) {
    match inputs.radar {
        Some(t) => (t.gap, t.speed),
        None => (f64::MAX, inputs.ego.speed),
    }
}
