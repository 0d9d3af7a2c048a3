//! # vehicles: dynamics, control laws and platoon topology
//!
//! A guided tour:
//!
//! - [`Configuration`] parses the study's configuration strings (`-PLP`: V0 independent,
//!   then PATH, PLOEG, PATH) and elects each vehicle's egoLeader (docs/model.md, *Configurations, egoLeader and topology*).
//! - [`powertrain`] turns a controller output into motion exactly as SUMO does: bounds on
//!   `u`, the first-order lag, the ballistic update. It is separate from every law.
//! - [`Controller`] is the trait every law implements: a desired acceleration from
//!   [`ControlInputs`] (own state, radar, the latest received beacons). The built-ins
//!   ([`Acc`], [`Ploeg`], [`Path`], [`Gsbl`], V0's [`LeaderDriver`]) sit in
//!   [`BuiltinController`]; a user's `Box<dyn Controller>` works the same way.
//! - [`linear`]: each built-in law also states its linear terms about the steady state
//!   ([`Linearise`]), from which the root crate's analysis assembles its matrices.
//!
//! ```
//! use vehicles::powertrain::{FirstOrderLag, PowertrainParams, VehicleState};
//! use vehicles::{BuiltinController, Configuration, ControlInputs, Controller,
//!                ControllerParams, EgoState, RadarTarget, Role};
//!
//! let config: Configuration = "-AL".parse()?;
//! let v = 100.0 / 3.6;
//! let mut acc = BuiltinController::for_kind(config.kind(1), Role::default(),
//!                                            &ControllerParams::default(), v + 10.0);
//! // at the ACC equilibrium gap 2 + 1.2 v the law asks for nothing
//! let inputs = ControlInputs {
//!     time_s: 0.0, dt_s: 0.01,
//!     ego: EgoState { speed: v, length: 4.0, ..EgoState::default() },
//!     radar: Some(RadarTarget { gap: 2.0 + 1.2 * v, speed: v }),
//!     predecessor: None, leader: None, follower: None,
//! };
//! let u = acc.desired_acceleration(&inputs);
//! assert!(u.abs() < 1e-12);
//! let lag = FirstOrderLag::new(&PowertrainParams::default(), 0.01)?;
//! let next = lag.step(&VehicleState { speed: v, ..VehicleState::default() }, u, 0.01, true);
//! assert!((next.position - 0.01 * v).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![forbid(unsafe_code)]

mod config;
pub mod connectivity;
mod controller;
pub mod controllers;
pub mod eidm;
pub mod linear;
pub mod powertrain;
pub mod topology;

pub use config::{elect_ego_leaders, ConfigError, Configuration, ControllerKind};
pub use controller::{ControlInputs, Controller, DataNeeds, EgoState, EquilibriumGap, RadarTarget};
pub use controllers::{
    Acc, AccParams, BuiltinController, CcParams, ControllerParams, Gsbl, GsblMode, GsblParams,
    LeaderDriver, LeaderMode, Path, PathParams, Ploeg, PloegParams, Role,
};
pub use eidm::{Eidm, EidmParams};
pub use linear::{Dynamics, LinearContext, Linearise, StateKind};
pub use powertrain::{FirstOrderLag, PowertrainParams, VehicleState};
pub use sim_core::FieldError;
