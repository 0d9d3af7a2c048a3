//! The ring's measurements as observers: loop detectors (flow) and per-vehicle speed
//! samples (volatility). See `docs/model.md`, *Ring road*.

use sim_core::{SimDuration, SimTime};

use crate::kernel::{Observer, StepView};

/// Number of loop detectors (N, E, S, W), equally spaced from ring position 0.
pub const DETECTORS: usize = 4;

/// Four loop detectors at ring positions 0, L/4, L/2, 3L/4, counting the vehicles whose
/// front crosses them in each detector interval of the measurement window (warm-up end,
/// end]. A crossing is counted at the end of the step it happens in, into the detector
/// of the quarter the vehicle enters, from its ring positions `[0, L)` at two
/// consecutive samples.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopDetectors {
    quarter: f64,
    warmup: SimTime,
    end: SimTime,
    interval_ns: u64,
    /// `counts[d][k]`: crossings of detector d in interval k.
    counts: Vec<Vec<u32>>,
    /// The quarter of the ring each vehicle was in at the last sample (empty before the
    /// first).
    last: Vec<u8>,
}

impl LoopDetectors {
    /// Detectors on a ring of `length_m` \[m\], counting over (`warmup`, `end`] in
    /// intervals of `interval` (the last one may be shorter).
    pub fn new(length_m: f64, warmup: SimTime, end: SimTime, interval: SimDuration) -> Self {
        let interval_ns = interval.as_nanos().max(1);
        let window_ns = end.as_nanos().saturating_sub(warmup.as_nanos());
        Self {
            quarter: length_m / DETECTORS as f64,
            warmup,
            end,
            interval_ns,
            counts: vec![vec![0; window_ns.div_ceil(interval_ns) as usize]; DETECTORS],
            last: Vec::new(),
        }
    }

    /// Crossings per detector and interval.
    pub fn counts(&self) -> &[Vec<u32>] {
        &self.counts
    }

    /// Flow per detector and interval [veh/h] (`flows[d][k]`), each interval over its own
    /// length.
    pub fn flows(&self) -> Vec<Vec<f64>> {
        let total_ns = self.end.as_nanos() - self.warmup.as_nanos();
        self.counts
            .iter()
            .map(|series| {
                series
                    .iter()
                    .enumerate()
                    .map(|(k, &c)| {
                        // the last interval may be shorter than the others
                        let len_ns = (total_ns - k as u64 * self.interval_ns).min(self.interval_ns);
                        c as f64 * 3600.0 / (len_ns as f64 * 1e-9)
                    })
                    .collect()
            })
            .collect()
    }

    /// Road throughput [veh/h]: each detector's count over the window of `measured_s`
    /// \[s\], averaged over the four detectors.
    pub fn throughput_vph(&self, measured_s: f64) -> f64 {
        let per_detector: Vec<f64> = self
            .counts
            .iter()
            .map(|s| s.iter().map(|&c| c as f64).sum::<f64>() * 3600.0 / measured_s)
            .collect();
        per_detector.iter().sum::<f64>() / per_detector.len() as f64
    }
}

/// The quarter of the ring (detector section, `quarter` \[m\] long) that position `x`
/// \[m\] lies in.
#[inline]
fn quarter_of(x: f64, quarter: f64) -> u8 {
    // DETECTORS is 4: the index fits a byte
    ((x / quarter) as usize).min(DETECTORS - 1) as u8
}

impl Observer for LoopDetectors {
    fn on_sample(&mut self, view: &StepView<'_>) {
        let step_end = view.time.as_nanos();
        let (warmup, end) = (self.warmup.as_nanos(), self.end.as_nanos());
        if self.last.len() == view.states.len() && step_end > warmup && step_end <= end {
            let k = ((step_end - warmup - 1) / self.interval_ns) as usize;
            let quarter = self.quarter;
            for (s, last) in view.states.iter().zip(self.last.iter_mut()) {
                let q_new = quarter_of(s.position, quarter);
                if *last != q_new {
                    let series = &mut self.counts[usize::from(q_new)];
                    let last_interval = series.len().saturating_sub(1);
                    if let Some(c) = series.get_mut(k.min(last_interval)) {
                        *c += 1;
                    }
                    *last = q_new;
                }
            }
        } else {
            let quarter = self.quarter;
            self.last.clear();
            self.last
                .extend(view.states.iter().map(|s| quarter_of(s.position, quarter)));
        }
    }
}

