//! One single-platoon run on the discrete-event kernel (docs/model.md, *Vehicle dynamics*, *Single-platoon scenarios*, *Communication*).
//!
//! # Event flow
//! The run is driven by a [`crate::kernel::Agenda`] (an event queue plus the per-step sample and
//! control tick) holding the kernel layer's closed [`Event`] enum. At each instant, events run in phase order:
//!
//! | phase | event | what it does |
//! |---|---|---|
//! | 0 | `Sample` | records the state at t into the metric window (and trace); checks the end |
//! | 1 | `BeaconSend(j)` | V_j broadcasts its state at t to the vehicles that listen to it |
//! | 2 | `BeaconDelivery` | a delayed beacon reaches its receiver (zero delay: delivered at once) |
//! | 3 | `Own(mode)` | V0's instruction changes (braking start, CC set-point update) |
//! | 4 | `ControlTick` | every controller on the start-of-step state, then bounds, lag, integration → t + dt; an overlap at t + dt is a collision: that state is sampled at once (window, observers, trace) and the run ends |
//!
//! So a beacon sent at t is used by the control tick at t (docs/model.md, *Communication*), and every vehicle is
//! updated from the same start-of-step state (Jacobi, like SUMO's planMove/executeMove).
//!
//! # Channel randomness
//! Every directed link sender j → receiver i draws from its own random stream,
//! `RngStreams::substream("channel", (j << 32) | i)` of the run's seed ([`Beacons`]). So
//! the k-th beacon on a link meets the same random numbers whatever the other vehicles
//! run: changing one vehicle's controller (and so who listens to whom) does not change
//! which beacons the other links lose (common random numbers across configurations).
//! The ideal channel draws nothing.
//!
//! # GSBL's communication disturbance δ_i (docs/model.md, *Control laws*)
//! At every control tick, for every vehicle running the built-in GSBL law, the kernel
//! computes u on the received beacons (the value applied) and, on a clone of the
//! controller taken before that call (so the real controller's override state is not
//! disturbed), u on the *true* inputs: beacons synthesised from the neighbours' current
//! states, stamped now (age 0). δ_i = u(received) − u(true), both the law's raw output
//! before SUMO's bounds (*Vehicle dynamics*); with the optional synthetic disturbance
//! ([`vehicles::GsblParams::synthetic_delta_max`]) the applied u, and so δ_i, includes
//! the synthetic draw. δ_i is summarised over the control ticks of the metric window
//! ([`RunOutcome::delta`]) and, with `record_trace`, kept per step ([`Trace::delta`]).
//! Other vehicles (including user-written controllers) cost nothing and report 0.

pub mod profile;
pub mod scenario;
pub mod study;

use net_models::{AgeMeter, AgeStats, Beacon, ChannelModel, LinkCounters};
use sim_core::rand::RngExt as _;
use sim_core::{FieldError, RngStreams, SimDuration, SimRng, SimTime, VehicleId};
use vehicles::{
    BuiltinController, Configuration, ControlInputs, Controller, ControllerKind, EgoState,
    EquilibriumGap, FirstOrderLag, LeaderMode, RadarTarget, VehicleState,
};

use crate::error::SetupError;
use crate::kernel::{
    self, Agenda, Beacons, ControllerFailure, Finish, Kernel, Observer, StepView, Tick,
};
use crate::metrics::{Collision, CommSummary, DeltaMeters, DeltaStats, MetricWindow, RunSummary};
use crate::platoon::profile::LeaderProfile;
use crate::platoon::scenario::{CommMode, PlatoonSetup, Scenario, SinusoidLeader, KMH};

/// The closed set of things that happen in a single-platoon run: the kernel layer's
/// events, whose own event ([`kernel::Event::Own`]) gives V0 a new instruction.
pub type Event = kernel::Event<LeaderMode>;

/// A follower's controller: a built-in law or a user's.
enum VehicleController {
    Builtin(BuiltinController),
    Custom(Box<dyn Controller + Send>),
}

impl VehicleController {
    /// V0's driver (V0 always runs the built-in one).
    fn as_leader_mut(&mut self) -> Option<&mut vehicles::LeaderDriver> {
        match self {
            Self::Builtin(c) => c.as_leader_mut(),
            Self::Custom(_) => None,
        }
    }

    fn get(&self) -> &dyn Controller {
        match self {
            Self::Builtin(c) => c,
            Self::Custom(c) => c.as_ref(),
        }
    }
    #[inline]
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        match self {
            Self::Builtin(c) => c.desired_acceleration(inputs),
            Self::Custom(c) => c.desired_acceleration(inputs),
        }
    }
}

