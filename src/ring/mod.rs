//! The ring highway (docs/model.md, *Ring road*): a closed multi-lane ring with human drivers (EIDM), ACC
//! vehicles and CACC platoons, MOBIL lane changes, loop detectors and per-vehicle speed
//! volatility.
//!
//! - [`RingSetup`] is plain data: road, population ([`Composition`], density, seed),
//!   durations, model parameters. Every field documents unit and default;
//!   [`RingSetup::validate`] names the field it rejects.
//! - [`RingSimulation::new`] builds the population ([`population`]) and
//!   [`RingSimulation::run`] drives it on the kernel layer's [`crate::kernel::Agenda`] ([`kernel`]) to a
//!   [`RingOutcome`]: the `runs.csv` row, one volatility per vehicle, the detector series,
//!   lane-change statistics and the collision, if any.
//! - [`lane_change`] holds the lane-change decision behind
//!   [`lane_change::LaneChangeModel`]: [`lane_change::mobil`] (Kesting, Treiber, Helbing
//!   2007, asymmetric), chosen by [`RingSetup::lane_change`].
//! - `campaign::ring` (feature `files`) runs lists of ring jobs in parallel, chunked,
//!   resumable and shardable; `output::ring` writes `runs.csv` / `volatility.csv` and the
//!   figures; `cli::ring` (feature `cli`) holds the examples' shared flags.
//!
//! ```
//! use mixplat::ring::{Composition, RingSetup, RingSimulation};
//! let setup = RingSetup {
//!     length_m: 1000.0,
//!     density_per_km: 20.0,
//!     composition: Composition::Acc,
//!     warmup_s: 5.0,
//!     measure_s: 15.0,
//!     dt_s: 0.1,
//!     ..RingSetup::default()
//! };
//! let outcome = RingSimulation::new(&setup)?.run();
//! assert_eq!(outcome.vehicles.len(), 20);
//! assert!(outcome.collision.is_none());
//! # Ok::<(), mixplat::SetupError>(())
//! ```
//!
//! # Choices where docs/model.md, *Ring road* is silent
//! - **EIDM motion**: SUMO's EIDM has no actuator lag. [`vehicles::Eidm`] already returns
//!   the acceleration SUMO would realise in the step (its own bounds: speed in
//!   `[v − b_emergency·dt, v + a·dt]`, ≥ 0, jerk limit); the ring applies it directly with
//!   SUMO's default Euler position update, as SUMO's EIDM rings run
//!   (`powertrain::integrate_euler`: `x' = x + dt·v'`, speed never negative). ACC and
//!   platoon vehicles go through docs/model.md, *Vehicle dynamics* (bounds on u,
//!   first-order lag, ballistic update, which Plexe's configurations select).
//! - **Platoons are closed formations**: a lane change is refused if it would put the
//!   vehicle between two members of one platoon (its new follower would be a platoon
//!   member other than V0).
//! - **No passing on the right** is applied inside the MOBIL incentive (the asymmetric
//!   form's `a^eur`) and, for human drivers above 60 km/h, in the car-following of every
//!   step as SUMO's LC2013 does it (see [`lane_change::mobil`]).
//! - **MOBIL safety** adds to the paper's criterion the changer's own `ã_c ≥ −b_safe` and
//!   a closing-speed margin on both new gaps (see [`lane_change::mobil`]); both removed rear-end
//!   collisions that the bare criterion produced.
//! - **Collided runs** end at the first negative gap; `runs.csv` reports them (empty
//!   throughput and mean speed, the collision time) and `volatility.csv` leaves them out.
//! - **Lane and class assignment** for platoon compositions, the interleaving of platoon
//!   blocks with single vehicles and the `moving` start speed: see [`population`].
//! - **Positions**: a ring coordinate in `[0, L)` for radar, detectors and lane order,
//!   plus an unwrapped odometer handed to controllers and beacons (GSBL predicts its
//!   follower's position), so a platoon straddling the wrap point sees consistent
//!   positions.

pub mod kernel;
pub mod lane_change;
pub mod population;
mod setup_serde;

use std::fmt;
use std::str::FromStr;

use net_models::ChannelSpec;
use serde::{Deserialize, Serialize};
use sim_core::error::ensure;
use sim_core::FieldError;
use vehicles::{ControllerKind, ControllerParams, EidmParams, PowertrainParams};

use crate::error::SetupError;

pub use crate::metrics::ring::{ClassLaneChanges, LaneSummary};
pub use kernel::{
    AutomatedVehicle, LaneChangeStats, RingCollision, RingOutcome, RingSimulation, VehicleKind,
    VehicleRecord,
};
pub use lane_change::lc2013::Lc2013Params;
pub use lane_change::mobil::MobilParams;
pub use lane_change::LaneChangeSpec;

