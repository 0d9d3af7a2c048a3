//! GSBL bidirectional CACC (Giordano, Segata, Blanchini, Lo Cigno, "The joint network /
//! control design of platooning algorithms can enforce guaranteed safety constraints",
//! Ad Hoc Networks 2019), with the mixed-platoon override heuristic of docs/model.md, *Control laws*.
//!
//! With bumper-to-bumper gaps g_i (to the predecessor) and g_{i+1} (of the follower):
//! `u_i = k(g_i − d) − k(g_{i+1} − d) − h(v_i − v_{i−1}) − h(v_i − v_{i+1}) − r(v_i − v_r)`,
//! dropping the predecessor terms at a platoon head and the follower terms at its tail.
//! The predecessor is measured by radar; the follower's position and speed come from its
//! beacon, predicted to the current instant t. `v_r` is the egoLeader's speed (Cruise) or
//! the override target (Override), or an external reference for a leaderless head.

use serde::{Deserialize, Serialize};
use sim_core::error::{ensure, finite, non_negative, positive};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::Role;
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// GSBL parameters, including the override heuristic's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GsblParams {
    /// Spring gain k [1/s²]. Default 0.7.
    pub k: f64,
    /// Damper gain h [1/s]. Default 0.71.
    pub h: f64,
    /// Nominal speed-reference gain r [1/s]. Default √0.5.
    pub r: f64,
    /// Spacing d \[m\]. Default 5.
    pub spacing_m: f64,
    /// Run the override heuristic. Default true.
    pub override_enabled: bool,
    /// Override threshold δ_a on the leader's u [m/s²]. Default −2.
    pub override_threshold: f64,
    /// Override horizon δ_t \[s\]. Default 1.
    pub override_horizon_s: f64,
    /// Lower bound of the adaptive r [1/s]. Default √0.5.
    pub r_min: f64,
    /// Upper bound of the adaptive r [1/s]. Default 8.
    pub r_max: f64,
    /// Gap below which closing in triggers the override \[m\]. Default 4.
    pub close_gap_m: f64,
    /// Closing speed v_i − v_{i−1} above which a close gap triggers the override [m/s].
    /// Default 0.1.
    pub closing_speed: f64,
    /// Bound δ̄ of an optional synthetic disturbance added to u [m/s²] (docs/model.md, *Control laws*: "an
    /// optional bounded synthetic δ (|δ| ≤ δ̄, seeded)" for robustness studies). When
    /// positive, the single-platoon kernel adds a fresh uniform draw from [−δ̄, δ̄] to every
    /// GSBL vehicle's output at every control step, from the vehicle's own random
    /// substream `("gsbl-delta", i)`. Default 0: off, and no random numbers are drawn.
    pub synthetic_delta_max: f64,
}

impl Default for GsblParams {
    fn default() -> Self {
        let sqrt_half = 0.5_f64.sqrt();
        Self {
            k: 0.7,
            h: 0.71,
            r: sqrt_half,
            spacing_m: 5.0,
            override_enabled: true,
            override_threshold: -2.0,
            override_horizon_s: 1.0,
            r_min: sqrt_half,
            r_max: 8.0,
            close_gap_m: 4.0,
            closing_speed: 0.1,
            synthetic_delta_max: 0.0,
        }
    }
}

impl GsblParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("k", self.k)?;
        non_negative("h", self.h)?;
        non_negative("r", self.r)?;
        non_negative("spacing_m", self.spacing_m)?;
        finite("override_threshold", self.override_threshold)?;
        non_negative("override_horizon_s", self.override_horizon_s)?;
        positive("r_min", self.r_min)?;
        positive("r_max", self.r_max)?;
        ensure(self.r_max >= self.r_min, "r_max", self.r_max, ">= r_min")?;
        non_negative("close_gap_m", self.close_gap_m)?;
        non_negative("closing_speed", self.closing_speed)?;
        non_negative("synthetic_delta_max", self.synthetic_delta_max)
    }
}

/// State of the override heuristic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GsblMode {
    /// Follow the egoLeader's speed with the nominal r.
    Cruise,
    /// Track the leader's announced deceleration with an adaptive r.
    Override,
}

/// GSBL vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Gsbl {
    params: GsblParams,
    role: Role,
    /// External speed reference for a GSBL head with no egoLeader [m/s].
    reference_speed: f64,
    mode: GsblMode,
    override_speed: f64,
    gain_r: f64,
    last_leader_beacon: Option<(sim_core::SimTime, u64)>,
}

