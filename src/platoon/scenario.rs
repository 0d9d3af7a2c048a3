//! Single-platoon experiment descriptions (docs/model.md, *Single-platoon scenarios*, *Communication*): the scenario, the platoon set-up
//! and the communication settings. Plain data with validated defaults.

use std::fmt;

use net_models::ChannelSpec;
use serde::{Deserialize, Serialize};
use sim_core::error::{ensure, non_negative, positive};
use sim_core::{FieldError, FieldPath};
use vehicles::{ControllerParams, PowertrainParams};

use crate::error::SetupError;
use crate::platoon::profile::LeaderProfile;

/// Largest platoon a set-up may hold (vehicles, V0 included).
pub const MAX_VEHICLES: usize = 64;

/// km/h → m/s.
pub const KMH: f64 = 1.0 / 3.6;

/// Which manoeuvre V0 performs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ScenarioKind {
    /// Sinusoidal speed oscillation.
    Sinusoidal,
    /// Emergency braking to standstill.
    Braking,
}

impl fmt::Display for ScenarioKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Sinusoidal => "sinusoidal",
            Self::Braking => "braking",
        })
    }
}

/// How V0 produces the sinusoid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SinusoidLeader {
    /// V0 commands `A·ω·cos(ω(t − t0))` every step through its lag (the study's numbers).
    Acceleration,
    /// Plexe's `SinusoidalScenario`: V0's CC set point `v* + A sin(ω(t − t0))`, updated
    /// every `cc_update_s` (its CC saturates at 1.5 m/s²).
    Cc,
}

/// Sinusoidal scenario parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SinusoidalParams {
    /// Speed amplitude A [km/h]. Default 10.
    pub amplitude_kmh: f64,
    /// Frequency \[Hz\]. Default 0.1.
    pub frequency_hz: f64,
    /// Length of the oscillation (and of the metric window) \[s\]. Default 60.
    pub duration_s: f64,
    /// How V0 oscillates. Default `acceleration`.
    pub leader: SinusoidLeader,
    /// Period of V0's set-point updates in `cc` mode \[s\]. Default 0.1.
    pub cc_update_s: f64,
    /// Followers' CC set point above the cruise speed [km/h]. Default 20 (Plexe).
    pub follower_margin_kmh: f64,
}

impl Default for SinusoidalParams {
    fn default() -> Self {
        Self {
            amplitude_kmh: 10.0,
            frequency_hz: 0.1,
            duration_s: 60.0,
            leader: SinusoidLeader::Acceleration,
            cc_update_s: 0.1,
            follower_margin_kmh: 20.0,
        }
    }
}

/// Braking scenario parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BrakingParams {
    /// V0's commanded deceleration (positive) [m/s²]. Default 8.
    pub deceleration: f64,
    /// The metric window closes when every vehicle is below this speed [km/h]. Default 5.
    pub stop_speed_kmh: f64,
    /// Give up after this long past the braking start \[s\]. Default 60.
    pub max_duration_s: f64,
    /// Followers' CC set point above the cruise speed [m/s]. Default 10 (Plexe).
    pub follower_margin_mps: f64,
}

impl Default for BrakingParams {
    fn default() -> Self {
        Self {
            deceleration: 8.0,
            stop_speed_kmh: 5.0,
            max_duration_s: 60.0,
            follower_margin_mps: 10.0,
        }
    }
}

/// The manoeuvre of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Scenario {
    /// Sinusoidal.
    Sinusoidal(SinusoidalParams),
    /// Braking.
    Braking(BrakingParams),
}

impl Scenario {
    /// The default scenario of a kind.
    pub fn of_kind(kind: ScenarioKind) -> Self {
        match kind {
            ScenarioKind::Sinusoidal => Self::Sinusoidal(SinusoidalParams::default()),
            ScenarioKind::Braking => Self::Braking(BrakingParams::default()),
        }
    }

    /// Its kind.
    pub fn kind(&self) -> ScenarioKind {
        match self {
            Self::Sinusoidal(_) => ScenarioKind::Sinusoidal,
            Self::Braking(_) => ScenarioKind::Braking,
        }
    }

    /// Checks the manoeuvre's parameters; errors name the field (`duration_s`).
    pub fn validate(&self) -> Result<(), FieldError> {
        match self {
            Self::Sinusoidal(p) => {
                non_negative("amplitude_kmh", p.amplitude_kmh)?;
                positive("frequency_hz", p.frequency_hz)?;
                positive("duration_s", p.duration_s)?;
                positive("cc_update_s", p.cc_update_s)?;
                non_negative("follower_margin_kmh", p.follower_margin_kmh)
            }
            Self::Braking(p) => {
                positive("deceleration", p.deceleration)?;
                positive("stop_speed_kmh", p.stop_speed_kmh)?;
                positive("max_duration_s", p.max_duration_s)?;
                non_negative("follower_margin_mps", p.follower_margin_mps)
            }
        }
    }
}

/// Communication preset (docs/model.md, *Communication*).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CommMode {
    /// Plexe's defaults: a beacon every 0.1 s per vehicle with its own phase, PATH prediction on.
    Plexe,
    /// A beacon from every vehicle every step, PATH prediction off.
    Perfect,
}

/// Beacon timing.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommSettings {
    /// Preset. Default `plexe`.
    pub mode: CommMode,
    /// Beacon interval in `plexe` mode [steps of dt]. Default 10 (0.1 s at dt = 0.01 s).
    pub interval_steps: u32,
    /// First-beacon offsets o_j ∈ 1..=interval_steps, V0 first (overrides the seed). In
    /// `plexe` mode vehicle j first beacons at (interval_steps + 1 + o_j)·dt, matching
    /// the SUMO harness's `--beacon-offsets`.
    pub offsets: Option<Vec<u32>>,
}