/// km/h → m/s.
const KMH: f64 = 1.0 / 3.6;

/// Followers of the platoons of a [`Composition::Platoons`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Followers {
    /// Every follower runs PATH (`P`).
    Path,
    /// Every follower runs PLOEG (`L`).
    Ploeg,
    /// Every follower runs GSBL (`G`).
    Gsbl,
    /// Each follower of each platoon drawn uniformly from {P, L, G} (seeded per platoon).
    Mix,
}

impl Followers {
    /// Every choice, in the figures' order (`P`, `L`, `G`, `mix`).
    pub const ALL: [Followers; 4] = [Self::Path, Self::Ploeg, Self::Gsbl, Self::Mix];

    /// The laws [`Followers::Mix`] draws from, in the draw's order.
    pub const MIX: [ControllerKind; 3] = [
        ControllerKind::Path,
        ControllerKind::Ploeg,
        ControllerKind::Gsbl,
    ];

    /// The law of every follower (`None`: [`Followers::Mix`]).
    pub const fn kind(self) -> Option<ControllerKind> {
        match self {
            Self::Path => Some(ControllerKind::Path),
            Self::Ploeg => Some(ControllerKind::Ploeg),
            Self::Gsbl => Some(ControllerKind::Gsbl),
            Self::Mix => None,
        }
    }

    /// The composition label: the law's [`label`](ControllerKind::label), or `mix`.
    pub const fn label(self) -> &'static str {
        match self.kind() {
            Some(kind) => kind.label(),
            None => "mix",
        }
    }

    /// Parses a [`label`](Self::label).
    pub fn from_label(label: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.label() == label)
    }
}

/// The traffic of a ring run (docs/model.md, *Ring road*).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Composition {
    /// Every vehicle is a human driver (EIDM).
    Eidm,
    /// Every vehicle is an ACC vehicle (radar only).
    Acc,
    /// ACC traffic with platoons (V0 ACC, followers as given).
    Platoons {
        /// Vehicles per platoon N (≥ 2).
        n: usize,
        /// Penetration R: fraction of all vehicles that are in platoons, in [0, 1].
        r: f64,
        /// The followers' controllers.
        followers: Followers,
    },
}

impl Composition {
    /// The `composition` column of `runs.csv`: `eidm`, `acc`, `P`, `L`, `G` or `mix`.
    pub fn label(&self) -> &'static str {
        match self {
            Self::Eidm => "eidm",
            Self::Acc => "acc",
            Self::Platoons { followers, .. } => followers.label(),
        }
    }

    /// (N, R) of a platoon composition.
    pub fn platoon_shape(&self) -> Option<(usize, f64)> {
        match *self {
            Self::Platoons { n, r, .. } => Some((n, r)),
            _ => None,
        }
    }

    /// Every composition label, in the study's and the figures' order: `eidm`, `acc`,
    /// then the platoon followers' ([`Followers::label`]).
    pub const LABELS: [&'static str; 6] = [
        "eidm",
        "acc",
        Followers::ALL[0].label(),
        Followers::ALL[1].label(),
        Followers::ALL[2].label(),
        Followers::ALL[3].label(),
    ];

    /// The composition named by a `runs.csv` label, with (N, R) for the platoon ones.
    pub fn from_label(label: &str, n: usize, r: f64) -> Option<Self> {
        match label {
            "eidm" => Some(Self::Eidm),
            "acc" => Some(Self::Acc),
            _ => Followers::from_label(label).map(|followers| Self::Platoons { n, r, followers }),
        }
    }
}

impl fmt::Display for Composition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Platoons { n, r, .. } => write!(f, "{} (N={n}, R={r})", self.label()),
            _ => f.write_str(self.label()),
        }
    }
}

/// Initial state of a ring run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Start {
    /// Everyone at 0 m/s (the SUMO harness `ring.py`).
    #[default]
    // serialised capitalised: the spelling is part of the ring campaign hash (`ring.json`),
    // so changing it would orphan every existing campaign folder; files may use either
    #[serde(alias = "rest")]
    Rest,
    /// Every lane at one speed consistent with its spacing: the largest speed (at most the
    /// slowest desired speed in the lane) at which the free space in front of every unit
    /// (a vehicle or a platoon block at its equilibrium gaps) is at least the ACC
    /// equilibrium gap `s0 + H·v`.
    #[serde(alias = "moving")]
    Moving,
}

impl FromStr for Start {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rest" => Ok(Self::Rest),
            "moving" => Ok(Self::Moving),
            _ => Err(format!("unknown start `{s}` (expected rest or moving)")),
        }
    }
}

