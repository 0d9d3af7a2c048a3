//! A loss model and a delay model composed into one [`ChannelModel`], and the
//! serde-friendly [`ChannelSpec`] that scenario files use to choose one.

use serde::{Deserialize, Serialize};
use sim_core::{FieldError, SimRng};

use crate::delay::{ConstantDelayParams, DelayModel, UniformJitterParams};
use crate::loss::{
    Bernoulli, BernoulliParams, DistancePdr, DistancePdrParams, GilbertElliott,
    GilbertElliottParams, LossModel,
};
use crate::{Beacon, ChannelModel, Delivery, Link};

/// Loss, then delay: a beacon is first offered to [`LossModel::is_lost`]; if it survives,
/// its delay is drawn from [`DelayModel::sample`]. A lost beacon draws no delay.
///
/// ```
/// use net_models::{
///     Beacon, Bernoulli, BernoulliParams, ChannelModel, ComposedChannel, DelayModel,
///     Delivery, Link, LossModel, UniformJitterParams,
/// };
/// use sim_core::{RngStreams, SimDuration, VehicleId};
///
/// let mut channel = ComposedChannel {
///     loss: LossModel::Bernoulli(Bernoulli::new(BernoulliParams { loss: 0.2 })?),
///     delay: DelayModel::uniform_jitter(UniformJitterParams { min_s: 0.001, max_s: 0.005 })?,
/// };
/// let mut rng = RngStreams::new(1).stream("channel");
/// let link = Link { sender: VehicleId(0), receiver: VehicleId(1), distance_m: 20.0 };
/// let mut delivered = 0;
/// for _ in 0..1000 {
///     if let Delivery::Delivered { delay } = channel.transmit(&link, &Beacon::default(), &mut rng) {
///         assert!(delay >= SimDuration::from_millis(1) && delay <= SimDuration::from_millis(5));
///         delivered += 1;
///     }
/// }
/// assert!((750..850).contains(&delivered));
/// # Ok::<(), sim_core::FieldError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ComposedChannel {
    /// Which beacons are lost.
    pub loss: LossModel,
    /// How long the others take.
    pub delay: DelayModel,
}

impl ChannelModel for ComposedChannel {
    fn transmit(&mut self, link: &Link, _beacon: &Beacon, rng: &mut SimRng) -> Delivery {
        if self.loss.is_lost(link, rng) {
            Delivery::Dropped
        } else {
            Delivery::Delivered {
                delay: self.delay.sample(rng),
            }
        }
    }
}

/// Choice of loss model in a [`ChannelSpec`], tagged by `model`:
/// `{ "model": "none" }`, `{ "model": "bernoulli", "loss": 0.1 }`,
/// `{ "model": "gilbert_elliott", "p_good_to_bad": 0.02, ... }`,
/// `{ "model": "distance_pdr", "d50_m": 300, "steepness_m": 30 }`. Omitted parameters
/// take their defaults; unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum LossSpec {
    /// No loss (default). A struct variant, so that stray fields such as
    /// `{ "model": "none", "loss": 0.3 }` are rejected rather than ignored.
    None {},
    /// Independent loss.
    Bernoulli(BernoulliParams),
    /// Bursty loss, a Markov chain per directed link.
    GilbertElliott(GilbertElliottParams),
    /// Loss growing with distance (logistic PDR).
    DistancePdr(DistancePdrParams),
}

impl Default for LossSpec {
    /// No loss.
    fn default() -> Self {
        Self::None {}
    }
}

impl LossSpec {
    /// Checks the parameters; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.build().map(|_| ())
    }

    /// The validated loss model (with fresh per-link state).
    pub fn build(&self) -> Result<LossModel, FieldError> {
        Ok(match *self {
            Self::None {} => LossModel::None,
            Self::Bernoulli(p) => LossModel::Bernoulli(Bernoulli::new(p)?),
            Self::GilbertElliott(p) => LossModel::GilbertElliott(GilbertElliott::new(p)?),
            Self::DistancePdr(p) => LossModel::DistancePdr(DistancePdr::new(p)?),
        })
    }
}

