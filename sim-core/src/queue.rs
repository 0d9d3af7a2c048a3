//! The deterministic discrete-event queue.
//!
//! [`EventQueue`] pops events in ascending `(time, phase, insertion
//! sequence)` order: earlier instants first, then lower [`Phase`]s among
//! events at the same instant, then first-scheduled-first among events with
//! the same instant and phase. Every scheduled event gets a unique
//! [`EventKey`] with which it can be cancelled before it pops.
//!
//! The queue is an indexed binary heap from the `priority-queue` crate: the
//! items are keyed by their sequence number (hashed with a fixed
//! multiplicative hasher, so no random state is involved) and carry their
//! payload, which makes cancellation `O(log n)` and keeps pops free of any
//! extra lookup.

use std::borrow::Borrow;
use std::cmp::Reverse;
use std::fmt;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use priority_queue::PriorityQueue;

use crate::time::{SimDuration, SimTime};

/// Ordering class among events at the same instant: lower phase runs first.
///
/// For example, sensing could run in phase 0, control in phase 1 and
/// actuation in phase 2 of every control step.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Phase(pub u8);

/// Handle of one scheduled event (unique, equal to its insertion sequence
/// number), for cancellation.
///
/// Keys are never reused by a queue, not even after [`EventQueue::clear`],
/// so a stale key can never cancel a later event.
#[derive(Copy, Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct EventKey(u64);

impl EventKey {
    /// The insertion sequence number: `0` for the first event a queue
    /// scheduled, `1` for the second, and so on.
    pub fn sequence(self) -> u64 {
        self.0
    }
}

/// A popped event.
#[derive(Debug, Clone, PartialEq)]
pub struct Scheduled<E> {
    /// The instant the event was scheduled for.
    pub time: SimTime,
    /// Its ordering class at that instant.
    pub phase: Phase,
    /// The key returned when it was scheduled.
    pub key: EventKey,
    /// The payload.
    pub event: E,
}

/// Why an event could not be scheduled.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ScheduleError {
    /// The requested instant lies before the queue's current time.
    #[error("cannot schedule an event at {requested}, before the current time {now}")]
    InPast {
        /// The queue's current time.
        now: SimTime,
        /// The instant that was asked for.
        requested: SimTime,
    },
    /// The current time plus the delay is not representable (past about
    /// 584 years).
    #[error("event time overflows the representable range (about 584 years)")]
    Overflow,
}

/// Hasher for the queue's sequence-number keys: one multiplication by an odd
/// 64-bit constant (Fibonacci hashing).
///
/// Sequential keys spread evenly over both the low bits (bucket index) and
/// the top bits (control bytes) that `hashbrown` uses, and the result does
/// not depend on any per-process random state.
#[derive(Clone, Copy, Debug, Default)]
struct SeqHasher(u64);

/// Multiplier of [`SeqHasher`], `2^64 / golden ratio` rounded to odd.
const SEQ_HASH_MULTIPLIER: u64 = 0x9e37_79b9_7f4a_7c15;

impl Hasher for SeqHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        // Only reached for non-`u64` keys, which the queue never hashes;
        // kept correct (if slow) for completeness.
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(SEQ_HASH_MULTIPLIER);
    }
}

type SeqBuildHasher = BuildHasherDefault<SeqHasher>;

/// A pending event: its sequence number (the heap item's identity) and its
/// payload.
///
/// Equality and hashing look at the sequence number only, exactly as for the
/// `u64` it borrows as, so the heap can be searched with a bare `u64`.
#[derive(Clone)]
struct Pending<E> {
    seq: u64,
    event: E,
}

impl<E> PartialEq for Pending<E> {
    fn eq(&self, other: &Self) -> bool {
        self.seq == other.seq
    }
}

impl<E> Eq for Pending<E> {}

impl<E> Hash for Pending<E> {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.seq.hash(state);
    }
}

impl<E> Borrow<u64> for Pending<E> {
    fn borrow(&self) -> &u64 {
        &self.seq
    }
}

/// Heap priority: the heap is a max-heap, so the smallest
/// `(time, phase, seq)` must compare greatest.
type Priority = Reverse<(SimTime, Phase, u64)>;

