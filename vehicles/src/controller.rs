//! The [`Controller`] trait and its typed inputs.

use net_models::Beacon;

/// The ego vehicle's own state at the start of the step (ground truth: it is its own).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EgoState {
    /// Front-bumper position \[m\].
    pub position: f64,
    /// Speed v [m/s].
    pub speed: f64,
    /// Realised acceleration of the previous step a [m/s²].
    pub acceleration: f64,
    /// Own stored (bounded) controller output of the previous step u [m/s²].
    pub command: f64,
    /// Own length \[m\].
    pub length: f64,
}

/// What the radar measures of the vehicle ahead, if it is within range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarTarget {
    /// Bumper-to-bumper gap g \[m\].
    pub gap: f64,
    /// Speed of the vehicle ahead v_p [m/s].
    pub speed: f64,
}

/// Everything a controller may read in one control tick.
///
/// Neighbour data comes only from the latest received beacons (sample and hold): each
/// beacon carries its send time, so its age is `time_s − beacon.sent_at`.
#[derive(Debug, Clone, Copy)]
pub struct ControlInputs<'a> {
    /// Current instant t \[s\] (start of the step).
    pub time_s: f64,
    /// Control/integration step dt \[s\].
    pub dt_s: f64,
    /// Own state.
    pub ego: EgoState,
    /// Radar reading of the vehicle ahead (`None`: no target within range).
    pub radar: Option<RadarTarget>,
    /// Latest beacon of the predecessor V(i−1), if the controller listens to it.
    pub predecessor: Option<&'a Beacon>,
    /// Latest beacon of the egoLeader (docs/model.md, *Configurations, egoLeader and topology*), if the controller listens to it.
    pub leader: Option<&'a Beacon>,
    /// Latest beacon of the follower V(i+1), if the controller listens to it.
    pub follower: Option<&'a Beacon>,
}

impl ControlInputs<'_> {
    /// Age of a beacon at the current instant \[s\].
    pub fn age_s(&self, beacon: &Beacon) -> f64 {
        self.time_s - beacon.sent_at.as_secs_f64()
    }
}

/// Which data a controller uses (docs/model.md, *Configurations, egoLeader and topology* connectivity): the simulator delivers only these
/// beacons to it, and the connectivity matrix is built from them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DataNeeds {
    /// Radar gap and speed of the vehicle ahead.
    pub radar: bool,
    /// Beacons of the predecessor.
    pub predecessor_beacon: bool,
    /// Beacons of the egoLeader.
    pub leader_beacon: bool,
    /// Beacons of the follower.
    pub follower_beacon: bool,
}

/// Steady-state gap a controller keeps to its predecessor at a constant speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EquilibriumGap {
    /// A gap that depends only on the speed \[m\].
    Gap(f64),
    /// The same gap as the follower keeps (GSBL with a follower); `alone` is the gap
    /// when there is no follower.
    SameAsFollower {
        /// Gap without a follower \[m\].
        alone: f64,
    },
}

/// A longitudinal control law: desired acceleration [m/s²] from typed inputs.
///
/// Per-vehicle controller state lives in the implementing value. The returned value is
/// the raw controller output; the simulator bounds it (see
/// [`bound_command`](crate::powertrain::bound_command)) and feeds the bounded value back as
/// `inputs.ego.command` at the next tick.
///
/// A user-written controller plugs in as `Box<dyn Controller>`:
///
/// ```
/// use vehicles::{ControlInputs, Controller, DataNeeds, EquilibriumGap};
///
/// /// Constant-time-gap law on radar only.
/// struct TimeGap { headway_s: f64, gain: f64 }
///
/// impl Controller for TimeGap {
///     fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
///         match inputs.radar {
///             Some(r) => self.gain * (r.gap - 2.0 - self.headway_s * inputs.ego.speed)
///                 + (r.speed - inputs.ego.speed),
///             None => 0.0,
///         }
///     }
///     fn data_needs(&self) -> DataNeeds {
///         DataNeeds { radar: true, ..DataNeeds::default() }
///     }
///     fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
///         EquilibriumGap::Gap(2.0 + self.headway_s * speed)
///     }
/// }
/// let boxed: Box<dyn Controller + Send> = Box::new(TimeGap { headway_s: 1.0, gain: 0.5 });
/// assert_eq!(boxed.letter(), '?');
/// ```
pub trait Controller {
    /// The desired acceleration for this tick [m/s²].
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64;

    /// Which data this controller reads.
    fn data_needs(&self) -> DataNeeds;

    /// The gap it holds at constant `speed` (used to start runs at equilibrium).
    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap;

    /// Letter broadcast in beacons and used by the egoLeader election (default `?`).
    fn letter(&self) -> char {
        '?'
    }
}

impl<C: Controller + ?Sized> Controller for Box<C> {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        (**self).desired_acceleration(inputs)
    }
    fn data_needs(&self) -> DataNeeds {
        (**self).data_needs()
    }
    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        (**self).equilibrium_gap(speed)
    }
    fn letter(&self) -> char {
        (**self).letter()
    }
}
