//! MOBIL lane changing (Kesting, Treiber, Helbing 2007, "General lane-changing model
//! MOBIL for car-following models", Transp. Res. Rec. 1999), asymmetric (keep-right,
//! European) form, docs/model.md, *Ring road*.
//!
//! Notation of the paper: `c` the deciding vehicle, `o` its old follower, `n` its new
//! follower in the target lane; `a` accelerations now, `ã` after the change, each from the
//! vehicle's own car-following law (ACC law for ACC vehicles, EIDM's
//! `lane_change_acceleration` for humans).
//!
//! - **Safety** (both directions): `ã_n ≥ −b_safe`, and bumper gaps of at least
//!   `min_gap_m` to the new leader and from the new follower. Added to the paper's
//!   criterion: the changer's own `ã_c ≥ −b_safe`. Without it the asymmetric rule accepts
//!   a move behind a much slower left leader whenever the politeness term is positive
//!   (`a_c^eur = ã_c` cancels the changer's own loss), which led to rear-end collisions.
//!   Also added: each gap must exceed `min_gap_m` by the closing speed times
//!   [`MobilParams::closing_time_s`] (ACC vehicles brake through a 0.5 s lag; a 2 m gap
//!   closing at 3 m/s behind a braking platoon tail collided).
//! - **To the left** (overtaking): `ã_c − a_c^eur + p·(ã_n − a_n) > Δa_th + Δa_bias`.
//! - **To the right** (keep right): `ã_c^eur − a_c + p·(ã_o − a_o) > Δa_th − Δa_bias`.
//! - **No passing on the right** (`a^eur`): the acceleration a vehicle would have on the
//!   right lane is capped by the one it would have behind the slower left-lane leader:
//!   for a left change `a_c^eur = min(a_c, ã_c)` when the left leader is slower than `c`;
//!   for a right change `ã_c^eur = min(ã_c, a_c)` when the current (then left) leader is
//!   slower. Human drivers also obey the rule in their car-following of every step
//!   ([`MobilParams::no_passing_right`], SUMO LC2013's default): above 60 km/h a human does
//!   not get faster than a slower leader on the lane to its left once it comes close.
//!   ACC vehicles and platoons are not capped (SUMO's Plexe car-following model does not
//!   take lane-change speed advice).
//!
//! Only the follower in the lane the vehicle enters counts in the left rule and only the
//! old follower in the right rule, as in the paper's asymmetric model.

use serde::{Deserialize, Serialize};
use sim_core::error::{finite, non_negative, positive};
use sim_core::FieldError;
use vehicles::RadarTarget;

pub use super::Direction;
use super::{Decision, LaneChangeModel, Schedule, Situation};

/// MOBIL parameters (defaults docs/model.md, *Ring road*).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MobilParams {
    /// Politeness p [-]. Default 0.5.
    pub politeness: f64,
    /// Switching threshold Δa_th [m/s²]. Default 0.1.
    pub threshold: f64,
    /// Keep-right bias Δa_bias [m/s²]. Default 0.3.
    pub keep_right_bias: f64,
    /// Maximum safe deceleration imposed on the new follower b_safe [m/s²]. Default 4.
    pub safe_decel: f64,
    /// Minimum bumper gap ahead of and behind the vehicle after a change \[m\]. Default 2.
    pub min_gap_m: f64,
    /// Closing-speed margin \[s\]: a gap after the change must also exceed
    /// `min_gap_m + closing_time_s · max(0, v_rear − v_front)`, so the rear vehicle does
    /// not close below the minimum gap within this time at the current speed difference
    /// (added to the paper: ACC and platoon vehicles react through a 0.5 s actuation lag,
    /// humans through their action points). Default 1.
    pub closing_time_s: f64,
    /// Evaluation period per vehicle \[s\] (each vehicle with its own seeded phase). Default
    /// 0.5.
    pub period_s: f64,
    /// No passing on the right in the car-following of every step (SUMO LC2013 with its
    /// default `lcOvertakeRight = 0`): a human driver faster than
    /// [`NO_PASSING_RIGHT_MIN_SPEED`] also keeps behind the leader on the lane to its left
    /// when that leader is slower (see [`vehicles::Eidm::desired_acceleration_advised`]).
    /// Default true. Only with more than one lane.
    pub no_passing_right: bool,
}

/// Below this speed traffic counts as congested and passing on the right is allowed
/// (SUMO `MSVehicle::congested`, 60 km/h; Kesting et al. 2007's `v_crit`) [m/s].
pub const NO_PASSING_RIGHT_MIN_SPEED: f64 = 60.0 / 3.6;

