//! The beacon component of a kernel: who listens to whom, the channel, one random stream
//! per directed link, the counters, and send / deliver around
//! [`net_models::BeaconRouter`].
//!
//! Vehicles are addressed by their index in the kernel; only *members* (every vehicle of
//! a platoon run, the platoon members of a ring) have an endpoint in the router.
//!
//! # Channel randomness
//! Every directed link sender j → receiver i (vehicle indices) draws from its own random
//! stream, `RngStreams::substream("channel", (j << 32) | i)` of the run's seed, created
//! when i first subscribes to j. So the k-th beacon on a link meets the same random
//! numbers whatever the other vehicles run (common random numbers across
//! configurations and compositions). The ideal channel draws nothing.

use net_models::{
    Beacon, BeaconRouter, BeaconSlot, ChannelModel, Fate, LinkCounters, LinkRngs, Role,
};
use sim_core::{RngStreams, SimRng, SimTime, VehicleId};
use vehicles::DataNeeds;

use super::{Agenda, Event};

/// No endpoint (a vehicle that neither sends nor receives beacons).
const NONE: u32 = u32::MAX;

/// The random stream of every subscribed directed link, by sender endpoint.
#[derive(Debug, Clone)]
struct LinkStreams {
    /// `by_sender[s]`: (receiver endpoint, its stream), in subscription order.
    by_sender: Vec<Vec<(u32, SimRng)>>,
    /// Handed out for a link that has no stream (never, by construction: the router
    /// only broadcasts on subscribed links).
    spare: SimRng,
}

impl LinkRngs for LinkStreams {
    fn for_link(&mut self, sender: usize, receiver: usize) -> &mut SimRng {
        let receiver = receiver as u32;
        match self.by_sender[sender]
            .iter_mut()
            .find(|(r, _)| *r == receiver)
        {
            Some((_, rng)) => rng,
            None => &mut self.spare,
        }
    }
}

/// Beacons of one run (see the module docs).
pub struct Beacons {
    router: BeaconRouter,
    channel: Box<dyn ChannelModel + Send>,
    streams: RngStreams,
    links: LinkStreams,
    /// `endpoint_of[vehicle]` ([`NONE`]: not a member).
    endpoint_of: Vec<u32>,
    /// `vehicle_of[endpoint]`.
    vehicle_of: Vec<u32>,
    /// Counters per endpoint.
    counters: Vec<LinkCounters>,
    /// Next sequence number per endpoint.
    sequence: Vec<u64>,
    /// `sources[endpoint]`: the vehicle each role slot listens to.
    sources: Vec<[Option<usize>; 3]>,
}

impl std::fmt::Debug for Beacons {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Beacons")
            .field("members", &self.vehicle_of.len())
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

impl Beacons {
    /// Beacons among `members` (vehicle indices, each once, below `vehicles`), sent
    /// through `channel`, each link drawing from its own `"channel"` substream of
    /// `streams`. No subscriptions yet.
    pub fn new(
        vehicles: usize,
        members: impl IntoIterator<Item = usize>,
        channel: Box<dyn ChannelModel + Send>,
        streams: &RngStreams,
    ) -> Self {
        let mut endpoint_of = vec![NONE; vehicles];
        let mut vehicle_of = Vec::new();
        for m in members {
            if endpoint_of[m] == NONE {
                endpoint_of[m] = vehicle_of.len() as u32;
                vehicle_of.push(m as u32);
            }
        }
        let k = vehicle_of.len();
        Self {
            router: BeaconRouter::new(k),
            channel,
            streams: *streams,
            links: LinkStreams {
                by_sender: vec![Vec::new(); k],
                spare: streams.stream("channel-spare"),
            },
            endpoint_of,
            vehicle_of,
            counters: vec![LinkCounters::default(); k],
            sequence: vec![0; k],
            sources: vec![[None; 3]; k],
        }
    }

    /// Uses another channel model from now on.
    pub fn set_channel(&mut self, channel: Box<dyn ChannelModel + Send>) {
        self.channel = channel;
    }

    fn endpoint(&self, vehicle: usize) -> Option<usize> {
        self.endpoint_of
            .get(vehicle)
            .copied()
            .filter(|&e| e != NONE)
            .map(|e| e as usize)
    }

    /// Drops every subscription (and the link streams; nothing may have been sent yet).
    pub fn clear_subscriptions(&mut self) {
        self.router.clear_subscriptions();
        for list in &mut self.links.by_sender {
            list.clear();
        }
        for s in &mut self.sources {
            *s = [None; 3];
        }
    }

