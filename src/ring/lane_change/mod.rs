//! Lane changes on the ring: the decision models a vehicle uses to pick its lane.
//!
//! The kernel ([`crate::ring::kernel`]) keeps the scheduling (when a vehicle decides) and
//! the application of a change (lane orders, statistics); everything else sits behind
//! [`LaneChangeModel`]:
//!
//! - the kernel asks the model *when* to call it ([`LaneChangeModel::schedule`]), builds a
//!   [`Situation`] for the deciding vehicle (its leader and follower, the leader and
//!   follower it would have in each lane it may enter, and a [`CarFollowing`] oracle for
//!   the accelerations any vehicle would want behind any other) and applies the
//!   [`Decision`];
//! - the model owns its per-vehicle state (sized by [`LaneChangeModel::start`], indexed by
//!   [`Situation::vehicle`]), so a model with accumulators or timers needs no kernel
//!   change;
//! - a model may also advise human drivers in their car-following of every step
//!   ([`LaneChangeModel::advice`]: a virtual leader to keep behind, as no passing on the
//!   right does).
//!
//! Rules of the ring that hold for every model (see `docs/model.md`, *Ring road*): platoon
//! members never decide (they keep their lane), and a lane whose vehicle behind the
//! deciding one would be a platoon member other than its head is not offered (platoons
//! are closed formations).
//!
//! [`lc2013`] is SUMO's LC2013, the default; [`mobil`] is MOBIL (Kesting, Treiber, Helbing
//! 2007) in its asymmetric form; [`LaneChangeSpec`] picks the model of a run.

pub mod lc2013;
pub mod mobil;

use serde::{Deserialize, Serialize};
use sim_core::{FieldError, VehicleId};
use vehicles::RadarTarget;

use crate::ring::VehicleKind;
use lc2013::{FollowLimits, Lc2013, Lc2013Params};
use mobil::{Mobil, MobilParams};

/// Direction of a lane change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Towards lane + 1 (overtaking).
    Left,
    /// Towards lane − 1 (keep right).
    Right,
}

/// One vehicle next to the deciding one, at the current positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Neighbour {
    /// Its id.
    pub id: VehicleId,
    /// Its law.
    pub kind: VehicleKind,
    /// Bumper gap \[m\]: from the deciding vehicle to it when it is a leader, from it to
    /// the deciding vehicle when it is a follower (measured along the ring, whatever the
    /// radar range).
    pub gap: f64,
    /// Its speed [m/s].
    pub speed: f64,
    /// Its realised acceleration of the last step [m/s²].
    pub acceleration: f64,
    /// Its desired speed [m/s].
    pub desired_speed: f64,
    /// (platoon, index in it) if it is a platoon member.
    pub platoon: Option<(u32, u32)>,
}

/// A lane the deciding vehicle may enter, with the vehicles it would be between.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetLane {
    /// The lane (0 rightmost).
    pub lane: usize,
    /// The vehicle that would be ahead (`None`: the lane is empty).
    pub leader: Option<Neighbour>,
    /// The vehicle that would be behind (`None`: the lane is empty; with a single vehicle
    /// in the lane it is also the leader).
    pub follower: Option<Neighbour>,
}

/// The car-following accelerations a lane-change model weighs: what a vehicle of the run
/// would want at its current speed behind a given leader.
pub trait CarFollowing {
    /// The acceleration `vehicle` would want at its current speed behind `leader` at the
    /// current positions (`None`, the vehicle itself, or a leader beyond radar range: free
    /// road) [m/s²]. Human drivers answer with EIDM's lane-change acceleration (no
    /// reaction time, no driving error, state unchanged), automated vehicles with the ACC
    /// law at their desired speed.
    fn behind(&self, vehicle: VehicleId, leader: Option<VehicleId>) -> f64;

    /// The bumper gap \[m\] `vehicle` needs behind a leader at `leader_speed` [m/s] when it
    /// drives at `speed` [m/s]: its standstill gap plus its own model's secure gap (see
    /// [`lc2013`]: EIDM's closed form, ACC vehicles Plexe's, platoon members their law's
    /// equilibrium gap × 0.8).
    fn secure_gap(&self, vehicle: VehicleId, speed: f64, leader_speed: f64) -> f64;

    /// The highest speed [m/s] at which `vehicle` could follow a leader at bumper `gap`
    /// \[m\] driving at `leader_speed` (SUMO's `maximumSafeFollowSpeed`, see [`lc2013`]).
    fn safe_speed(&self, vehicle: VehicleId, gap: f64, leader_speed: f64) -> f64;

