//! Delivery-delay models: constant and uniform jitter.
//!
//! Delays are whole nanoseconds ([`SimDuration`]); parameters are given in seconds and
//! rounded to the nearest nanosecond once, at construction. A jittered delay can make a
//! later beacon arrive before an earlier one; the receiver's [`crate::BeaconSlot`] keeps
//! the newest by send time, so reordering never makes a receiver go back to older data.

use serde::{Deserialize, Serialize};
use sim_core::rand::RngExt as _;
use sim_core::{FieldError, SimDuration, SimRng};

/// `s` seconds as a duration, or an error naming `field`.
fn duration(field: &'static str, s: f64) -> Result<SimDuration, FieldError> {
    SimDuration::from_secs_f64(s)
        .map_err(|_| FieldError::new(field, s, "finite, >= 0 and representable in nanoseconds"))
}

/// Parameters of a constant delivery delay.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConstantDelayParams {
    /// Send-to-reception delay \[s\], finite and >= 0. Default 0 (the ideal channel, docs/model.md, *Communication*).
    pub delay_s: f64,
}

impl ConstantDelayParams {
    /// Checks every field; errors name the field (`delay_s`).
    pub fn validate(&self) -> Result<(), FieldError> {
        duration("delay_s", self.delay_s).map(|_| ())
    }
}

/// Parameters of a delay drawn uniformly in `[min_s, max_s]` for every beacon.
///
/// The defaults (1 ms to 10 ms) are illustrative of 802.11p channel access plus
/// processing at low load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UniformJitterParams {
    /// Smallest delay \[s\], finite and >= 0. Default 0.001.
    pub min_s: f64,
    /// Largest delay \[s\], finite and >= `min_s`. Default 0.010.
    pub max_s: f64,
}

impl Default for UniformJitterParams {
    fn default() -> Self {
        Self {
            min_s: 0.001,
            max_s: 0.010,
        }
    }
}

impl UniformJitterParams {
    /// Checks every field; errors name the field (`min_s`, `max_s`).
    pub fn validate(&self) -> Result<(), FieldError> {
        self.durations().map(|_| ())
    }

    fn durations(&self) -> Result<(SimDuration, SimDuration), FieldError> {
        let min = duration("min_s", self.min_s)?;
        let max = duration("max_s", self.max_s)?;
        if max < min {
            return Err(FieldError::new("max_s", self.max_s, ">= min_s"));
        }
        Ok((min, max))
    }
}

/// The delay half of a [`crate::ComposedChannel`], validated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DelayModel {
    /// The same delay for every beacon (no random draw).
    Constant(SimDuration),
    /// A delay uniform over the nanoseconds of `[min, max]`, both included (one integer
    /// draw per delivered beacon; none when `min == max`).
    UniformJitter {
        /// Smallest delay.
        min: SimDuration,
        /// Largest delay.
        max: SimDuration,
    },
}

impl Default for DelayModel {
    /// Zero delay.
    fn default() -> Self {
        Self::Constant(SimDuration::ZERO)
    }
}

impl DelayModel {
    /// A validated constant delay.
    pub fn constant(params: ConstantDelayParams) -> Result<Self, FieldError> {
        duration("delay_s", params.delay_s).map(Self::Constant)
    }

    /// A validated uniform jitter.
    pub fn uniform_jitter(params: UniformJitterParams) -> Result<Self, FieldError> {
        let (min, max) = params.durations()?;
        Ok(Self::UniformJitter { min, max })
    }

    /// Draws the delay of one delivered beacon.
    pub fn sample(&self, rng: &mut SimRng) -> SimDuration {
        match *self {
            Self::Constant(d) => d,
            Self::UniformJitter { min, max } if min == max => min,
            Self::UniformJitter { min, max } => {
                SimDuration::from_nanos(rng.random_range(min.as_nanos()..=max.as_nanos()))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::RngStreams;

    #[test]
    fn constant_delay_is_exact() {
        let d = DelayModel::constant(ConstantDelayParams { delay_s: 0.02 }).unwrap();
        let mut r = RngStreams::new(1).stream("delay");
        assert_eq!(d.sample(&mut r), SimDuration::from_millis(20));
        assert_eq!(DelayModel::default().sample(&mut r), SimDuration::ZERO);
    }

    #[test]
    fn jitter_stays_in_range_with_the_uniform_mean() {
        let p = UniformJitterParams {
            min_s: 0.002,
            max_s: 0.012,
        };
        let d = DelayModel::uniform_jitter(p).unwrap();
        let mut r = RngStreams::new(2).stream("jitter");
        let n = 100_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let x = d.sample(&mut r);
            assert!(x >= SimDuration::from_millis(2) && x <= SimDuration::from_millis(12));
            sum += x.as_secs_f64();
        }
        // uniform on [a, b]: mean (a + b)/2, variance (b − a)²/12
        let mean = sum / n as f64;
        let sigma = ((0.010f64).powi(2) / 12.0 / n as f64).sqrt();
        assert!((mean - 0.007).abs() <= 3.0 * sigma, "{mean}");
    }

    #[test]
    fn validation_names_the_field() {
        let field = |e: FieldError| e.path.to_string();
        let e = ConstantDelayParams { delay_s: -1.0 }
            .validate()
            .unwrap_err();
        assert_eq!(field(e), "delay_s");
        let e = UniformJitterParams {
            min_s: 0.01,
            max_s: 0.005,
        }
        .validate()
        .unwrap_err();
        assert_eq!(field(e), "max_s");
        let e = UniformJitterParams {
            min_s: f64::NAN,
            max_s: 0.005,
        }
        .validate()
        .unwrap_err();
        assert_eq!(field(e), "min_s");
        // a degenerate interval is a constant delay
        let d = DelayModel::uniform_jitter(UniformJitterParams {
            min_s: 0.003,
            max_s: 0.003,
        })
        .unwrap();
        let mut r = RngStreams::new(3).stream("x");
        assert_eq!(d.sample(&mut r), SimDuration::from_millis(3));
    }
}