/// Per-step trace of a run (`record_trace = true`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Sample instants \[s\].
    pub time_s: Vec<f64>,
    /// `states[k][i]`: state of vehicle i at `time_s[k]`.
    pub states: Vec<Vec<VehicleState>>,
    /// `gaps[k][i]`: gap of vehicle i to its predecessor at `time_s[k]` (NaN for V0).
    pub gaps: Vec<Vec<f64>>,
    /// `delta[k][i]`: GSBL's communication disturbance δ_i [m/s²] at the control tick at
    /// `time_s[k]` (0 for vehicles that are not built-in GSBL). The last sample (the end
    /// rule met, a collision, a controller failure) has no tick, so `delta` is one entry
    /// shorter than `time_s`.
    pub delta: Vec<Vec<f64>>,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Metric reduction.
    pub summary: RunSummary,
    /// Beacon counters per vehicle, V0 first.
    pub beacons: Vec<LinkCounters>,
    /// Age of the beacon data each vehicle uses, V0 first: sampled at every control
    /// tick, once per distinct sender it holds a beacon of (age = now − send time).
    /// Counted by [`AgeMeter`] in exact nanoseconds.
    pub data_age: Vec<AgeStats>,
    /// GSBL's communication disturbance δ_i per vehicle, V0 first, over the control ticks
    /// of the metric window (t ≥ t0); zero samples (and 0, not NaN) for vehicles that are
    /// not built-in GSBL. See the module documentation.
    pub delta: Vec<DeltaStats>,
    /// First-beacon offsets used, V0 first (steps).
    pub beacon_offsets: Vec<u32>,
    /// The per-step trace, if requested.
    pub trace: Option<Trace>,
    /// Set if a law returned a non-finite acceleration: the run stopped at that control
    /// tick (`summary.end_time_s`), before anybody moved. The summary then covers a cut
    /// run and must not be scored as a normal one; a study reports the failure as an
    /// error ([`crate::platoon::study::StudyError::Controller`]).
    pub failure: Option<ControllerFailure>,
}

/// A single-platoon simulation ready to run.
///
/// ```
/// use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
/// let setup = PlatoonSetup::new(ScenarioKind::Braking);
/// let outcome = PlatoonSimulation::new(&setup, &"-PLP".parse()?)?.run();
/// assert!(outcome.summary.collision.is_none());
/// assert!(outcome.summary.vehicles[1].min_gap > 0.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct PlatoonSimulation {
    setup: PlatoonSetup,
    config: Configuration,
    controllers: Vec<VehicleController>,
    /// `letters[j]`: the controller letter V_j's beacons carry.
    letters: Vec<char>,
    lag: FirstOrderLag,
    /// Who listens to whom (every vehicle is a member), each vehicle's inbox, the
    /// channel and its per-link streams, the counters.
    beacons: Beacons,
    /// Senders whose true current state some built-in GSBL vehicle needs for δ_i.
    truth_senders: Vec<usize>,
    /// `truth[j]`: beacon of V_j's current state (age 0), refreshed at each control tick
    /// for the `truth_senders`.
    truth: Vec<Beacon>,
    /// Synthetic bounded δ per vehicle: its random stream and bound (GSBL with δ̄ > 0).
    synthetic_delta: Vec<Option<(SimRng, f64)>>,
    /// Compute GSBL's δ_i (default true; see [`PlatoonSimulation::set_delta_recording`]).
    record_delta: bool,
    /// The user's observers (see [`PlatoonSimulation::add_observer`]).
    observers: Vec<Box<dyn Observer + Send>>,
    /// V0's instructions replacing the scenario's (see
    /// [`PlatoonSimulation::set_leader_profile`]).
    leader_profile: Option<LeaderProfile>,
    states: Vec<VehicleState>,
    lengths: Vec<f64>,
    ego_leaders: Vec<Option<usize>>,
    ages: Vec<AgeMeter>,
    offsets: Vec<u32>,
    agenda: Agenda<LeaderMode>,
    dt: SimDuration,
    start: SimTime,
    /// Set by the first [`PlatoonSimulation::run_until`]; boxed so that taking it out for
    /// one event (see `dispatch`) moves a pointer, not the recorders.
    progress: Option<Box<Progress>>,
}