    /// The speed [m/s] `vehicle` would have after one step of its car-following model
    /// from `speed` behind `leader` (`None`: free road); stateless.
    fn next_speed(&self, vehicle: VehicleId, speed: f64, leader: Option<RadarTarget>) -> f64;

    /// [`Self::next_speed`] behind each of three leaders from the same `speed`: the same
    /// numbers, for models that can share the work (LC2013 asks for the own lane's and
    /// both target lanes' leaders at once).
    fn next_speeds(
        &self,
        vehicle: VehicleId,
        speed: f64,
        leaders: [Option<RadarTarget>; 3],
    ) -> [f64; 3] {
        leaders.map(|leader| self.next_speed(vehicle, speed, leader))
    }

    /// The accelerations, headway and standstill gap of `vehicle`'s model.
    fn limits(&self, vehicle: VehicleId) -> FollowLimits;
}

/// What one vehicle sees when it decides (a vehicle not in a platoon).
#[derive(Clone, Copy)]
pub struct Situation<'a> {
    /// Instant \[s\].
    pub time_s: f64,
    /// The deciding vehicle.
    pub vehicle: VehicleId,
    /// Its law.
    pub kind: VehicleKind,
    /// Its lane.
    pub lane: usize,
    /// Its speed [m/s].
    pub speed: f64,
    /// Its realised acceleration of the last step [m/s²].
    pub acceleration: f64,
    /// Its desired speed [m/s].
    pub desired_speed: f64,
    /// Its length \[m\].
    pub length: f64,
    /// Radar range of the run \[m\]: a leader farther away is not seen by car-following.
    pub radar_range_m: f64,
    /// The model's evaluation period in this run \[s\] (its [`Schedule`] period rounded to
    /// whole steps).
    pub period_s: f64,
    /// The control and integration step of the run \[s\].
    pub dt_s: f64,
    /// The vehicle ahead in its lane (`None`: alone in the lane).
    pub leader: Option<Neighbour>,
    /// The vehicle behind in its lane (`None`: alone; with two vehicles in the lane it is
    /// also the leader).
    pub follower: Option<Neighbour>,
    /// The lane to the left, if there is one and it may be entered.
    pub left: Option<TargetLane>,
    /// The lane to the right, if there is one and it may be entered.
    pub right: Option<TargetLane>,
    /// Accelerations of any vehicle behind any leader.
    pub follow: &'a dyn CarFollowing,
}

impl Situation<'_> {
    /// The target lane in `direction`, if it may be entered.
    pub fn side(&self, direction: Direction) -> Option<&TargetLane> {
        match direction {
            Direction::Left => self.left.as_ref(),
            Direction::Right => self.right.as_ref(),
        }
    }
}

/// What a model decided for one vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// Keep the lane.
    Stay,
    /// Change lanes now (only to a side offered in the [`Situation`]; the kernel ignores
    /// any other).
    Change(Direction),
}

/// When the kernel asks a model to decide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Schedule {
    /// Every vehicle not in a platoon, every `period_s` \[s\] (rounded to whole steps), each
    /// with its own seeded phase in the first period; a change applies at once.
    Periodic {
        /// The evaluation period \[s\].
        period_s: f64,
    },
    /// Every `period_s` \[s\] (rounded to whole steps, at least one), right after the motion
    /// update: every vehicle not in a platoon once, in decreasing ring position (the
    /// front-most from the ring origin first, across all lanes); a change applies at once
    /// and is seen by the vehicles evaluated after it.
    Sweep {
        /// The evaluation period \[s\].
        period_s: f64,
    },
    /// Never: every vehicle keeps its lane.
    Never,
}

/// A lane-change decision model. One value per run, owning the state of every vehicle it
/// needs.
pub trait LaneChangeModel {
    /// When the kernel calls [`LaneChangeModel::decide`].
    fn schedule(&self) -> Schedule;

    /// Called once before the run with the number of vehicles, to size per-vehicle state
    /// (indexed by [`VehicleId::index`]). Default: nothing.
    fn start(&mut self, _vehicles: usize) {}