/// Everything one ring run needs (docs/model.md, *Ring road*). Plain data; [`Default`] is the study's ring.
///
/// Files and manifests spell every field under its name, except [`RingSetup::lane_change`]
/// (see its doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    into = "setup_serde::RingSetupFields",
    try_from = "setup_serde::RingSetupFields"
)]
pub struct RingSetup {
    /// Ring length L \[m\]. Default 10 000.
    pub length_m: f64,
    /// Lanes M (lane 0 rightmost). Default 3.
    pub lanes: usize,
    /// Density D [veh/km of road, all lanes]; the run has `round(D·L/1000)` vehicles.
    /// Default 20.
    pub density_per_km: f64,
    /// Traffic composition. Default all EIDM.
    pub composition: Composition,
    /// Master seed of every random stream of the run. Default 1.
    pub seed: u64,
    /// Initial state. Default [`Start::Rest`].
    pub start: Start,
    /// Desired-speed classes [km/h], equally likely (round-robin). Default 100, 115, 130.
    pub speed_classes_kmh: Vec<f64>,
    /// Half width of the uniform spread around a class [km/h]. Default 5.
    pub speed_spread_kmh: f64,
    /// Warm-up before measuring \[s\]. Default 300.
    pub warmup_s: f64,
    /// Measurement window \[s\]. Default 600.
    pub measure_s: f64,
    /// Control and integration step \[s\]. Default 0.01 (docs/model.md, *Conventions and units*).
    pub dt_s: f64,
    /// Radar range \[m\]. Default 250.
    pub radar_range_m: f64,
    /// Beacon period of platoon members \[s\]; rounded to whole steps. Default 0.1.
    pub beacon_interval_s: f64,
    /// Speed sampling period for volatility \[s\]. Default 0.5.
    pub sample_period_s: f64,
    /// Loop-detector aggregation interval \[s\]. Default 15.
    pub detector_interval_s: f64,
    /// Lane-change model: LC2013, MOBIL or none. Files choose it with
    /// `[lane_change] model = "lc2013" | "mobil" | "off"` and give its parameters in the
    /// `[lc2013]` or `[mobil]` table; a file with only a `[mobil]` table (earlier files)
    /// means MOBIL (`enabled = false`: none). Default LC2013 with
    /// [`Lc2013Params::default`].
    pub lane_change: LaneChangeSpec,
    /// Human-driver parameters (length 5 m). Default SUMO's EIDM.
    pub eidm: EidmParams,
    /// Automated controllers' parameters (ACC, PLOEG, PATH, GSBL). Default docs/model.md, *Control laws*.
    pub controllers: ControllerParams,
    /// Powertrain of automated vehicles. Default docs/model.md, *Vehicle dynamics* (τ 0.5 s, 2.5 / 9 m/s²).
    pub powertrain: PowertrainParams,
    /// Length of automated vehicles \[m\]. Default 4.
    pub automated_length_m: f64,
    /// egoLeader election inside platoons (docs/model.md, *Configurations, egoLeader and topology*). Default true.
    pub election: bool,
    /// Beacon channel of platoon members. Default ideal.
    pub channel: ChannelSpec,
}

impl Default for RingSetup {
    fn default() -> Self {
        Self {
            length_m: 10_000.0,
            lanes: 3,
            density_per_km: 20.0,
            composition: Composition::Eidm,
            seed: 1,
            start: Start::Rest,
            speed_classes_kmh: vec![100.0, 115.0, 130.0],
            speed_spread_kmh: 5.0,
            warmup_s: 300.0,
            measure_s: 600.0,
            dt_s: 0.01,
            radar_range_m: 250.0,
            beacon_interval_s: 0.1,
            sample_period_s: 0.5,
            detector_interval_s: 15.0,
            lane_change: LaneChangeSpec::default(),
            eidm: EidmParams::default(),
            controllers: ControllerParams::default(),
            powertrain: PowertrainParams::default(),
            automated_length_m: 4.0,
            election: true,
            channel: ChannelSpec::default(),
        }
    }
}

fn check(
    ok: bool,
    field: &'static str,
    value: impl fmt::Display,
    expected: &'static str,
) -> Result<(), FieldError> {
    ensure(ok, field, value, expected)
}

impl RingSetup {
    /// The number of vehicles, `round(D·L/1000)`.
    pub fn vehicle_count(&self) -> usize {
        (self.density_per_km * self.length_m / 1000.0).round() as usize
    }

    /// Checks every field; the error names the first field out of range.
    pub fn validate(&self) -> Result<(), SetupError> {
        self.check_fields().map_err(SetupError::from)
    }

