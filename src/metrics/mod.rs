//! The study's metrics (docs/model.md, *Single-platoon scenarios*): comfort Δa, safety Δd, efficiency η.
//!
//! A run is first reduced to a [`RunSummary`] (per-vehicle peaks and minimum gap over the
//! metric window, the largest total platoon length); metrics of a configuration compare
//! its summary with the [`Baselines`] of the same (scenario, N): the all-ACC string for
//! Δa and η, and for Δd the homogeneous platoon of each vehicle's own controller.
//!
//! Each run also carries, per vehicle, what the beacon channel did to it
//! ([`CommSummary`]: beacons lost, largest data age, GSBL's communication disturbance δ_i
//! as RMS and max |δ_i|, docs/model.md, *Control laws* and *Communication*); [`config_metrics`] passes it through to
//! [`VehicleMetrics::comm`] and so to the last four columns of `vehicles.csv`.

pub mod ring;

use std::collections::BTreeMap;

use sim_core::{SimTime, VehicleId};
use vehicles::{Configuration, ControllerKind};

use crate::error::StudyError;
use crate::kernel::{Observer, StepView, Tick};
use crate::platoon::scenario::ScenarioKind;

/// Where and when a run collided (any bumper-to-bumper gap below 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// Time of the first state with an overlap \[s\].
    pub time_s: f64,
    /// The vehicle behind.
    pub rear: VehicleId,
    /// The vehicle it ran into.
    pub front: VehicleId,
    /// Speed of the rear vehicle at that instant [m/s].
    pub rear_speed: f64,
    /// Speed of the front vehicle at that instant [m/s].
    pub front_speed: f64,
}

/// Per-vehicle reduction of one run over the metric window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleSummary {
    /// max_t |a(t)| of the realised acceleration [m/s²].
    pub max_abs_acc: f64,
    /// max_t a(t), the signed peak [m/s²].
    pub max_acc: f64,
    /// min_t g(t), gap to the predecessor \[m\] (`+∞` for V0).
    pub min_gap: f64,
}

/// Statistics of the GSBL communication disturbance δ_i of one vehicle (docs/model.md, *Control laws*): at every
/// control tick of the metric window, δ_i = u(received data) − u(true current state).
///
/// With no sample (a vehicle that is not a built-in GSBL controller, for which δ is not
/// defined) `rms` and `max_abs` are 0 and `samples` is 0, never NaN.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeltaStats {
    /// Number of control ticks sampled.
    pub samples: u64,
    /// Root mean square of δ_i [m/s²].
    pub rms: f64,
    /// max |δ_i| [m/s²].
    pub max_abs: f64,
}

/// Running accumulator behind [`DeltaStats`].
///
/// ```
/// use mixplat::metrics::DeltaMeter;
/// let mut m = DeltaMeter::default();
/// assert_eq!(m.stats().rms, 0.0);
/// for d in [3.0, -4.0] {
///     m.record(d);
/// }
/// let s = m.stats();
/// assert_eq!((s.samples, s.max_abs), (2, 4.0));
/// assert!((s.rms - 12.5_f64.sqrt()).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeltaMeter {
    samples: u64,
    sum_sq: f64,
    max_abs: f64,
}

impl DeltaMeter {
    /// Adds one δ sample [m/s²].
    #[inline]
    pub fn record(&mut self, delta: f64) {
        self.samples += 1;
        self.sum_sq += delta * delta;
        self.max_abs = self.max_abs.max(delta.abs());
    }

    /// The statistics so far.
    pub fn stats(&self) -> DeltaStats {
        DeltaStats {
            samples: self.samples,
            rms: if self.samples == 0 {
                0.0
            } else {
                (self.sum_sq / self.samples as f64).sqrt()
            },
            max_abs: self.max_abs,
        }
    }
}

/// What the beacon channel did to one vehicle in one run (docs/model.md, *Communication*), as reported in the
/// last four columns of `vehicles.csv`.
///
/// All zeros (the [`Default`]) for a vehicle that uses no beacons; the δ fields are 0 for
/// vehicles that do not run the built-in GSBL law.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CommSummary {
    /// Beacons addressed to the vehicle that the channel dropped, over the whole run
    /// (`RunOutcome::beacons[i].lost`).
    pub beacons_lost: u64,
    /// Largest age of the beacon data it used, over the whole run \[s\]
    /// (`RunOutcome::data_age[i].max_s`).
    pub max_age_s: f64,
    /// RMS of GSBL's δ_i over the metric window [m/s²] ([`DeltaStats::rms`]).
    pub delta_rms: f64,
    /// max |δ_i| over the metric window [m/s²] ([`DeltaStats::max_abs`]).
    pub delta_max: f64,
}