/// A deterministic discrete-event queue with cancellation.
///
/// Events pop in ascending `(time, phase, insertion sequence)` order, see
/// the crate documentation's *Event ordering guarantees*. The queue keeps a
/// current time, [`now`](Self::now), which is the time of the last popped
/// event; scheduling before it is an error.
///
/// ```
/// use sim_core::{EventQueue, Phase, SimDuration, SimTime};
///
/// let mut q = EventQueue::new();
/// q.schedule(SimTime::from_nanos(20), Phase(0), "late").unwrap();
/// q.schedule_in(SimDuration::from_nanos(10), Phase(0), "early").unwrap();
/// assert_eq!(q.pop().unwrap().event, "early");
/// assert_eq!(q.now(), SimTime::from_nanos(10));
/// assert!(q.schedule(SimTime::from_nanos(5), Phase(0), "past").is_err());
/// ```
#[derive(Clone)]
pub struct EventQueue<E> {
    heap: PriorityQueue<Pending<E>, Priority, SeqBuildHasher>,
    now: SimTime,
    next_seq: u64,
}

impl<E> EventQueue<E> {
    /// An empty queue at [`SimTime::ZERO`].
    pub fn new() -> Self {
        Self::with_capacity(0)
    }

    /// An empty queue at [`SimTime::ZERO`] with room for `n` pending events
    /// before it reallocates.
    pub fn with_capacity(n: usize) -> Self {
        EventQueue {
            heap: PriorityQueue::with_capacity_and_hasher(n, SeqBuildHasher::default()),
            now: SimTime::ZERO,
            next_seq: 0,
        }
    }

    /// The time of the last popped event; [`SimTime::ZERO`] before the first
    /// pop.
    pub fn now(&self) -> SimTime {
        self.now
    }

    /// Schedules `event` at `time` in `phase` and returns its key.
    ///
    /// `time` may equal [`now`](Self::now): the event then pops after every
    /// pending event at the same instant with a lower phase, or with the same
    /// phase and scheduled earlier.
    ///
    /// # Errors
    ///
    /// [`ScheduleError::InPast`] if `time < now()`; the event is dropped.
    pub fn schedule(
        &mut self,
        time: SimTime,
        phase: Phase,
        event: E,
    ) -> Result<EventKey, ScheduleError> {
        if time < self.now {
            return Err(ScheduleError::InPast {
                now: self.now,
                requested: time,
            });
        }
        let seq = self.next_seq;
        // 2^64 insertions cannot happen in practice (centuries at 10^9 per
        // second), so running out of keys is a plain bug-level panic.
        self.next_seq = seq.checked_add(1).expect("EventQueue ran out of keys");
        self.heap
            .push(Pending { seq, event }, Reverse((time, phase, seq)));
        Ok(EventKey(seq))
    }

    /// Schedules `event` at `now() + delay` in `phase` and returns its key.
    ///
    /// # Errors
    ///
    /// [`ScheduleError::Overflow`] if `now() + delay` is not representable;
    /// the event is dropped.
    pub fn schedule_in(
        &mut self,
        delay: SimDuration,
        phase: Phase,
        event: E,
    ) -> Result<EventKey, ScheduleError> {
        let time = self.now.checked_add(delay).ok_or(ScheduleError::Overflow)?;
        self.schedule(time, phase, event)
    }

    /// Cancels the pending event `key` and returns its payload, or `None` if
    /// it already popped or was cancelled (or was never scheduled by this
    /// queue).
    pub fn cancel(&mut self, key: EventKey) -> Option<E> {
        self.heap.remove(&key.0).map(|(pending, _)| pending.event)
    }

    /// Whether the event `key` is still pending.
    pub fn contains(&self, key: EventKey) -> bool {
        self.heap.contains(&key.0)
    }

    /// Removes and returns the next event, advancing [`now`](Self::now) to
    /// its time; `None` if no event is pending.
    pub fn pop(&mut self) -> Option<Scheduled<E>> {
        let (pending, Reverse((time, phase, seq))) = self.heap.pop()?;
        debug_assert!(time >= self.now, "event queue went back in time");
        debug_assert_eq!(pending.seq, seq);
        self.now = time;
        Some(Scheduled {
            time,
            phase,
            key: EventKey(seq),
            event: pending.event,
        })
    }

    /// Pops the next event only if its time is at or before `horizon`, e.g.
    /// to run a simulation up to the end of a time step.
    pub fn pop_at_or_before(&mut self, horizon: SimTime) -> Option<Scheduled<E>> {
        match self.peek() {
            Some((time, _, _)) if time <= horizon => self.pop(),
            _ => None,
        }
    }

    /// The time, phase and key of the next event, without removing it.
    pub fn peek(&self) -> Option<(SimTime, Phase, EventKey)> {
        self.heap
            .peek()
            .map(|(_, &Reverse((time, phase, seq)))| (time, phase, EventKey(seq)))
    }

    /// The number of pending events.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// Whether no event is pending.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }

    /// Drops every pending event.
    ///
    /// [`now`](Self::now) is kept, and keys keep counting up, so keys issued
    /// before the call never match events scheduled after it.
    pub fn clear(&mut self) {
        self.heap.clear();
    }
}

impl<E> Default for EventQueue<E> {
    fn default() -> Self {
        Self::new()
    }
}

impl<E> fmt::Debug for EventQueue<E> {
    /// A summary (current time, pending count, next key, next event); the
    /// payloads are not printed.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EventQueue")
            .field("now", &self.now)
            .field("pending", &self.len())
            .field("next_sequence", &self.next_seq)
            .field("next", &self.peek())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(ns: u64) -> SimTime {
        SimTime::from_nanos(ns)
    }

    fn drain<E>(q: &mut EventQueue<E>) -> Vec<E> {
        std::iter::from_fn(|| q.pop().map(|s| s.event)).collect()
    }

    #[test]
    fn orders_by_time_then_phase() {
        let mut q = EventQueue::new();
        q.schedule(t(10), Phase(2), "t10-p2").unwrap();
        q.schedule(t(10), Phase(0), "t10-p0").unwrap();
        q.schedule(t(5), Phase(9), "t5-p9").unwrap();
        q.schedule(t(10), Phase(1), "t10-p1").unwrap();
        q.schedule(t(20), Phase(0), "t20-p0").unwrap();
        assert_eq!(
            drain(&mut q),
            ["t5-p9", "t10-p0", "t10-p1", "t10-p2", "t20-p0"]
        );
    }

    #[test]
    fn fifo_at_equal_time_and_phase() {
        let mut q = EventQueue::new();
        for i in 0..100 {
            // Interleave another phase to make sure it does not disturb FIFO.
            q.schedule(t(7), Phase(1), i).unwrap();
            q.schedule(t(7), Phase(3), 1000 + i).unwrap();
        }
        let got = drain(&mut q);
        let expected: Vec<i32> = (0..100).chain(1000..1100).collect();
        assert_eq!(got, expected);
    }

    #[test]
    fn popped_event_carries_its_schedule() {
        let mut q = EventQueue::new();
        let k = q.schedule(t(3), Phase(4), 'x').unwrap();
        assert_eq!(
            q.pop(),
            Some(Scheduled {
                time: t(3),
                phase: Phase(4),
                key: k,
                event: 'x'
            })
        );
        assert_eq!(q.pop(), None);
    }

    #[test]
    fn keys_are_insertion_sequence_numbers() {
        let mut q = EventQueue::new();
        let a = q.schedule(t(9), Phase(0), ()).unwrap();
        let b = q.schedule(t(1), Phase(0), ()).unwrap();
        assert_eq!((a.sequence(), b.sequence()), (0, 1));
        q.clear();
        let c = q.schedule(t(1), Phase(0), ()).unwrap();
        assert_eq!(c.sequence(), 2, "keys are not reused after clear");
    }

    #[test]
    fn scheduling_in_the_past_is_an_error() {
        let mut q = EventQueue::new();
        q.schedule(t(100), Phase(0), 1).unwrap();
        assert_eq!(q.pop().unwrap().time, t(100));
        assert_eq!(
            q.schedule(t(99), Phase(0), 2),
            Err(ScheduleError::InPast {
                now: t(100),
                requested: t(99)
            })
        );
        assert!(q.is_empty(), "a rejected event is not queued");
        // Exactly now is allowed, in any phase.
        q.schedule(t(100), Phase(0), 3).unwrap();
        assert_eq!(q.pop().unwrap().event, 3);
        let msg = ScheduleError::InPast {
            now: t(100),
            requested: t(99),
        }
        .to_string();
        assert!(
            msg.contains("0.000000099s") && msg.contains("0.0000001s"),
            "{msg}"
        );
    }

    #[test]
    fn schedule_in_is_relative_to_now_and_checks_overflow() {
        let mut q = EventQueue::new();
        q.schedule_in(SimDuration::from_nanos(50), Phase(0), 'a')
            .unwrap();
        q.pop().unwrap();
        q.schedule_in(SimDuration::from_nanos(25), Phase(0), 'b')
            .unwrap();
        q.schedule_in(SimDuration::ZERO, Phase(0), 'c').unwrap();
        assert_eq!(q.peek().map(|(time, _, _)| time), Some(t(50)));
        assert_eq!(q.pop().unwrap().event, 'c');
        let b = q.pop().unwrap();
        assert_eq!((b.time, b.event), (t(75), 'b'));
        assert_eq!(
            q.schedule_in(SimDuration::MAX, Phase(0), 'd'),
            Err(ScheduleError::Overflow)
        );
    }

