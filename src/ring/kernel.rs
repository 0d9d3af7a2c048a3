//! One ring run on the discrete-event kernel (docs/model.md, *Vehicle dynamics*, *Communication*, *Ring road*).
//!
//! # Event flow
//! A [`crate::kernel::Agenda`] (event queue plus the per-step control tick) of the kernel layer's closed [`Event`] enum
//! ([`crate::kernel`]); at equal time, by phase:
//!
//! | phase | event | what it does |
//! |---|---|---|
//! | 1 | `BeaconSend(j)` | platoon member j broadcasts its state to the members that listen |
//! | 2 | `BeaconDelivery` | a delayed beacon reaches its receiver |
//! | 3 | `Own(i)` | lane-change decision of non-platoon vehicle i (MOBIL: every 0.5 s, own phase) |
//! | 4 | `ControlTick` | radar pass (collision check), observers (detectors, speed samples, trace) on the start-of-step state, every law, bounds, lag, integration → t + dt |
//!
//! # State
//! Struct-of-arrays indexed by vehicle; each lane keeps its vehicles as a `Vec` sorted by
//! ring position (rear to front), so a vehicle's leader is the next entry (the first one
//! across the wrap) and its follower the previous one. Order inside a lane only changes by
//! lane changes (`remove` / `insert` at a binary-searched index) and by vehicles crossing
//! the wrap point (the last entries move to the front: `rotate_right`). The radar pass is
//! one sweep per lane per step.

use crate::kernel::{
    self, Agenda, Beacons, ControllerFailure, Finish, Kernel, Observer, StepView, Tick,
};
use crate::metrics::ring::{LaneStats, LaneSummary, LoopDetectors, SampleClock, SpeedSamples};
use net_models::{Beacon, BeaconSlot, ChannelModel, LinkCounters};
use sim_core::rand::RngExt as _;
use sim_core::{FieldError, RngStreams, SimDuration, SimTime, VehicleId};
use vehicles::powertrain::{bound_command, integrate_euler};
use vehicles::{
    Acc, BuiltinController, ControlInputs, Controller, ControllerKind, EgoState, Eidm,
    EquilibriumGap, FirstOrderLag, RadarTarget, Role as ControllerRole, VehicleState,
};

use super::lane_change::lc2013::{self, FollowLimits};
use super::lane_change::{
    CarFollowing, Decision, Direction, LaneChangeModel, Neighbour, Schedule, Situation, TargetLane,
};
use super::population::{self, Population};
use super::RingSetup;
use crate::error::SetupError;

pub use crate::metrics::ring::DETECTORS;

/// The law a ring vehicle runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VehicleKind {
    /// Human driver (EIDM), letter `H`.
    Human,
    /// An automated vehicle running a built-in law: ACC (single vehicles and platoon
    /// heads) or a platoon follower's PLOEG, PATH or GSBL.
    Automated(ControllerKind),
}

impl VehicleKind {
    /// The letter used in `volatility.csv` (`H`, or the law's letter `A`, `L`, `P`, `G`).
    pub fn letter(self) -> char {
        match self {
            Self::Human => Eidm::LETTER,
            Self::Automated(kind) => kind.letter(),
        }
    }
}

/// The closed set of things that happen in a ring run: the kernel layer's events, whose
/// own event ([`kernel::Event::Own`]) is a non-platoon vehicle evaluating a lane change.
pub type Event = kernel::Event<VehicleId>;

/// A collision: the run stopped at `time_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingCollision {
    /// Instant of the state with a negative gap \[s\].
    pub time_s: f64,
    /// Lane.
    pub lane: usize,
    /// The vehicle behind.
    pub rear: VehicleId,
    /// The vehicle it overlaps.
    pub front: VehicleId,
    /// Law of the rear vehicle.
    pub rear_kind: VehicleKind,
    /// Law of the front vehicle.
    pub front_kind: VehicleKind,
    /// Speeds [m/s] of rear and front.
    pub speeds: (f64, f64),
}

/// Lane changes of a run, with the worst situations they left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneChangeStats {
    /// Lane-change decisions taken (MOBIL evaluations).
    pub evaluations: u64,
    /// Changes to the left.
    pub left: u64,
    /// Changes to the right.
    pub right: u64,
    /// Smallest bumper gap to the new leader right after a change \[m\] (∞: none).
    pub min_gap_ahead: f64,
    /// Smallest bumper gap of the new follower right after a change \[m\] (∞: none).
    pub min_gap_behind: f64,
    /// Lowest acceleration a change imposed on its new follower [m/s²] (∞: none).
    pub min_follower_accel: f64,
}

impl Default for LaneChangeStats {
    fn default() -> Self {
        Self {
            evaluations: 0,
            left: 0,
            right: 0,
            min_gap_ahead: f64::INFINITY,
            min_gap_behind: f64::INFINITY,
            min_follower_accel: f64::INFINITY,
        }
    }
}

/// One vehicle's identity and measured volatility.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleRecord {
    /// Its id (index in the population).
    pub id: VehicleId,
    /// Its law.
    pub kind: VehicleKind,
    /// Desired speed [m/s].
    pub desired_speed: f64,
    /// Mean of its sampled speeds [m/s] (NaN if never sampled).
    pub mean_speed: f64,
    /// ξ = σ/|mean| of its speed samples (population σ); `None` if fewer than 3 samples or
    /// a mean below 0.1 m/s (as the SUMO harness, which drops those vehicles).
    pub volatility: Option<f64>,
    /// Lane at the end of the run.
    pub lane: usize,
    /// Its lane changes over the whole run.
    pub lane_changes: u32,
}

/// What a ring run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RingOutcome {
    /// Road throughput: mean over the four detectors of their mean flow over the
    /// measurement intervals [veh/h]; `None` if the run collided.
    pub throughput_vph: Option<f64>,
    /// Free-flow reference D × mean desired speed [veh/h].
    pub free_flow_vph: f64,
    /// Mean over vehicles of their mean sampled speed [km/h]; `None` if collided.
    pub mean_speed_kmh: Option<f64>,
    /// Flow per detector and 15 s interval [veh/h] (`detector_flows[d][k]`).
    pub detector_flows: Vec<Vec<f64>>,
    /// Every vehicle, by id.
    pub vehicles: Vec<VehicleRecord>,
    /// The collision that ended the run, if any.
    pub collision: Option<RingCollision>,
    /// Lane changes.
    pub lane_changes: LaneChangeStats,
    /// Lane changes per vehicle (whole run, window, by class) and lane use in the window
    /// (see `docs/model.md`, *Lane statistics*).
    pub lanes: LaneSummary,
    /// Beacons per platoon member (sent, received, lost), summed over the run.
    pub beacons: LinkCounters,
    /// Control steps run.
    pub steps: u64,
    /// Vehicle updates (vehicles × steps).
    pub vehicle_updates: u64,
    /// Simulated end \[s\].
    pub end_time_s: f64,
    /// Set if a law returned a non-finite acceleration: the run stopped after that
    /// control tick, and, as for a collision, it has no throughput and no mean speed.
    pub failure: Option<ControllerFailure>,
}