/// Running mean and M2 (Welford).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Welford {
    count: u64,
    mean: f64,
    m2: f64,
}

impl Welford {
    fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
    }
}

/// The sampling instants of the measurement window: warm-up end + k·period, k ≥ 1, up to
/// the end (with the defaults 300.5 s, 301 s, …, 900 s). Every per-vehicle sample of the
/// ring ([`SpeedSamples`], [`LaneStats`]) is taken at these instants, on the start-of-step
/// state of the control tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleClock {
    warmup: SimTime,
    end: SimTime,
    period_ns: u64,
}

impl SampleClock {
    /// Instants every `period` in (`warmup`, `end`].
    pub fn new(warmup: SimTime, end: SimTime, period: SimDuration) -> Self {
        Self {
            warmup,
            end,
            period_ns: period.as_nanos().max(1),
        }
    }

    /// Whether `t` is a sampling instant.
    pub fn is_sample(&self, t: SimTime) -> bool {
        t > self.warmup
            && t <= self.end
            && (t.as_nanos() - self.warmup.as_nanos()) % self.period_ns == 0
    }

    /// Whether `t` lies in the measurement window (warm-up end, end].
    pub fn in_window(&self, t: SimTime) -> bool {
        t > self.warmup && t <= self.end
    }
}

/// Every vehicle's speed sampled at the [`SampleClock`]'s instants, reduced to its mean
/// and volatility.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedSamples {
    clock: SampleClock,
    stats: Vec<Welford>,
}

impl SpeedSamples {
    /// Samples of `vehicles` vehicles at the instants of `clock`.
    pub fn new(vehicles: usize, clock: SampleClock) -> Self {
        Self {
            clock,
            stats: vec![Welford::default(); vehicles],
        }
    }

    /// Mean of vehicle i's sampled speeds [m/s] (NaN if never sampled) and its volatility
    /// ξ = σ/|mean| (population σ; `None` with fewer than 3 samples or a mean below
    /// 0.1 m/s, as the SUMO harness, which drops those vehicles).
    pub fn mean_and_volatility(&self, i: usize) -> (f64, Option<f64>) {
        let w = self.stats[i];
        let mean = if w.count > 0 { w.mean } else { f64::NAN };
        let volatility = (w.count >= 3 && mean.abs() > 0.1)
            .then(|| (w.m2 / w.count as f64).max(0.0).sqrt() / mean.abs());
        (mean, volatility)
    }
}

impl Observer for SpeedSamples {
    fn on_sample(&mut self, view: &StepView<'_>) {
        if self.clock.is_sample(view.time) {
            for (w, s) in self.stats.iter_mut().zip(view.states) {
                w.push(s.speed);
            }
        }
    }
}

/// Every vehicle's lane changes (over the whole run and inside the measurement window)
/// and its lane at each of the [`SampleClock`]'s instants (kept as a count of samples per
/// lane), reduced to a [`LaneSummary`]. The kernel reports each change
/// ([`LaneStats::record_change`]); the lanes are read from the observer's view.
/// See `docs/model.md`, *Lane statistics*.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneStats {
    clock: SampleClock,
    lanes: usize,
    /// `class[i]`: vehicle i's desired-speed class (index into `class_speeds_kmh`).
    class: Vec<usize>,
    class_speeds_kmh: Vec<f64>,
    /// Lane changes of each vehicle over the whole run.
    changes: Vec<u32>,
    /// Lane changes of each vehicle inside the measurement window.
    window_changes: Vec<u32>,
    /// `samples[i * lanes + q]`: samples at which vehicle i was in lane q.
    samples: Vec<u32>,
}

