//! PATH CACC (Rajamani, *Vehicle Dynamics and Control*, eq. 7.39; SUMO
//! `MSCFModel_CC::_cacc`), constant spacing.
//!
//! `u = α1 u~_{i−1} + α2 u~_L + α3 (v − v~_{i−1}) + α4 (v − v~_L) + α5 (d − g)`.

use serde::{Deserialize, Serialize};
use sim_core::error::{ensure, finite, non_negative};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::ploeg::radar_or_far;
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// PATH parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PathParams {
    /// Weight of the leader's acceleration C1 [-]. Default 0.5.
    pub c1: f64,
    /// Damping ratio ξ [-] (≥ 1). Default 1.
    pub xi: f64,
    /// Bandwidth ω_n [rad/s]. Default 0.2.
    pub omega_n: f64,
    /// Constant spacing d \[m\]. Default 5.
    pub spacing_m: f64,
    /// Plexe's prediction: extrapolate received speeds to t + dt with the received
    /// actual acceleration. Default true (Plexe); "perfect" communication turns it off.
    pub prediction: bool,
}

impl Default for PathParams {
    fn default() -> Self {
        Self {
            c1: 0.5,
            xi: 1.0,
            omega_n: 0.2,
            spacing_m: 5.0,
            prediction: true,
        }
    }
}

impl PathParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        finite("c1", self.c1)?;
        ensure(
            self.xi.is_finite() && self.xi >= 1.0,
            "xi",
            self.xi,
            "finite and >= 1",
        )?;
        non_negative("omega_n", self.omega_n)?;
        non_negative("spacing_m", self.spacing_m)
    }

    /// The gains (α1 … α5) of eq. 7.39.
    pub fn alphas(&self) -> [f64; 5] {
        let root = (self.xi * self.xi - 1.0).sqrt();
        [
            1.0 - self.c1,
            self.c1,
            -(2.0 * self.xi - self.c1 * (self.xi + root)) * self.omega_n,
            -self.c1 * (self.xi + root) * self.omega_n,
            -self.omega_n * self.omega_n,
        ]
    }
}

/// PATH vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    params: PathParams,
    alphas: [f64; 5],
}

impl Path {
    /// Builds a PATH controller.
    pub fn new(params: PathParams) -> Self {
        Self {
            alphas: params.alphas(),
            params,
        }
    }

    /// Its parameters.
    pub fn params(&self) -> &PathParams {
        &self.params
    }
}

impl Controller for Path {
    #[inline]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        // no decision until data of both predecessor and leader arrived (SUMO `caccInitialized`)
        let (Some(front), Some(leader)) = (inputs.predecessor, inputs.leader) else {
            return 0.0;
        };
        let (front_speed, leader_speed) = if self.params.prediction {
            // Plexe predicts to the actuation instant t + dt
            let at = inputs.time_s + inputs.dt_s;
            (front.predicted_speed(at), leader.predicted_speed(at))
        } else {
            (front.speed, leader.speed)
        };
        let (gap, _) = radar_or_far(inputs);
        let v = inputs.ego.speed;
        let [a1, a2, a3, a4, a5] = self.alphas;
        a1 * front.command
            + a2 * leader.command
            + a3 * (v - front_speed)
            + a4 * (v - leader_speed)
            + a5 * (self.params.spacing_m - gap)
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            predecessor_beacon: true,
            leader_beacon: true,
            follower_beacon: false,
        }
    }

    fn equilibrium_gap(&self, _speed: f64) -> EquilibriumGap {
        EquilibriumGap::Gap(self.params.spacing_m)
    }

    fn letter(&self) -> char {
        ControllerKind::Path.letter()
    }
}

impl Linearise for Path {
    /// Rajamani eq. 7.39 with fresh data (no prediction):
    /// `u = α1 u~_{i−1} + α2 u~_L + α3 (v − v~_{i−1}) + α4 (v − v~_L) + α5 (d − g)`;
    /// without an egoLeader, V0 stands in for it.
    #[inline]
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics {
        let [a1, a2, a3, a4, a5] = self.alphas;
        let (i, pred, l) = (ctx.vehicle, ctx.predecessor(), ctx.leader.unwrap_or(0));
        push(StateKind::Command, pred, a1);
        push(StateKind::Command, l, a2);
        push(StateKind::Speed, i, a3 + a4);
        push(StateKind::Speed, pred, -a3);
        push(StateKind::Speed, l, -a4);
        push(StateKind::Gap, i, -a5);
        Dynamics::Static
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_alphas_match_spec() {
        let a = PathParams::default().alphas();
        let expect = [0.5, 0.5, -0.3, -0.1, -0.04];
        for (x, y) in a.iter().zip(expect) {
            assert!((x - y).abs() < 1e-15, "{a:?}");
        }
    }
}