impl PlatoonSimulation {
    /// Builds the run: validates the set-up, elects egoLeaders, places the platoon at the
    /// configuration's steady state and schedules the first events.
    pub fn new(setup: &PlatoonSetup, config: &Configuration) -> Result<Self, SetupError> {
        setup.validate()?;
        let n = config.len();
        if n < 2 || config.kind(0) != ControllerKind::Independent {
            return Err(SetupError::NeedsIndependentHead(config.to_string()));
        }
        let mut setup = setup.clone();
        if setup.comm.mode == CommMode::Perfect {
            setup.controllers.path.prediction = false;
        }
        let v0 = setup.cruise_speed();
        let follower_speed = match &setup.scenario {
            Scenario::Sinusoidal(p) => v0 + p.follower_margin_kmh * KMH,
            Scenario::Braking(p) => v0 + p.follower_margin_mps,
        };
        let roles = config.roles(setup.election);
        let controllers: Vec<VehicleController> = (0..n)
            .map(|i| {
                let desired = if i == 0 { v0 } else { follower_speed };
                let mut c = BuiltinController::for_kind(
                    config.kind(i),
                    roles[i],
                    &setup.controllers,
                    desired,
                );
                if let (Some(leader), Scenario::Sinusoidal(p)) =
                    (c.as_leader_mut(), &setup.scenario)
                {
                    if p.leader == SinusoidLeader::Acceleration && setup.leader_profile.is_none() {
                        leader.mode = LeaderMode::Sinusoid {
                            start_s: setup.start_s,
                            amplitude: p.amplitude_kmh * KMH,
                            omega: 2.0 * std::f64::consts::PI * p.frequency_hz,
                        };
                    }
                }
                VehicleController::Builtin(c)
            })
            .collect();
        let dt = SimDuration::from_secs_f64(setup.dt_s)
            .map_err(|_| FieldError::new("dt_s", setup.dt_s, "a representable duration"))?;
        let start = SimTime::from_secs_f64(setup.start_s)
            .map_err(|_| FieldError::new("start_s", setup.start_s, "a representable instant"))?;
        let lag = FirstOrderLag::new(&setup.powertrain, setup.dt_s)?;
        let offsets = match (&setup.comm.offsets, setup.comm.mode) {
            (Some(o), _) if o.len() < n => {
                return Err(SetupError::OffsetCount {
                    given: o.len(),
                    needed: n,
                })
            }
            (Some(o), _) => o[..n].to_vec(),
            (None, _) => {
                let streams = RngStreams::new(setup.seed);
                (0..n)
                    .map(|j| {
                        streams
                            .substream("beacon-phase", j as u64)
                            .random_range(1..=setup.comm.interval_steps)
                    })
                    .collect()
            }
        };
        let streams = RngStreams::new(setup.seed);
        let beacons = Beacons::new(n, 0..n, setup.channel.build()?, &streams);
        let delta_bound = setup.controllers.gsbl.synthetic_delta_max;
        let synthetic_delta = (0..n)
            .map(|i| {
                (delta_bound > 0.0 && config.kind(i) == ControllerKind::Gsbl)
                    .then(|| (streams.substream("gsbl-delta", i as u64), delta_bound))
            })
            .collect();
        let mut sim = Self {
            lengths: vec![setup.vehicle_length_m; n],
            states: vec![VehicleState::default(); n],
            ego_leaders: config.ego_leaders(setup.election),
            ages: vec![AgeMeter::default(); n],
            offsets,
            agenda: Agenda::with_capacity(4 * n + 8),
            letters: controllers.iter().map(|c| c.get().letter()).collect(),
            controllers,
            config: config.clone(),
            lag,
            beacons,
            truth_senders: Vec::new(),
            truth: vec![Beacon::default(); n],
            synthetic_delta,
            record_delta: true,
            observers: Vec::new(),
            leader_profile: setup.leader_profile.clone(),
            dt,
            start,
            setup,
            progress: None,
        };
        sim.rebuild_listeners();
        sim.place_at_equilibrium();
        Ok(sim)
    }

    /// Replaces follower `vehicle`'s controller by a user-written one (before the first
    /// [`PlatoonSimulation::run_until`]; afterwards it is an error).
    /// The configuration letter still decides the egoLeader election and the initial gap
    /// of the built-in it replaces is replaced by the new controller's equilibrium gap.
    pub fn replace_controller(
        &mut self,
        vehicle: usize,
        controller: Box<dyn Controller + Send>,
    ) -> Result<(), SetupError> {
        if vehicle == 0 || vehicle >= self.controllers.len() {
            return Err(SetupError::NoSuchFollower(vehicle));
        }
        if self.progress.is_some() {
            return Err(SetupError::AlreadyStarted(vehicle));
        }
        self.letters[vehicle] = controller.letter();
        self.controllers[vehicle] = VehicleController::Custom(controller);
        self.rebuild_listeners();
        self.place_at_equilibrium();
        Ok(())
    }

    /// Uses another beacon channel model (default: the one built from `setup.channel`,
    /// ideal unless configured). It draws from the run's per-link `"channel"` random
    /// streams (module documentation).
    pub fn set_channel(&mut self, channel: Box<dyn ChannelModel + Send>) {
        self.beacons.set_channel(channel);
    }