impl LaneStats {
    /// Statistics of vehicles of the given classes (`class[i]` an index into
    /// `class_speeds_kmh`, the classes' speeds [km/h]) on `lanes` lanes, sampled at the
    /// instants of `clock`.
    pub fn new(
        lanes: usize,
        class: Vec<usize>,
        class_speeds_kmh: Vec<f64>,
        clock: SampleClock,
    ) -> Self {
        let n = class.len();
        Self {
            clock,
            lanes,
            class,
            class_speeds_kmh,
            changes: vec![0; n],
            window_changes: vec![0; n],
            samples: vec![0; n * lanes],
        }
    }

    /// Vehicle `vehicle` changed lane at `time` (counted in the window when `time` is
    /// after the warm-up and not after the end).
    pub fn record_change(&mut self, vehicle: usize, time: SimTime) {
        if let Some(c) = self.changes.get_mut(vehicle) {
            *c += 1;
        }
        if self.clock.in_window(time) {
            if let Some(c) = self.window_changes.get_mut(vehicle) {
                *c += 1;
            }
        }
    }

    /// Lane changes of vehicle i over the whole run.
    pub fn changes_of(&self, i: usize) -> u32 {
        self.changes.get(i).copied().unwrap_or(0)
    }

    /// The run's lane summary.
    pub fn summary(&self) -> LaneSummary {
        let n = self.changes.len();
        let per_vehicle = |total: u64, count: usize| {
            if count == 0 {
                0.0
            } else {
                total as f64 / count as f64
            }
        };
        let total: u64 = self.changes.iter().map(|&c| u64::from(c)).sum();
        let window: u64 = self.window_changes.iter().map(|&c| u64::from(c)).sum();
        let by_class = self
            .class_speeds_kmh
            .iter()
            .enumerate()
            .map(|(k, &speed_kmh)| {
                let members = self.class.iter().filter(|&&c| c == k).count();
                let changes: u64 = self
                    .class
                    .iter()
                    .zip(&self.changes)
                    .filter(|(&c, _)| c == k)
                    .map(|(_, &x)| u64::from(x))
                    .sum();
                ClassLaneChanges {
                    speed_kmh,
                    vehicles: members,
                    changes_per_vehicle: per_vehicle(changes, members),
                }
            })
            .collect();
        let rows: Vec<&[u32]> = if self.lanes == 0 {
            Vec::new()
        } else {
            self.samples.chunks(self.lanes).collect()
        };
        let (shares, most_used) = lane_shares_and_most_used(&rows);
        LaneSummary {
            vehicles: n,
            changes_per_vehicle: per_vehicle(total, n),
            changes_per_vehicle_window: per_vehicle(window, n),
            by_class,
            lane_shares: shares,
            most_used_lane_share: most_used,
        }
    }
}

/// Pooled lane shares and the mean most-used-lane share of per-vehicle sample counts
/// (`counts[i][q]`: samples of vehicle i in lane q): the share of all samples in each lane
/// (empty without samples), and the mean over the vehicles with at least one sample of
/// the fraction of their samples in their most used lane (`None` without samples).
fn lane_shares_and_most_used(counts: &[&[u32]]) -> (Vec<f64>, Option<f64>) {
    let lanes = counts.first().map_or(0, |c| c.len());
    let mut per_lane = vec![0u64; lanes];
    let (mut sum_most, mut sampled) = (0.0, 0usize);
    for row in counts {
        let total: u64 = row.iter().map(|&c| u64::from(c)).sum();
        if total == 0 {
            continue;
        }
        for (p, &c) in per_lane.iter_mut().zip(row.iter()) {
            *p += u64::from(c);
        }
        let most = row.iter().copied().max().unwrap_or(0);
        sum_most += f64::from(most) / total as f64;
        sampled += 1;
    }
    let all: u64 = per_lane.iter().sum();
    if all == 0 {
        return (Vec::new(), None);
    }
    let shares = per_lane.iter().map(|&c| c as f64 / all as f64).collect();
    (shares, Some(sum_most / sampled as f64))
}