    #[test]
    fn cancel_returns_payload_and_event_never_pops() {
        let mut q = EventQueue::new();
        let a = q.schedule(t(1), Phase(0), "a").unwrap();
        let b = q.schedule(t(2), Phase(0), "b").unwrap();
        let c = q.schedule(t(3), Phase(0), "c").unwrap();
        assert!(q.contains(b));
        assert_eq!(q.cancel(b), Some("b"));
        assert!(!q.contains(b));
        assert_eq!(q.cancel(b), None, "cancel twice");
        assert_eq!(q.len(), 2);
        assert_eq!(drain(&mut q), ["a", "c"]);
        assert_eq!(q.cancel(a), None, "already popped");
        assert_eq!(q.cancel(c), None, "already popped");
    }

    #[test]
    fn cancel_the_head_updates_peek() {
        let mut q = EventQueue::new();
        let a = q.schedule(t(1), Phase(0), "a").unwrap();
        let b = q.schedule(t(1), Phase(1), "b").unwrap();
        assert_eq!(q.peek(), Some((t(1), Phase(0), a)));
        q.cancel(a);
        assert_eq!(q.peek(), Some((t(1), Phase(1), b)));
    }

    #[test]
    fn now_advances_with_pops_only() {
        let mut q = EventQueue::new();
        assert_eq!(q.now(), SimTime::ZERO);
        q.schedule(t(30), Phase(0), ()).unwrap();
        q.schedule(t(10), Phase(0), ()).unwrap();
        assert_eq!(q.now(), SimTime::ZERO, "scheduling does not move time");
        q.pop();
        assert_eq!(q.now(), t(10));
        q.pop();
        assert_eq!(q.now(), t(30));
        assert!(q.pop().is_none());
        assert_eq!(q.now(), t(30), "popping an empty queue keeps time");
    }

    #[test]
    fn pop_at_or_before_respects_the_horizon() {
        let mut q = EventQueue::new();
        q.schedule(t(10), Phase(0), 1).unwrap();
        q.schedule(t(20), Phase(0), 2).unwrap();
        assert_eq!(q.pop_at_or_before(t(9)), None);
        assert_eq!(q.pop_at_or_before(t(10)).map(|s| s.event), Some(1));
        assert_eq!(q.pop_at_or_before(t(15)), None);
        assert_eq!(q.now(), t(10));
        assert_eq!(q.len(), 1);
    }

    #[test]
    fn len_clear_default_and_debug() {
        let mut q: EventQueue<u8> = EventQueue::default();
        assert!(q.is_empty());
        for i in 0..10 {
            q.schedule(t(u64::from(i)), Phase(0), i).unwrap();
        }
        assert_eq!(q.len(), 10);
        q.pop();
        q.clear();
        assert!(q.is_empty());
        assert_eq!(q.peek(), None);
        assert_eq!(q.now(), t(0));
        let dbg = format!("{q:?}");
        assert!(
            dbg.contains("pending: 0") && dbg.contains("next_sequence: 10"),
            "{dbg}"
        );

        let q2: EventQueue<u8> = EventQueue::with_capacity(64);
        assert!(q2.is_empty());
    }

    #[test]
    fn clone_is_an_independent_snapshot() {
        let mut q = EventQueue::new();
        for i in 0..20u64 {
            q.schedule(t(i % 5), Phase((i % 3) as u8), i).unwrap();
        }
        q.pop();
        let mut snapshot = q.clone();
        let k = q.schedule(t(4), Phase(0), 99).unwrap();
        assert!(!snapshot.contains(k));
        q.cancel(k);
        assert_eq!(drain(&mut q), drain(&mut snapshot));
    }

    #[test]
    fn hasher_is_deterministic_and_spreads_sequential_keys() {
        use std::hash::BuildHasher;
        let bh = SeqBuildHasher::default();
        assert_eq!(
            bh.hash_one(12345u64),
            SeqBuildHasher::default().hash_one(12345u64)
        );
        // Top 7 bits (hashbrown's control byte) vary across sequential keys.
        let tops: std::collections::BTreeSet<u64> =
            (0..1000u64).map(|k| bh.hash_one(k) >> 57).collect();
        assert!(
            tops.len() > 100,
            "only {} distinct control bytes",
            tops.len()
        );
        // A `Pending` hashes exactly like the `u64` it borrows as.
        let p = Pending {
            seq: 77,
            event: "x",
        };
        assert_eq!(bh.hash_one(&p), bh.hash_one(77u64));
    }
}