impl Default for MobilParams {
    fn default() -> Self {
        Self {
            politeness: 0.5,
            threshold: 0.1,
            keep_right_bias: 0.3,
            safe_decel: 4.0,
            min_gap_m: 2.0,
            closing_time_s: 1.0,
            period_s: 0.5,
            no_passing_right: true,
        }
    }
}

impl MobilParams {
    /// Checks every field; errors name the field (`politeness`).
    pub fn validate(&self) -> Result<(), FieldError> {
        non_negative("politeness", self.politeness)?;
        non_negative("threshold", self.threshold)?;
        finite("keep_right_bias", self.keep_right_bias)?;
        non_negative("safe_decel", self.safe_decel)?;
        non_negative("min_gap_m", self.min_gap_m)?;
        non_negative("closing_time_s", self.closing_time_s)?;
        positive("period_s", self.period_s)
    }
}

/// The accelerations and gaps of one candidate change [m/s², m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Direction.
    pub direction: Direction,
    /// `a_c`: own acceleration in the current lane.
    pub own_now: f64,
    /// `ã_c`: own acceleration behind the new leader.
    pub own_after: f64,
    /// The slower-left-leader cap (`a^eur`) applies: the leader of the lane to the left of
    /// where `c` would be is slower than `c`.
    pub left_leader_slower: bool,
    /// `a_n`: new follower's acceleration now (0 when there is none).
    pub new_follower_now: f64,
    /// `ã_n`: new follower's acceleration behind `c` (0 when there is none).
    pub new_follower_after: f64,
    /// `a_o`: old follower's acceleration behind `c` (0 when there is none).
    pub old_follower_now: f64,
    /// `ã_o`: old follower's acceleration behind `c`'s current leader (0 when none).
    pub old_follower_after: f64,
    /// Bumper gap to the new leader (∞ when none).
    pub gap_ahead: f64,
    /// Bumper gap of the new follower to `c` (∞ when none).
    pub gap_behind: f64,
    /// Closing speed on the gap ahead, `v_c − v_leader` [m/s] (0 when none).
    pub closing_ahead: f64,
    /// Closing speed on the gap behind, `v_follower − v_c` [m/s] (0 when none).
    pub closing_behind: f64,
}

impl Candidate {
    /// Whether the change is safe: each gap ≥ `min_gap_m + closing_time_s·max(0, closing)`,
    /// `ã_n ≥ −b_safe`, `ã_c ≥ −b_safe`.
    pub fn is_safe(&self, p: &MobilParams) -> bool {
        self.gap_ahead >= p.min_gap_m + p.closing_time_s * self.closing_ahead.max(0.0)
            && self.gap_behind >= p.min_gap_m + p.closing_time_s * self.closing_behind.max(0.0)
            && self.new_follower_after >= -p.safe_decel
            && self.own_after >= -p.safe_decel
    }

    /// The incentive minus its threshold (> 0: change). Does not include safety.
    pub fn margin(&self, p: &MobilParams) -> f64 {
        match self.direction {
            Direction::Left => {
                let own_now = if self.left_leader_slower {
                    self.own_now.min(self.own_after)
                } else {
                    self.own_now
                };
                self.own_after - own_now
                    + p.politeness * (self.new_follower_after - self.new_follower_now)
                    - (p.threshold + p.keep_right_bias)
            }
            Direction::Right => {
                let own_after = if self.left_leader_slower {
                    self.own_after.min(self.own_now)
                } else {
                    self.own_after
                };
                own_after - self.own_now
                    + p.politeness * (self.old_follower_after - self.old_follower_now)
                    - (p.threshold - p.keep_right_bias)
            }
        }
    }

    /// Safe and worth it: the margin when the change should be made.
    pub fn decide(&self, p: &MobilParams) -> Option<f64> {
        let m = self.margin(p);
        (self.is_safe(p) && m > 0.0 && m.is_finite()).then_some(m)
    }
}

/// MOBIL as a [`LaneChangeModel`]: every vehicle not in a platoon evaluates both sides
/// every [`MobilParams::period_s`] and takes the safe change with the larger margin (left
/// on a tie); human drivers above [`NO_PASSING_RIGHT_MIN_SPEED`] keep behind a slower left
/// leader ([`MobilParams::no_passing_right`]). Stateless between evaluations.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mobil {
    /// Parameters.
    pub params: MobilParams,
}

impl Mobil {
    /// MOBIL with `params`.
    pub fn new(params: MobilParams) -> Self {
        Self { params }
    }