/// Choice of delay model in a [`ChannelSpec`], tagged by `model`:
/// `{ "model": "constant", "delay_s": 0.0 }` or
/// `{ "model": "uniform_jitter", "min_s": 0.001, "max_s": 0.01 }`. Omitted parameters
/// take their defaults; unknown fields are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelaySpec {
    /// Constant delay (default: 0).
    Constant(ConstantDelayParams),
    /// Uniform jitter.
    UniformJitter(UniformJitterParams),
}

impl Default for DelaySpec {
    /// Zero delay.
    fn default() -> Self {
        Self::Constant(ConstantDelayParams::default())
    }
}

impl DelaySpec {
    /// Checks the parameters; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.build().map(|_| ())
    }

    /// The validated delay model.
    pub fn build(&self) -> Result<DelayModel, FieldError> {
        match *self {
            Self::Constant(p) => DelayModel::constant(p),
            Self::UniformJitter(p) => DelayModel::uniform_jitter(p),
        }
    }
}

/// A beacon channel as plain data, for scenario files: a loss model and a delay model.
/// The default (no loss, zero delay) is the ideal channel of docs/model.md, *Communication* and draws no random
/// numbers.
///
/// ```
/// use net_models::{ChannelSpec, LossSpec};
/// let spec: ChannelSpec = serde_json::from_str(
///     r#"{ "loss": { "model": "gilbert_elliott", "p_bad_to_good": 0.25 },
///          "delay": { "model": "uniform_jitter", "min_s": 0.0, "max_s": 0.02 } }"#,
/// )?;
/// let LossSpec::GilbertElliott(ge) = spec.loss else { panic!() };
/// assert_eq!(ge.p_good_to_bad, 0.02); // default
/// let _channel = spec.build()?; // Box<dyn ChannelModel + Send>
/// assert!(ChannelSpec::default().is_ideal());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChannelSpec {
    /// Loss model. Default none.
    pub loss: LossSpec,
    /// Delay model. Default constant 0 s.
    pub delay: DelaySpec,
}

impl ChannelSpec {
    /// Checks every parameter; errors name the field by its key (`loss.loss`,
    /// `delay.max_s`).
    pub fn validate(&self) -> Result<(), FieldError> {
        self.loss.validate().map_err(|e| e.under("loss"))?;
        self.delay.validate().map_err(|e| e.under("delay"))
    }

    /// `true` for no loss and zero constant delay.
    pub fn is_ideal(&self) -> bool {
        matches!(self.loss, LossSpec::None {})
            && matches!(self.delay, DelaySpec::Constant(p) if p.delay_s == 0.0)
    }

    /// The validated channel, as a concrete type (fresh per-link state).
    pub fn build_composed(&self) -> Result<ComposedChannel, FieldError> {
        Ok(ComposedChannel {
            loss: self.loss.build().map_err(|e| e.under("loss"))?,
            delay: self.delay.build().map_err(|e| e.under("delay"))?,
        })
    }

