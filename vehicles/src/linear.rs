//! Linear terms of a control law about a platoon's steady state: the one thing a law
//! tells the linear analysis (which assembles the matrices, judges stability and computes
//! frequency responses from these terms alone).
//!
//! About cruising at a common speed v*, with every vehicle at its equilibrium gap, a law
//! is written in the deviations from that steady state as a sum of `gain × state`, each
//! state named by its [`StateKind`] and the index of the vehicle that owns it. The terms
//! are the continuous-time, fresh-data form: communicated values are the sender's current
//! ones (the *perfect-communication* limit, in which PATH's prediction is off and GSBL's
//! is the identity), saturations are ignored, ACC sits on its ACC branch and GSBL in
//! Cruise mode with the nominal r.
//!
//! ```
//! use vehicles::linear::{Dynamics, LinearContext, Linearise, StateKind};
//! use vehicles::{Ploeg, PloegParams};
//!
//! let ploeg = Ploeg { params: PloegParams::default() };
//! let ctx = LinearContext { vehicle: 2, leader: Some(1), follower: None };
//! let mut terms = Vec::new();
//! let dynamics = ploeg.terms(&ctx, &mut |kind, vehicle, gain| terms.push((kind, vehicle, gain)));
//! assert_eq!(dynamics, Dynamics::Integrating);
//! // u̇ carries −u/h of its own stored command and +u~/h of its predecessor's
//! assert!(terms.contains(&(StateKind::Command, 2, -2.0)));
//! assert!(terms.contains(&(StateKind::Command, 1, 2.0)));
//! ```

/// One kind of per-vehicle state of the linear model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum StateKind {
    /// Gap deviation g_i − g_i* (V_i's radar distance to V(i−1)) \[m\].
    Gap,
    /// Speed deviation v_i − v* \[m/s\].
    Speed,
    /// Actual acceleration a_i (discrete: of the previous step) \[m/s²\].
    Accel,
    /// Controller output u_i (discrete: the stored one of the previous step, which is what
    /// beacons carry) \[m/s²\].
    Command,
}

/// How the terms of a law make its command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dynamics {
    /// A static law: `u = Σ terms` (ACC, PATH, GSBL).
    Static,
    /// A dynamic law: `u̇ = Σ terms`, integrated on its own stored output (PLOEG).
    Integrating,
    /// The command follows the vehicle's own profile and none of the platoon's states:
    /// it is the linear model's input (V0's independent driver).
    Input,
}

/// Where the linearised vehicle sits: its own index and those of the neighbours whose
/// data its law may read. The neighbours given here are authoritative for the terms (a
/// law built for another role still answers for this one).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinearContext {
    /// Index i of the vehicle (≥ 1 for a follower; its predecessor is i − 1).
    pub vehicle: usize,
    /// Index of its egoLeader, if it has one.
    pub leader: Option<usize>,
    /// Index of its follower V(i+1), if there is one.
    pub follower: Option<usize>,
}

impl LinearContext {
    /// Index of the predecessor V(i−1) (the vehicle its radar measures).
    pub fn predecessor(&self) -> usize {
        self.vehicle.saturating_sub(1)
    }
}

/// A control law that can state its linear terms about the steady state.
pub trait Linearise {
    /// Calls `push(kind, vehicle, gain)` once per term of the law of `ctx.vehicle` (a
    /// term may repeat a state: gains of the same state add up) and says how the terms
    /// make the command.
    fn terms(&self, ctx: &LinearContext, push: &mut dyn FnMut(StateKind, usize, f64)) -> Dynamics;

    /// Whether the law also tracks an external speed reference (a virtual leader, column
    /// 0 of the extended connectivity matrix). Default `false`.
    fn uses_external_reference(&self, _ctx: &LinearContext) -> bool {
        false
    }
}