impl Observer for LaneStats {
    fn on_sample(&mut self, view: &StepView<'_>) {
        if self.lanes == 0 || !self.clock.is_sample(view.time) {
            return;
        }
        let n = self.changes.len();
        for (i, row) in self.samples.chunks_mut(self.lanes).enumerate().take(n) {
            // an empty lane list: everybody in lane 0
            let q = view.lanes.get(i).copied().unwrap_or(0).min(self.lanes - 1);
            row[q] += 1;
        }
    }
}

/// Lane changes of one desired-speed class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassLaneChanges {
    /// The class's speed [km/h] (before the spread).
    pub speed_kmh: f64,
    /// Vehicles of the class.
    pub vehicles: usize,
    /// Lane changes per vehicle of the class over the whole run (0 without vehicles).
    pub changes_per_vehicle: f64,
}

/// Lane statistics of a ring run (see `docs/model.md`, *Lane statistics*). For a run that
/// collided or failed they cover the time it ran.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneSummary {
    /// Vehicles on the ring (the divisor of the per-vehicle figures: every vehicle,
    /// platoon members included).
    pub vehicles: usize,
    /// Lane changes per vehicle over the whole run (warm-up included).
    pub changes_per_vehicle: f64,
    /// Lane changes per vehicle inside the measurement window (after the warm-up).
    pub changes_per_vehicle_window: f64,
    /// Lane changes per vehicle over the whole run, by desired-speed class, in the order
    /// of `RingSetup::speed_classes_kmh`.
    pub by_class: Vec<ClassLaneChanges>,
    /// Share of all vehicle samples in the window spent in each lane, right → left (lane
    /// 0 first); they sum to 1. Empty if nothing was sampled.
    pub lane_shares: Vec<f64>,
    /// Mean over the sampled vehicles of the share of their samples in the lane they used
    /// most (1: nobody left their lane); `None` if nothing was sampled.
    pub most_used_lane_share: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use vehicles::VehicleState;

    fn at(ns: u64, positions: &[f64]) -> (SimTime, Vec<VehicleState>) {
        let states = positions
            .iter()
            .map(|&position| VehicleState {
                position,
                speed: 10.0,
                ..VehicleState::default()
            })
            .collect();
        (SimTime::from_nanos(ns), states)
    }

    /// A ring of 400 m (detectors at 0, 100, 200, 300 m), window (1 s, 3 s] in 1 s
    /// intervals: a crossing before the window is not counted, one in each interval is
    /// counted in the detector entered.
    #[test]
    fn detectors_count_crossings_in_their_interval() {
        let s = 1_000_000_000;
        let mut d = LoopDetectors::new(
            400.0,
            SimTime::from_nanos(s),
            SimTime::from_nanos(3 * s),
            SimDuration::from_nanos(s),
        );
        let samples = [
            at(0, &[95.0, 250.0]),
            at(s, &[105.0, 250.0]),     // before the window: not counted
            at(2 * s, &[110.0, 301.0]), // interval 0: detector 3
            at(3 * s, &[190.0, 399.0]), // interval 1: nobody enters a new quarter
        ];
        for (t, states) in &samples {
            d.on_sample(&StepView {
                time: *t,
                states,
                gaps: &[],
                lanes: &[],
            });
        }
        assert_eq!(
            d.counts(),
            &[vec![0, 0], vec![0, 0], vec![0, 0], vec![1, 0]]
        );
        assert_eq!(d.flows()[3], vec![3600.0, 0.0]);
        // one crossing in 2 s at one of four detectors: 1800 / 4 veh/h
        assert_eq!(d.throughput_vph(2.0), 450.0);
    }

    fn view_at(ns: u64, lanes: &[usize]) -> (SimTime, Vec<VehicleState>, Vec<usize>) {
        let (t, states) = at(ns, &vec![0.0; lanes.len()]);
        (t, states, lanes.to_vec())
    }

    /// Window (1 s, 3 s] sampled every 0.5 s: four instants 1.5, 2, 2.5, 3 s; the samples
    /// at 0.5 s, 1 s (warm-up) and 3.5 s (after the end) and those between instants are
    /// not counted. Vehicle 0 spends 3 of its 4 samples in lane 2, vehicle 1 all 4 in
    /// lane 0, vehicle 2 two in lane 0 and two in lane 1.
    #[test]
    fn lane_samples_give_the_pooled_shares_and_the_most_used_share() {
        let s = 1_000_000_000;
        let half = s / 2;
        let clock = SampleClock::new(
            SimTime::from_nanos(s),
            SimTime::from_nanos(3 * s),
            SimDuration::from_nanos(half),
        );
        let mut stats = LaneStats::new(3, vec![0, 1, 2], vec![100.0, 115.0, 130.0], clock);
        let sequence = [
            (half, [1, 1, 1]),         // warm-up: not sampled
            (s, [1, 1, 1]),            // warm-up end: not sampled
            (s + half, [2, 0, 0]),     // 1.5 s
            (s + half + 1, [0, 2, 2]), // between instants: not sampled
            (2 * s, [2, 0, 0]),        // 2 s
            (2 * s + half, [1, 0, 1]), // 2.5 s
            (3 * s, [2, 0, 1]),        // 3 s
            (3 * s + half, [0, 2, 2]), // after the end: not sampled
        ];
        for (ns, lanes) in sequence {
            let (time, states, lanes) = view_at(ns, &lanes);
            stats.on_sample(&StepView {
                time,
                states: &states,
                gaps: &[],
                lanes: &lanes,
            });
        }
        let summary = stats.summary();
        // 12 samples: lane 0 holds 4 + 2 = 6, lane 1 holds 1 + 2 = 3, lane 2 holds 3
        assert_eq!(summary.lane_shares, vec![0.5, 0.25, 0.25]);
        // most used: 3/4, 4/4, 2/4
        assert_eq!(summary.most_used_lane_share, Some(0.75));
        assert_eq!(summary.changes_per_vehicle, 0.0);
    }

    /// Changes at or before the warm-up end count for the whole run only; changes after
    /// it and up to the end count in the window too; per class over the whole run.
    #[test]
    fn lane_changes_count_per_vehicle_in_the_run_and_in_the_window() {
        let s = 1_000_000_000;
        let clock = SampleClock::new(
            SimTime::from_nanos(10 * s),
            SimTime::from_nanos(20 * s),
            SimDuration::from_nanos(s),
        );
        // vehicles 0 and 2 of class 0, vehicle 1 of class 1, nobody of class 2
        let mut stats = LaneStats::new(2, vec![0, 1, 0], vec![100.0, 115.0, 130.0], clock);
        for (vehicle, t) in [(0, 5), (0, 10), (0, 11), (1, 20), (2, 15), (2, 16)] {
            stats.record_change(vehicle, SimTime::from_nanos(t * s));
        }
        assert_eq!(
            (0..3).map(|i| stats.changes_of(i)).collect::<Vec<_>>(),
            vec![3, 1, 2]
        );
        let summary = stats.summary();
        assert_eq!(summary.vehicles, 3);
        assert_eq!(summary.changes_per_vehicle, 2.0); // 6 / 3
        assert_eq!(summary.changes_per_vehicle_window, 4.0 / 3.0); // 11, 20, 15, 16 s
        let by_class: Vec<(usize, f64)> = summary
            .by_class
            .iter()
            .map(|c| (c.vehicles, c.changes_per_vehicle))
            .collect();
        assert_eq!(by_class, vec![(2, 2.5), (1, 1.0), (0, 0.0)]);
        // nothing sampled
        assert!(summary.lane_shares.is_empty());
        assert_eq!(summary.most_used_lane_share, None);
    }
}
