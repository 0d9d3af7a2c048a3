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
    /// Ring positions at the last sample (empty before the first).
    last: Vec<f64>,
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

impl Observer for LoopDetectors {
    fn on_sample(&mut self, view: &StepView<'_>) {
        let step_end = view.time.as_nanos();
        let (warmup, end) = (self.warmup.as_nanos(), self.end.as_nanos());
        if self.last.len() == view.states.len() && step_end > warmup && step_end <= end {
            let k = ((step_end - warmup - 1) / self.interval_ns) as usize;
            for (s, &old) in view.states.iter().zip(&self.last) {
                let q_old = ((old / self.quarter) as usize).min(DETECTORS - 1);
                let q_new = ((s.position / self.quarter) as usize).min(DETECTORS - 1);
                if q_old != q_new {
                    let series = &mut self.counts[q_new];
                    let last = series.len().saturating_sub(1);
                    if let Some(c) = series.get_mut(k.min(last)) {
                        *c += 1;
                    }
                }
            }
        }
        self.last.clear();
        self.last.extend(view.states.iter().map(|s| s.position));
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

/// Every vehicle's speed sampled every `period` in the measurement window (at warm-up
/// end + k·period, k ≥ 1, up to the end), reduced to its mean and volatility.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedSamples {
    warmup: SimTime,
    end: SimTime,
    period_ns: u64,
    stats: Vec<Welford>,
}

impl SpeedSamples {
    /// Samples of `vehicles` vehicles over (`warmup`, `end`], every `period`.
    pub fn new(vehicles: usize, warmup: SimTime, end: SimTime, period: SimDuration) -> Self {
        Self {
            warmup,
            end,
            period_ns: period.as_nanos().max(1),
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
        let t = view.time;
        if t > self.warmup
            && t <= self.end
            && (t.as_nanos() - self.warmup.as_nanos()) % self.period_ns == 0
        {
            for (w, s) in self.stats.iter_mut().zip(view.states) {
                w.push(s.speed);
            }
        }
    }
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
}