    /// The candidate change towards `direction`, if that side is offered.
    pub fn candidate(&self, s: &Situation<'_>, direction: Direction) -> Option<Candidate> {
        let t = s.side(direction)?;
        let (me, v, follow) = (s.vehicle, s.speed, s.follow);
        let seen_slower = |n: &super::Neighbour| n.gap <= s.radar_range_m && n.speed < v;
        let cur_leader = s.leader.map(|n| n.id);
        let new_leader = t.leader.map(|n| n.id);
        let (old_follower_now, old_follower_after) = match s.follower {
            Some(o) => (
                follow.behind(o.id, Some(me)),
                follow.behind(o.id, cur_leader),
            ),
            None => (0.0, 0.0),
        };
        let (new_follower_now, new_follower_after) = match t.follower {
            Some(f) => (
                follow.behind(f.id, new_leader),
                follow.behind(f.id, Some(me)),
            ),
            None => (0.0, 0.0),
        };
        Some(Candidate {
            direction,
            own_now: follow.behind(me, cur_leader),
            own_after: follow.behind(me, new_leader),
            left_leader_slower: match direction {
                Direction::Left => t.leader.as_ref().is_some_and(seen_slower),
                Direction::Right => s.leader.as_ref().is_some_and(seen_slower),
            },
            new_follower_now,
            new_follower_after,
            old_follower_now,
            old_follower_after,
            gap_ahead: t.leader.map_or(f64::INFINITY, |n| n.gap),
            gap_behind: t.follower.map_or(f64::INFINITY, |n| n.gap),
            closing_ahead: t.leader.map_or(0.0, |n| v - n.speed),
            closing_behind: t.follower.map_or(0.0, |n| n.speed - v),
        })
    }
}

impl LaneChangeModel for Mobil {
    fn schedule(&self) -> Schedule {
        Schedule::Periodic {
            period_s: self.params.period_s,
        }
    }

    fn decide(&mut self, s: &Situation<'_>) -> Decision {
        let mut best: Option<(f64, Direction)> = None;
        for direction in [Direction::Left, Direction::Right] {
            let Some(c) = self.candidate(s, direction) else {
                continue;
            };
            if let Some(margin) = c.decide(&self.params) {
                if best.is_none_or(|(b, _)| margin > b) {
                    best = Some((margin, direction));
                }
            }
        }
        best.map_or(Decision::Stay, |(_, d)| Decision::Change(d))
    }

    fn advises(&self) -> bool {
        self.params.no_passing_right
    }

    fn advice(&self, speed: f64, left_leader: Option<RadarTarget>) -> Option<RadarTarget> {
        left_leader.filter(|t| speed >= NO_PASSING_RIGHT_MIN_SPEED && t.speed < speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base(direction: Direction) -> Candidate {
        Candidate {
            direction,
            own_now: 0.0,
            own_after: 0.0,
            left_leader_slower: false,
            new_follower_now: 0.0,
            new_follower_after: 0.0,
            old_follower_now: 0.0,
            old_follower_after: 0.0,
            gap_ahead: f64::INFINITY,
            gap_behind: f64::INFINITY,
            closing_ahead: 0.0,
            closing_behind: 0.0,
        }
    }

    #[test]
    fn keep_right_when_indifferent_overtake_only_with_gain() {
        let p = MobilParams::default();
        // equal accelerations: go right (threshold − bias < 0), stay out of the left lane
        assert!(base(Direction::Right).decide(&p).is_some());
        assert!(base(Direction::Left).decide(&p).is_none());
        let c = Candidate {
            own_now: -0.5,
            ..base(Direction::Left)
        };
        assert!(c.decide(&p).is_some());
    }

    #[test]
    fn unsafe_changes_are_refused() {
        let p = MobilParams::default();
        let c = Candidate {
            own_now: -2.0,
            gap_behind: 1.9,
            ..base(Direction::Left)
        };
        assert!(c.decide(&p).is_none());
        let c = Candidate {
            own_now: -2.0,
            new_follower_after: -4.1,
            ..base(Direction::Left)
        };
        assert!(c.decide(&p).is_none());
        // regression: behind a much slower left leader the politeness gain alone must not
        // pull the vehicle over (it collided in the D = 60 EIDM ring)
        let c = Candidate {
            own_now: 0.0,
            own_after: -30.0,
            left_leader_slower: true,
            new_follower_now: -3.0,
            new_follower_after: 0.0,
            ..base(Direction::Left)
        };
        assert!(c.margin(&p) > 0.0 && c.decide(&p).is_none());
    }

    #[test]
    fn no_gain_from_passing_on_the_right() {
        let p = MobilParams::default();
        // behind a slow left leader, moving right would be a gain of 1 m/s², capped to 0
        let c = Candidate {
            own_now: -1.0,
            own_after: 0.5,
            left_leader_slower: true,
            ..base(Direction::Right)
        };
        assert!((c.margin(&p) - 0.2).abs() < 1e-12, "{}", c.margin(&p));
    }
}
