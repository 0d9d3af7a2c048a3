//! Cruise control and ACC (Rajamani, *Vehicle Dynamics and Control*, eq. 5.5 with K_i = 0
//! and eq. 6.18; SUMO `MSCFModel_CC::_cc`, `_acc`).

use serde::{Deserialize, Serialize};
use sim_core::error::{non_negative, positive};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// Cruise-control (speed keeping) parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CcParams {
    /// Proportional gain k_p [1/s]. Default 1 (SUMO `ccKp`).
    pub gain: f64,
    /// Acceleration bound of the CC output [m/s²]. Default 1.5 (SUMO `ccAccel`).
    pub max_accel: f64,
    /// Deceleration bound of the CC output (positive) [m/s²]. Default 1.5 (SUMO `ccDecel`).
    pub max_decel: f64,
}

impl Default for CcParams {
    fn default() -> Self {
        Self {
            gain: 1.0,
            max_accel: 1.5,
            max_decel: 1.5,
        }
    }
}

impl CcParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("gain", self.gain)?;
        non_negative("max_accel", self.max_accel)?;
        non_negative("max_decel", self.max_decel)
    }
}

/// CC output `clamp(−k_p(v − v_des), −b_cc, a_cc)`.
pub fn cruise_control(params: &CcParams, speed: f64, desired_speed: f64) -> f64 {
    (-params.gain * (speed - desired_speed))
        .max(-params.max_decel)
        .min(params.max_accel)
}

/// ACC parameters (constant time headway).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AccParams {
    /// Time headway H \[s\]. Default 1.2.
    pub headway_s: f64,
    /// Gap-error gain λ [1/s]. Default 0.1.
    pub lambda: f64,
    /// Standstill distance s₀ \[m\]. Default 2 (SUMO's literal `+ 2`).
    pub standstill_m: f64,
    /// The CC inside the ACC.
    pub cc: CcParams,
}

impl Default for AccParams {
    fn default() -> Self {
        Self {
            headway_s: 1.2,
            lambda: 0.1,
            standstill_m: 2.0,
            cc: CcParams::default(),
        }
    }
}

impl AccParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("headway_s", self.headway_s)?;
        non_negative("lambda", self.lambda)?;
        non_negative("standstill_m", self.standstill_m)?;
        self.cc.validate().map_err(|e| e.under("cc"))
    }

    /// ACC term `−(1/H)[(v − v_p) + λ(H v + s₀ − g)]`.
    pub fn spacing_law(&self, speed: f64, predecessor_speed: f64, gap: f64) -> f64 {
        -((speed - predecessor_speed)
            + self.lambda * (self.headway_s * speed + self.standstill_m - gap))
            / self.headway_s
    }
}

/// ACC vehicle: `min(u_cc, u_acc)` with a radar target, `u_cc` without. Radar only.
#[derive(Debug, Clone, PartialEq)]
pub struct Acc {
    /// Parameters.
    pub params: AccParams,
    /// CC set point v_des [m/s].
    pub desired_speed: f64,
}

impl Acc {
    /// The ACC output for `inputs` with set point `desired_speed`: `min(u_cc, u_acc)`
    /// with a radar target, `u_cc` without (SUMO: CC when the gap exceeds the radar range).
    pub fn command(params: &AccParams, desired_speed: f64, inputs: &ControlInputs<'_>) -> f64 {
        let v = inputs.ego.speed;
        let cc = cruise_control(&params.cc, v, desired_speed);
        match inputs.radar {
            Some(target) => cc.min(params.spacing_law(v, target.speed, target.gap)),
            None => cc,
        }
    }
}

impl Controller for Acc {
    #[inline]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        Self::command(&self.params, self.desired_speed, inputs)
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            ..DataNeeds::default()
        }
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.params.standstill_m + self.params.headway_s * speed)
    }

    fn letter(&self) -> char {
        ControllerKind::Acc.letter()
    }
}

impl Linearise for Acc {
    /// The ACC branch of `min(u_cc, u_acc)` (u_cc sits at its cap when the set point is
    /// above the cruising speed): Rajamani eq. 6.18,
    /// `u_acc = −(1/H)[(v − v_p) + λ(H v + s₀ − g)]`.
    #[inline]
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics {
        let (h, l) = (self.params.headway_s, self.params.lambda);
        push(StateKind::Speed, ctx.vehicle, -(1.0 + l * h) / h);
        push(StateKind::Speed, ctx.predecessor(), 1.0 / h);
        push(StateKind::Gap, ctx.vehicle, l / h);
        Dynamics::Static
    }
}