impl Gsbl {
    /// Builds a GSBL controller for a vehicle with the given neighbours.
    /// `reference_speed` [m/s] is used only when the vehicle has no egoLeader.
    pub fn new(params: GsblParams, role: Role, reference_speed: f64) -> Self {
        Self {
            gain_r: params.r,
            params,
            role,
            reference_speed,
            mode: GsblMode::Cruise,
            override_speed: reference_speed,
            last_leader_beacon: None,
        }
    }

    /// The parameters it runs with.
    pub fn params(&self) -> &GsblParams {
        &self.params
    }

    /// Current heuristic state.
    pub fn mode(&self) -> GsblMode {
        self.mode
    }

    /// Current speed-reference gain r [1/s].
    pub fn gain_r(&self) -> f64 {
        self.gain_r
    }

    /// Runs the override heuristic on a fresh egoLeader beacon `(v_l, u_l)`.
    fn on_leader_beacon(&mut self, inputs: &ControlInputs<'_>, leader_speed: f64, leader_u: f64) {
        let p = &self.params;
        let v = inputs.ego.speed;
        if leader_u >= 0.0 {
            self.mode = GsblMode::Cruise;
        } else {
            let closing_in = inputs
                .radar
                .is_some_and(|t| t.gap <= p.close_gap_m && v - t.speed > p.closing_speed);
            if leader_u <= p.override_threshold || closing_in {
                self.mode = GsblMode::Override;
            }
        }
        match self.mode {
            GsblMode::Cruise => self.gain_r = p.r,
            GsblMode::Override => {
                let desired_accel = leader_u;
                self.override_speed = leader_speed + leader_u * p.override_horizon_s;
                let dv = v - self.override_speed;
                self.gain_r = if dv == 0.0 {
                    p.r_max
                } else {
                    (desired_accel / dv).abs().clamp(p.r_min, p.r_max)
                };
            }
        }
    }
}

impl Controller for Gsbl {
    #[inline]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        let p = self.params;
        let t = inputs.time_s;
        let ego = &inputs.ego;
        let v = ego.speed;
        if self.role.has_follower && inputs.follower.is_none() {
            return 0.0;
        }
        let speed_reference = if self.role.has_leader {
            let Some(leader) = inputs.leader else {
                return 0.0;
            };
            let stamp = (leader.sent_at, leader.sequence);
            if p.override_enabled && self.last_leader_beacon != Some(stamp) {
                self.last_leader_beacon = Some(stamp);
                self.on_leader_beacon(inputs, leader.speed, leader.command);
            }
            match self.mode {
                GsblMode::Cruise => leader.predicted_speed(t),
                GsblMode::Override => self.override_speed,
            }
        } else {
            self.reference_speed
        };
        let mut u = -self.gain_r * (v - speed_reference);
        if self.role.has_predecessor {
            if let Some(target) = inputs.radar {
                u += p.k * (target.gap - p.spacing_m) - p.h * (v - target.speed);
            }
        }
        if let (true, Some(follower)) = (self.role.has_follower, inputs.follower) {
            let follower_gap = ego.position - ego.length - follower.predicted_position(t);
            let follower_speed = follower.predicted_speed(t);
            u += -p.k * (follower_gap - p.spacing_m) - p.h * (v - follower_speed);
        }
        u
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: self.role.has_predecessor,
            predecessor_beacon: false,
            leader_beacon: self.role.has_leader,
            follower_beacon: self.role.has_follower,
        }
    }

    fn equilibrium_gap(&self, _speed: f64) -> EquilibriumGap {
        EquilibriumGap::SameAsFollower {
            alone: self.params.spacing_m,
        }
    }

    fn letter(&self) -> char {
        ControllerKind::Gsbl.letter()
    }
}

impl Linearise for Gsbl {
    /// The law of Giordano et al. 2019 (the module's equation) in Cruise mode with the
    /// nominal r: `u = −r(v − v_r) + k(g_i − d) − h(v − v_{i−1}) [− k(g_{i+1} − d) −
    /// h(v − v_{i+1})]`, v_r the egoLeader's speed (an external reference without one),
    /// the bracket only with a follower. The neighbours are those of `ctx`.
    #[inline]
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics {
        let (g, i) = (&self.params, ctx.vehicle);
        push(StateKind::Speed, i, -g.r - g.h);
        if let Some(l) = ctx.leader {
            push(StateKind::Speed, l, g.r);
        }
        push(StateKind::Gap, i, g.k);
        push(StateKind::Speed, ctx.predecessor(), g.h);
        if let Some(f) = ctx.follower {
            push(StateKind::Gap, f, -g.k);
            push(StateKind::Speed, i, -g.h);
            push(StateKind::Speed, f, g.h);
        }
        Dynamics::Static
    }

    fn uses_external_reference(&self, ctx: &LinearContext) -> bool {
        ctx.leader.is_none()
    }
}
