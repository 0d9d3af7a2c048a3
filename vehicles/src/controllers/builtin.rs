//! The built-in controllers behind one enum (static dispatch on the hot path).

use serde::{Deserialize, Serialize};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::{
    Acc, AccParams, Gsbl, GsblParams, LeaderDriver, LeaderMode, Path, PathParams, Ploeg,
    PloegParams,
};
use crate::linear::{Dynamics, LinearContext, Linearise, StateKind};

/// Where a vehicle sits in its platoon: which neighbours it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Role {
    /// A platoon member ahead (V(i−1)).
    pub has_predecessor: bool,
    /// A platoon member behind (V(i+1)).
    pub has_follower: bool,
    /// An egoLeader (docs/model.md, *Configurations, egoLeader and topology*).
    pub has_leader: bool,
}

/// Parameters of every built-in law (defaults from docs/model.md, *Control laws*).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// ACC (and V0's CC).
    pub acc: AccParams,
    /// PLOEG.
    pub ploeg: PloegParams,
    /// PATH.
    pub path: PathParams,
    /// GSBL.
    pub gsbl: GsblParams,
}

impl ControllerParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.acc.validate().map_err(|e| e.under("acc"))?;
        self.ploeg.validate().map_err(|e| e.under("ploeg"))?;
        self.path.validate().map_err(|e| e.under("path"))?;
        self.gsbl.validate().map_err(|e| e.under("gsbl"))
    }
}

/// One of the built-in control laws.
#[derive(Debug, Clone, PartialEq)]
pub enum BuiltinController {
    /// V0's independent driver.
    Leader(LeaderDriver),
    /// ACC.
    Acc(Acc),
    /// PLOEG.
    Ploeg(Ploeg),
    /// PATH.
    Path(Path),
    /// GSBL.
    Gsbl(Gsbl),
}

impl BuiltinController {
    /// The controller of `kind` for a vehicle in `role`. `desired_speed` [m/s] is the CC
    /// set point (ACC, V0) or the external reference of a leaderless GSBL head.
    pub fn for_kind(
        kind: ControllerKind,
        role: Role,
        params: &ControllerParams,
        desired_speed: f64,
    ) -> Self {
        match kind {
            ControllerKind::Independent => Self::Leader(LeaderDriver {
                acc: params.acc,
                mode: LeaderMode::Cruise { desired_speed },
            }),
            ControllerKind::Acc => Self::Acc(Acc {
                params: params.acc,
                desired_speed,
            }),
            ControllerKind::Ploeg => Self::Ploeg(Ploeg {
                params: params.ploeg,
            }),
            ControllerKind::Path => Self::Path(Path::new(params.path)),
            ControllerKind::Gsbl => Self::Gsbl(Gsbl::new(params.gsbl, role, desired_speed)),
        }
    }

    /// The kind of law it runs.
    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Leader(_) => ControllerKind::Independent,
            Self::Acc(_) => ControllerKind::Acc,
            Self::Ploeg(_) => ControllerKind::Ploeg,
            Self::Path(_) => ControllerKind::Path,
            Self::Gsbl(_) => ControllerKind::Gsbl,
        }
    }

    /// V0's driver, if this is one (scenario events change its mode).
    pub fn as_leader_mut(&mut self) -> Option<&mut LeaderDriver> {
        match self {
            Self::Leader(l) => Some(l),
            _ => None,
        }
    }

    fn inner(&self) -> &dyn Controller {
        match self {
            Self::Leader(c) => c,
            Self::Acc(c) => c,
            Self::Ploeg(c) => c,
            Self::Path(c) => c,
            Self::Gsbl(c) => c,
        }
    }
}

impl Controller for BuiltinController {
    #[inline(always)]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        match self {
            Self::Leader(c) => c.desired_acceleration(inputs),
            Self::Acc(c) => c.desired_acceleration(inputs),
            Self::Ploeg(c) => c.desired_acceleration(inputs),
            Self::Path(c) => c.desired_acceleration(inputs),
            Self::Gsbl(c) => c.desired_acceleration(inputs),
        }
    }

    fn data_needs(&self) -> DataNeeds {
        self.inner().data_needs()
    }

    #[inline]
    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        match self {
            Self::Leader(c) => c.equilibrium_gap(speed),
            Self::Acc(c) => c.equilibrium_gap(speed),
            Self::Ploeg(c) => c.equilibrium_gap(speed),
            Self::Path(c) => c.equilibrium_gap(speed),
            Self::Gsbl(c) => c.equilibrium_gap(speed),
        }
    }

    fn letter(&self) -> char {
        self.kind().letter()
    }
}

impl Linearise for BuiltinController {
    #[inline]
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics {
        match self {
            Self::Leader(c) => c.terms(ctx, push),
            Self::Acc(c) => c.terms(ctx, push),
            Self::Ploeg(c) => c.terms(ctx, push),
            Self::Path(c) => c.terms(ctx, push),
            Self::Gsbl(c) => c.terms(ctx, push),
        }
    }