/// One run reduced to what the metrics need.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Scenario it ran.
    pub scenario: ScenarioKind,
    /// Configuration it ran.
    pub config: Configuration,
    /// One entry per vehicle, V0 first.
    pub vehicles: Vec<VehicleSummary>,
    /// L_max = max_t Σ_{i≥1} g_i(t) \[m\].
    pub max_total_gap: f64,
    /// The first collision, if any (the run stopped there).
    pub collision: Option<Collision>,
    /// Last simulated instant \[s\].
    pub end_time_s: f64,
    /// Control steps simulated.
    pub steps: u64,
    /// Per-vehicle communication summary, V0 first (empty in hand-made summaries: then
    /// every vehicle's [`VehicleMetrics::comm`] is zero).
    pub comm: Vec<CommSummary>,
}

/// Metrics of one follower of a configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleMetrics {
    /// Vehicle index i ≥ 1.
    pub vehicle: usize,
    /// Its controller.
    pub controller: ControllerKind,
    /// Δa(c,i) = max|a_i^A| − max|a_i^c| [m/s²] (positive = more comfortable than ACC).
    pub delta_a: f64,
    /// Δa⁺(c,i), the same with the signed peak max a [m/s²].
    pub delta_a_peak: f64,
    /// Δd(c,i) = min g_i^c − min g_i^⋆ \[m\] (⋆: homogeneous platoon of V_i's controller).
    pub delta_d: f64,
    /// max |a_i^c| [m/s²].
    pub max_abs_acc: f64,
    /// min g_i^c \[m\].
    pub min_gap: f64,
    /// What the channel did to V_i in this run (beacons lost, max data age, δ_i).
    pub comm: CommSummary,
}

/// Metrics of one configuration (one row of `configs.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigMetrics {
    /// Scenario.
    pub scenario: ScenarioKind,
    /// Configuration.
    pub config: Configuration,
    /// Δa(c) = min_i Δa(c,i) [m/s²].
    pub delta_a: f64,
    /// argmin vehicle of Δa.
    pub delta_a_vehicle: usize,
    /// Δa⁺(c) = min_i Δa⁺(c,i) [m/s²].
    pub delta_a_peak: f64,
    /// argmin vehicle of Δa⁺.
    pub delta_a_peak_vehicle: usize,
    /// Δd(c) = min_i Δd(c,i) \[m\].
    pub delta_d: f64,
    /// argmin vehicle of Δd.
    pub delta_d_vehicle: usize,
    /// η_c = L_max^A / L_max^c.
    pub eta: f64,
    /// Whether this configuration's run collided.
    pub collided: bool,
    /// Per-follower metrics, V1 first.
    pub vehicles: Vec<VehicleMetrics>,
}

impl ConfigMetrics {
    /// Number of vehicles N.
    pub fn n(&self) -> usize {
        self.config.len()
    }
}

/// The reference runs of one (scenario, N): computed once, reused for every configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Baselines {
    /// The all-ACC string `-AAA…`.
    pub acc: RunSummary,
    /// Homogeneous `-XXX…` per follower controller.
    pub homogeneous: BTreeMap<ControllerKind, RunSummary>,
}

impl Baselines {
    /// The configurations a set of baselines for N vehicles needs: `-AAA…` and the
    /// homogeneous platoon of each kind in `kinds`.
    pub fn required(n: usize, kinds: &[ControllerKind]) -> Vec<Configuration> {
        let mut out = vec![Configuration::homogeneous(n, ControllerKind::Acc)];
        for &k in kinds {
            let c = Configuration::homogeneous(n, k);
            if !out.contains(&c) {
                out.push(c);
            }
        }
        out
    }

    /// Collects baselines from summaries of homogeneous runs (which must include `-AAA…`).
    pub fn from_runs<'a>(runs: impl IntoIterator<Item = &'a RunSummary>) -> Option<Self> {
        let mut homogeneous = BTreeMap::new();
        for run in runs {
            let kinds = run.config.kinds();
            if kinds.len() >= 2 && kinds[1..].iter().all(|k| *k == kinds[1]) {
                homogeneous.insert(kinds[1], run.clone());
            }
        }
        let acc = homogeneous.get(&ControllerKind::Acc)?.clone();
        Some(Self { acc, homogeneous })
    }
}

