//! Beacon content and receiver-side sample-and-hold storage.

use serde::{Deserialize, Serialize};
use sim_core::{SimDuration, SimTime, VehicleId};

/// One cooperative-awareness message, as broadcast by a vehicle (docs/model.md, *Communication*).
///
/// It carries the sender's state at the send instant, i.e. after the previous step's
/// integration. All quantities are SI.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Beacon {
    /// Sender.
    pub sender: VehicleId,
    /// Send instant (time stamp `t~` used for ageing and prediction).
    pub sent_at: SimTime,
    /// Front-bumper position along the road \[m\].
    pub position: f64,
    /// Speed [m/s].
    pub speed: f64,
    /// Actual (realised) acceleration [m/s²].
    pub acceleration: f64,
    /// Stored controller output `u` after SUMO's bounds [m/s²].
    pub command: f64,
    /// Letter of the sender's controller (docs/model.md, *Conventions and units*: `-`, `A`, `L`, `P`, `G`; `H` for humans).
    pub controller: char,
    /// Vehicle length \[m\].
    pub length: f64,
    /// Platoon the sender belongs to.
    pub platoon: u32,
    /// Sender's index inside its platoon (0 = platoon head).
    pub platoon_index: u32,
    /// Per-sender sequence number, starting at 0.
    pub sequence: u64,
}

impl Beacon {
    /// Speed extrapolated to `at` with the beacon's actual acceleration:
    /// `v~ + a~·(at − t~)` (negative ages, for a beacon from the future, give a
    /// negative correction; they do not occur in a causal run).
    pub fn predicted_speed(&self, at_s: f64) -> f64 {
        self.speed + (at_s - self.sent_at.as_secs_f64()) * self.acceleration
    }

    /// Position extrapolated to `at` with constant acceleration:
    /// `x~ + v~·τ + ½·a~·τ²`, `τ = at − t~`.
    pub fn predicted_position(&self, at_s: f64) -> f64 {
        let tau = at_s - self.sent_at.as_secs_f64();
        self.position + self.speed * tau + 0.5 * self.acceleration * tau * tau
    }
}

/// Receiver-side storage of the latest beacon of one sender (sample and hold).
///
/// A beacon is accepted only if it is newer (by send time, then sequence) than the one
/// held, so jitter that reorders packets never makes a receiver go back to older data.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BeaconSlot {
    latest: Option<Beacon>,
}

impl BeaconSlot {
    /// Offers a received beacon; returns `true` if it replaced the held one.
    pub fn offer(&mut self, beacon: Beacon) -> bool {
        let newer = match &self.latest {
            None => true,
            Some(held) => (beacon.sent_at, beacon.sequence) > (held.sent_at, held.sequence),
        };
        if newer {
            self.latest = Some(beacon);
        }
        newer
    }

    /// The newest beacon received so far (`None`: no packet yet).
    pub fn latest(&self) -> Option<&Beacon> {
        self.latest.as_ref()
    }

    /// Age of the held data at `now` \[s\] (`None`: no packet yet).
    pub fn age_s(&self, now: SimTime) -> Option<f64> {
        self.latest
            .as_ref()
            .map(|b| now.saturating_duration_since(b.sent_at).as_secs_f64())
    }

    /// Forgets the held beacon.
    pub fn clear(&mut self) {
        self.latest = None;
    }
}

/// Per-vehicle beacon bookkeeping.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkCounters {
    /// Beacons this vehicle broadcast.
    pub sent: u64,
    /// Beacons addressed to this vehicle (by a sender it listens to) that arrived.
    pub received: u64,
    /// Beacons addressed to this vehicle that the channel dropped.
    pub lost: u64,
}

/// Mean and maximum age of the beacon data a vehicle uses (docs/model.md, *Communication* "data age").
///
/// Sampled at every control tick, once per distinct sender whose beacon the vehicle
/// holds: age = now − send time of the held beacon. Ticks before a sender's first
/// beacon arrives add no sample. With no sample at all (e.g. V0, which listens to
/// nobody) `mean_s` and `max_s` are 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct AgeStats {
    /// Number of (tick, sender) samples.
    pub samples: u64,
    /// Mean age \[s\].
    pub mean_s: f64,
    /// Largest age \[s\].
    pub max_s: f64,
}

/// Running accumulator behind [`AgeStats`] (exact: integer nanoseconds).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AgeMeter {
    samples: u64,
    sum_ns: u128,
    max_ns: u64,
}

impl AgeMeter {
    /// Adds one age sample.
    #[inline]
    pub fn record(&mut self, age: SimDuration) {
        let ns = age.as_nanos();
        self.samples += 1;
        self.sum_ns += u128::from(ns);
        self.max_ns = self.max_ns.max(ns);
    }

    /// Adds the age at `now` of the beacon held in `slot`, if any.
    #[inline]
    pub fn record_slot(&mut self, slot: &BeaconSlot, now: SimTime) {
        if let Some(b) = &slot.latest {
            self.record(now.saturating_duration_since(b.sent_at));
        }
    }

    /// The statistics so far.
    pub fn stats(&self) -> AgeStats {
        AgeStats {
            samples: self.samples,
            mean_s: if self.samples == 0 {
                0.0
            } else {
                self.sum_ns as f64 * 1e-9 / self.samples as f64
            },
            max_s: SimDuration::from_nanos(self.max_ns).as_secs_f64(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn beacon_at(ms: u64, seq: u64, speed: f64) -> Beacon {
        Beacon {
            sent_at: SimTime::from_nanos(ms * 1_000_000),
            sequence: seq,
            speed,
            ..Beacon::default()
        }
    }

    #[test]
    fn slot_keeps_the_newest_by_send_time() {
        let mut slot = BeaconSlot::default();
        assert!(slot.latest().is_none());
        assert!(slot.offer(beacon_at(200, 2, 2.0)));
        // a reordered, older packet arrives later: ignored
        assert!(!slot.offer(beacon_at(100, 1, 1.0)));
        assert_eq!(slot.latest().map(|b| b.speed), Some(2.0));
        assert!(slot.offer(beacon_at(300, 3, 3.0)));
        assert_eq!(slot.latest().map(|b| b.sequence), Some(3));
    }

    #[test]
    fn age_meter_mean_and_max() {
        let mut m = AgeMeter::default();
        assert_eq!(m.stats(), AgeStats::default());
        for ms in [0, 50, 100] {
            m.record(SimDuration::from_millis(ms));
        }
        let s = m.stats();
        assert_eq!(s.samples, 3);
        assert!((s.mean_s - 0.05).abs() < 1e-15);
        assert_eq!(s.max_s, 0.1);
        let mut slot = BeaconSlot::default();
        m.record_slot(&slot, SimTime::from_nanos(1));
        assert_eq!(m.stats().samples, 3);
        slot.offer(beacon_at(200, 0, 0.0));
        m.record_slot(&slot, SimTime::from_nanos(500_000_000));
        assert_eq!(m.stats().samples, 4);
        assert!((m.stats().max_s - 0.3).abs() < 1e-15);
    }

    #[test]
    fn prediction_is_constant_acceleration() {
        let b = Beacon {
            sent_at: SimTime::from_nanos(1_000_000_000),
            position: 10.0,
            speed: 20.0,
            acceleration: -2.0,
            ..Beacon::default()
        };
        // tau = 0.5 s: v = 20 - 1 = 19, x = 10 + 10 - 0.25 = 19.75
        assert!((b.predicted_speed(1.5) - 19.0).abs() < 1e-12);
        assert!((b.predicted_position(1.5) - 19.75).abs() < 1e-12);
    }
}