    #[inline]
    fn uses_external_reference(&self, ctx: &LinearContext) -> bool {
        match self {
            Self::Leader(c) => c.uses_external_reference(ctx),
            Self::Acc(c) => c.uses_external_reference(ctx),
            Self::Ploeg(c) => c.uses_external_reference(ctx),
            Self::Path(c) => c.uses_external_reference(ctx),
            Self::Gsbl(c) => c.uses_external_reference(ctx),
        }
    }
}

#[cfg(test)]
mod tests {
    use net_models::Beacon;
    use proptest::prelude::*;
    use sim_core::{SimDuration, SimTime};

    use super::*;
    use crate::controller::{EgoState, RadarTarget};

    /// A platoon cruising at `speed`: the ego at `position` with every neighbour its law
    /// reads placed at its equilibrium, and beacons sent `age` ago with the state they had
    /// then (positions one age of travel back, the same speed, no acceleration or command).
    struct SteadyState {
        time_s: f64,
        ego: EgoState,
        radar: RadarTarget,
        predecessor: Beacon,
        leader: Beacon,
        follower: Beacon,
        needs: DataNeeds,
    }

    impl SteadyState {
        fn new(
            law: &BuiltinController,
            speed: f64,
            position: f64,
            follower_gap: f64,
            role: Role,
            age: SimDuration,
        ) -> Self {
            let (length, now) = (4.0, SimTime::from_nanos(12_340_000_000));
            let sent_at = SimTime::from_nanos(now.as_nanos() - age.as_nanos());
            let travelled = now.as_secs_f64() - sent_at.as_secs_f64();
            let (gap, follower_gap) = match law.equilibrium_gap(speed) {
                EquilibriumGap::Gap(gap) => (gap, follower_gap),
                // in the middle of a platoon: the gap of its follower, whatever law that runs
                EquilibriumGap::SameAsFollower { .. }
                    if role.has_predecessor && role.has_follower =>
                {
                    (follower_gap, follower_gap)
                }
                // at the tail: its own spacing; at the head the spring to its follower is
                // the only one, so the steady state has the follower at that spacing
                EquilibriumGap::SameAsFollower { alone } => (alone, alone),
            };
            let beacon = |front_now: f64| Beacon {
                sent_at,
                position: front_now - speed * travelled,
                speed,
                length,
                ..Beacon::default()
            };
            let predecessor_front = position + gap + length;
            Self {
                time_s: now.as_secs_f64(),
                ego: EgoState {
                    position,
                    speed,
                    length,
                    ..EgoState::default()
                },
                radar: RadarTarget { gap, speed },
                predecessor: beacon(predecessor_front),
                // the egoLeader somewhere further ahead, at the same speed
                leader: beacon(predecessor_front + 3.0 * (gap + length)),
                follower: beacon(position - length - follower_gap),
                needs: law.data_needs(),
            }
        }

