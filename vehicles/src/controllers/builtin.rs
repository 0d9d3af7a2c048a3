//! The built-in controllers behind one enum (static dispatch on the hot path).

use serde::{Deserialize, Serialize};
use sim_core::FieldError;

use crate::config::ControllerKind;
use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
use crate::controllers::{
    Acc, AccParams, Gsbl, GsblParams, LeaderDriver, LeaderMode, Path, PathParams, Ploeg,
    PloegParams,
};

/// Where a vehicle sits in its platoon: which neighbours it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Role {
    /// A platoon member ahead (V(i−1)).
    pub has_predecessor: bool,
    /// A platoon member behind (V(i+1)).
    pub has_follower: bool,
    /// An egoLeader (SPEC §4).
    pub has_leader: bool,
}

/// Parameters of every built-in law (defaults from SPEC §3).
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
    #[inline]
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

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        self.inner().equilibrium_gap(speed)
    }

    fn letter(&self) -> char {
        self.inner().letter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