/// Orders two configurations from worst to best on `key`, a metric where lower is worse
/// (Δa(c), Δd(c)): a collided configuration comes before every other (ties between two
/// collided ones are equal, so a stable sort keeps their order), then the defined values
/// from the lowest up, then the undefined ones (NaN: compared with a collided baseline).
///
/// Every worst-case ranking uses it, so a crash is always listed as a worst case; a
/// "best" pick skips collided and undefined rows ([`is_defined`]).
pub fn worst_first(
    a: &ConfigMetrics,
    b: &ConfigMetrics,
    key: impl Fn(&ConfigMetrics) -> f64,
) -> std::cmp::Ordering {
    let rank = |m: &ConfigMetrics| {
        if m.collided {
            0
        } else if key(m).is_nan() {
            2
        } else {
            1
        }
    };
    rank(a).cmp(&rank(b)).then_with(|| {
        if a.collided {
            std::cmp::Ordering::Equal
        } else {
            key(a).total_cmp(&key(b))
        }
    })
}

/// Whether `value` of `m` is a defined metric: `m` did not collide and the value is not
/// NaN (a metric against a collided baseline). Only defined values can be a "best".
pub fn is_defined(m: &ConfigMetrics, value: f64) -> bool {
    !m.collided && !value.is_nan()
}

/// Computes the metrics of `run` against `baselines` (docs/model.md, *Single-platoon scenarios*).
///
/// Ties in the argmin go to the vehicle nearest the front.
///
/// A collided run stopped at the crash, so comparing it with complete runs means nothing:
/// every metric of a collided configuration is NaN (Δa, Δa⁺, Δd per vehicle and of the
/// configuration, η, and each follower's max |a|); only each follower's minimum gap is
/// kept, the crash included (below 0 for the vehicle that hit its predecessor), and the
/// argmin vehicles name that vehicle. A metric compared with a collided baseline (the
/// all-ACC run for Δa, Δa⁺, η; the homogeneous run of V_i's law for Δd(c,i)) is NaN too,
/// and so is the configuration's minimum over vehicles when one of them is.
pub fn config_metrics(
    run: &RunSummary,
    baselines: &Baselines,
) -> Result<ConfigMetrics, StudyError> {
    let n = run.config.len();
    if n < 2 {
        return Err(StudyError::NoFollowers(run.config.to_string()));
    }
    let check = |b: &RunSummary| {
        if b.config.len() == n && b.scenario == run.scenario {
            Ok(())
        } else {
            Err(StudyError::BaselineMismatch {
                baseline: b.config.to_string(),
                config: run.config.to_string(),
            })
        }
    };
    check(&baselines.acc)?;
    let collided = run.collision.is_some();
    let acc_collided = baselines.acc.collision.is_some();
    let mut vehicles = Vec::with_capacity(n - 1);
    for i in 1..n {
        let kind = run.config.kind(i);
        let star = baselines
            .homogeneous
            .get(&kind)
            .ok_or(StudyError::MissingBaseline(kind.letter(), n))?;
        check(star)?;
        let own = &run.vehicles[i];
        let reference = &baselines.acc.vehicles[i];
        let own_comfort = defined(collided, own.max_abs_acc);
        vehicles.push(VehicleMetrics {
            vehicle: i,
            controller: kind,
            delta_a: defined(acc_collided, reference.max_abs_acc) - own_comfort,
            delta_a_peak: defined(acc_collided, reference.max_acc) - defined(collided, own.max_acc),
            delta_d: defined(collided, own.min_gap)
                - defined(star.collision.is_some(), star.vehicles[i].min_gap),
            max_abs_acc: own_comfort,
            min_gap: own.min_gap,
            comm: run.comm.get(i).copied().unwrap_or_default(),
        });
    }
    let argmin = |f: fn(&VehicleMetrics) -> f64| {
        if let Some(c) = run.collision {
            return (f64::NAN, c.rear.index());
        }
        if let Some(v) = vehicles.iter().find(|v| f(v).is_nan()) {
            return (f64::NAN, v.vehicle);
        }
        vehicles
            .iter()
            .fold(None::<&VehicleMetrics>, |best, v| match best {
                Some(b) if f(b) <= f(v) => Some(b),
                _ => Some(v),
            })
            .map(|v| (f(v), v.vehicle))
            .unwrap_or((f64::NAN, 0))
    };
    let (delta_a, delta_a_vehicle) = argmin(|v| v.delta_a);
    let (delta_a_peak, delta_a_peak_vehicle) = argmin(|v| v.delta_a_peak);
    let (delta_d, delta_d_vehicle) = argmin(|v| v.delta_d);
    Ok(ConfigMetrics {
        scenario: run.scenario,
        config: run.config.clone(),
        delta_a,
        delta_a_vehicle,
        delta_a_peak,
        delta_a_peak_vehicle,
        delta_d,
        delta_d_vehicle,
        eta: defined(acc_collided, baselines.acc.max_total_gap)
            / defined(collided, run.max_total_gap),
        collided,
        vehicles,
    })
}