        fn inputs(&self) -> ControlInputs<'_> {
            let n = &self.needs;
            ControlInputs {
                time_s: self.time_s,
                dt_s: 0.01,
                ego: self.ego,
                radar: n.radar.then_some(self.radar),
                predecessor: n.predecessor_beacon.then_some(&self.predecessor),
                leader: n.leader_beacon.then_some(&self.leader),
                follower: n.follower_beacon.then_some(&self.follower),
            }
        }
    }

    /// Moves the state `(kind, vehicle)` of the steady state by `eps` in every input that
    /// measures it (vehicle 2 is the ego, 1 its predecessor, 0 the egoLeader, 3 its
    /// follower). `false` if no input of this law carries that state.
    fn perturb(s: &mut SteadyState, kind: StateKind, vehicle: usize, eps: f64) -> bool {
        match (kind, vehicle) {
            (StateKind::Gap, 2) => s.radar.gap += eps,
            (StateKind::Speed, 2) => s.ego.speed += eps,
            (StateKind::Accel, 2) => s.ego.acceleration += eps,
            (StateKind::Command, 2) => s.ego.command += eps,
            (StateKind::Speed, 1) => {
                s.radar.speed += eps;
                s.predecessor.speed += eps;
            }
            (StateKind::Command, 1) => s.predecessor.command += eps,
            (StateKind::Speed, 0) => s.leader.speed += eps,
            (StateKind::Command, 0) => s.leader.command += eps,
            // the follower's gap grows when it falls back
            (StateKind::Gap, 3) => s.follower.position -= eps,
            (StateKind::Speed, 3) => s.follower.speed += eps,
            _ => return false,
        }
        true
    }

    /// Each law's linear terms are its own derivatives: moving one state of the steady
    /// state by ε changes the law's output by (sum of that state's gains)·ε, and states
    /// with no term do not move it (PLOEG: its Euler step `u + dt·u̇`, so the terms are
    /// those of u̇).
    #[test]
    fn linear_terms_are_the_laws_derivatives() {
        let kinds = [
            StateKind::Gap,
            StateKind::Speed,
            StateKind::Accel,
            StateKind::Command,
        ];
        let (dt, eps) = (0.01, 1e-3);
        for kind in ControllerKind::FOLLOWERS {
            for (has_leader, has_follower) in
                [(true, true), (true, false), (false, true), (false, false)]
            {
                for speed in [5.0, 27.0] {
                    let role = Role {
                        has_predecessor: true,
                        has_follower,
                        has_leader,
                    };
                    let desired = if kind == ControllerKind::Gsbl {
                        speed
                    } else {
                        speed + 20.0
                    };
                    let law = BuiltinController::for_kind(
                        kind,
                        role,
                        &ControllerParams::default(),
                        desired,
                    );
                    let ctx = LinearContext {
                        vehicle: 2,
                        leader: has_leader.then_some(0),
                        follower: has_follower.then_some(3),
                    };
                    let mut terms = Vec::new();
                    let dynamics = law.terms(&ctx, &mut |k, j, gain| terms.push((k, j, gain)));
                    let steady =
                        SteadyState::new(&law, speed, 800.0, 20.0, role, SimDuration::ZERO);
                    let u0 = law.clone().desired_acceleration(&steady.inputs());
                    for vehicle in 0..4 {
                        for state in kinds {
                            let expected: f64 = terms
                                .iter()
                                .filter(|t| (t.0, t.1) == (state, vehicle))
                                .map(|t| t.2)
                                .sum();
                            let mut moved =
                                SteadyState::new(&law, speed, 800.0, 20.0, role, SimDuration::ZERO);
                            if !perturb(&mut moved, state, vehicle, eps) {
                                assert_eq!(expected, 0.0, "{kind:?}: a term on {state:?} of V{vehicle}, which no input carries");
                                continue;
                            }
                            let u = law.clone().desired_acceleration(&moved.inputs());
                            let derivative = match dynamics {
                                Dynamics::Integrating => {
                                    let own = f64::from(u8::from(
                                        (state, vehicle) == (StateKind::Command, 2),
                                    ));
                                    ((u - u0) / eps - own) / dt
                                }
                                _ => (u - u0) / eps,
                            };
                            assert!(
                                (derivative - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                                "{kind:?} {role:?} at {speed} m/s, {state:?} of V{vehicle}: law {derivative}, terms {expected}"
                            );
                        }
                    }
                }
            }
        }
    }

    proptest! {
        /// Every built-in follower law, in every role, asks for nothing at its own
        /// equilibrium gap. ACC, PLOEG and PATH give exactly 0 (each gap term cancels the
        /// gap the law itself states); GSBL reconstructs its follower's gap from beacon
        /// positions, so its two gap terms cancel only to the rounding of positions of a
        /// few km (≈ 1e-12 m): 1e-9 m/s² bounds that with a wide margin, while a 1 mm gap
        /// error gives more than 1e-6 m/s² in every law (least in PLOEG's Euler step:
        /// dt·k_p/h × 1 mm = 4e-6 m/s²).
        #[test]
        fn at_equilibrium_every_builtin_follower_commands_zero(
            speed in 1.0..40.0f64,
            kind in prop::sample::select(ControllerKind::FOLLOWERS.to_vec()),
            (has_predecessor, has_follower, has_leader) in any::<(bool, bool, bool)>(),
            set_point_margin in 0.0..20.0f64,
            position in 0.0..5_000.0f64,
            follower_gap in 2.0..80.0f64,
            age_ms in 0u64..500,
        ) {
            let role = Role { has_predecessor, has_follower, has_leader };
            // the steady state cruises at `speed`: ACC's set point may lie above it (its CC
            // then saturates and the spacing law decides), GSBL's external reference is it
            let desired_speed = match kind {
                ControllerKind::Gsbl => speed,
                _ => speed + set_point_margin,
            };
            let mut law =
                BuiltinController::for_kind(kind, role, &ControllerParams::default(), desired_speed);
            prop_assert_eq!(law.kind(), kind);
            let age = SimDuration::from_nanos(age_ms * 1_000_000);
            let steady = SteadyState::new(&law, speed, position, follower_gap, role, age);
            let u = law.desired_acceleration(&steady.inputs());
            prop_assert!(u.abs() < 1e-9, "{:?} in {:?} at {} m/s: u = {}", kind, role, speed, u);
        }
    }

    #[test]
    fn a_nested_parameter_error_carries_its_full_key() {
        let mut p = ControllerParams::default();
        p.acc.cc.gain = -1.0;
        let e = p.validate().unwrap_err();
        assert_eq!(e.path.to_string(), "acc.cc.gain");
        assert_eq!(
            e.to_string(),
            "invalid `acc.cc.gain` = -1: expected finite and >= 0"
        );
        let mut p = ControllerParams::default();
        p.gsbl.r_max = p.gsbl.r_min / 2.0;
        assert_eq!(p.validate().unwrap_err().path.to_string(), "gsbl.r_max");
        assert!(ControllerParams::default().validate().is_ok());
    }
}