impl RingOutcome {
    /// Median volatility over the vehicles that have one.
    pub fn median_volatility(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.vehicles.iter().filter_map(|r| r.volatility).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let m = v.len();
        Some(if m % 2 == 1 {
            v[m / 2]
        } else {
            0.5 * (v[m / 2 - 1] + v[m / 2])
        })
    }
}

/// A vehicle's law with its state.
enum Driver {
    Human(Box<Eidm>),
    /// An ACC vehicle or a platoon member running a built-in law, held inline and called
    /// without dynamic dispatch (the boxed call cost the all-ACC ring about a third of its
    /// speed, see BENCHMARKS.md).
    Builtin(BuiltinController),
    /// An ACC vehicle or a platoon member running a user's law.
    Automated(Box<dyn Controller + Send>),
}

/// What a lane-change evaluation reads of a neighbour, held together so that one look-up
/// reads one cache line instead of six columns (see [`RingSimulation::neighbour`]).
#[derive(Debug, Clone, Copy)]
struct NeighbourRow {
    pos: f64,
    len: f64,
    speed: f64,
    accel: f64,
    desired: f64,
    kind: VehicleKind,
    platoon: Option<(u32, u32)>,
}

/// An automated vehicle (single ACC vehicle or platoon member) offered to the `laws` of
/// [`RingSimulation::with_controllers`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutomatedVehicle {
    /// Its id.
    pub id: VehicleId,
    /// The built-in law the population gives it (ACC for single vehicles and platoon
    /// heads).
    pub kind: VehicleKind,
    /// (platoon, index in it) for platoon members.
    pub platoon: Option<(u32, u32)>,
    /// Its neighbours in the platoon (a single ACC vehicle has none).
    pub role: ControllerRole,
    /// Its desired speed (CC set point) [m/s].
    pub desired_speed: f64,
}

/// A ring run ready to go (or part-way through, see [`RingSimulation::run_until`]).
pub struct RingSimulation {
    setup: RingSetup,
    length: f64,
    // struct of arrays, by vehicle
    pos: Vec<f64>,
    odo: Vec<f64>,
    speed: Vec<f64>,
    accel: Vec<f64>,
    command: Vec<f64>,
    len: Vec<f64>,
    desired: Vec<f64>,
    lane: Vec<usize>,
    kind: Vec<VehicleKind>,
    platoon: Vec<Option<(u32, u32)>>,
    drivers: Vec<Driver>,
    lanes: Vec<Vec<u32>>,
    // scratch
    gap: Vec<f64>,
    lead_speed: Vec<f64>,
    /// Bumper gap to and speed of the leader on the lane to the left (∞ / 0: none or not
    /// tracked), for no passing on the right.
    left_gap: Vec<f64>,
    left_speed: Vec<f64>,
    /// The lane-change model advises humans (no passing on the right): several lanes,
    /// humans present.
    no_passing_right: bool,
    /// The lane-change model (`None` only while it decides, see
    /// [`RingSimulation::evaluate_lane_change`]).
    lane_change: Option<Box<dyn LaneChangeModel + Send>>,
    /// Its evaluation period in steps ([`Schedule::Periodic`] or [`Schedule::Sweep`]).
    lane_change_steps: u64,
    /// The model evaluates every vehicle in one sweep after the motion update
    /// ([`Schedule::Sweep`]).
    lane_change_sweep: bool,
    /// The model caps speeds ([`LaneChangeModel::speed_cap`]).
    speed_caps: bool,
    /// Every vehicle's speed cap as of its latest evaluation (the model's
    /// [`LaneChangeModel::speed_cap`], read once per evaluation instead of once per
    /// step: a cap only changes when its vehicle is evaluated); all `None` unless
    /// [`Self::speed_caps`].
    caps: Vec<Option<f64>>,
    /// The model evaluates each vehicle at its own phase ([`Schedule::Periodic`]).
    lane_change_periodic: bool,
    /// Scratch: the order of a sweep.
    sweep_order: Vec<u32>,
    /// Every vehicle's [`NeighbourRow`], refreshed from the columns before lane-change
    /// evaluations read it ([`Self::refresh_rows`]); the state does not move between a
    /// refresh and the evaluations that follow it.
    rows: Vec<NeighbourRow>,
    /// During a sweep over lanes sorted by position: per lane, the latest insertion index
    /// searched there (where the next search starts walking); only read while
    /// [`Self::sweep_walks`].
    sweep_cursors: Vec<usize>,
    /// Whether [`Self::sweep_cursors`] is in use (a sweep over sorted lanes is running).
    sweep_walks: bool,
    wrapped: Vec<u32>,
    just_wrapped: Vec<bool>,
    /// Beacons among the platoon members: who listens to whom, inboxes, channel,
    /// counters.
    beacons: Beacons,
    lag: FirstOrderLag,
    agenda: Agenda<VehicleId>,
    dt: SimDuration,
    end: SimTime,
    // measurement
    detectors: LoopDetectors,
    speeds: SpeedSamples,
    lane_stats: LaneStats,
    failure: Option<ControllerFailure>,
    lane_changes: LaneChangeStats,
    collision: Option<RingCollision>,
    steps: u64,
    vehicle_updates: u64,
    now: SimTime,
    finished: bool,
    /// The user's observers (see [`RingSimulation::add_observer`]).
    observers: Vec<Box<dyn Observer + Send>>,
    /// Scratch rows of the observers' view (start-of-step state and gaps).
    view_states: Vec<VehicleState>,
    view_gaps: Vec<f64>,
}

fn duration(field: &'static str, s: f64) -> Result<SimDuration, SetupError> {
    SimDuration::from_secs_f64(s)
        .map_err(|_| FieldError::new(field, s, "a representable duration").into())
}

impl RingSimulation {
    /// Validates the set-up, builds the population ([`population`]) and schedules the
    /// first events.
    pub fn new(setup: &RingSetup) -> Result<Self, SetupError> {
        Self::with_controllers(setup, |_| None)
    }