    /// Switches the computation of GSBL's δ_i on (default) or off. It costs one extra
    /// evaluation of the GSBL law per GSBL vehicle and control tick of the metric window
    /// (about +10 % run time for a mixed N = 16 platoon, up to +50 % for an all-GSBL one);
    /// campaigns that do not need δ may switch it off: then [`RunOutcome::delta`] has no
    /// samples and the δ columns of `vehicles.csv` read 0. Nothing else changes (δ is
    /// only observed, never fed back; the synthetic δ̄ is still applied).
    pub fn set_delta_recording(&mut self, on: bool) {
        self.record_delta = on;
    }

    /// Adds an observer of the run (see [`crate::kernel::Observer`]): it sees the state
    /// of every vehicle at each sample instant (every step from t = 0, the instants of
    /// [`Trace::time_s`], lanes empty), the commands (and GSBL's δ, when computed) of
    /// every control tick and the end of the run, e.g. a
    /// [`crate::output::trace::TraceFile`] streaming the trace to disk. Observers only
    /// read: nothing else changes.
    pub fn add_observer(&mut self, observer: Box<dyn Observer + Send>) {
        self.observers.push(observer);
    }

    /// Drives V0 by a custom speed profile from the manoeuvre start `start_s` on (the
    /// scenario's own leader instructions are not scheduled; its end rule still ends the
    /// run): one [`kernel::Event::Own`] per profile point, each a
    /// [`LeaderMode::ProfileSegment`] (feed-forward of the profile's acceleration plus
    /// a CC correction towards the interpolated speed; see [`crate::platoon::profile`]). It must be
    /// set before the first [`PlatoonSimulation::run_until`]; later it has no effect.
    pub fn set_leader_profile(&mut self, profile: &LeaderProfile) {
        self.leader_profile = Some(profile.clone());
    }

    /// The configuration being run.
    pub fn config(&self) -> &Configuration {
        &self.config
    }

    /// Current states, V0 first.
    pub fn states(&self) -> &[VehicleState] {
        &self.states
    }