    /// The validated channel, boxed for [`ChannelModel`] users.
    pub fn build(&self) -> Result<Box<dyn ChannelModel + Send>, FieldError> {
        Ok(Box::new(self.build_composed()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::BeaconSlot;
    use sim_core::{RngStreams, SimDuration, SimTime, VehicleId};

    fn link() -> Link {
        Link {
            sender: VehicleId(0),
            receiver: VehicleId(1),
            distance_m: 15.0,
        }
    }

    #[test]
    fn default_spec_is_the_ideal_channel_and_draws_nothing() {
        let mut channel = ChannelSpec::default().build_composed().unwrap();
        let mut rng = RngStreams::new(5).stream("channel");
        let untouched = rng.clone();
        for _ in 0..100 {
            assert_eq!(
                channel.transmit(&link(), &Beacon::default(), &mut rng),
                Delivery::Delivered {
                    delay: SimDuration::ZERO
                }
            );
        }
        assert_eq!(rng, untouched);
    }

    /// Beacons every 100 ms through a jitter of up to 350 ms arrive out of order; the
    /// receiver's slot never goes back to an older send time and ends on the newest.
    #[test]
    fn reordered_deliveries_never_make_a_slot_go_back() {
        let spec = ChannelSpec {
            loss: LossSpec::Bernoulli(BernoulliParams { loss: 0.1 }),
            delay: DelaySpec::UniformJitter(UniformJitterParams {
                min_s: 0.0,
                max_s: 0.35,
            }),
        };
        let mut channel = spec.build().unwrap();
        let mut rng = RngStreams::new(9).stream("channel");
        let mut arrivals = Vec::new();
        for k in 0..2000u64 {
            let beacon = Beacon {
                sent_at: SimTime::from_nanos(k * 100_000_000),
                sequence: k,
                ..Beacon::default()
            };
            if let Delivery::Delivered { delay } = channel.transmit(&link(), &beacon, &mut rng) {
                arrivals.push((beacon.sent_at + delay, beacon));
            }
        }
        arrivals.sort_by_key(|(at, b)| (*at, b.sequence));
        let mut slot = BeaconSlot::default();
        let mut held = SimTime::ZERO;
        let mut stale = 0;
        for (at, beacon) in &arrivals {
            if !slot.offer(*beacon) {
                stale += 1;
            }
            let now = slot.latest().unwrap().sent_at;
            assert!(now >= held, "slot went back from {held} to {now}");
            assert!(now <= *at);
            held = now;
        }
        assert!(stale > 100, "only {stale} reordered packets: test too weak");
        let newest = arrivals.iter().map(|(_, b)| b.sent_at).max().unwrap();
        assert_eq!(slot.latest().unwrap().sent_at, newest);
    }

    #[test]
    fn spec_parses_with_defaults_and_rejects_unknown_fields() {
        let spec: ChannelSpec = serde_json::from_str("{}").unwrap();
        assert_eq!(spec, ChannelSpec::default());
        let spec: ChannelSpec =
            serde_json::from_str(r#"{ "loss": { "model": "bernoulli", "loss": 0.3 } }"#).unwrap();
        assert_eq!(
            spec.loss,
            LossSpec::Bernoulli(BernoulliParams { loss: 0.3 })
        );
        assert_eq!(spec.delay, DelaySpec::default());
        let spec: ChannelSpec =
            serde_json::from_str(r#"{ "loss": { "model": "distance_pdr" } }"#).unwrap();
        assert_eq!(
            spec.loss,
            LossSpec::DistancePdr(DistancePdrParams::default())
        );
        for bad in [
            r#"{ "loss": { "model": "bernoulli", "p": 0.3 } }"#,
            r#"{ "loss": { "model": "none", "loss": 0.3 } }"#,
            r#"{ "loss": { "model": "rayleigh" } }"#,
            r#"{ "delay": { "model": "constant", "delay": 0.1 } }"#,
            r#"{ "jitter": 0.1 }"#,
        ] {
            assert!(serde_json::from_str::<ChannelSpec>(bad).is_err(), "{bad}");
        }
        // round trip
        let spec = ChannelSpec {
            loss: LossSpec::GilbertElliott(GilbertElliottParams::default()),
            delay: DelaySpec::UniformJitter(UniformJitterParams::default()),
        };
        let text = serde_json::to_string(&spec).unwrap();
        assert_eq!(serde_json::from_str::<ChannelSpec>(&text).unwrap(), spec);
    }

    #[test]
    fn build_validates() {
        let spec = ChannelSpec {
            loss: LossSpec::Bernoulli(BernoulliParams { loss: 1.2 }),
            ..ChannelSpec::default()
        };
        let e = spec.build().err().expect("loss 1.2 is rejected");
        assert_eq!(e.path.to_string(), "loss.loss");
        assert_eq!(
            e.to_string(),
            "invalid `loss.loss` = 1.2: expected a probability in [0, 1]"
        );
        let spec = ChannelSpec {
            delay: DelaySpec::Constant(ConstantDelayParams { delay_s: -0.1 }),
            ..ChannelSpec::default()
        };
        let e = spec.validate().unwrap_err();
        assert_eq!(e.path.to_string(), "delay.delay_s");
        assert!(!spec.is_ideal());
    }
}