    /// As [`RingSimulation::new`], with user laws: `laws` is asked once for every
    /// automated vehicle (single ACC vehicles and platoon members, by id) and its answer,
    /// if any, replaces the built-in law of the population. The vehicle keeps its
    /// [`VehicleKind`] (the `volatility.csv` letter, the egoLeader election), starts where
    /// the population placed it (at the built-in law's gaps), beacons the law's
    /// [`Controller::letter`] and receives the beacons of its [`Controller::data_needs`]
    /// (platoon members only: single vehicles have radar only). Lane-change decisions
    /// weigh every automated vehicle by the ACC law.
    pub fn with_controllers(
        setup: &RingSetup,
        mut laws: impl FnMut(&AutomatedVehicle) -> Option<Box<dyn Controller + Send>>,
    ) -> Result<Self, SetupError> {
        setup.validate()?;
        let Population { vehicles, platoons } = population::build(setup)?;
        let n = vehicles.len();
        let l = setup.length_m;
        let dt = duration("dt_s", setup.dt_s)?;
        let warmup = SimTime::ZERO + duration("warmup_s", setup.warmup_s)?;
        let end = warmup + duration("measure_s", setup.measure_s)?;
        let steps_of = |s: f64| ((s / setup.dt_s).round() as u64).max(1);
        let streams = RngStreams::new(setup.seed);

        let mut drivers = Vec::with_capacity(n);
        let mut kind = Vec::with_capacity(n);
        let mut platoon = vec![None; n];
        for (i, v) in vehicles.iter().enumerate() {
            kind.push(v.kind);
            drivers.push(match v.kind {
                super::VehicleKind::Human => Driver::Human(Box::new(Eidm::with_rng(
                    vehicles::EidmParams {
                        desired_speed: v.desired_speed,
                        ..setup.eidm
                    },
                    streams.substream("eidm", i as u64),
                )?)),
                _ => Driver::Builtin(BuiltinController::for_kind(
                    ControllerKind::Acc,
                    ControllerRole::default(),
                    &setup.controllers,
                    v.desired_speed,
                )),
            });
        }
        let mut beaconing = Vec::new();
        // (member, predecessor, egoLeader, follower)
        let mut member_egos: Vec<[Option<usize>; 4]> = Vec::new();
        for (k, (config, members)) in platoons.iter().enumerate() {
            let roles = config.roles(setup.election);
            let egos = config.ego_leaders(setup.election);
            for (idx, &m) in members.iter().enumerate() {
                platoon[m] = Some((k as u32, idx as u32));
                drivers[m] = Driver::Builtin(BuiltinController::for_kind(
                    config.kind(idx),
                    roles[idx],
                    &setup.controllers,
                    vehicles[m].desired_speed,
                ));
                beaconing.push(m);
                member_egos.push([
                    Some(m),
                    (idx > 0).then(|| members[idx - 1]),
                    egos[idx].map(|e| members[e]),
                    members.get(idx + 1).copied(),
                ]);
            }
        }
        for (i, v) in vehicles.iter().enumerate() {
            if v.kind == VehicleKind::Human {
                continue;
            }
            let (role, platoon_of) = match v.platoon {
                Some((k, idx)) => (platoons[k].0.roles(setup.election)[idx], platoon[i]),
                None => (ControllerRole::default(), None),
            };
            let vehicle = AutomatedVehicle {
                id: VehicleId::from_index(i),
                kind: v.kind,
                platoon: platoon_of,
                role,
                desired_speed: v.desired_speed,
            };
            if let Some(law) = laws(&vehicle) {
                drivers[i] = Driver::Automated(law);
            }
        }
        let mut beacons = Beacons::new(
            n,
            beaconing.iter().copied(),
            setup.channel.build()?,
            &streams,
        );
        for &[m, pred, leader, follower] in &member_egos {
            let Some(m) = m else { continue };
            let needs = match &drivers[m] {
                Driver::Builtin(c) => c.data_needs(),
                Driver::Automated(c) => c.data_needs(),
                Driver::Human(_) => continue,
            };
            beacons.subscribe_needs(m, needs, [pred, leader, follower]);
        }

        let pos: Vec<f64> = vehicles.iter().map(|v| v.odometer.rem_euclid(l)).collect();
        let mut lanes: Vec<Vec<u32>> = vec![Vec::new(); setup.lanes];
        for (i, v) in vehicles.iter().enumerate() {
            lanes[v.lane].push(i as u32);
        }
        for ord in &mut lanes {
            ord.sort_by(|&a, &b| pos[a as usize].total_cmp(&pos[b as usize]).then(a.cmp(&b)));
        }
        let has_human = kind.contains(&VehicleKind::Human);
        let mut lane_change = setup.lane_change.model();
        lane_change.start(n);
        let lane_change_period = match lane_change.schedule() {
            Schedule::Periodic { period_s } if setup.lanes > 1 => Some(steps_of(period_s)),
            _ => None,
        };
        let sweep_period = match lane_change.schedule() {
            Schedule::Sweep { period_s } if setup.lanes > 1 => Some(steps_of(period_s)),
            _ => None,
        };
        let sample_clock = SampleClock::new(warmup, end, dt * steps_of(setup.sample_period_s));
        let mut sim = Self {
            length: l,
            odo: vehicles.iter().map(|v| v.odometer).collect(),
            speed: vehicles.iter().map(|v| v.speed).collect(),
            accel: vec![0.0; n],
            command: vec![0.0; n],
            len: vehicles.iter().map(|v| v.length).collect(),
            desired: vehicles.iter().map(|v| v.desired_speed).collect(),
            lane: vehicles.iter().map(|v| v.lane).collect(),
            pos,
            kind,
            platoon,
            drivers,
            lanes,
            gap: vec![f64::INFINITY; n],
            lead_speed: vec![0.0; n],
            left_gap: vec![f64::INFINITY; n],
            left_speed: vec![0.0; n],
            no_passing_right: lane_change.advises() && setup.lanes > 1 && has_human,
            speed_caps: lane_change.caps_speed() && setup.lanes > 1,
            caps: vec![None; n],
            lane_change: Some(lane_change),
            lane_change_steps: lane_change_period.or(sweep_period).unwrap_or(1),
            lane_change_sweep: sweep_period.is_some(),
            lane_change_periodic: lane_change_period.is_some(),
            sweep_order: Vec::with_capacity(n),
            rows: Vec::with_capacity(n),
            sweep_cursors: Vec::new(),
            sweep_walks: false,
            wrapped: Vec::new(),
            just_wrapped: vec![false; n],
            beacons,
            lag: FirstOrderLag::new(&setup.powertrain, setup.dt_s)?,
            agenda: Agenda::with_capacity(2 * n + 8),
            dt,
            end,
            detectors: LoopDetectors::new(l, warmup, end, dt * steps_of(setup.detector_interval_s)),
            speeds: SpeedSamples::new(n, sample_clock),
            lane_stats: LaneStats::new(
                setup.lanes,
                vehicles.iter().map(|v| v.class).collect(),
                setup.speed_classes_kmh.clone(),
                sample_clock,
            ),
            failure: None,
            lane_changes: LaneChangeStats::default(),
            collision: None,
            steps: 0,
            vehicle_updates: 0,
            now: SimTime::ZERO,
            finished: false,
            observers: Vec::new(),
            view_states: Vec::with_capacity(n),
            view_gaps: vec![f64::NAN; n],
            setup: setup.clone(),
        };

        // first events
        let beacon_steps = steps_of(setup.beacon_interval_s);
        for &j in &beaconing {
            let o: u64 = streams
                .substream("beacon-phase", j as u64)
                .random_range(1..=beacon_steps);
            sim.schedule(
                SimTime::ZERO + dt * (beacon_steps + 1 + o),
                Event::BeaconSend(VehicleId::from_index(j)),
            );
        }
        if let Some(lc_steps) = lane_change_period {
            for i in 0..n {
                if sim.platoon[i].is_none() {
                    let o: u64 = streams
                        .substream("lane-change-phase", i as u64)
                        .random_range(1..=lc_steps);
                    sim.schedule(SimTime::ZERO + dt * o, Event::Own(VehicleId::from_index(i)));
                }
            }
        }
        sim.refresh_rows();
        sim.schedule(SimTime::ZERO, Event::ControlTick);
        Ok(sim)
    }