    /// Current bumper-to-bumper gaps to the predecessor \[m\], V0 first (NaN for V0), as
    /// [`Trace::gaps`] holds them.
    ///
    /// ```
    /// use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
    /// let setup = PlatoonSetup::new(ScenarioKind::Braking);
    /// let sim = PlatoonSimulation::new(&setup, &"-AA".parse()?)?;
    /// let gaps = sim.gaps();
    /// assert!(gaps[0].is_nan());
    /// // ACC's equilibrium gap s0 + H v at the cruising speed
    /// let acc = setup.controllers.acc;
    /// let expected = acc.standstill_m + acc.headway_s * setup.cruise_speed();
    /// assert!((gaps[1] - expected).abs() < 1e-9);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn gaps(&self) -> Vec<f64> {
        (0..self.states.len())
            .map(|i| if i == 0 { f64::NAN } else { self.gap(i) })
            .collect()
    }

    /// Gives V0 a new instruction now (a fixed acceleration, a CC set point, …): it acts
    /// from the next control tick until the scenario's next instruction for V0, if any
    /// (braking's deceleration at t0, the sinusoid's set-point updates, a leader profile's
    /// segments). This is how a caller steps a run like SUMO's TraCI, changing V0's speed
    /// between [`PlatoonSimulation::run_until`] calls. The run stays deterministic: the
    /// same instructions at the same instants give the same run.
    ///
    /// ```
    /// use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
    /// use mixplat::vehicles::LeaderMode;
    /// let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    /// setup.start_s = 100.0; // the scenario's braking comes late
    /// let mut sim = PlatoonSimulation::new(&setup, &"-AA".parse()?)?;
    /// sim.run_until(1.0);
    /// sim.set_leader_mode(LeaderMode::FixedAcceleration(-1.0));
    /// sim.run_until(2.0);
    /// assert!(sim.states()[0].speed < setup.cruise_speed() - 0.5);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn set_leader_mode(&mut self, mode: LeaderMode) {
        if let Some(leader) = self.controllers[0].as_leader_mut() {
            leader.mode = mode;
        }
    }

    fn rebuild_listeners(&mut self) {
        let n = self.controllers.len();
        self.beacons.clear_subscriptions();
        for i in 0..n {
            let needs = self.controllers[i].get().data_needs();
            let neighbours = [
                i.checked_sub(1),
                self.ego_leaders[i],
                (i + 1 < n).then_some(i + 1),
            ];
            self.beacons.subscribe_needs(i, needs, neighbours);
        }
        let mut senders: Vec<usize> = (0..n)
            .filter(|&i| {
                matches!(
                    self.controllers[i],
                    VehicleController::Builtin(BuiltinController::Gsbl(_))
                )
            })
            .flat_map(|i| self.beacons.sources(i).into_iter().flatten())
            .collect();
        senders.sort_unstable();
        senders.dedup();
        self.truth_senders = senders;
    }

    /// Initial state: everyone at v*, gaps at the configuration's steady state, GSBL gaps
    /// solved from the rear (a GSBL car with a follower keeps its follower's gap).
    fn place_at_equilibrium(&mut self) {
        let n = self.controllers.len();
        let v = self.setup.cruise_speed();
        let mut gaps = vec![0.0; n];
        for i in (1..n).rev() {
            gaps[i] = match self.controllers[i].get().equilibrium_gap(v) {
                EquilibriumGap::Gap(g) => g,
                EquilibriumGap::SameAsFollower { alone } => {
                    if i + 1 < n {
                        gaps[i + 1]
                    } else {
                        alone
                    }
                }
            };
        }
        let total: f64 = gaps.iter().sum::<f64>() + self.lengths.iter().sum::<f64>();
        let mut x = total;
        for (i, gap) in gaps.iter().enumerate() {
            if i > 0 {
                x -= self.lengths[i - 1] + gap;
            }
            self.states[i] = VehicleState {
                position: x,
                speed: v,
                acceleration: 0.0,
                command: 0.0,
            };
        }
    }

    fn gap(&self, i: usize) -> f64 {
        self.states[i - 1].position - self.lengths[i - 1] - self.states[i].position
    }

    fn schedule(&mut self, time: SimTime, event: Event) {
        self.agenda.schedule(time, event);
    }

    /// Runs to the end of the scenario (or the first collision).
    pub fn run(mut self) -> RunOutcome {
        self.run_until(f64::INFINITY);
        self.finish()
    }

    /// Runs every event up to and including the instant `t_s` \[s\] (or to the end of the
    /// scenario / the first collision, whichever comes first), and stops there: the run
    /// can go on with another `run_until` or [`PlatoonSimulation::finish`]. A control tick
    /// at t moves the vehicles to t + dt, so after `run_until(t)` with t a tick instant
    /// [`PlatoonSimulation::states`] holds the state at t + dt.
    ///
    /// Cutting a run into pieces changes nothing: any sequence of `run_until` calls
    /// followed by `finish` gives the same outcome, bit for bit, as [`PlatoonSimulation::run`].
    ///
    /// ```
    /// use mixplat::{PlatoonSetup, PlatoonSimulation, ScenarioKind};
    /// let setup = PlatoonSetup::new(ScenarioKind::Braking);
    /// let mut sim = PlatoonSimulation::new(&setup, &"-AA".parse()?)?;
    /// sim.run_until(1.0);
    /// assert!((sim.time_s() - 1.0).abs() < 1e-12);
    /// assert!(!sim.is_finished());
    /// let outcome = sim.finish();
    /// assert!(outcome.summary.end_time_s > 1.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn run_until(&mut self, t_s: f64) {
        if self.progress.is_none() {
            self.progress = Some(Box::new(self.start()));
        }
        kernel::run_until(self, t_s);
    }

    /// Time of the last event run \[s\] (0 before the run starts).
    pub fn time_s(&self) -> f64 {
        self.progress.as_ref().map_or(0.0, |p| p.now.as_secs_f64())
    }

    /// Whether the run is over (its end rule met, or a collision).
    pub fn is_finished(&self) -> bool {
        self.progress.as_ref().is_some_and(|p| p.finished)
    }

    /// Runs what is left of the run and reduces it to its outcome.
    pub fn finish(mut self) -> RunOutcome {
        self.run_until(f64::INFINITY);
        let n = self.controllers.len();
        // run_until has started the run, so this `start` never runs
        let progress = match self.progress.take() {
            Some(p) => *p,
            None => self.start(),
        };
        let summary = RunSummary {
            scenario: self.setup.scenario.kind(),
            config: self.config.clone(),
            vehicles: progress.window.vehicles().to_vec(),
            max_total_gap: progress.window.max_total_gap(),
            collision: progress.collision,
            end_time_s: progress.end_time.as_secs_f64(),
            steps: progress.steps,
            comm: Vec::new(),
        };
        self.observers.on_finish(&Finish {
            time: progress.end_time,
            collided: progress.collision.is_some(),
            failure: progress.failure,
        });
        let data_age: Vec<AgeStats> = self.ages.iter().map(AgeMeter::stats).collect();
        let delta: Vec<DeltaStats> = progress.delta.stats();
        let comm = (0..n)
            .map(|i| CommSummary {
                beacons_lost: self.beacons.counters()[i].lost,
                max_age_s: data_age[i].max_s,
                delta_rms: delta[i].rms,
                delta_max: delta[i].max_abs,
            })
            .collect();
        RunOutcome {
            summary: RunSummary { comm, ..summary },
            beacons: self.beacons.counters().to_vec(),
            data_age,
            delta,
            beacon_offsets: self.offsets,
            trace: progress.trace,
            failure: progress.failure,
        }
    }

    /// Schedules the first events (beacons, samples, ticks, V0's instructions) and sets
    /// up the recorders; called once, by the first `run_until`.
    fn start(&mut self) -> Progress {
        let n = self.controllers.len();
        let dt = self.dt;
        let t0 = self.start;
        // beacons: perfect = every step from t = 0; plexe = first at (interval + 1 + o)·dt
        let (first_beacon, beacon_interval) = match self.setup.comm.mode {
            CommMode::Perfect => (vec![SimTime::ZERO; n], dt),
            CommMode::Plexe => {
                let k = u64::from(self.setup.comm.interval_steps);
                (
                    self.offsets
                        .iter()
                        .map(|&o| SimTime::ZERO + dt * (k + 1 + u64::from(o)))
                        .collect(),
                    dt * k,
                )
            }
        };
        for (j, &t) in first_beacon.iter().enumerate() {
            self.schedule(t, Event::BeaconSend(VehicleId::from_index(j)));
        }
        self.schedule(SimTime::ZERO, Event::Sample);
        self.schedule(SimTime::ZERO, Event::ControlTick);
        let custom = self.leader_profile.take();
        if let Some(profile) = &custom {
            for (t, mode) in profile.segments(t0.as_secs_f64()) {
                if let Ok(d) = SimDuration::from_secs_f64(t) {
                    self.schedule(SimTime::ZERO + d, Event::Own(mode));
                }
            }
        }
        let end_rule = match self.setup.scenario {
            Scenario::Sinusoidal(p) => {
                if p.leader == SinusoidLeader::Cc && custom.is_none() {
                    let update = SimDuration::from_secs_f64(p.cc_update_s).unwrap_or(dt);
                    let amp = p.amplitude_kmh * KMH;
                    let omega = 2.0 * std::f64::consts::PI * p.frequency_hz;
                    let v0 = self.setup.cruise_speed();
                    let mut t = t0;
                    let end = t0 + SimDuration::from_secs_f64(p.duration_s).unwrap_or(dt);
                    while t <= end {
                        let elapsed = (t.as_nanos() - t0.as_nanos()) as f64 * 1e-9;
                        let mode = LeaderMode::Cruise {
                            desired_speed: v0 + amp * (omega * elapsed).sin(),
                        };
                        self.schedule(t, Event::Own(mode));
                        t += update;
                    }
                }
                EndRule::After(p.duration_s)
            }
            Scenario::Braking(p) => {
                if custom.is_none() {
                    self.schedule(
                        t0,
                        Event::Own(LeaderMode::FixedAcceleration(-p.deceleration)),
                    );
                }
                EndRule::Stopped {
                    max_s: p.max_duration_s,
                    stop_speed: p.stop_speed_kmh * KMH,
                }
            }
        };
        Progress {
            beacon_interval,
            end_rule,
            window: MetricWindow::new(n).from(t0),
            delta: DeltaMeters::new(
                self.controllers
                    .iter()
                    .map(|c| matches!(c, VehicleController::Builtin(BuiltinController::Gsbl(_))))
                    .collect(),
                t0,
            ),
            failure: None,
            trace: self.setup.record_trace.then(Trace::default),
            collision: None,
            now: SimTime::ZERO,
            end_time: SimTime::ZERO,
            steps: 0,
            gaps: vec![f64::NAN; n],
            commands: vec![0.0; n],
            deltas: vec![0.0; n],
            braking_started: false,
            finished: false,
        }
    }

    /// Runs one event of a started run.
    fn dispatch(&mut self, now: SimTime, event: Event) {
        let Some(mut p) = self.progress.take() else {
            return;
        };
        p.now = now;
        let dt = self.dt;
        let t0 = self.start;
        match event {
            Event::Sample => {
                self.sample(&mut p, now, false);
                let mut over = false;
                if now >= t0 {
                    let elapsed = (now.as_nanos() - t0.as_nanos()) as f64 * 1e-9;
                    over = match p.end_rule {
                        EndRule::After(d) => elapsed >= d - 1e-9,
                        EndRule::Stopped { max_s, stop_speed } => {
                            (p.braking_started && self.states.iter().all(|s| s.speed < stop_speed))
                                || elapsed > max_s
                        }
                    };
                    p.braking_started = true;
                }
                if over {
                    p.finished = true;
                } else {
                    self.schedule(now + dt, Event::Sample);
                }
            }
            Event::BeaconSend(sender) => {
                self.send_beacon(sender.index(), now);
                self.schedule(now + p.beacon_interval, Event::BeaconSend(sender));
            }
            Event::BeaconDelivery { receiver, beacon } => {
                self.beacons.deliver(receiver.index(), beacon);
            }
            Event::Own(mode) => self.set_leader_mode(mode),
            Event::ControlTick => {
                let computed = match self.decide(now, now >= t0, &mut p.commands, &mut p.deltas) {
                    Ok(computed) => computed,
                    Err(failure) => {
                        p.failure = Some(failure);
                        p.end_time = now;
                        p.finished = true;
                        self.progress = Some(p);
                        return;
                    }
                };
                let view = StepView {
                    time: now,
                    states: &self.states,
                    gaps: &p.gaps,
                    lanes: &[],
                };
                let tick = Tick {
                    commands: &p.commands,
                    delta: computed.then_some(&p.deltas[..]),
                };
                p.delta.on_tick(&view, &tick);
                self.observers.on_tick(&view, &tick);
                let dt_s = self.setup.dt_s;
                for (state, &command) in self.states.iter_mut().zip(p.commands.iter()) {
                    *state = self.lag.advance(state, command, dt_s);
                }
                if let Some(tr) = p.trace.as_mut() {
                    tr.delta.push(p.deltas.clone());
                }
                p.steps += 1;
                let next = now + dt;
                if let Some(c) = self.find_collision(next) {
                    // the overlapping state is the run's last sample: the metrics, the
                    // observers and the trace all see the crash (min gap < 0)
                    p.collision = Some(c);
                    self.sample(&mut p, next, true);
                    p.finished = true;
                } else {
                    self.schedule(next, Event::ControlTick);
                }
            }
        }
        self.progress = Some(p);
    }

    /// Samples the state at `now`: the gaps, the metric window, the observers and the
    /// trace. The instant of a collision (`collision`) is part of the metric window even
    /// before the window starts, so a crash always shows as a minimum gap below 0.
    fn sample(&mut self, p: &mut Progress, now: SimTime, collision: bool) {
        p.end_time = now;
        for i in 1..self.states.len() {
            p.gaps[i] = self.gap(i);
        }
        let view = StepView {
            time: now,
            states: &self.states,
            gaps: &p.gaps,
            lanes: &[],
        };
        if collision {
            p.window.observe_view(&view);
        } else {
            p.window.on_sample(&view);
        }
        self.observers.on_sample(&view);
        if let Some(tr) = p.trace.as_mut() {
            tr.time_s.push(now.as_secs_f64());
            tr.states.push(self.states.clone());
            tr.gaps.push(p.gaps.clone());
        }
    }

    /// The beacon V_j would broadcast at `now` (its current state, next sequence number).
    #[inline]
    fn beacon_of(&self, j: usize, now: SimTime) -> Beacon {
        let s = self.states[j];
        Beacon {
            sender: VehicleId::from_index(j),
            sent_at: now,
            position: s.position,
            speed: s.speed,
            acceleration: s.acceleration,
            command: s.command,
            controller: self.letters[j],
            length: self.lengths[j],
            platoon: 0,
            platoon_index: j as u32,
            sequence: self.beacons.sequence(j),
        }
    }

    fn send_beacon(&mut self, j: usize, now: SimTime) {
        let beacon = self.beacon_of(j, now);
        let states = &self.states;
        self.beacons.send(
            j,
            beacon,
            now,
            |i| (states[j].position - states[i].position).abs(),
            &mut self.agenda,
        );
    }

    /// Every law of one control step on the start-of-step state: `commands[i]` gets the
    /// bounded command, `deltas[i]` GSBL's δ_i (0 for others). δ is computed in the
    /// metric window (`in_window`) and, for the trace, outside it; the result says
    /// whether it was (otherwise `deltas` is left alone). A non-finite law output stops
    /// there, as an error naming the vehicle.
    fn decide(
        &mut self,
        now: SimTime,
        in_window: bool,
        commands: &mut [f64],
        deltas: &mut [f64],
    ) -> Result<bool, ControllerFailure> {
        let n = self.controllers.len();
        let time_s = now.as_secs_f64();
        let dt_s = self.setup.dt_s;
        let range = self.setup.radar_range_m;
        // true neighbour data for GSBL's δ_i: beacons of their current state, age 0
        let want_delta = self.record_delta && (in_window || self.setup.record_trace);
        let truth_senders = if want_delta {
            self.truth_senders.len()
        } else {
            0
        };
        for k in 0..truth_senders {
            let j = self.truth_senders[k];
            self.truth[j] = self.beacon_of(j, now);
        }
        // Jacobi: every law reads the start-of-step state; commands are bounded (docs/model.md, *Vehicle dynamics*
        // item 1) with the same state, and only then is anybody moved.
        // every column cut to n up front, so the loop indexes without bounds checks
        let (states, lengths) = (&self.states[..n], &self.lengths[..n]);
        let (controllers, ages) = (&mut self.controllers[..n], &mut self.ages[..n]);
        let synthetic_delta = &mut self.synthetic_delta[..n];
        let (commands, deltas) = (&mut commands[..n], &mut deltas[..n]);
        for i in 0..n {
            let s = &states[i];
            let radar = if i > 0 {
                let gap = states[i - 1].position - lengths[i - 1] - s.position;
                (gap <= range).then_some(RadarTarget {
                    gap,
                    speed: states[i - 1].speed,
                })
            } else {
                None
            };
            let slots = self.beacons.inbox(i);
            // data age of each distinct sender used (the predecessor can also be the
            // egoLeader, e.g. V0 for V1; the follower is neither)
            let ages = &mut ages[i];
            ages.record_slot(&slots[0], now);
            let same = slots[0].latest().map(|b| b.sender);
            if slots[1].latest().is_some_and(|b| Some(b.sender) != same) {
                ages.record_slot(&slots[1], now);
            }
            ages.record_slot(&slots[2], now);
            let inputs = ControlInputs {
                time_s,
                dt_s,
                ego: EgoState {
                    position: s.position,
                    speed: s.speed,
                    acceleration: s.acceleration,
                    command: s.command,
                    length: lengths[i],
                },
                radar,
                predecessor: slots[0].latest(),
                leader: slots[1].latest(),
                follower: slots[2].latest(),
            };
            let raw = match &mut controllers[i] {
                VehicleController::Builtin(BuiltinController::Gsbl(law)) => {
                    // the clone is taken before the real call updates the override state
                    let shadow = want_delta.then(|| law.clone());
                    let mut u = law.desired_acceleration(&inputs);
                    if let Some((rng, bound)) = &mut synthetic_delta[i] {
                        u += rng.random_range(-*bound..=*bound);
                    }
                    if let Some(mut shadow) = shadow {
                        let [p, l, f] = self.beacons.sources(i);
                        let truth = &self.truth;
                        let true_inputs = ControlInputs {
                            predecessor: p.map(|j| &truth[j]),
                            leader: l.map(|j| &truth[j]),
                            follower: f.map(|j| &truth[j]),
                            ..inputs
                        };
                        deltas[i] = u - shadow.desired_acceleration(&true_inputs);
                    }
                    u
                }
                other => other.desired_acceleration(&inputs),
            };
            let raw = ControllerFailure::check(i, now, raw)?;
            commands[i] = vehicles::powertrain::bound_command(
                raw,
                s.speed,
                dt_s,
                self.setup.powertrain.max_accel,
                radar.is_some(),
            );
        }
        Ok(want_delta)
    }

    fn find_collision(&self, at: SimTime) -> Option<Collision> {
        (1..self.states.len())
            .find(|&i| self.gap(i) < 0.0)
            .map(|i| Collision {
                time_s: at.as_secs_f64(),
                rear: VehicleId::from_index(i),
                front: VehicleId::from_index(i - 1),
                rear_speed: self.states[i].speed,
                front_speed: self.states[i - 1].speed,
            })
    }
}

