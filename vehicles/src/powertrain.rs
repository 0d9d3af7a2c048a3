//! Actuation and integration, separate from every control law (docs/model.md, *Vehicle dynamics*).
//!
//! One step of a vehicle, from the start-of-step state, is
//! 1. [`bound_command`]: SUMO's bounds on the controller output `u` (its speed planning:
//!    no more than `a_max`, never a negative speed, and, without a radar target, never a
//!    planned speed below 1 mm/s). The bounded value is what is stored, broadcast and
//!    integrated by PLOEG.
//! 2. [`FirstOrderLag::actuate`]: SUMO's `FirstOrderLagModel`,
//!    `a_k = clamp(α·u_k + (1−α)·a_{k−1}, −b_max, a_max)`, `α = dt/(τ + dt)`.
//! 3. [`integrate_ballistic`]: `v' = max(0, v + dt·a)`, `x' = x + dt·(v + v')/2`, realised
//!    acceleration `(v' − v)/dt`.

use serde::{Deserialize, Serialize};
use sim_core::error::positive;
use sim_core::FieldError;

/// Lowest speed SUMO lets a vehicle without a radar target plan [m/s] (1 mm/s).
pub const MIN_FREE_SPEED_MPS: f64 = 0.001;

/// Kinematic state of one vehicle at an instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VehicleState {
    /// Front-bumper position along the road \[m\].
    pub position: f64,
    /// Speed [m/s].
    pub speed: f64,
    /// Realised acceleration of the step that led to this state [m/s²].
    pub acceleration: f64,
    /// Stored (bounded) controller output of that step [m/s²].
    pub command: f64,
}

/// Powertrain of an automated vehicle (defaults: Plexe's vehicle type).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PowertrainParams {
    /// First-order actuation lag τ \[s\]. Default 0.5.
    pub lag_s: f64,
    /// Maximum acceleration a_max [m/s²]. Default 2.5.
    pub max_accel: f64,
    /// Maximum deceleration b_max (positive) [m/s²]. Default 9.
    pub max_decel: f64,
}

impl Default for PowertrainParams {
    fn default() -> Self {
        // Plexe vehicle type (plexe `src/plexe/...` vType and SUMO MSCFModel_CC defaults)
        Self {
            lag_s: 0.5,
            max_accel: 2.5,
            max_decel: 9.0,
        }
    }
}

impl PowertrainParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("lag_s", self.lag_s)?;
        positive("max_accel", self.max_accel)?;
        positive("max_decel", self.max_decel)
    }
}

/// SUMO's bounds on a controller output (docs/model.md, *Bounds on the command*).
///
/// `u ← min(u, a_max)`, `u ← max(u, −v/dt)`, and without a radar target
/// `u ← max(u, (0.001 − v)/dt)`. A NaN command is treated as 0 (coast) so that a faulty
/// user controller cannot poison the state.
pub fn bound_command(u: f64, speed: f64, dt: f64, max_accel: f64, has_radar_target: bool) -> f64 {
    let u = if u.is_nan() { 0.0 } else { u };
    let mut bounded = u.min(max_accel).max(-speed / dt);
    if !has_radar_target {
        bounded = bounded.max((MIN_FREE_SPEED_MPS - speed) / dt);
    }
    bounded
}

/// Discrete first-order lag from commanded to actual acceleration (SUMO `FirstOrderLagModel`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderLag {
    alpha: f64,
    max_accel: f64,
    max_decel: f64,
}

impl FirstOrderLag {
    /// Builds the lag for step `dt` \[s\].
    pub fn new(params: &PowertrainParams, dt: f64) -> Result<Self, FieldError> {
        params.validate()?;
        positive("dt_s", dt)?;
        Ok(Self {
            alpha: dt / (params.lag_s + dt),
            max_accel: params.max_accel,
            max_decel: params.max_decel,
        })
    }