    fn schedule(&mut self, time: SimTime, event: Event) {
        self.agenda.schedule(time, event);
    }

    /// Adds an observer of the run (see [`crate::kernel::Observer`]): at every control
    /// step (`t = 0, dt, …`, up to the end or the collision step) it sees the
    /// start-of-step state, with lane, ring position `x` in `[0, L)`, speed, realised
    /// acceleration, stored command `u` (for EIDM drivers the applied acceleration) and
    /// the bumper gap to the leader in the lane (NaN when alone in it), then the commands
    /// of the step, and the end of the run; e.g. a [`crate::output::trace::TraceFile`].
    /// Observers only read: nothing else changes.
    pub fn add_observer(&mut self, observer: Box<dyn Observer + Send>) {
        self.observers.push(observer);
    }

    /// Uses another beacon channel model for the platoon members' beacons from now on
    /// (default: the one built from `setup.channel`, ideal unless configured), e.g. a
    /// user's [`ChannelModel`]. It draws from the run's per-link `"channel"` random
    /// streams, as the built-in models do.
    pub fn set_channel(&mut self, channel: Box<dyn ChannelModel + Send>) {
        self.beacons.set_channel(channel);
    }

    /// Fills the observers' view with the start-of-step state (gaps fresh from the radar
    /// pass).
    fn fill_view(&mut self) {
        // written in place (the vehicles never change in number): no push per vehicle
        self.view_states
            .resize(self.pos.len(), VehicleState::default());
        let columns = self
            .pos
            .iter()
            .zip(&self.speed)
            .zip(self.accel.iter().zip(&self.command));
        for (state, ((&position, &speed), (&acceleration, &command))) in
            self.view_states.iter_mut().zip(columns)
        {
            *state = VehicleState {
                position,
                speed,
                acceleration,
                command,
            };
        }
        for ((g, &gap), &lane) in self.view_gaps.iter_mut().zip(&self.gap).zip(&self.lane) {
            *g = if self.lanes[lane].len() < 2 {
                f64::NAN
            } else {
                gap
            };
        }
    }

    /// Ends the run at `now` and tells the observers.
    fn end_run(&mut self, now: SimTime) {
        self.finished = true;
        self.observers.on_finish(&Finish {
            time: now,
            collided: self.collision.is_some(),
            failure: self.failure,
        });
    }

    /// Number of vehicles.
    pub fn vehicle_count(&self) -> usize {
        self.pos.len()
    }

    /// Current simulated time \[s\].
    pub fn time_s(&self) -> f64 {
        self.now.as_secs_f64()
    }

    /// Whether the run is over (end reached or collision).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Ring position of a vehicle's front bumper, in `[0, L)` \[m\].
    pub fn position(&self, vehicle: VehicleId) -> f64 {
        self.pos[vehicle.index()]
    }

    /// Current speed [m/s].
    pub fn speed(&self, vehicle: VehicleId) -> f64 {
        self.speed[vehicle.index()]
    }

    /// Vehicle length \[m\].
    pub fn length(&self, vehicle: VehicleId) -> f64 {
        self.len[vehicle.index()]
    }

    /// Current lane.
    pub fn lane(&self, vehicle: VehicleId) -> usize {
        self.lane[vehicle.index()]
    }

    /// The law of a vehicle.
    pub fn kind(&self, vehicle: VehicleId) -> VehicleKind {
        self.kind[vehicle.index()]
    }

    /// Lane changes of a vehicle so far (what [`VehicleRecord::lane_changes`] reports
    /// at the end of the run).
    pub fn lane_changes_of(&self, vehicle: VehicleId) -> u32 {
        self.lane_stats.changes_of(vehicle.index())
    }

    /// The run's lane changes so far (what [`RingOutcome::lane_changes`] reports at the
    /// end of the run).
    pub fn lane_change_stats(&self) -> LaneChangeStats {
        self.lane_changes
    }

    /// The vehicles of a lane, rear to front by ring position.
    pub fn lane_order(&self, lane: usize) -> Vec<VehicleId> {
        self.lanes[lane]
            .iter()
            .map(|&i| VehicleId::from_index(i as usize))
            .collect()
    }

    /// The vehicle directly ahead in the same lane (across the wrap; `None` if alone).
    pub fn leader(&self, vehicle: VehicleId) -> Option<VehicleId> {
        let i = vehicle.index();
        let ord = &self.lanes[self.lane[i]];
        if ord.len() < 2 {
            return None;
        }
        let k = self.rank(self.lane[i], i);
        Some(VehicleId::from_index(ord[(k + 1) % ord.len()] as usize))
    }

    /// Bumper gap from `rear` to the vehicle ahead of it in its lane \[m\] (∞ if alone).
    pub fn gap_ahead(&self, rear: VehicleId) -> f64 {
        match self.leader(rear) {
            Some(f) => self.ring_gap(rear.index(), f.index()),
            None => f64::INFINITY,
        }
    }

    fn ring_gap(&self, rear: usize, front: usize) -> f64 {
        ring_distance(self.pos[front] - self.pos[rear], self.length) - self.len[front]
    }

    /// Index of vehicle i in its lane order.
    fn rank(&self, lane: usize, i: usize) -> usize {
        let p = self.pos[i];
        let k = self.lanes[lane].partition_point(|&j| self.pos[j as usize] < p);
        self.rank_from(lane, i, k)
    }

    /// [`Self::rank`] given the lane's insertion index `k` of vehicle i's position.
    fn rank_from(&self, lane: usize, i: usize, mut k: usize) -> usize {
        let ord = &self.lanes[lane];
        while k < ord.len() && ord[k] as usize != i {
            k += 1;
        }
        if k == ord.len() {
            // order broken (only after a collision): linear search
            k = ord.iter().position(|&j| j as usize == i).unwrap_or(0);
        }
        k
    }

    /// The first index of `lane` whose vehicle is not behind position `p` (a binary
    /// search). During a sweep over sorted lanes ([`Self::sweep_walks`]) a walk from the
    /// lane's previous answer instead: on a sorted lane that index is unique, so both find
    /// the same one, and the sweep's positions fall slowly, so the walk is short.
    fn insertion_index(&mut self, lane: usize, p: f64) -> usize {
        let ord = &self.lanes[lane];
        let pos = &self.pos;
        if !self.sweep_walks {
            return ord.partition_point(|&j| pos[j as usize] < p);
        }
        let cursors = &mut self.sweep_cursors;
        let behind = |j: u32| pos[j as usize] < p;
        let mut k = cursors[lane].min(ord.len());
        while k > 0 && !behind(ord[k - 1]) {
            k -= 1;
        }
        while k < ord.len() && behind(ord[k]) {
            k += 1;
        }
        cursors[lane] = k;
        k
    }