#[derive(Debug, Clone, Copy)]
enum EndRule {
    /// Sinusoidal: end `d` seconds after t0.
    After(f64),
    /// Braking: end when every vehicle is below `stop_speed` [m/s], or `max_s` s after t0.
    Stopped { max_s: f64, stop_speed: f64 },
}

/// The state of a started run beyond the vehicles: what the next events need and what
/// the recorders hold so far.
struct Progress {
    beacon_interval: SimDuration,
    end_rule: EndRule,
    window: MetricWindow,
    delta: DeltaMeters,
    trace: Option<Trace>,
    collision: Option<Collision>,
    failure: Option<ControllerFailure>,
    /// Time of the last event run.
    now: SimTime,
    /// Time of the last sample (or of the collision).
    end_time: SimTime,
    steps: u64,
    // scratch rows, reused at every sample / tick
    gaps: Vec<f64>,
    commands: Vec<f64>,
    deltas: Vec<f64>,
    /// The first sample of the metric window has been seen (braking's stop rule waits
    /// for it).
    braking_started: bool,
    finished: bool,
}

impl Kernel for PlatoonSimulation {
    type Own = LeaderMode;

    fn agenda(&mut self) -> &mut Agenda<Self::Own> {
        &mut self.agenda
    }

    fn is_finished(&self) -> bool {
        self.progress.as_ref().is_none_or(|p| p.finished)
    }

    fn dispatch(&mut self, now: SimTime, event: Event) {
        PlatoonSimulation::dispatch(self, now, event);
    }
}