/// `value`, or NaN when it comes from a collided run (`collided`).
fn defined(collided: bool, value: f64) -> f64 {
    if collided {
        f64::NAN
    } else {
        value
    }
}

/// Streaming reduction of a run's samples over the metric window into per-vehicle peaks,
/// minimum gaps and L_max (no trace is kept).
///
/// As an [`Observer`] it reads every sample at or after its window start
/// ([`MetricWindow::from`]; the platoon kernel starts it at the manoeuvre start t0).
#[derive(Debug, Clone, PartialEq)]
pub struct MetricWindow {
    vehicles: Vec<VehicleSummary>,
    max_total_gap: f64,
    samples: u64,
    from: SimTime,
}

impl MetricWindow {
    /// An empty window for `n` vehicles.
    pub fn new(n: usize) -> Self {
        Self {
            vehicles: vec![
                VehicleSummary {
                    max_abs_acc: 0.0,
                    max_acc: f64::NEG_INFINITY,
                    min_gap: f64::INFINITY,
                };
                n
            ],
            max_total_gap: f64::NEG_INFINITY,
            samples: 0,
            from: SimTime::ZERO,
        }
    }

    /// The same window, observing only the samples at or after `start`.
    #[must_use]
    pub fn from(self, start: SimTime) -> Self {
        Self {
            from: start,
            ..self
        }
    }

    /// Adds one instant: realised accelerations of all vehicles and gaps (`gaps[0]`, V0's,
    /// is ignored).
    pub fn observe(&mut self, accelerations: &[f64], gaps: &[f64]) {
        let mut total = 0.0;
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            let a = accelerations[i];
            v.max_abs_acc = v.max_abs_acc.max(a.abs());
            v.max_acc = v.max_acc.max(a);
            if i > 0 {
                v.min_gap = v.min_gap.min(gaps[i]);
                total += gaps[i];
            }
        }
        self.max_total_gap = self.max_total_gap.max(total);
        self.samples += 1;
    }

    /// The samples of one instant: like [`MetricWindow::observe`], with the realised
    /// accelerations read from `states` (whether or not the window has started).
    pub(crate) fn observe_view(&mut self, view: &StepView<'_>) {
        let mut total = 0.0;
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            let a = view.states[i].acceleration;
            v.max_abs_acc = v.max_abs_acc.max(a.abs());
            v.max_acc = v.max_acc.max(a);
            if i > 0 {
                v.min_gap = v.min_gap.min(view.gaps[i]);
                total += view.gaps[i];
            }
        }
        self.max_total_gap = self.max_total_gap.max(total);
        self.samples += 1;
    }

    /// Number of instants observed.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Per-vehicle summaries so far.
    pub fn vehicles(&self) -> &[VehicleSummary] {
        &self.vehicles
    }

    /// L_max so far \[m\].
    pub fn max_total_gap(&self) -> f64 {
        self.max_total_gap
    }
}

impl Observer for MetricWindow {
    #[inline]
    fn on_sample(&mut self, view: &StepView<'_>) {
        if view.time >= self.from {
            self.observe_view(view);
        }
    }
}

/// GSBL's δ_i statistics of every vehicle over the metric window: an [`Observer`] that
/// records, at each control tick at or after its start where the kernel computed δ, the
/// δ_i of the vehicles it measures (the built-in GSBL vehicles).
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaMeters {
    from: SimTime,
    measured: Vec<bool>,
    meters: Vec<DeltaMeter>,
}

impl DeltaMeters {
    /// Meters for the vehicles with `measured[i]`, from `start` on.
    pub fn new(measured: Vec<bool>, start: SimTime) -> Self {
        Self {
            from: start,
            meters: vec![DeltaMeter::default(); measured.len()],
            measured,
        }
    }

    /// The statistics per vehicle (zero samples for the vehicles not measured).
    pub fn stats(&self) -> Vec<DeltaStats> {
        self.meters.iter().map(DeltaMeter::stats).collect()
    }
}