impl CommSettings {
    /// Checks the beacon timing; errors name the field (`interval_steps`, `offsets[2]`).
    pub fn validate(&self) -> Result<(), FieldError> {
        ensure(self.interval_steps >= 1, "interval_steps", 0, ">= 1")?;
        for (i, &o) in self.offsets.iter().flatten().enumerate() {
            if !(1..=self.interval_steps).contains(&o) {
                return Err(FieldError::new(
                    FieldPath::new("offsets").index(i),
                    o,
                    "each offset in 1..=comm.interval_steps",
                ));
            }
        }
        Ok(())
    }
}

impl Default for CommSettings {
    fn default() -> Self {
        Self {
            mode: CommMode::Plexe,
            interval_steps: 10,
            offsets: None,
        }
    }
}

/// Everything but the configuration string that defines a single-platoon run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlatoonSetup {
    /// The manoeuvre.
    pub scenario: Scenario,
    /// Initial (cruise) speed v* [km/h]. Default 100.
    pub cruise_speed_kmh: f64,
    /// Manoeuvre start t0 \[s\]. Default 5.
    pub start_s: f64,
    /// Control and integration step \[s\], in (0, 0.25]. Default 0.01.
    pub dt_s: f64,
    /// Vehicle length \[m\]. Default 4. (A file's old spelling `length_m` is read too;
    /// on the ring `length_m` is the road's length.)
    #[serde(alias = "length_m")]
    pub vehicle_length_m: f64,
    /// Radar range \[m\]. Default 250.
    pub radar_range_m: f64,
    /// Powertrain of every vehicle.
    pub powertrain: PowertrainParams,
    /// Control-law parameters.
    pub controllers: ControllerParams,
    /// egoLeader election (docs/model.md, *Configurations, egoLeader and topology*); `false`: everyone uses V0. Default true.
    pub election: bool,
    /// Beacon timing.
    pub comm: CommSettings,
    /// Beacon channel (loss and delay models, docs/model.md, *Communication*). Default: ideal (no loss, zero
    /// delay), which draws no random numbers.
    pub channel: ChannelSpec,
    /// Master seed (beacon phases unless `comm.offsets` is given). Default 1.
    pub seed: u64,
    /// Keep a per-step trace of every vehicle. Default false.
    pub record_trace: bool,
    /// A custom leader speed profile replacing V0's manoeuvre from `start_s` on (the
    /// scenario's end rule still ends the run; see
    /// [`crate::platoon::PlatoonSimulation::set_leader_profile`]). Default none. In an
    /// experiment file: `[scenario] leader_profile = "profile.csv"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader_profile: Option<LeaderProfile>,
}

impl Default for PlatoonSetup {
    fn default() -> Self {
        Self {
            scenario: Scenario::of_kind(ScenarioKind::Sinusoidal),
            cruise_speed_kmh: 100.0,
            start_s: 5.0,
            dt_s: 0.01,
            vehicle_length_m: 4.0,
            radar_range_m: 250.0,
            powertrain: PowertrainParams::default(),
            controllers: ControllerParams::default(),
            election: true,
            comm: CommSettings::default(),
            channel: ChannelSpec::default(),
            seed: 1,
            record_trace: false,
            leader_profile: None,
        }
    }
}

impl PlatoonSetup {
    /// The default set-up of a scenario kind.
    pub fn new(kind: ScenarioKind) -> Self {
        Self {
            scenario: Scenario::of_kind(kind),
            ..Self::default()
        }
    }

    /// Checks every field; errors name the field by its key in the set-up
    /// (`controllers.acc.headway_s`, `channel.loss.loss`, `comm.offsets[2]`).
    pub fn validate(&self) -> Result<(), SetupError> {
        positive("cruise_speed_kmh", self.cruise_speed_kmh)?;
        non_negative("start_s", self.start_s)?;
        crate::kernel::check_step(self.dt_s)?;
        positive("vehicle_length_m", self.vehicle_length_m)?;
        positive("radar_range_m", self.radar_range_m)?;
        (self.powertrain.validate()).map_err(|e| e.under("powertrain"))?;
        (self.controllers.validate()).map_err(|e| e.under("controllers"))?;
        self.scenario.validate().map_err(|e| e.under("scenario"))?;
        (self.channel.validate()).map_err(|e| e.under("channel"))?;
        self.comm.validate().map_err(|e| e.under("comm"))?;
        Ok(())
    }

    /// v* [m/s].
    pub fn cruise_speed(&self) -> f64 {
        self.cruise_speed_kmh * KMH
    }

    /// The control steps a run of this set-up is expected to take, for progress reports
    /// and cost estimates: the settling time plus the sinusoid's duration, or plus the
    /// time V0 needs to stop at its deceleration (at most the braking run's limit). Not
    /// exact: a braking run ends when every vehicle is slow, a collided run at once.
    pub fn planned_steps(&self) -> u64 {
        let manoeuvre_s = match &self.scenario {
            Scenario::Sinusoidal(p) => p.duration_s,
            Scenario::Braking(p) => {
                let stop_s = (self.cruise_speed() - p.stop_speed_kmh * KMH).max(0.0)
                    / p.deceleration.max(f64::MIN_POSITIVE);
                stop_s.min(p.max_duration_s)
            }
        };
        let steps = ((self.start_s + manoeuvre_s) / self.dt_s).round();
        if steps.is_finite() && steps > 0.0 {
            steps as u64
        } else {
            0
        }
    }
}