    /// Runs every event up to and including `t_s` \[s\] (or to the end / a collision).
    pub fn run_until(&mut self, t_s: f64) {
        kernel::run_until(self, t_s);
    }

    /// Runs to the end of the measurement window (or the first collision).
    pub fn run(mut self) -> RingOutcome {
        self.run_until(f64::INFINITY);
        self.finish()
    }

    fn dispatch(&mut self, now: SimTime, event: Event) {
        self.now = now;
        match event {
            // the ring samples at its control ticks (observers); it schedules no Sample
            Event::Sample => {}
            Event::BeaconSend(sender) => {
                self.send_beacon(sender.index(), now);
                let k = ((self.setup.beacon_interval_s / self.setup.dt_s).round() as u64).max(1);
                self.schedule(now + self.dt * k, Event::BeaconSend(sender));
            }
            Event::BeaconDelivery { receiver, beacon } => {
                self.beacons.deliver(receiver.index(), beacon);
            }
            Event::Own(v) => {
                self.evaluate_lane_change(v.index(), now);
                let k = self.lane_change_steps;
                self.schedule(now + self.dt * k, Event::Own(v));
            }
            Event::ControlTick => {
                let hit = self.radar_pass(now);
                self.fill_view();
                let view = StepView {
                    time: now,
                    states: &self.view_states,
                    gaps: &self.view_gaps,
                    lanes: &self.lane,
                };
                self.detectors.on_sample(&view);
                self.speeds.on_sample(&view);
                self.lane_stats.on_sample(&view);
                self.observers.on_sample(&view);
                if let Some(c) = hit {
                    self.collision = Some(c);
                    self.end_run(now);
                    return;
                }
                if now >= self.end {
                    self.end_run(now);
                    return;
                }
                self.control_tick(now);
                if !self.observers.is_empty() {
                    let view = StepView {
                        time: now,
                        states: &self.view_states,
                        gaps: &self.view_gaps,
                        lanes: &self.lane,
                    };
                    let tick = Tick {
                        commands: &self.command,
                        delta: None,
                    };
                    self.observers.on_tick(&view, &tick);
                }
                if self.failure.is_some() {
                    self.end_run(now);
                    return;
                }
                if self.lane_change_sweep {
                    if self.steps % self.lane_change_steps == 0 {
                        self.refresh_rows();
                        self.lane_change_sweep(now + self.dt);
                    }
                } else if self.lane_change_periodic {
                    // vehicles evaluate one by one until the next motion update
                    self.refresh_rows();
                }
                self.schedule(now + self.dt, Event::ControlTick);
            }
        }
    }

    /// Gap and leader speed of every vehicle; the first negative gap, if any.
    fn radar_pass(&mut self, now: SimTime) -> Option<RingCollision> {
        let l = self.length;
        let mut hit = None;
        for (q, ord) in self.lanes.iter().enumerate() {
            let m = ord.len();
            for k in 0..m {
                let i = ord[k] as usize;
                let (f, wrap) = if k + 1 < m {
                    (ord[k + 1] as usize, 0.0)
                } else {
                    (ord[0] as usize, l)
                };
                let g = self.pos[f] + wrap - self.len[f] - self.pos[i];
                self.gap[i] = g;
                self.lead_speed[i] = self.speed[f];
                if g < 0.0 && hit.is_none() {
                    hit = Some(RingCollision {
                        time_s: now.as_secs_f64(),
                        lane: q,
                        rear: VehicleId::from_index(i),
                        front: VehicleId::from_index(f),
                        rear_kind: self.kind[i],
                        front_kind: self.kind[f],
                        speeds: (self.speed[i], self.speed[f]),
                    });
                }
            }
        }
        if self.no_passing_right {
            self.left_leader_pass();
        }
        hit
    }

    /// Gap to and speed of every human driver's leader on the lane to its left: the first
    /// vehicle there whose front is ahead of its front (the gap is negative while the two
    /// overlap), as SUMO's `neighLead`. One merge of two sorted lanes per lane pair.
    fn left_leader_pass(&mut self) {
        let l = self.length;
        if let Some(top) = self.lanes.last() {
            for &i in top {
                self.left_gap[i as usize] = f64::INFINITY;
            }
        }
        for q in 0..self.lanes.len().saturating_sub(1) {
            let (lo, hi) = self.lanes.split_at(q + 1);
            let (ord, left) = (&lo[q], &hi[0]);
            let m = left.len();
            let mut k = 0;
            for &i in ord {
                let i = i as usize;
                if !matches!(self.drivers[i], Driver::Human(_)) {
                    continue;
                }
                let p = self.pos[i];
                while k < m && self.pos[left[k] as usize] <= p {
                    k += 1;
                }
                if m == 0 {
                    self.left_gap[i] = f64::INFINITY;
                    continue;
                }
                let (f, wrap) = if k < m {
                    (left[k] as usize, 0.0)
                } else {
                    (left[0] as usize, l)
                };
                self.left_gap[i] = self.pos[f] + wrap - self.len[f] - p;
                self.left_speed[i] = self.speed[f];
            }
        }
    }