    /// The smoothing factor α = dt/(τ + dt).
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Actual acceleration for the command `u` given the previous actual acceleration.
    pub fn actuate(&self, command: f64, previous_accel: f64) -> f64 {
        (self.alpha * command + (1.0 - self.alpha) * previous_accel)
            .max(-self.max_decel)
            .min(self.max_accel)
    }

    /// One whole step: bounds `u`, actuates, integrates. Returns the next state.
    pub fn step(
        &self,
        state: &VehicleState,
        controller_output: f64,
        dt: f64,
        has_radar_target: bool,
    ) -> VehicleState {
        let command = bound_command(
            controller_output,
            state.speed,
            dt,
            self.max_accel,
            has_radar_target,
        );
        self.advance(state, command, dt)
    }

    /// Actuates an already bounded `command` and integrates one step.
    pub fn advance(&self, state: &VehicleState, command: f64, dt: f64) -> VehicleState {
        let accel = self.actuate(command, state.acceleration);
        let (position, speed, realised) =
            integrate_ballistic(state.position, state.speed, accel, dt);
        VehicleState {
            position,
            speed,
            acceleration: realised,
            command,
        }
    }
}

/// SUMO's ballistic update: returns `(x', v', realised a)`.
pub fn integrate_ballistic(position: f64, speed: f64, accel: f64, dt: f64) -> (f64, f64, f64) {
    let next_speed = (speed + dt * accel).max(0.0);
    let next_position = position + dt * (speed + next_speed) * 0.5;
    (next_position, next_speed, (next_speed - speed) / dt)
}

/// SUMO's default (Euler) update, `x' = x + dt·v'`: returns `(x', v', realised a)`.
pub fn integrate_euler(position: f64, speed: f64, accel: f64, dt: f64) -> (f64, f64, f64) {
    let next_speed = (speed + dt * accel).max(0.0);
    (
        position + dt * next_speed,
        next_speed,
        (next_speed - speed) / dt,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_step_response_matches_closed_form() {
        // constant command u from rest: a_k = u (1 - (1-α)^(k+1)), independently derived
        let dt = 0.01;
        let lag = FirstOrderLag::new(&PowertrainParams::default(), dt).unwrap();
        let alpha = dt / (0.5 + dt);
        let u = 1.0;
        let mut a = 0.0;
        for k in 0..2000 {
            a = lag.actuate(u, a);
            let closed = u * (1.0 - (1.0 - alpha).powi(k + 1));
            assert!((a - closed).abs() < 1e-12, "step {k}: {a} vs {closed}");
        }
    }

    #[test]
    fn lag_output_is_clamped_but_command_is_not() {
        let lag = FirstOrderLag::new(&PowertrainParams::default(), 0.01).unwrap();
        assert_eq!(lag.actuate(-1000.0, -8.9), -9.0);
        assert_eq!(lag.actuate(1000.0, 2.4), 2.5);
        // command bounds: a_max above, -v/dt below, nothing else with a target
        assert_eq!(bound_command(5.0, 10.0, 0.01, 2.5, true), 2.5);
        assert_eq!(bound_command(-50.0, 10.0, 0.01, 2.5, true), -50.0);
        assert_eq!(bound_command(-5000.0, 10.0, 0.01, 2.5, true), -1000.0);
        // without a target the planned speed stays >= 1 mm/s
        assert!((bound_command(-8.0, 0.0, 0.01, 2.5, false) - 0.1).abs() < 1e-12);
        assert_eq!(bound_command(f64::NAN, 10.0, 0.01, 2.5, true), 0.0);
    }

    #[test]
    fn ballistic_stops_without_reversing() {
        let (x, v, a) = integrate_ballistic(0.0, 0.05, -9.0, 0.01);
        assert_eq!(v, 0.0);
        assert!((a + 5.0).abs() < 1e-12);
        assert!((x - 0.00025).abs() < 1e-15);
    }

    #[test]
    fn invalid_params_name_the_field() {
        let p = PowertrainParams {
            lag_s: f64::NAN,
            ..Default::default()
        };
        let e = FirstOrderLag::new(&p, 0.01).unwrap_err();
        assert_eq!(e.path.to_string(), "lag_s");
    }
}