    fn check_fields(&self) -> Result<(), FieldError> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        check(
            pos(self.length_m),
            "length_m",
            self.length_m,
            "finite and > 0",
        )?;
        check(
            (1..=64).contains(&self.lanes),
            "lanes",
            self.lanes,
            "1..=64",
        )?;
        check(
            pos(self.density_per_km),
            "density_per_km",
            self.density_per_km,
            "finite and > 0",
        )?;
        check(
            self.vehicle_count() >= 1,
            "density_per_km",
            self.density_per_km,
            "at least one vehicle on the ring (D·L/1000 ≥ 0.5)",
        )?;
        if let Composition::Platoons { n, r, .. } = self.composition {
            check(n >= 2, "composition.n", n, ">= 2")?;
            check(
                r.is_finite() && (0.0..=1.0).contains(&r),
                "composition.r",
                r,
                "in [0, 1]",
            )?;
        }
        check(
            !self.speed_classes_kmh.is_empty() && self.speed_classes_kmh.iter().all(|&v| pos(v)),
            "speed_classes_kmh",
            format!("{:?}", self.speed_classes_kmh),
            "a non-empty list of finite speeds > 0",
        )?;
        check(
            self.speed_spread_kmh.is_finite()
                && self.speed_spread_kmh >= 0.0
                && self
                    .speed_classes_kmh
                    .iter()
                    .all(|&v| v > self.speed_spread_kmh),
            "speed_spread_kmh",
            self.speed_spread_kmh,
            "finite, >= 0 and below every class",
        )?;
        check(
            self.warmup_s.is_finite() && self.warmup_s >= 0.0,
            "warmup_s",
            self.warmup_s,
            "finite and >= 0",
        )?;
        check(
            pos(self.measure_s),
            "measure_s",
            self.measure_s,
            "finite and > 0",
        )?;
        crate::kernel::check_step(self.dt_s)?;
        check(
            pos(self.radar_range_m),
            "radar_range_m",
            self.radar_range_m,
            "finite and > 0",
        )?;
        check(
            pos(self.beacon_interval_s),
            "beacon_interval_s",
            self.beacon_interval_s,
            "finite and > 0",
        )?;
        check(
            pos(self.sample_period_s),
            "sample_period_s",
            self.sample_period_s,
            "finite and > 0",
        )?;
        check(
            pos(self.detector_interval_s),
            "detector_interval_s",
            self.detector_interval_s,
            "finite and > 0",
        )?;
        check(
            pos(self.automated_length_m),
            "automated_length_m",
            self.automated_length_m,
            "finite and > 0",
        )?;
        self.lane_change.validate()?;
        (self.eidm.validate()).map_err(|e| e.under("eidm"))?;
        (self.controllers.validate()).map_err(|e| e.under("controllers"))?;
        (self.powertrain.validate()).map_err(|e| e.under("powertrain"))?;
        (self.channel.validate()).map_err(|e| e.under("channel"))
    }

    /// Free-flow reference of docs/model.md, *Ring road* for desired speeds `desired` [m/s]:
    /// D × mean desired speed [veh/h].
    pub fn free_flow_vph(&self, desired: &[f64]) -> f64 {
        if desired.is_empty() {
            return 0.0;
        }
        let mean = desired.iter().sum::<f64>() / desired.len() as f64;
        self.density_per_km * mean * 3.6
    }
}

/// The ACC capacity bound of `lanes` lanes at speed `v` [m/s]: every vehicle at its ACC
/// equilibrium spacing `s0 + H·v + l` gives at most `lanes · v / (s0 + H v + l)` vehicles per
/// second; returned in veh/h.
pub fn acc_capacity_vph(lanes: usize, v: f64, params: &vehicles::AccParams, length_m: f64) -> f64 {
    lanes as f64 * v / (params.standstill_m + params.headway_s * v + length_m) * 3600.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_errors_name_the_field() {
        RingSetup::default().validate().unwrap();
        let bad = RingSetup {
            density_per_km: f64::NAN,
            ..RingSetup::default()
        };
        assert!(
            matches!(bad.validate(), Err(SetupError::Field(e)) if e.path.to_string() == "density_per_km")
        );
        let bad = RingSetup {
            density_per_km: -3.0,
            ..RingSetup::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("density_per_km"));
        let bad = RingSetup {
            composition: Composition::Platoons {
                n: 8,
                r: 1.5,
                followers: Followers::Path,
            },
            ..RingSetup::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("composition.r"));
    }

    #[test]
    fn labels_round_trip() {
        for label in ["eidm", "acc", "P", "L", "G", "mix"] {
            let c = Composition::from_label(label, 4, 0.25).unwrap();
            assert_eq!(c.label(), label);
        }
        assert!(Composition::from_label("X", 4, 0.25).is_none());
    }

    #[test]
    fn capacity_bound_at_100_kmh() {
        let q = acc_capacity_vph(1, 100.0 * KMH, &vehicles::AccParams::default(), 4.0);
        // 27.78 / (6 + 33.33) veh/s
        assert!((q - 27.777_777 / 39.333_333 * 3600.0).abs() < 0.1);
    }
}