    fn control_tick(&mut self, now: SimTime) {
        let n = self.pos.len();
        let dt_s = self.setup.dt_s;
        let time_s = now.as_secs_f64();
        let range = self.setup.radar_range_m;
        let max_accel = self.setup.powertrain.max_accel;
        let l = self.length;
        let mut failure = None;
        // a non-finite law output: the first one is reported, the step goes on with 0
        let mut finite = |i: usize, a: f64| {
            ControllerFailure::check(i, now, a).unwrap_or_else(|f| {
                failure.get_or_insert(f);
                0.0
            })
        };
        // Jacobi: every law reads the start-of-step state (odometer, speed, gaps), then
        // each vehicle is moved; nobody reads a moved neighbour within the step. Every
        // column is cut to n up front, so the loop indexes without bounds checks.
        let (gaps, lead_speeds, lengths) = (&self.gap[..n], &self.lead_speed[..n], &self.len[..n]);
        let (pos, odometer) = (&mut self.pos[..n], &mut self.odo[..n]);
        let (speeds, accels, commands) = (
            &mut self.speed[..n],
            &mut self.accel[..n],
            &mut self.command[..n],
        );
        let (drivers, platoon, just_wrapped) = (
            &mut self.drivers[..n],
            &self.platoon[..n],
            &mut self.just_wrapped[..n],
        );
        let (left_gaps, left_speeds) = (&self.left_gap[..], &self.left_speed[..]);
        // the lane-change model's speed cap applies (an upper bound on every command)
        let capping = self.speed_caps && self.lane_change.is_some();
        let caps = &self.caps[..n];
        for i in 0..n {
            let g = gaps[i];
            let radar = (g <= range).then_some(RadarTarget {
                gap: g,
                speed: lead_speeds[i],
            });
            let v = speeds[i];
            let ego = EgoState {
                position: odometer[i],
                speed: v,
                acceleration: accels[i],
                command: commands[i],
                length: lengths[i],
            };
            let cap = if capping { caps[i] } else { None };
            let (odo, speed, accel, command) = match &mut drivers[i] {
                Driver::Human(e) => {
                    let inputs = ControlInputs {
                        time_s,
                        dt_s,
                        ego,
                        radar,
                        predecessor: None,
                        leader: None,
                        follower: None,
                    };
                    let a = match &self.lane_change {
                        Some(_) if capping => e.desired_acceleration_capped(&inputs, cap),
                        Some(model) if self.no_passing_right => {
                            let advice = model.advice(
                                v,
                                (left_gaps[i] <= range).then_some(RadarTarget {
                                    gap: left_gaps[i],
                                    speed: left_speeds[i],
                                }),
                            );
                            e.desired_acceleration_advised(&inputs, advice)
                        }
                        _ => e.desired_acceleration_advised(&inputs, None),
                    };
                    let a = finite(i, a);
                    let (x, v1, realised) = integrate_euler(ego.position, v, a, dt_s);
                    (x, v1, realised, a)
                }
                Driver::Builtin(c) => automated_step(
                    c,
                    platoon[i].is_some().then(|| self.beacons.inbox(i)),
                    &self.lag,
                    (time_s, dt_s, max_accel),
                    ego,
                    radar,
                    |raw| capped(finite(i, raw), cap, v, dt_s),
                ),
                Driver::Automated(c) => automated_step(
                    &mut **c,
                    platoon[i].is_some().then(|| self.beacons.inbox(i)),
                    &self.lag,
                    (time_s, dt_s, max_accel),
                    ego,
                    radar,
                    |raw| capped(finite(i, raw), cap, v, dt_s),
                ),
            };
            let old = pos[i];
            let mut p = old + (odo - odometer[i]);
            if p >= l {
                p -= l;
                self.wrapped.push(i as u32);
                just_wrapped[i] = true;
            }
            pos[i] = p;
            odometer[i] = odo;
            speeds[i] = speed;
            accels[i] = accel;
            commands[i] = command;
        }
        if !self.wrapped.is_empty() {
            // each lane a vehicle wrapped on, in lane order (no list built: a step
            // allocates nothing)
            for q in 0..self.lanes.len() {
                if !self.wrapped.iter().any(|&i| self.lane[i as usize] == q) {
                    continue;
                }
                let ord = &mut self.lanes[q];
                let c = ord
                    .iter()
                    .rev()
                    .take_while(|&&j| self.just_wrapped[j as usize])
                    .count();
                ord.rotate_right(c);
            }
            for &i in &self.wrapped {
                self.just_wrapped[i as usize] = false;
            }
            self.wrapped.clear();
        }
        self.steps += 1;
        self.vehicle_updates += n as u64;
        if failure.is_some() {
            self.failure = failure;
        }
    }

    fn send_beacon(&mut self, j: usize, now: SimTime) {
        let (platoon, index) = self.platoon[j].unwrap_or((0, 0));
        let beacon = Beacon {
            sender: VehicleId::from_index(j),
            sent_at: now,
            position: self.odo[j],
            speed: self.speed[j],
            acceleration: self.accel[j],
            command: self.command[j],
            controller: match &self.drivers[j] {
                Driver::Builtin(c) => c.letter(),
                Driver::Automated(c) => c.letter(),
                Driver::Human(_) => self.kind[j].letter(),
            },
            length: self.len[j],
            platoon,
            platoon_index: index,
            sequence: self.beacons.sequence(j),
        };
        let odo = &self.odo;
        self.beacons.send(
            j,
            beacon,
            now,
            |receiver| (odo[j] - odo[receiver]).abs(),
            &mut self.agenda,
        );
    }

    /// Radar target of `rear` if `front` (≠ rear) is within range.
    fn target(&self, rear: usize, front: Option<usize>) -> Option<RadarTarget> {
        let f = front.filter(|&f| f != rear)?;
        let gap = self.ring_gap(rear, f);
        (gap <= self.setup.radar_range_m).then_some(RadarTarget {
            gap,
            speed: self.speed[f],
        })
    }

    /// The acceleration vehicle `j` would want at speed `v` behind `target` (lane-change
    /// evaluation, see [`CarFollowing`]).
    fn lane_change_accel(&self, j: usize, v: f64, target: Option<RadarTarget>) -> f64 {
        match &self.drivers[j] {
            Driver::Human(e) => e.lane_change_acceleration(v, target),
            Driver::Builtin(_) | Driver::Automated(_) => {
                let inputs = ControlInputs {
                    time_s: self.now.as_secs_f64(),
                    dt_s: self.setup.dt_s,
                    ego: EgoState {
                        speed: v,
                        ..EgoState::default()
                    },
                    radar: target,
                    predecessor: None,
                    leader: None,
                    follower: None,
                };
                Acc::command(&self.setup.controllers.acc, self.desired[j], &inputs)
            }
        }
    }

    /// [`CarFollowing::next_speed`] of `vehicle` from `speed` behind each of `leaders` (a
    /// human driver's free-road part computed once).
    fn next_speeds_behind<const N: usize>(
        &self,
        vehicle: VehicleId,
        speed: f64,
        leaders: [Option<RadarTarget>; N],
    ) -> [f64; N] {
        let j = vehicle.index();
        let accels = match &self.drivers[j] {
            Driver::Human(e) => e.lane_change_accelerations(speed, leaders),
            Driver::Builtin(_) | Driver::Automated(_) => {
                leaders.map(|leader| self.lane_change_accel(j, speed, leader))
            }
        };
        let max_accel = self.limits(vehicle).max_accel;
        accels.map(|a| (speed + self.setup.dt_s * a.min(max_accel)).max(0.0))
    }

    /// Copies the columns a lane-change evaluation reads into [`Self::rows`] (lengths,
    /// laws, desired speeds and platoon places never change during a run: only the
    /// state is copied once the rows exist).
    fn refresh_rows(&mut self) {
        let n = self.pos.len();
        if self.rows.len() != n {
            self.rows.clear();
            self.rows.extend((0..n).map(|i| NeighbourRow {
                pos: self.pos[i],
                len: self.len[i],
                speed: self.speed[i],
                accel: self.accel[i],
                desired: self.desired[i],
                kind: self.kind[i],
                platoon: self.platoon[i],
            }));
            return;
        }
        let state = self.pos.iter().zip(&self.speed).zip(&self.accel);
        for (row, ((&pos, &speed), &accel)) in self.rows.iter_mut().zip(state) {
            row.pos = pos;
            row.speed = speed;
            row.accel = accel;
        }
    }

    /// The vehicle `rear` sees as `front` in a lane-change situation (from the rows).
    #[inline]
    fn neighbour(&self, rear: usize, front: usize, of: usize) -> Neighbour {
        let (r, f, o) = (&self.rows[rear], &self.rows[front], &self.rows[of]);
        Neighbour {
            id: VehicleId::from_index(of),
            kind: o.kind,
            gap: ring_distance(f.pos - r.pos, self.length) - f.len,
            speed: o.speed,
            acceleration: o.accel,
            desired_speed: o.desired,
            platoon: o.platoon,
        }
    }