    /// Member `receiver` listens to the neighbours its law needs: `neighbours` are the
    /// (predecessor, egoLeader, follower) vehicles, each taken only if `needs` asks for
    /// that beacon and the neighbour is a member. Subscribes in that role order.
    pub fn subscribe_needs(
        &mut self,
        receiver: usize,
        needs: DataNeeds,
        neighbours: [Option<usize>; 3],
    ) {
        let wanted = [
            needs.predecessor_beacon,
            needs.leader_beacon,
            needs.follower_beacon,
        ];
        for ((role, want), source) in [Role::Predecessor, Role::Leader, Role::Follower]
            .into_iter()
            .zip(wanted)
            .zip(neighbours)
        {
            if let (true, Some(j)) = (want, source) {
                self.subscribe(j, receiver, role);
            }
        }
    }

    /// Member `receiver` listens to member `sender` in `role` (ignored if either is not
    /// a member).
    pub fn subscribe(&mut self, sender: usize, receiver: usize, role: Role) {
        let (Some(s), Some(r)) = (self.endpoint(sender), self.endpoint(receiver)) else {
            return;
        };
        self.router.subscribe(s, r, role);
        self.sources[r][role.slot()] = Some(sender);
        let list = &mut self.links.by_sender[s];
        if !list.iter().any(|&(x, _)| x as usize == r) {
            let key = ((sender as u64) << 32) | receiver as u64;
            list.push((r as u32, self.streams.substream("channel", key)));
        }
    }

    /// The vehicle each role slot of `receiver` listens to (predecessor, egoLeader,
    /// follower); all `None` for a non-member.
    pub fn sources(&self, receiver: usize) -> [Option<usize>; 3] {
        self.endpoint(receiver)
            .map_or([None; 3], |r| self.sources[r])
    }

    /// The received-beacon slots of member `receiver`, indexed by [`Role::slot`].
    ///
    /// # Panics
    /// If `receiver` is not a member (a kernel bug).
    pub fn inbox(&self, receiver: usize) -> &[BeaconSlot; 3] {
        self.router.inbox(self.endpoint_of[receiver] as usize)
    }

    /// The sequence number `sender`'s next beacon carries (0 for a non-member).
    pub fn sequence(&self, sender: usize) -> u64 {
        self.endpoint(sender).map_or(0, |s| self.sequence[s])
    }

    /// Broadcasts `beacon` (which must carry [`Beacons::sequence`]) from member
    /// `sender` at `now` to its listeners, through the channel: a zero-delay copy is in
    /// the inbox at once, a delayed one is scheduled as an [`Event::BeaconDelivery`] on
    /// `agenda`. `distance(receiver)` is the distance between the two vehicles \[m\].
    pub fn send<K>(
        &mut self,
        sender: usize,
        beacon: Beacon,
        now: SimTime,
        distance: impl Fn(usize) -> f64,
        agenda: &mut Agenda<K>,
    ) {
        let Some(s) = self.endpoint(sender) else {
            return;
        };
        self.sequence[s] += 1;
        self.counters[s].sent += 1;
        let (vehicle_of, counters) = (&self.vehicle_of, &mut self.counters);
        self.router.broadcast(
            s,
            &beacon,
            &mut *self.channel,
            &mut self.links,
            |r| {
                let receiver = vehicle_of[r] as usize;
                (VehicleId::from_index(receiver), distance(receiver))
            },
            |r, fate| match fate {
                Fate::Delivered => counters[r].received += 1,
                Fate::Dropped => counters[r].lost += 1,
                Fate::InFlight(delay) => agenda.schedule(
                    now + delay,
                    Event::BeaconDelivery {
                        receiver: VehicleId::from_index(vehicle_of[r] as usize),
                        beacon,
                    },
                ),
            },
        );
    }

    /// A delayed beacon reaches `receiver` (an [`Event::BeaconDelivery`]).
    pub fn deliver(&mut self, receiver: usize, beacon: Beacon) {
        let (Some(s), Some(r)) = (
            self.endpoint(beacon.sender.index()),
            self.endpoint(receiver),
        ) else {
            return;
        };
        if self.router.deliver(s, r, beacon) {
            self.counters[r].received += 1;
        }
    }

    /// Counters per member, in member order.
    pub fn counters(&self) -> &[LinkCounters] {
        &self.counters
    }

    /// The counters of every member, summed.
    pub fn total(&self) -> LinkCounters {
        self.counters
            .iter()
            .fold(LinkCounters::default(), |a, c| LinkCounters {
                sent: a.sent + c.sent,
                received: a.received + c.received,
                lost: a.lost + c.lost,
            })
    }
}
