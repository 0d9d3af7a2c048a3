//! Who listens to whom: the beacon fan-out of a set of vehicles and what each receiver
//! holds.
//!
//! A [`BeaconRouter`] works on dense *endpoint* numbers `0..n` (the caller maps its
//! vehicles onto them: a platoon uses the vehicle index, a ring numbers only its platoon
//! members). A receiver [`subscribes`](BeaconRouter::subscribe) to a sender in one or
//! more [`Role`]s; a broadcast goes through the [`ChannelModel`] once per receiver, and a
//! delivered beacon is offered to each [`BeaconSlot`] of the receiver whose role the
//! sender fills (the predecessor can also be the egoLeader, e.g. V0 for V1: one copy,
//! two slots).

use sim_core::{SimDuration, SimRng, VehicleId};

use crate::{Beacon, BeaconSlot, ChannelModel, Delivery, Link};

/// The role a sender plays for a receiver, i.e. which received-beacon slot it fills.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The vehicle directly ahead.
    Predecessor,
    /// The receiver's egoLeader (the platoon leader, or its stand-in).
    Leader,
    /// The vehicle directly behind.
    Follower,
}

impl Role {
    /// Index of the role's slot in a receiver's inbox.
    pub const fn slot(self) -> usize {
        match self {
            Self::Predecessor => 0,
            Self::Leader => 1,
            Self::Follower => 2,
        }
    }

    const fn bit(self) -> u8 {
        1 << self.slot()
    }
}

/// What became of one receiver's copy of a broadcast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// Delivered at once (zero delay): already in the receiver's inbox.
    Delivered,
    /// Lost on the channel.
    Dropped,
    /// On its way: the caller delivers it with [`BeaconRouter::deliver`] after `delay`.
    InFlight(SimDuration),
}

/// The random stream each directed link draws from.
pub trait LinkRngs {
    /// The stream of the link `sender` → `receiver` (endpoint numbers).
    fn for_link(&mut self, sender: usize, receiver: usize) -> &mut SimRng;
}

/// One stream shared by every link.
impl LinkRngs for SimRng {
    fn for_link(&mut self, _sender: usize, _receiver: usize) -> &mut SimRng {
        self
    }
}

/// One stream per directed link of `n` endpoints, row-major by sender.
#[derive(Debug, Clone)]
pub struct PerLinkRngs {
    endpoints: usize,
    streams: Vec<SimRng>,
}

impl PerLinkRngs {
    /// `stream(sender, receiver)` makes the stream of each of the n² links.
    pub fn new(endpoints: usize, mut stream: impl FnMut(usize, usize) -> SimRng) -> Self {
        let streams = (0..endpoints * endpoints)
            .map(|k| stream(k / endpoints, k % endpoints))
            .collect();
        Self { endpoints, streams }
    }
}

impl LinkRngs for PerLinkRngs {
    fn for_link(&mut self, sender: usize, receiver: usize) -> &mut SimRng {
        &mut self.streams[sender * self.endpoints + receiver]
    }
}

/// Subscriptions and inboxes of `n` endpoints.
///
/// ```
/// use net_models::{Beacon, BeaconRouter, Fate, IdealChannel, Role};
/// use sim_core::{RngStreams, SimTime, VehicleId};
///
/// // V1 listens to V0 as predecessor and as leader; V2 to V1 as predecessor
/// let mut router = BeaconRouter::new(3);
/// router.subscribe(0, 1, Role::Predecessor);
/// router.subscribe(0, 1, Role::Leader);
/// router.subscribe(1, 2, Role::Predecessor);
/// let beacon = Beacon { sender: VehicleId(0), sent_at: SimTime::ZERO, ..Beacon::default() };
/// let mut rng = RngStreams::new(1).stream("channel");
/// let mut fates = Vec::new();
/// router.broadcast(
///     0,
///     &beacon,
///     &mut IdealChannel::default(),
///     &mut rng,
///     |receiver| (VehicleId::from_index(receiver), 10.0),
///     |receiver, fate| fates.push((receiver, fate)),
/// );
/// assert_eq!(fates, [(1, Fate::Delivered)]);
/// assert!(router.inbox(1)[Role::Leader.slot()].latest().is_some());
/// assert!(router.inbox(2).iter().all(|s| s.latest().is_none()));
/// ```
#[derive(Debug, Clone, Default)]
pub struct BeaconRouter {
    /// `listeners[sender]`: (receiver, role bits) in subscription order.
    listeners: Vec<Vec<(u32, u8)>>,
    /// `inbox[receiver]`: one slot per [`Role`].
    inbox: Vec<[BeaconSlot; 3]>,
}