    /// One [`Schedule::Sweep`] at `at` (the state right after the motion update): every
    /// vehicle not in a platoon once, in decreasing ring position, each seeing the changes
    /// made before it.
    fn lane_change_sweep(&mut self, at: SimTime) {
        let mut order = std::mem::take(&mut self.sweep_order);
        order.clear();
        // each lane front to back: (nearly) sorted runs, which the run-detecting sort below
        // merges; its key (position, then id) is a strict total order, so the result does
        // not depend on the order it starts from
        let platoon = &self.platoon;
        for ord in &self.lanes {
            order.extend(ord.iter().rev().filter(|&&i| platoon[i as usize].is_none()));
        }
        let pos = &self.pos;
        order.sort_by(|&a, &b| pos[b as usize].total_cmp(&pos[a as usize]).then(a.cmp(&b)));
        // the walks of `insertion_index` need every lane sorted by position (a lane change
        // inserts at the sorted place, so the sweep keeps them sorted)
        let sorted = self.lanes.iter().all(|ord| {
            ord.windows(2)
                .all(|w| pos[w[0] as usize] <= pos[w[1] as usize])
        });
        // the cursors' buffer is reused from sweep to sweep: a step allocates nothing
        self.sweep_cursors.clear();
        self.sweep_cursors.extend(self.lanes.iter().map(Vec::len));
        self.sweep_walks = sorted;
        self.now = at;
        for &i in &order {
            self.evaluate_lane_change(i as usize, at);
        }
        self.sweep_walks = false;
        self.sweep_order = order;
    }

    /// Asks the lane-change model about vehicle `i` and applies its decision.
    fn evaluate_lane_change(&mut self, i: usize, now: SimTime) {
        let me = self.rows[i];
        if self.finished || me.platoon.is_some() {
            return;
        }
        let Some(mut model) = self.lane_change.take() else {
            return;
        };
        self.lane_changes.evaluations += 1;
        let q = self.lane[i];
        let k = self.insertion_index(q, me.pos);
        let rank = self.rank_from(q, i, k);
        let ord = &self.lanes[q];
        let m = ord.len();
        let (leader, follower) = if m > 1 {
            let (f, b) = (
                ord[next_index(rank, m)] as usize,
                ord[previous_index(rank, m)] as usize,
            );
            (Some(self.neighbour(i, f, f)), Some(self.neighbour(b, i, b)))
        } else {
            (None, None)
        };
        // each side that may be entered, and the vehicle's insertion index in its lane
        // (built in place: a side is large, and a step makes many)
        let (mut left_at, mut right_at) = (0, 0);
        let left = if q + 1 < self.setup.lanes {
            self.target_lane(i, q + 1, me.pos, &mut left_at)
        } else {
            None
        };
        let right = match q.checked_sub(1) {
            Some(t) => self.target_lane(i, t, me.pos, &mut right_at),
            None => None,
        };
        let situation = Situation {
            time_s: now.as_secs_f64(),
            vehicle: VehicleId::from_index(i),
            kind: me.kind,
            lane: q,
            speed: me.speed,
            acceleration: me.accel,
            desired_speed: me.desired,
            length: me.len,
            radar_range_m: self.setup.radar_range_m,
            period_s: self.lane_change_steps as f64 * self.setup.dt_s,
            dt_s: self.setup.dt_s,
            leader,
            follower,
            left,
            right,
            follow: &*self,
        };
        let decision = model.decide(&situation);
        if self.speed_caps {
            self.caps[i] = model.speed_cap(VehicleId::from_index(i));
        }
        self.lane_change = Some(model);
        let side = match decision {
            Decision::Stay => None,
            Decision::Change(Direction::Left) => left.map(|t| (t.lane, left_at)),
            Decision::Change(Direction::Right) => right.map(|t| (t.lane, right_at)),
        };
        if let Some((t, k)) = side {
            self.change_lane(i, q, rank, t, k);
        }
    }

    /// Lane `t` as vehicle `i` at position `p` would enter it (its insertion index there
    /// into `at`); `None` if entering would cut into a platoon.
    #[inline]
    fn target_lane(&mut self, i: usize, t: usize, p: f64, at: &mut usize) -> Option<TargetLane> {
        let k = self.insertion_index(t, p);
        *at = k;
        let tord = &self.lanes[t];
        let tm = tord.len();
        if tm == 0 {
            return Some(TargetLane {
                lane: t,
                leader: None,
                follower: None,
            });
        }
        // k in 0..=tm: the leader is at k (wrapping to the front), the follower at k − 1
        let f = tord[if k == tm { 0 } else { k }] as usize;
        let b = tord[previous_index(k, tm)] as usize;
        if matches!(self.rows[b].platoon, Some((_, idx)) if idx > 0) {
            return None; // never cut into a platoon
        }
        Some(TargetLane {
            lane: t,
            leader: Some(self.neighbour(i, f, f)),
            follower: Some(self.neighbour(b, i, b)),
        })
    }

    fn change_lane(&mut self, i: usize, from: usize, rank: usize, to: usize, at: usize) {
        self.lanes[from].remove(rank);
        self.lanes[to].insert(at, i as u32);
        self.lane[i] = to;
        self.lane_stats.record_change(i, self.now);
        if to > from {
            self.lane_changes.left += 1;
        } else {
            self.lane_changes.right += 1;
        }
        // the situation the change left, measured on the new lane order
        let ord = &self.lanes[to];
        let m = ord.len();
        if m > 1 {
            let f = ord[next_index(at, m)] as usize;
            let b = ord[previous_index(at, m)] as usize;
            let ahead = self.ring_gap(i, f);
            let behind = self.ring_gap(b, i);
            let st = &mut self.lane_changes;
            st.min_gap_ahead = st.min_gap_ahead.min(ahead);
            st.min_gap_behind = st.min_gap_behind.min(behind);
            let accel = self.lane_change_accel(b, self.speed[b], self.target(b, Some(i)));
            let st = &mut self.lane_changes;
            st.min_follower_accel = st.min_follower_accel.min(accel);
        }
    }