    /// The decision of `situation.vehicle`.
    fn decide(&mut self, situation: &Situation<'_>) -> Decision;

    /// Whether the model advises human drivers in their car-following
    /// ([`LaneChangeModel::advice`]); the kernel then tracks every human driver's leader
    /// on the lane to its left. Default false.
    fn advises(&self) -> bool {
        false
    }

    /// Car-following advice of one step for a human driver at `speed` [m/s] whose leader
    /// on the lane to its left is `left_leader` (`None`: none within radar range): a
    /// virtual leader to keep behind as well as its own (see
    /// [`vehicles::Eidm::desired_acceleration_advised`]). Default none.
    fn advice(&self, _speed: f64, _left_leader: Option<RadarTarget>) -> Option<RadarTarget> {
        None
    }

    /// Whether the model limits speeds ([`LaneChangeModel::speed_cap`]). Default false.
    fn caps_speed(&self) -> bool {
        false
    }

    /// The highest speed [m/s] `vehicle` may reach in the coming step, as decided at its
    /// latest evaluation (`None`: no limit). Human drivers reach it jerk-limited
    /// ([`vehicles::Eidm::desired_acceleration_capped`]), automated vehicles take it as an
    /// upper bound on their command. Default none.
    fn speed_cap(&self, _vehicle: VehicleId) -> Option<f64> {
        None
    }
}

/// The lane-change model of a ring run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LaneChangeSpec {
    /// SUMO's LC2013 (see [`lc2013`]), the default.
    Lc2013(Lc2013Params),
    /// MOBIL, asymmetric (see [`mobil`]).
    Mobil(MobilParams),
    /// No lane changes: every vehicle keeps its lane.
    Off,
}

impl Default for LaneChangeSpec {
    fn default() -> Self {
        Self::Lc2013(Lc2013Params::default())
    }
}

impl LaneChangeSpec {
    /// MOBIL with its default parameters.
    pub fn mobil_default() -> Self {
        Self::Mobil(MobilParams::default())
    }

    /// Checks every parameter of the model; errors name the model's table (`lc2013.…`,
    /// `mobil.…`).
    pub fn validate(&self) -> Result<(), FieldError> {
        match self {
            Self::Lc2013(p) => p.validate().map_err(|e| e.under("lc2013")),
            Self::Mobil(p) => p.validate().map_err(|e| e.under("mobil")),
            Self::Off => Ok(()),
        }
    }

    /// The `model` name files spell (`lc2013`, `mobil`, `off`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Lc2013(_) => "lc2013",
            Self::Mobil(_) => "mobil",
            Self::Off => "off",
        }
    }

    /// MOBIL's parameters, if this is MOBIL.
    pub fn mobil(&self) -> Option<&MobilParams> {
        match self {
            Self::Mobil(p) => Some(p),
            _ => None,
        }
    }

    /// LC2013's parameters, if this is LC2013.
    pub fn lc2013(&self) -> Option<&Lc2013Params> {
        match self {
            Self::Lc2013(p) => Some(p),
            _ => None,
        }
    }

    /// The model of one run.
    pub fn model(&self) -> Box<dyn LaneChangeModel + Send> {
        match *self {
            Self::Lc2013(params) => Box::new(Lc2013::new(params)),
            Self::Mobil(params) => Box::new(Mobil::new(params)),
            Self::Off => Box::new(Off),
        }
    }
}

impl std::str::FromStr for LaneChangeSpec {
    type Err = String;

    /// A model by its [`LaneChangeSpec::name`], with its default parameters.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lc2013" => Ok(Self::default()),
            "mobil" => Ok(Self::mobil_default()),
            "off" => Ok(Self::Off),
            _ => Err(format!(
                "unknown lane-change model `{s}` (expected lc2013, mobil or off)"
            )),
        }
    }
}

/// [`LaneChangeSpec::Off`]: never decides.
struct Off;

impl LaneChangeModel for Off {
    fn schedule(&self) -> Schedule {
        Schedule::Never
    }
    fn decide(&mut self, _situation: &Situation<'_>) -> Decision {
        Decision::Stay
    }
}

/// The `mobil` table as files and the ring campaign's manifest spell it: MOBIL's
/// parameters with `enabled` (false: [`LaneChangeSpec::Off`]), in this field order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub(crate) struct MobilTable {
    politeness: f64,
    threshold: f64,
    keep_right_bias: f64,
    safe_decel: f64,
    min_gap_m: f64,
    closing_time_s: f64,
    period_s: f64,
    /// Lane changes on (false: every vehicle keeps its lane). Default true.
    enabled: bool,
    no_passing_right: bool,
}

impl Default for MobilTable {
    fn default() -> Self {
        Self::new(&MobilParams::default(), true)
    }
}

impl MobilTable {
    fn spec(&self) -> LaneChangeSpec {
        if !self.enabled {
            return LaneChangeSpec::Off;
        }
        LaneChangeSpec::Mobil(MobilParams {
            politeness: self.politeness,
            threshold: self.threshold,
            keep_right_bias: self.keep_right_bias,
            safe_decel: self.safe_decel,
            min_gap_m: self.min_gap_m,
            closing_time_s: self.closing_time_s,
            period_s: self.period_s,
            no_passing_right: self.no_passing_right,
        })
    }

