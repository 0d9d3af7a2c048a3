//! The channel-model trait and the ideal channel.

use crate::Beacon;
use sim_core::{SimDuration, SimRng, VehicleId};

/// One directed sender → receiver link, as seen when a beacon is sent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Transmitting vehicle.
    pub sender: VehicleId,
    /// Receiving vehicle.
    pub receiver: VehicleId,
    /// Sender–receiver distance at send time \[m\] (front bumper to front bumper).
    pub distance_m: f64,
}

/// What the channel does with one beacon on one link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Lost.
    Dropped,
    /// Received after `delay`.
    Delivered {
        /// Time from send to reception.
        delay: SimDuration,
    },
}

/// A seeded, stateful beacon channel: (link, beacon, rng) → dropped or delivered after d.
///
/// Implementations may keep per-link state (e.g. a Gilbert–Elliott chain); they must draw
/// randomness only from the `rng` they are handed so that runs are reproducible.
pub trait ChannelModel {
    /// Decides the fate of `beacon` on `link`.
    fn transmit(&mut self, link: &Link, beacon: &Beacon, rng: &mut SimRng) -> Delivery;
}

/// Every beacon is delivered after a fixed delay (default: zero, docs/model.md, *Communication* "ideal").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IdealChannel {
    /// Constant delivery delay (default 0).
    pub delay: SimDuration,
}

impl ChannelModel for IdealChannel {
    fn transmit(&mut self, _link: &Link, _beacon: &Beacon, _rng: &mut SimRng) -> Delivery {
        Delivery::Delivered { delay: self.delay }
    }
}

impl<C: ChannelModel + ?Sized> ChannelModel for Box<C> {
    fn transmit(&mut self, link: &Link, beacon: &Beacon, rng: &mut SimRng) -> Delivery {
        (**self).transmit(link, beacon, rng)
    }
}