    /// Reduces the run to its outcome.
    pub fn finish(self) -> RingOutcome {
        let measured_s = self.setup.measure_s;
        // a collided or failed run has no throughput and no mean speed
        let collided = self.collision.is_some() || self.failure.is_some();
        let detector_flows = self.detectors.flows();
        // each detector's flow over the window = its count / window; road = mean of four
        let throughput = (!collided).then(|| self.detectors.throughput_vph(measured_s));
        let vehicles: Vec<VehicleRecord> = (0..self.pos.len())
            .map(|i| {
                let (mean, volatility) = self.speeds.mean_and_volatility(i);
                VehicleRecord {
                    id: VehicleId::from_index(i),
                    kind: self.kind[i],
                    desired_speed: self.desired[i],
                    mean_speed: mean,
                    volatility,
                    lane: self.lane[i],
                    lane_changes: self.lane_stats.changes_of(i),
                }
            })
            .collect();
        let mean_speed_kmh = (!collided)
            .then(|| {
                let means: Vec<f64> = vehicles
                    .iter()
                    .map(|v| v.mean_speed)
                    .filter(|m| m.is_finite())
                    .collect();
                (!means.is_empty()).then(|| means.iter().sum::<f64>() / means.len() as f64 * 3.6)
            })
            .flatten();
        RingOutcome {
            throughput_vph: throughput,
            free_flow_vph: self.setup.free_flow_vph(&self.desired),
            mean_speed_kmh,
            detector_flows,
            vehicles,
            collision: self.collision,
            lane_changes: self.lane_changes,
            lanes: self.lane_stats.summary(),
            beacons: self.beacons.total(),
            steps: self.steps,
            vehicle_updates: self.vehicle_updates,
            end_time_s: self.now.as_secs_f64(),
            failure: self.failure,
        }
    }
}

impl CarFollowing for RingSimulation {
    fn behind(&self, vehicle: VehicleId, leader: Option<VehicleId>) -> f64 {
        let j = vehicle.index();
        self.lane_change_accel(
            j,
            self.speed[j],
            self.target(j, leader.map(VehicleId::index)),
        )
    }

    fn secure_gap(&self, vehicle: VehicleId, speed: f64, leader_speed: f64) -> f64 {
        let equilibrium = match &self.drivers[vehicle.index()] {
            Driver::Human(e) => {
                let p = e.params();
                return p.min_gap + lc2013::eidm_secure_gap(p, speed, leader_speed);
            }
            Driver::Builtin(c) => c.equilibrium_gap(speed),
            Driver::Automated(c) => c.equilibrium_gap(speed),
        };
        let gap = match equilibrium {
            EquilibriumGap::Gap(g) => g,
            EquilibriumGap::SameAsFollower { alone } => alone,
        };
        lc2013::AUTOMATED_SECURE_GAP_FACTOR * gap
    }

    fn safe_speed(&self, vehicle: VehicleId, gap: f64, leader_speed: f64) -> f64 {
        match &self.drivers[vehicle.index()] {
            Driver::Human(e) => {
                let p = e.params();
                // (humans follow humans only: every composition with automated vehicles
                // has no human drivers, so the leader brakes as the vehicle does)
                lc2013::euler_stopping_safe_speed(
                    gap - p.min_gap,
                    leader_speed,
                    p.decel,
                    p.tau_s,
                    self.setup.dt_s,
                )
            }
            Driver::Builtin(_) | Driver::Automated(_) => lc2013::stopping_safe_speed(
                gap,
                leader_speed,
                self.setup.powertrain.max_decel,
                lc2013::AUTOMATED_HEADWAY_S,
            ),
        }
    }

    fn next_speed(&self, vehicle: VehicleId, speed: f64, leader: Option<RadarTarget>) -> f64 {
        let [v] = self.next_speeds_behind(vehicle, speed, [leader]);
        v
    }

    fn next_speeds(
        &self,
        vehicle: VehicleId,
        speed: f64,
        leaders: [Option<RadarTarget>; 3],
    ) -> [f64; 3] {
        self.next_speeds_behind(vehicle, speed, leaders)
    }

    fn limits(&self, vehicle: VehicleId) -> FollowLimits {
        match &self.drivers[vehicle.index()] {
            Driver::Human(e) => {
                let p = e.params();
                FollowLimits {
                    max_accel: p.accel,
                    decel: p.decel,
                    headway_s: p.tau_s,
                    min_gap: p.min_gap,
                }
            }
            Driver::Builtin(_) | Driver::Automated(_) => FollowLimits {
                max_accel: self.setup.powertrain.max_accel,
                decel: self.setup.powertrain.max_decel,
                headway_s: lc2013::AUTOMATED_HEADWAY_S,
                min_gap: 0.0,
            },
        }
    }
}

/// The index after `k` in a lane order of `m > 0` vehicles (the first after the last).
#[inline]
fn next_index(k: usize, m: usize) -> usize {
    if k + 1 >= m {
        0
    } else {
        k + 1
    }
}

/// The index before `k` (`k ≤ m`) in a lane order of `m > 0` vehicles (the last before the
/// first).
#[inline]
fn previous_index(k: usize, m: usize) -> usize {
    if k == 0 {
        m - 1
    } else {
        k - 1
    }
}

/// The distance ahead along a ring of length `l` for a position difference `d` (front
/// minus rear), in `[0, l)`.
#[inline]
fn ring_distance(d: f64, l: f64) -> f64 {
    // for |d| < L the remainder is d itself (fmod is exact), so `rem_euclid` reduces to
    // one addition; the same value, without the library call
    if d.abs() < l {
        if d < 0.0 {
            d + l
        } else {
            d
        }
    } else {
        d.rem_euclid(l)
    }
}

/// An automated command `u` [m/s²] bounded so that the speed `v` [m/s] reaches at most
/// `cap` [m/s] after a step of `dt_s` \[s\] (`None`: `u`).
fn capped(u: f64, cap: Option<f64>, v: f64, dt_s: f64) -> f64 {
    cap.map_or(u, |c| u.min((c - v) / dt_s))
}

/// One step of an automated vehicle: its law on the start-of-step inputs (beacons from
/// its `inbox` if it is a platoon member), `finite` on the law's output (see
/// [`ControllerFailure`]), the bounds on u, the first-order lag and the ballistic update.
/// (position, speed, acceleration, command).
#[inline(always)]
fn automated_step<C: Controller + ?Sized>(
    law: &mut C,
    inbox: Option<&[BeaconSlot; 3]>,
    lag: &FirstOrderLag,
    (time_s, dt_s, max_accel): (f64, f64, f64),
    ego: EgoState,
    radar: Option<RadarTarget>,
    finite: impl FnOnce(f64) -> f64,
) -> (f64, f64, f64, f64) {
    let inputs = ControlInputs {
        time_s,
        dt_s,
        ego,
        radar,
        predecessor: inbox.and_then(|s| s[0].latest()),
        leader: inbox.and_then(|s| s[1].latest()),
        follower: inbox.and_then(|s| s[2].latest()),
    };
    let raw = finite(law.desired_acceleration(&inputs));
    let u = bound_command(raw, ego.speed, dt_s, max_accel, radar.is_some());
    let s = lag.advance(&state_of(&ego), u, dt_s);
    (s.position, s.speed, s.acceleration, s.command)
}

fn state_of(ego: &EgoState) -> VehicleState {
    VehicleState {
        position: ego.position,
        speed: ego.speed,
        acceleration: ego.acceleration,
        command: ego.command,
    }
}

impl Kernel for RingSimulation {
    type Own = VehicleId;

    fn agenda(&mut self) -> &mut Agenda<Self::Own> {
        &mut self.agenda
    }

    fn is_finished(&self) -> bool {
        self.finished
    }

    fn dispatch(&mut self, now: SimTime, event: Event) {
        RingSimulation::dispatch(self, now, event);
    }
}