impl Observer for DeltaMeters {
    #[inline]
    fn on_tick(&mut self, view: &StepView<'_>, tick: &Tick<'_>) {
        let Some(delta) = tick.delta else {
            return;
        };
        if view.time < self.from {
            return;
        }
        for ((m, &on), &d) in self.meters.iter_mut().zip(&self.measured).zip(delta) {
            if on {
                m.record(d);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made 3-vehicle trace of 3 instants, metrics computed by hand.
    fn summary(config: &str, accs: [[f64; 3]; 3], gaps: [[f64; 3]; 3]) -> RunSummary {
        let mut w = MetricWindow::new(3);
        for k in 0..3 {
            w.observe(&accs[k], &gaps[k]);
        }
        RunSummary {
            scenario: ScenarioKind::Braking,
            config: config.parse().unwrap(),
            vehicles: w.vehicles().to_vec(),
            max_total_gap: w.max_total_gap(),
            collision: None,
            end_time_s: 0.02,
            steps: 2,
            comm: Vec::new(),
        }
    }

    #[test]
    fn hand_computed_metrics_on_a_tiny_trace() {
        // all-ACC reference: V1 |a| peaks 3 (signed max 1), V2 peaks 4 (signed max 2)
        let acc = summary(
            "-AA",
            [[0.0, 1.0, -1.0], [0.0, -3.0, 2.0], [0.0, 0.5, -4.0]],
            [[0.0, 30.0, 30.0], [0.0, 29.0, 31.0], [0.0, 28.0, 33.0]],
        );
        // L_max^A = max(60, 60, 61) = 61
        assert_eq!(acc.max_total_gap, 61.0);
        let pp = summary(
            "-PP",
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0, 5.0, 5.0], [0.0, 4.0, 6.0], [0.0, 4.5, 4.0]],
        );
        let ll = summary(
            "-LL",
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0, 15.0, 15.0], [0.0, 14.0, 16.0], [0.0, 13.0, 17.0]],
        );
        // the configuration: V1 PATH, V2 PLOEG
        let c = summary(
            "-PL",
            [[0.0, 2.0, -1.0], [0.0, -2.5, 3.0], [0.0, 1.0, -1.5]],
            [[0.0, 5.0, 15.0], [0.0, 3.0, 15.5], [0.0, 4.0, 12.0]],
        );
        let b = Baselines::from_runs([&acc, &pp, &ll]).unwrap();
        let m = config_metrics(&c, &b).unwrap();
        // V1: max|a| 2.5 vs 3 → Δa = 0.5; signed 2 vs 1 → Δa⁺ = −1; min gap 3 vs PATH's 4 → −1
        // V2: max|a| 3 vs 4 → 1; signed 3 vs 2 → −1; min gap 12 vs PLOEG's 15 → −3
        assert_eq!(m.vehicles[0].delta_a, 0.5);
        assert_eq!(m.vehicles[1].delta_a, 1.0);
        assert_eq!((m.delta_a, m.delta_a_vehicle), (0.5, 1));
        // tie at −1 goes to the front-most vehicle
        assert_eq!((m.delta_a_peak, m.delta_a_peak_vehicle), (-1.0, 1));
        assert_eq!((m.delta_d, m.delta_d_vehicle), (-3.0, 2));
        // L_max^c = max(20, 18.5, 16) = 20 → η = 61/20
        assert_eq!(m.eta, 61.0 / 20.0);
        // hand-made summaries carry no communication data: zeros, not NaN
        assert!(m.vehicles.iter().all(|v| v.comm == CommSummary::default()));
        // a run's per-vehicle communication summary reaches its vehicle's metrics
        let comm = |i: u64| CommSummary {
            beacons_lost: i,
            max_age_s: 0.1 * i as f64,
            delta_rms: 0.5 * i as f64,
            delta_max: i as f64,
        };
        let c = RunSummary {
            comm: (0..3).map(comm).collect(),
            ..c
        };
        let m = config_metrics(&c, &b).unwrap();
        assert_eq!(m.vehicles[0].comm, comm(1));
        assert_eq!(m.vehicles[1].comm, comm(2));
    }

    #[test]
    fn missing_baseline_is_an_error() {
        let acc = summary("-AA", [[0.0; 3]; 3], [[0.0, 1.0, 1.0]; 3]);
        let c = summary("-GG", [[0.0; 3]; 3], [[0.0, 1.0, 1.0]; 3]);
        let b = Baselines::from_runs([&acc]).unwrap();
        assert_eq!(
            config_metrics(&c, &b),
            Err(StudyError::MissingBaseline('G', 3))
        );
    }
}