    fn new(p: &MobilParams, enabled: bool) -> Self {
        Self {
            politeness: p.politeness,
            threshold: p.threshold,
            keep_right_bias: p.keep_right_bias,
            safe_decel: p.safe_decel,
            min_gap_m: p.min_gap_m,
            closing_time_s: p.closing_time_s,
            period_s: p.period_s,
            enabled,
            no_passing_right: p.no_passing_right,
        }
    }
}

/// The `[lane_change]` table: which model (`model = "lc2013" | "mobil" | "off"`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ModelChoice {
    model: String,
}

/// How files and the ring campaign's manifest spell a [`LaneChangeSpec`]: three optional
/// tables, `lane_change` (the model), `lc2013` and `mobil` (their parameters).
///
/// MOBIL and no lane changes are written as before LC2013 existed, as the `mobil` table
/// alone (`enabled = false`: none), so the manifests (and hashes) of earlier campaigns
/// stay the same; LC2013 is written as `lane_change = { model = "lc2013" }` and its
/// `lc2013` table. Read back: `lane_change.model` picks the model (the other model's table
/// must then be absent); without it a `mobil` table means MOBIL (or none), as in earlier
/// files, and otherwise LC2013 (with the `lc2013` table, if any).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct LaneChangeTables {
    pub(crate) lane_change: Option<ModelChoice>,
    pub(crate) lc2013: Option<Lc2013Params>,
    pub(crate) mobil: Option<MobilTable>,
}

impl From<LaneChangeSpec> for LaneChangeTables {
    fn from(spec: LaneChangeSpec) -> Self {
        match spec {
            LaneChangeSpec::Lc2013(p) => Self {
                lane_change: Some(ModelChoice {
                    model: spec.name().into(),
                }),
                lc2013: Some(p),
                mobil: None,
            },
            LaneChangeSpec::Mobil(p) => Self {
                mobil: Some(MobilTable::new(&p, true)),
                ..Self::default()
            },
            LaneChangeSpec::Off => Self {
                mobil: Some(MobilTable::new(&MobilParams::default(), false)),
                ..Self::default()
            },
        }
    }
}

impl TryFrom<LaneChangeTables> for LaneChangeSpec {
    type Error = String;

    fn try_from(t: LaneChangeTables) -> Result<Self, String> {
        let mobil = |m: Option<MobilTable>| m.unwrap_or_default().spec();
        match t.lane_change.as_ref().map(|c| c.model.as_str()) {
            Some("lc2013") => match t.mobil {
                Some(_) => Err(
                    "`[mobil]` sets MOBIL's parameters but `lane_change.model` is \
                                `lc2013` (remove one of them)"
                        .into(),
                ),
                None => Ok(Self::Lc2013(t.lc2013.unwrap_or_default())),
            },
            Some("mobil") => match t.lc2013 {
                Some(_) => Err(
                    "`[lc2013]` sets LC2013's parameters but `lane_change.model` \
                                is `mobil` (remove one of them)"
                        .into(),
                ),
                None => Ok(mobil(t.mobil)),
            },
            Some("off") => Ok(Self::Off),
            Some(other) => Err(format!(
                "unknown `lane_change.model` = `{other}` (expected lc2013, mobil or off)"
            )),
            None => match (t.lc2013, t.mobil) {
                (Some(_), Some(_)) => Err("both `[lc2013]` and `[mobil]` are given; choose the \
                                           model with `[lane_change] model = ...`"
                    .into()),
                (lc2013, None) => Ok(Self::Lc2013(lc2013.unwrap_or_default())),
                (None, m) => Ok(mobil(m)),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ring::{RingSetup, RingSimulation};

    #[test]
    fn without_a_lane_change_model_every_vehicle_keeps_its_lane() {
        let setup = RingSetup {
            length_m: 1000.0,
            density_per_km: 30.0,
            warmup_s: 5.0,
            measure_s: 25.0,
            dt_s: 0.1,
            lane_change: LaneChangeSpec::Off,
            ..RingSetup::default()
        };
        let mut sim = RingSimulation::new(&setup).unwrap();
        let lanes: Vec<usize> = (0..sim.vehicle_count())
            .map(|i| sim.lane(VehicleId::from_index(i)))
            .collect();
        sim.run_until(f64::INFINITY);
        let o = sim.finish();
        assert_eq!(o.lane_changes.evaluations, 0);
        assert_eq!(o.lane_changes.left + o.lane_changes.right, 0);
        assert!(o.vehicles.iter().all(|v| v.lane == lanes[v.id.index()]));
        // with MOBIL the same ring changes lanes (the test above can fail)
        let o = RingSimulation::new(&RingSetup {
            lane_change: LaneChangeSpec::mobil_default(),
            ..setup
        })
        .unwrap()
        .run();
        assert!(o.lane_changes.left + o.lane_changes.right > 0);
    }
}