impl BeaconRouter {
    /// `endpoints` endpoints, no subscriptions, empty inboxes.
    pub fn new(endpoints: usize) -> Self {
        Self {
            listeners: vec![Vec::new(); endpoints],
            inbox: vec![[BeaconSlot::default(); 3]; endpoints],
        }
    }

    /// Drops every subscription (inboxes are kept).
    pub fn clear_subscriptions(&mut self) {
        for list in &mut self.listeners {
            list.clear();
        }
    }

    /// `receiver` listens to `sender` in `role` (in addition to any role it had).
    pub fn subscribe(&mut self, sender: usize, receiver: usize, role: Role) {
        let list = &mut self.listeners[sender];
        let receiver = receiver as u32;
        match list.iter_mut().find(|(r, _)| *r == receiver) {
            Some((_, bits)) => *bits |= role.bit(),
            None => list.push((receiver, role.bit())),
        }
    }

    /// The receivers of `sender`'s beacons, in subscription order.
    pub fn receivers(&self, sender: usize) -> impl Iterator<Item = usize> + '_ {
        self.listeners[sender].iter().map(|&(r, _)| r as usize)
    }

    /// The received-beacon slots of `receiver`, indexed by [`Role::slot`].
    pub fn inbox(&self, receiver: usize) -> &[BeaconSlot; 3] {
        &self.inbox[receiver]
    }

    /// Offers `beacon` (from endpoint `sender`) to the slots of `receiver` it fills.
    /// Returns whether `receiver` listens to `sender` at all (a beacon nobody subscribed
    /// to is ignored).
    pub fn deliver(&mut self, sender: usize, receiver: usize, beacon: Beacon) -> bool {
        let Some(&(_, bits)) = self.listeners[sender]
            .iter()
            .find(|(r, _)| *r as usize == receiver)
        else {
            return false;
        };
        self.offer(receiver, bits, beacon);
        true
    }

    /// Offers `beacon` to each slot of `receiver` whose role bit is in `bits`.
    fn offer(&mut self, receiver: usize, bits: u8, beacon: Beacon) {
        for role in [Role::Predecessor, Role::Leader, Role::Follower] {
            if bits & role.bit() != 0 {
                self.inbox[receiver][role.slot()].offer(beacon);
            }
        }
    }

    /// Sends `beacon` from endpoint `sender` to each of its receivers through `channel`,
    /// in subscription order, each copy drawing from its link's stream. `link_to(receiver)`
    /// gives the receiver's vehicle id and its distance from the sender \[m\]; `fate` hears
    /// what became of each copy (a zero-delay copy is delivered before `fate` hears of it).
    pub fn broadcast<C: ChannelModel + ?Sized>(
        &mut self,
        sender: usize,
        beacon: &Beacon,
        channel: &mut C,
        rngs: &mut impl LinkRngs,
        mut link_to: impl FnMut(usize) -> (VehicleId, f64),
        mut fate: impl FnMut(usize, Fate),
    ) {
        for k in 0..self.listeners[sender].len() {
            let (receiver, bits) = self.listeners[sender][k];
            let receiver = receiver as usize;
            let (id, distance_m) = link_to(receiver);
            let link = Link {
                sender: beacon.sender,
                receiver: id,
                distance_m,
            };
            let outcome = channel.transmit(&link, beacon, rngs.for_link(sender, receiver));
            let what = match outcome {
                Delivery::Dropped => Fate::Dropped,
                Delivery::Delivered { delay } if delay.is_zero() => {
                    self.offer(receiver, bits, *beacon);
                    Fate::Delivered
                }
                Delivery::Delivered { delay } => Fate::InFlight(delay),
            };
            fate(receiver, what);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BernoulliParams, ChannelSpec, ConstantDelayParams, DelaySpec, LossSpec};
    use sim_core::{RngStreams, SimTime};

    fn beacon(sender: usize, ms: u64) -> Beacon {
        Beacon {
            sender: VehicleId::from_index(sender),
            sent_at: SimTime::from_nanos(ms * 1_000_000),
            ..Beacon::default()
        }
    }

    /// A double subscription fills both slots from one copy; other slots stay empty, and
    /// a beacon from a sender the receiver does not listen to is refused.
    #[test]
    fn roles_fill_their_own_slots() {
        let mut router = BeaconRouter::new(3);
        router.subscribe(0, 1, Role::Predecessor);
        router.subscribe(0, 1, Role::Leader);
        router.subscribe(2, 1, Role::Follower);
        assert_eq!(router.receivers(0).collect::<Vec<_>>(), [1]);
        assert!(router.deliver(0, 1, beacon(0, 10)));
        let inbox = router.inbox(1);
        assert_eq!(
            inbox[0].latest().map(|b| b.sent_at.as_nanos()),
            Some(10_000_000)
        );
        assert_eq!(
            inbox[1].latest().map(|b| b.sent_at.as_nanos()),
            Some(10_000_000)
        );
        assert!(inbox[2].latest().is_none());
        assert!(
            !router.deliver(1, 0, beacon(1, 10)),
            "0 does not listen to 1"
        );
        assert!(router.inbox(0).iter().all(|s| s.latest().is_none()));
        router.clear_subscriptions();
        assert_eq!(router.receivers(0).count(), 0);
        assert!(!router.deliver(0, 1, beacon(0, 20)));
    }

    /// Under a lossy, delaying channel every copy is either dropped or in flight, never
    /// delivered at once; the drop count of 1000 copies at loss 0.5 is binomial (within
    /// 4σ = 63 of 500), and per-link streams make one link's fates independent of the
    /// other receivers.
    #[test]
    fn broadcast_reports_each_copy() {
        let spec = ChannelSpec {
            loss: LossSpec::Bernoulli(BernoulliParams { loss: 0.5 }),
            delay: DelaySpec::Constant(ConstantDelayParams { delay_s: 0.02 }),
        };
        let streams = RngStreams::new(3);
        let fates_of_link_0_1 = |receivers: &[usize]| {
            let mut channel = spec.build().unwrap();
            let mut rngs = PerLinkRngs::new(3, |s, r| streams.substream("l", (s * 3 + r) as u64));
            let mut router = BeaconRouter::new(3);
            for &r in receivers {
                router.subscribe(0, r, Role::Leader);
            }
            let mut fates = Vec::new();
            for k in 0..1000 {
                router.broadcast(
                    0,
                    &beacon(0, k),
                    &mut channel,
                    &mut rngs,
                    |r| (VehicleId::from_index(r), 5.0),
                    |r, f| {
                        if r == 1 {
                            fates.push(f)
                        }
                    },
                );
            }
            fates
        };
        let alone = fates_of_link_0_1(&[1]);
        let dropped = alone.iter().filter(|f| **f == Fate::Dropped).count();
        assert!((437..=563).contains(&dropped), "{dropped}");
        let delay = SimDuration::from_secs_f64(0.02).unwrap();
        assert!(alone
            .iter()
            .all(|f| matches!(f, Fate::Dropped) || *f == Fate::InFlight(delay)));
        assert_eq!(fates_of_link_0_1(&[2, 1]), alone);
    }
}
