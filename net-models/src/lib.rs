//! # net-models: beacons and the channels they cross
//!
//! Cooperative controllers never read another vehicle's ground truth: they read the
//! latest [`Beacon`] that reached them. This crate holds
//!
//! - [`Beacon`]: what a vehicle broadcasts (docs/model.md, *Communication*: sender, send time, position, speed,
//!   actual acceleration, stored controller output `u`, controller letter, length,
//!   platoon id and index, sequence number);
//! - [`ChannelModel`]: a seeded, stateful model that decides, for one beacon on one
//!   [`Link`], whether it is [`Delivery::Dropped`] or delivered after a delay;
//! - [`IdealChannel`]: every beacon delivered after a fixed delay (default 0);
//! - [`BeaconSlot`]: sample-and-hold storage on the receiver side that keeps the newest
//!   beacon by send time (a late, reordered packet never replaces newer data), and
//!   [`LinkCounters`] for sent / received / lost bookkeeping, [`AgeStats`] for data age;
//! - lossy, delaying channels ([`ComposedChannel`] = a [`LossModel`] + a [`DelayModel`]),
//!   each seeded and stateful per link, drawing only from the `rng` handed to
//!   [`ChannelModel::transmit`]:
//!   - loss ([`loss`]): none, Bernoulli ([`BernoulliParams`]), Gilbert–Elliott bursts
//!     with one two-state chain per directed link ([`GilbertElliottParams`], with
//!     closed-form stationary loss and mean burst length), distance-dependent logistic
//!     PDR ([`DistancePdrParams::pdr`]);
//!   - delay ([`delay`]): constant or uniform jitter (jitter reorders packets; the
//!     receiver's [`BeaconSlot`] never goes back to older data);
//! - [`BeaconRouter`]: who listens to whom ([`Role`]: predecessor, leader, follower) and
//!   each receiver's inbox; a broadcast crosses the channel once per receiver, each
//!   directed link drawing from its own stream ([`PerLinkRngs`]) or one shared stream;
//! - [`ChannelSpec`]: the same as plain serde data for scenario files (unknown fields
//!   rejected), validated into a `Box<dyn ChannelModel + Send>` by [`ChannelSpec::build`];
//!   its default is the ideal channel. Every `…Params` struct documents unit and default
//!   of each field and has a `validate()` whose [`sim_core::FieldError`] names the field by its key
//!   (`loss.p_bad_to_good` in a [`ChannelSpec`]).
//!
//! ```
//! use net_models::{Beacon, BeaconSlot, ChannelModel, Delivery, IdealChannel, Link};
//! use sim_core::{RngStreams, SimTime, VehicleId};
//!
//! let mut channel = IdealChannel::default();
//! let mut rng = RngStreams::new(7).stream("channel");
//! let beacon = Beacon {
//!     sender: VehicleId(0),
//!     sent_at: SimTime::from_nanos(110_000_000),
//!     speed: 27.8,
//!     ..Beacon::default()
//! };
//! let link = Link { sender: VehicleId(0), receiver: VehicleId(1), distance_m: 20.0 };
//! let mut slot = BeaconSlot::default();
//! match channel.transmit(&link, &beacon, &mut rng) {
//!     Delivery::Delivered { delay } => {
//!         assert!(delay.is_zero());
//!         assert!(slot.offer(beacon));
//!     }
//!     Delivery::Dropped => unreachable!("the ideal channel never drops"),
//! }
//! let held = slot.latest().expect("delivered");
//! assert_eq!(slot.age_s(SimTime::from_nanos(150_000_000)), Some(0.04_f64));
//! assert_eq!(held.speed, 27.8);
//! ```
#![forbid(unsafe_code)]

mod beacon;
mod channel;
mod composed;
pub mod delay;
pub mod loss;
mod router;

pub use beacon::{AgeMeter, AgeStats, Beacon, BeaconSlot, LinkCounters};
pub use channel::{ChannelModel, Delivery, IdealChannel, Link};
pub use composed::{ChannelSpec, ComposedChannel, DelaySpec, LossSpec};
pub use delay::{ConstantDelayParams, DelayModel, UniformJitterParams};
pub use loss::{
    Bernoulli, BernoulliParams, DistancePdr, DistancePdrParams, GeState, GilbertElliott,
    GilbertElliottParams, LossModel,
};
pub use router::{BeaconRouter, Fate, LinkRngs, PerLinkRngs, Role};
