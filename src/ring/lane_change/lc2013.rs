//! Lane changes as SUMO's default lane-change model makes them on a junction-free ring: a
//! reading of SUMO 1.28's LC2013 (`src/microsim/lcmodels/MSLCM_LC2013.cpp`, function
//! `_wantsChange` and `anticipateFollowSpeed`), described in `docs/model.md`, *Ring road*.
//! On a ring every lane continues, so LC2013's strategic and cooperative changes never
//! trigger; what is left is the speed gain, keep right and no passing on the right.
//!
//! Notation: `v` the vehicle's speed, `v_max` its desired speed, `Δt` the evaluation period
//! ([`Lc2013Params::period_s`] rounded to whole steps), gaps are bumper gaps; SUMO hands the
//! model gaps net of the vehicle's own standstill gap (`minGap`: 2.5 m for humans, 0 for
//! automated vehicles), and so does this file.
//!
//! - **Order** ([`Schedule::Sweep`]): after the motion update, front-most vehicle first;
//!   right examined first, left only if no right change was made.
//! - **Anticipated lane speed** (`anticipateFollowSpeed`): `min(v_max, V_safe(g, v_L))`
//!   behind the lane's leader (none within radar range: `v_max`), or, when the leader of
//!   the current or the examined lane is accelerating, the car-following model's speed
//!   after one step from `v + a_max·(1 − dt)` (SUMO's `maxSpeed1s`) for both lanes.
//!   `V_safe`: SUMO's generic stopping-distance form (`MSCFModel::maximumSafeFollowSpeed`
//!   on insertion), in the Euler update SUMO's EIDM ring runs for humans
//!   ([`euler_stopping_safe_speed`]: SUMO's EIDM does not replace it, as measured there)
//!   and in the ballistic update of the ACC ring for automated vehicles
//!   ([`stopping_safe_speed`]). Relative gain
//!   `r = (v_tgt − v_cur)/max(v_tgt, 10 m/s)` (`RELGAIN_NORMALIZATION_MIN_SPEED`).
//! - **Speed gain**: `P_L` decays by `0.5^Δt` when the current lane is faster, by `0.8^Δt`
//!   when both are equal, else grows by `Δt·r`; left is wanted when `P_L > 0.2` and
//!   `r > 0.001` ([`RELGAIN_EPS`]; or the overtaking impulse fired). `P_R` decays by `0.5^Δt` when the current lane is
//!   more than 5 km/h faster, else grows by `Δt·r`; right is wanted when `P_R > 2`.
//! - **Keep right** (the `myKeepRightProbability` update): in that second right branch
//!   `K ← K − Δt·2·(T_free/T_acc)/5`, right wanted when `K < −2`, with
//!   `T_acc = 7·(v_max/v_limit)·max(1, v)` and `T_free` the time the vehicle could drive
//!   at `v_max` on the right lane: the free distance `d` (the look-ahead less the brake
//!   gap at `v_max`) over `v_max`; behind a slower right-lane leader `d` is cut to its gap
//!   less the secure gap at `v_max` and `T_free` to `d/(v_max − v_R)`; above 60 km/h, behind
//!   an own leader whose desired speed is below `v_max` (moving right would pass it), `d`
//!   is cut further to that leader's net gap and `T_free` to `d/(v_max − v_O)` (negative
//!   when that leader is faster than `v_max`, which raises `K`).
//! - **No passing on the right** (`avoidOvertakeRight`, LC2013's "VARIANT_20"): above
//!   60 km/h, with a leader `N` on the lane to the left and
//!   `ΔV = max(v_max − v_max,N, v − v_N) > 0`, the vehicle's next speed is capped by its
//!   follow speed behind `N` if reaching it needs at most `b` (else by
//!   `max(v − b·Δt, v_N − 10 km/h)`; `canOvertakeRight`), raised to `v_N` while
//!   `P_L < 0.2`; the cap also caps `v_cur` in the left comparison. If the follow
//!   speed at the gap `g_N − 8·ΔV` is below the cap, `P_L` grows by `Δt·ΔV/max(v_max, 10)`
//!   (the overtaking impulse). The cap is not applied while the vehicle wants right.
//! - **Safety**: the gap to the new leader must be at least the vehicle's own secure gap
//!   and the gap of the new follower at least that follower's
//!   ([`CarFollowing::secure_gap`](super::CarFollowing::secure_gap): [`eidm_secure_gap`] for humans, Plexe's
//!   `0.8·(s0 + H·v)` = [`AUTOMATED_SECURE_GAP_FACTOR`] × the ACC equilibrium gap for ACC
//!   vehicles, the same factor × their law's equilibrium gap for platoon members). A
//!   blocked wish keeps its accumulators.
//! - **After a change** `P_L = P_R = K = 0` and the speed cap is dropped.
//!
//! Left out, because they cannot trigger on the ring or are not in the reading above:
//! SUMO's "tie-breaker" increment of the speed gain behind a slow leader in the keep-right
//! branch, the `neighDist/v > 20 s` condition (always true with the ring's look-ahead), and
//! `speedGainLookahead` (0 by default).

use std::cell::Cell;

use serde::{Deserialize, Serialize};
use sim_core::error::{ensure, non_negative, positive};
use sim_core::{FieldError, VehicleId};
use vehicles::{EidmParams, RadarTarget};

use super::{Decision, Direction, LaneChangeModel, Neighbour, Schedule, Situation, TargetLane};

/// km/h → m/s.
const KMH: f64 = 1.0 / 3.6;

/// Floor of the speed a relative gain is normalised by (SUMO LC2013
/// `RELGAIN_NORMALIZATION_MIN_SPEED`) [m/s].
pub const RELGAIN_MIN_SPEED: f64 = 10.0;

/// A relative gain must exceed this for a left change (SUMO `NUMERICAL_EPS` in LC2013's
/// left speed-gain request) [-].
pub const RELGAIN_EPS: f64 = 0.001;

/// Factor on an automated vehicle's equilibrium gap that gives its secure gap (Plexe's CC
/// model, `MSCFModel_CC::getSecureGap`: `0.8·(2 + 1.2·v)` in ACC mode) [-].
pub const AUTOMATED_SECURE_GAP_FACTOR: f64 = 0.8;

/// Headway of SUMO's generic safe follow speed and brake gap for automated vehicles (the
/// vehicle type's default `tau`) \[s\].
pub const AUTOMATED_HEADWAY_S: f64 = 1.0;

/// LC2013 parameters (defaults: SUMO 1.28's, see `docs/model.md`, *Ring road*).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Lc2013Params {
    /// Threshold of the left speed-gain accumulator `P_L` (SUMO `0.2/lcSpeedGain`) [-].
    /// Default 0.2.
    pub speed_gain_threshold: f64,
    /// Threshold of the right speed-gain accumulator `P_R` and of the keep-right
    /// accumulator `K` (SUMO `0.2/lcSpeedGainRight/lcSpeedGain`) [-]. Default 2.
    pub right_threshold: f64,
    /// Decay of `P_L`, `P_R` per second while the current lane is faster [-]. Default 0.5.
    pub decay_slower: f64,
    /// Decay of `P_L` per second while both lanes are equally fast [-]. Default 0.8.
    pub decay_equal: f64,
    /// The current lane counts as faster than the right one only by more than this
    /// [km/h]. Default 5.
    pub right_discount_kmh: f64,
    /// Keep-right time (SUMO `KEEP_RIGHT_TIME`): with a free right lane, `K` reaches its
    /// threshold after this time times `T_acc/T_free` \[s\]. Default 5.
    pub keep_right_time_s: f64,
    /// Factor of the keep-right acceptance time `T_acc = factor·(v_max/v_limit)·max(1, v)`
    /// (SUMO's legacy `lcKeepRightAcceptanceTime = -1`) [s per m/s]. Default 7.
    pub acceptance_factor: f64,
    /// The road's speed limit `v_limit` [km/h] (the SUMO ring realises the speed classes as
    /// speed factors on a 100 km/h road). Default 100.
    pub speed_limit_kmh: f64,
    /// How far ahead a driver sees the right lane continue (SUMO's best-lanes look-ahead:
    /// the four 2.5 km edges of the SUMO ring) \[m\]. Default 10 000.
    pub look_ahead_m: f64,
    /// Above this speed a vehicle does not pass on the right (SUMO
    /// `MSVehicle::congested`) [km/h]. Default 60.
    pub no_passing_right_kmh: f64,
    /// How far below the left leader's speed the capped speed may fall once an overtaking
    /// wish has built up (SUMO `HELP_OVERTAKE`) [km/h]. Default 10.
    pub stay_behind_kmh: f64,
    /// Horizon of the overtaking impulse: it fires when the vehicle would have to brake
    /// behind the left leader after closing in at ΔV for this long (SUMO literal 8) \[s\].
    /// Default 8.
    pub impulse_horizon_s: f64,
    /// Evaluation period Δt \[s\]; rounded to whole steps, at least one step (SUMO
    /// evaluates every action step). Default 0.1.
    pub period_s: f64,
}

impl Default for Lc2013Params {
    fn default() -> Self {
        Self {
            speed_gain_threshold: 0.2,
            right_threshold: 2.0,
            decay_slower: 0.5,
            decay_equal: 0.8,
            right_discount_kmh: 5.0,
            keep_right_time_s: 5.0,
            acceptance_factor: 7.0,
            speed_limit_kmh: 100.0,
            look_ahead_m: 10_000.0,
            no_passing_right_kmh: 60.0,
            stay_behind_kmh: 10.0,
            impulse_horizon_s: 8.0,
            period_s: 0.1,
        }
    }
}

impl Lc2013Params {
    /// Checks every field; errors name the field (`speed_gain_threshold`).
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("speed_gain_threshold", self.speed_gain_threshold)?;
        positive("right_threshold", self.right_threshold)?;
        let fraction = |field, v: f64| ensure((0.0..=1.0).contains(&v), field, v, "in [0, 1]");
        fraction("decay_slower", self.decay_slower)?;
        fraction("decay_equal", self.decay_equal)?;
        non_negative("right_discount_kmh", self.right_discount_kmh)?;
        positive("keep_right_time_s", self.keep_right_time_s)?;
        positive("acceptance_factor", self.acceptance_factor)?;
        positive("speed_limit_kmh", self.speed_limit_kmh)?;
        non_negative("look_ahead_m", self.look_ahead_m)?;
        non_negative("no_passing_right_kmh", self.no_passing_right_kmh)?;
        non_negative("stay_behind_kmh", self.stay_behind_kmh)?;
        non_negative("impulse_horizon_s", self.impulse_horizon_s)?;
        positive("period_s", self.period_s)
    }
}

/// EIDM's secure gap net of the standstill gap \[m\] at speed `v` behind a leader at `v_l`
/// [m/s] (SUMO 1.28 `MSCFModel_EIDM::getSecureGap`):
/// `max(0, v·T + v(v − v_l)/(2√(ab)))/√(1 + b/a)`.
pub fn eidm_secure_gap(p: &EidmParams, v: f64, v_l: f64) -> f64 {
    let two_sqrt_ab = 2.0 * (p.accel * p.decel).sqrt();
    (v * p.tau_s + v * (v - v_l) / two_sqrt_ab).max(0.0) / (1.0 + p.decel / p.accel).sqrt()
}

/// Distance [m] a vehicle at `v` [m/s] covers braking at `b` [m/s²] in whole steps of `dt`
/// \[s\] without reaction time (SUMO 1.28 `MSCFModel::brakeGapEuler` with headway 0).
fn euler_brake_gap(v: f64, b: f64, dt: f64) -> f64 {
    let reduction = b * dt;
    let steps = (v / reduction).floor();
    dt * (steps * v - reduction * steps * (steps + 1.0) / 2.0)
}

/// SUMO's generic safe follow speed in its default (Euler) position update [m/s], as
/// LC2013 anticipates a lane for a human driver (SUMO 1.28 `MSCFModel::maximumSafeFollowSpeed`
/// → `maximumSafeStopSpeedEuler`): the highest speed from which the vehicle, after its
/// headway `tau` \[s\] at that speed and then braking by `b·dt` each step of `dt` \[s\], stops
/// within the net gap `g` \[m\] plus the leader's own stopping distance from `v_l` [m/s] at
/// `b` [m/s²] (0 if that distance is negative).
///
/// SUMO's EIDM does not replace this function in 1.28: with `lcSpeedGain = 0.001` (so that
/// the accumulator can be read back), an EIDM driver at 20.0 m/s desiring 30 m/s, 20.30 m
/// behind an EIDM leader at 20.0 m/s with an empty lane to its left, builds its left
/// speed-gain wish at 0.3315 per second, i.e. `r = 1 − v_cur/30` with `v_cur` = 20.055
/// m/s: this function (20.056), not EIDM's own closed form (21.84, `r` = 0.272).
pub fn euler_stopping_safe_speed(g: f64, v_l: f64, b: f64, tau: f64, dt: f64) -> f64 {
    // SUMO's `NUMERICAL_EPS`, taken off the gap so that an exact stop stays behind it
    let gap = g + euler_brake_gap(v_l.max(0.0), b, dt) - 1e-6;
    if gap < 0.0 {
        return 0.0;
    }
    let reduction = b * dt;
    // n whole braking steps after the headway, then the remainder spread over them
    let inner = dt * dt + 4.0 * (dt * (2.0 * gap / reduction - tau) + tau * tau);
    let n = (0.5 - (tau - 0.5 * inner.sqrt()) / dt).floor().max(0.0);
    let covered = 0.5 * n * (n - 1.0) * reduction * dt + n * reduction * tau;
    n * reduction + (gap - covered) / (n * dt + tau)
}

/// SUMO's generic safe follow speed on insertion (`MSCFModel::maximumSafeFollowSpeed` →
/// `maximumSafeStopSpeedBallistic` with `onInsertion`) [m/s]: the speed `v` with
/// `v·τ + v²/(2b) = g + v_l²/(2b)`, deceleration `b` [m/s²] of both vehicles, headway `τ`
/// \[s\], net gap `g` \[m\] (floored at 0).
///
/// Plexe's CC model keeps it in SUMO 1.28 (measured as for
/// [`euler_stopping_safe_speed`]: an ACC vehicle desiring 30 m/s, 26.0 m behind an ACC
/// leader at 20.0 m/s, builds its left wish at 0.2731 per second, i.e. `v_cur` = 21.807
/// m/s; this function gives 21.806).
pub fn stopping_safe_speed(g: f64, v_l: f64, b: f64, tau: f64) -> f64 {
    let reach = g.max(0.0) + v_l * v_l / (2.0 * b);
    -b * tau + ((b * tau) * (b * tau) + 2.0 * b * reach).sqrt()
}

/// A vehicle's car-following limits as LC2013 uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowLimits {
    /// Maximum acceleration [m/s²].
    pub max_accel: f64,
    /// Comfortable deceleration (positive) [m/s²].
    pub decel: f64,
    /// Headway of its brake gap `v·(τ + v/(2b))` \[s\].
    pub headway_s: f64,
    /// Standstill gap (SUMO `minGap`) \[m\].
    pub min_gap: f64,
}

/// The accumulators of one vehicle [-].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Accumulators {
    /// Left speed gain `P_L`.
    pub speed_gain_left: f64,
    /// Right speed gain `P_R`.
    pub speed_gain_right: f64,
    /// Keep right `K` (≤ 0; right wanted below `−right_threshold`).
    pub keep_right: f64,
}

/// One vehicle's state between evaluations.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Memory {
    acc: Accumulators,
    /// The no-passing-right cap of the latest evaluation [m/s].
    cap: Option<f64>,
}

/// LC2013 as a [`LaneChangeModel`] (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Lc2013 {
    /// Parameters.
    pub params: Lc2013Params,
    memory: Vec<Memory>,
    /// The decay factors of the latest evaluation period (the same every evaluation).
    decays: Option<Decays>,
}

/// The decay factors per evaluation, `decay^Δt`, and what they were computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Decays {
    /// Δt \[s\], `decay_slower` and `decay_equal` they are for.
    of: [f64; 3],
    /// `decay_slower^Δt`.
    slower: f64,
    /// `decay_equal^Δt`.
    equal: f64,
}

impl Decays {
    /// The factors for `params` and period `dt` \[s\], reusing `cached` if it is for the same.
    fn of(cached: Option<Self>, params: &Lc2013Params, dt: f64) -> Self {
        let of = [dt, params.decay_slower, params.decay_equal];
        match cached {
            Some(d) if d.of.map(f64::to_bits) == of.map(f64::to_bits) => d,
            _ => Self {
                of,
                slower: params.decay_slower.powf(dt),
                equal: params.decay_equal.powf(dt),
            },
        }
    }
}

impl Lc2013 {
    /// LC2013 with `params`, sized by [`LaneChangeModel::start`].
    pub fn new(params: Lc2013Params) -> Self {
        Self {
            params,
            memory: Vec::new(),
            decays: None,
        }
    }

    /// The accumulators of `vehicle` (zero before its first evaluation).
    pub fn accumulators(&self, vehicle: VehicleId) -> Accumulators {
        self.memory
            .get(vehicle.index())
            .map(|m| m.acc)
            .unwrap_or_default()
    }
}

/// One evaluation of one vehicle.
struct Evaluation<'s, 'a> {
    s: &'s Situation<'a>,
    p: &'s Lc2013Params,
    /// Δt \[s\].
    dt: f64,
    v: f64,
    v_max: f64,
    limits: FollowLimits,
    decays: Decays,
    /// The anticipated speeds behind the own lane's, the right lane's and the left lane's
    /// leaders when one of them accelerates, once computed (the right and the left
    /// examination share them).
    accelerating_speeds: Cell<Option<[f64; 3]>>,
}

impl Evaluation<'_, '_> {
    /// A neighbour if car-following sees it (within radar range).
    fn seen<'n>(&self, n: Option<&'n Neighbour>) -> Option<&'n Neighbour> {
        n.filter(|n| n.gap <= self.s.radar_range_m)
    }

    fn accelerating(&self, target: &TargetLane) -> bool {
        [self.s.leader.as_ref(), target.leader.as_ref()]
            .into_iter()
            .any(|n| self.seen(n).is_some_and(|n| n.acceleration > 0.0))
    }

    /// The leader car-following would see on the lane in `direction`.
    fn seen_leader(&self, direction: Direction) -> Option<RadarTarget> {
        let target = self.s.side(direction)?;
        self.seen(target.leader.as_ref()).map(radar)
    }

    /// The anticipated speeds (`anticipateFollowSpeed`) behind the own lane's leader and
    /// behind the leader of the lane in `direction`: `(v_cur, v_tgt)`.
    fn lane_speeds(&self, direction: Direction, target: &TargetLane) -> (f64, f64) {
        let (s, me) = (self.s, self.s.vehicle);
        let own = self.seen(s.leader.as_ref()).map(radar);
        let (v_cur, v_tgt) = if self.accelerating(target) {
            let [v_cur, v_right, v_left] = match self.accelerating_speeds.get() {
                Some(speeds) => speeds,
                None => {
                    let from = self.v + self.limits.max_accel * (1.0 - s.dt_s);
                    let leaders = [
                        own,
                        self.seen_leader(Direction::Right),
                        self.seen_leader(Direction::Left),
                    ];
                    let speeds = s.follow.next_speeds(me, from, leaders);
                    self.accelerating_speeds.set(Some(speeds));
                    speeds
                }
            };
            match direction {
                Direction::Right => (v_cur, v_right),
                Direction::Left => (v_cur, v_left),
            }
        } else {
            let new = self.seen(target.leader.as_ref()).map(radar);
            let safe = |l: Option<RadarTarget>| {
                l.map_or(self.v_max, |n| s.follow.safe_speed(me, n.gap, n.speed))
            };
            (safe(own), safe(new))
        };
        (v_cur.min(self.v_max), v_tgt.min(self.v_max))
    }

    fn relative_gain(v_cur: f64, v_tgt: f64) -> f64 {
        (v_tgt - v_cur) / v_tgt.max(RELGAIN_MIN_SPEED)
    }

    /// Both gaps of the target lane at least the secure gaps.
    fn is_safe(&self, t: &TargetLane) -> bool {
        let (f, me, v) = (self.s.follow, self.s.vehicle, self.v);
        t.leader
            .is_none_or(|l| l.gap >= f.secure_gap(me, v, l.speed))
            && t.follower
                .is_none_or(|b| b.gap >= f.secure_gap(b.id, b.speed, v))
    }

    fn avoids_passing_right(&self) -> bool {
        self.v >= self.p.no_passing_right_kmh * KMH
    }

    /// The right examination: updates `P_R` and `K`; whether right is wanted.
    fn wants_right(&self, t: &TargetLane, acc: &mut Accumulators) -> bool {
        let p = self.p;
        let (v_cur, v_tgt) = self.lane_speeds(Direction::Right, t);
        if v_cur - p.right_discount_kmh * KMH > v_tgt {
            acc.speed_gain_right *= self.decays.slower;
            return false;
        }
        acc.speed_gain_right += self.dt * Self::relative_gain(v_cur, v_tgt);
        // keep right: how long the vehicle could drive at v_max on the right lane
        let v_max = self.v_max.max(f64::MIN_POSITIVE);
        let t_acc =
            p.acceptance_factor * (self.v_max / (p.speed_limit_kmh * KMH)) * self.v.max(1.0);
        let l = &self.limits;
        let brake_gap = v_max * (l.headway_s + v_max / (2.0 * l.decel));
        // SUMO 1.28 `MSLCM_LC2013::_wantsChange`, keep-right branch: one free distance
        // (`fullSpeedGap`) is cut first behind the right-lane leader, then behind the own
        // leader, and each cut divides the distance left so far by its closing speed
        let mut free_gap = (p.look_ahead_m - brake_gap).max(0.0);
        let mut t_free = t_acc.min(free_gap / v_max);
        if let Some(r) = self.seen(t.leader.as_ref()).filter(|r| r.speed < v_max) {
            let secure = self.s.follow.secure_gap(self.s.vehicle, v_max, r.speed);
            free_gap = free_gap.min(r.gap - secure).max(0.0);
            t_free = t_free.min(free_gap / (v_max - r.speed));
        }
        if self.avoids_passing_right() {
            let own = self.seen(self.s.leader.as_ref());
            if let Some(o) = own.filter(|o| o.desired_speed < v_max) {
                // SUMO takes this cut whatever the leader's speed: a leader driving faster
                // than v_max gives a negative time, which moves K back up (no cut at equal
                // speeds, where SUMO would divide by zero)
                free_gap = free_gap.min(o.gap - l.min_gap);
                let closing = v_max - o.speed;
                if closing != 0.0 {
                    t_free = t_free.min(free_gap / closing);
                }
            }
        }
        acc.keep_right -= self.dt * p.right_threshold * (t_free / t_acc) / p.keep_right_time_s;
        acc.keep_right < -p.right_threshold || acc.speed_gain_right > p.right_threshold
    }

    /// The left examination: updates `P_L` (and the cap); whether left is wanted.
    fn wants_left(&self, t: &TargetLane, acc: &mut Accumulators, cap: &mut Option<f64>) -> bool {
        let (p, s, me) = (self.p, self.s, self.s.vehicle);
        let mut impulse = false;
        let mut v_cur_bound = self.v_max;
        let left_leader = self.seen(t.leader.as_ref());
        if let Some(n) = left_leader.filter(|_| self.avoids_passing_right()) {
            let dv = (self.v_max - n.desired_speed).max(self.v - n.speed);
            if dv > 0.0 {
                let closer = RadarTarget {
                    gap: n.gap - p.impulse_horizon_s * dv,
                    speed: n.speed,
                };
                let [follow, follow_closer, _] =
                    s.follow
                        .next_speeds(me, self.v, [Some(radar(n)), Some(closer), None]);
                // SUMO 1.28 `MSAbstractLaneChangeModel::canOvertakeRight`: the follow speed
                // if it needs at most the comfortable deceleration, else the comfortable
                // floor, at least the left leader's speed less `HELP_OVERTAKE`
                let slowest = (self.v - self.limits.decel * self.dt).max(0.0);
                let mut v_cap = if follow >= slowest {
                    follow
                } else {
                    slowest.max(n.speed - p.stay_behind_kmh * KMH)
                };
                // `_wantsChange`: raised to the leader's speed while `P_L` is below its
                // threshold (strictly)
                if acc.speed_gain_left < p.speed_gain_threshold {
                    v_cap = v_cap.max(n.speed);
                }
                v_cur_bound = v_cap;
                *cap = Some(v_cap);
                if follow_closer < v_cap {
                    acc.speed_gain_left += self.dt * dv / self.v_max.max(RELGAIN_MIN_SPEED);
                    impulse = true;
                }
            }
        }
        let (v_cur, v_tgt) = self.lane_speeds(Direction::Left, t);
        let v_cur = v_cur.min(v_cur_bound);
        let r = Self::relative_gain(v_cur, v_tgt);
        if v_cur > v_tgt {
            acc.speed_gain_left *= self.decays.slower;
        } else if v_cur == v_tgt {
            acc.speed_gain_left *= self.decays.equal;
        } else {
            acc.speed_gain_left += self.dt * r;
        }
        // SUMO 1.28 `_wantsChange`: the gain must exceed `NUMERICAL_EPS`
        acc.speed_gain_left > p.speed_gain_threshold && (r > RELGAIN_EPS || impulse)
    }
}

fn radar(n: &Neighbour) -> RadarTarget {
    RadarTarget {
        gap: n.gap,
        speed: n.speed,
    }
}

impl LaneChangeModel for Lc2013 {
    fn schedule(&self) -> Schedule {
        Schedule::Sweep {
            period_s: self.params.period_s,
        }
    }

    fn start(&mut self, vehicles: usize) {
        self.memory = vec![Memory::default(); vehicles];
    }

    fn decide(&mut self, s: &Situation<'_>) -> Decision {
        let i = s.vehicle.index();
        if i >= self.memory.len() {
            self.memory.resize(i + 1, Memory::default());
        }
        let decays = Decays::of(self.decays, &self.params, s.period_s);
        self.decays = Some(decays);
        let e = Evaluation {
            s,
            p: &self.params,
            dt: s.period_s,
            v: s.speed,
            v_max: s.desired_speed,
            limits: limits_of(s),
            decays,
            accelerating_speeds: Cell::new(None),
        };
        let mut acc = self.memory[i].acc;
        let mut cap = None;
        let mut decision = Decision::Stay;
        let mut wants_right = false;
        if let Some(t) = s.right.as_ref() {
            wants_right = e.wants_right(t, &mut acc);
            if wants_right && e.is_safe(t) {
                decision = Decision::Change(Direction::Right);
            }
        }
        if decision == Decision::Stay {
            if let Some(t) = s.left.as_ref() {
                if e.wants_left(t, &mut acc, &mut cap) && e.is_safe(t) {
                    decision = Decision::Change(Direction::Left);
                }
            }
        }
        self.memory[i] = match decision {
            Decision::Change(_) => Memory::default(),
            Decision::Stay => Memory {
                acc,
                cap: cap.filter(|_| !wants_right),
            },
        };
        decision
    }

    fn caps_speed(&self) -> bool {
        true
    }

    fn speed_cap(&self, vehicle: VehicleId) -> Option<f64> {
        self.memory.get(vehicle.index()).and_then(|m| m.cap)
    }
}

fn limits_of(s: &Situation<'_>) -> FollowLimits {
    s.follow.limits(s.vehicle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ring::lane_change::CarFollowing;
    use crate::ring::VehicleKind;
    use vehicles::Eidm;

    const DT: f64 = 0.1;

    /// Human drivers without estimation errors, by vehicle index.
    struct Humans(Vec<Eidm>);

    impl Humans {
        fn new(desired: &[f64]) -> Self {
            let p = EidmParams::default().without_errors();
            Self(
                desired
                    .iter()
                    .map(|&v| Eidm::new(p, v, 1).unwrap())
                    .collect(),
            )
        }
    }

    impl CarFollowing for Humans {
        fn behind(&self, _vehicle: VehicleId, _leader: Option<VehicleId>) -> f64 {
            0.0
        }
        fn secure_gap(&self, vehicle: VehicleId, speed: f64, leader_speed: f64) -> f64 {
            let p = self.0[vehicle.index()].params();
            p.min_gap + eidm_secure_gap(p, speed, leader_speed)
        }
        fn safe_speed(&self, vehicle: VehicleId, gap: f64, leader_speed: f64) -> f64 {
            let p = self.0[vehicle.index()].params();
            euler_stopping_safe_speed(gap - p.min_gap, leader_speed, p.decel, p.tau_s, DT)
        }
        fn next_speed(&self, vehicle: VehicleId, speed: f64, leader: Option<RadarTarget>) -> f64 {
            let e = &self.0[vehicle.index()];
            (speed + DT * e.lane_change_acceleration(speed, leader)).max(0.0)
        }
        fn limits(&self, vehicle: VehicleId) -> FollowLimits {
            let p = self.0[vehicle.index()].params();
            FollowLimits {
                max_accel: p.accel,
                decel: p.decel,
                headway_s: p.tau_s,
                min_gap: p.min_gap,
            }
        }
    }

    fn neighbour(id: usize, gap: f64, speed: f64, desired_speed: f64) -> Neighbour {
        Neighbour {
            id: VehicleId::from_index(id),
            kind: VehicleKind::Human,
            gap,
            speed,
            acceleration: 0.0,
            desired_speed,
            platoon: None,
        }
    }

    fn situation<'a>(humans: &'a Humans, lane: usize, speed: f64) -> Situation<'a> {
        Situation {
            time_s: 0.0,
            vehicle: VehicleId::from_index(0),
            kind: VehicleKind::Human,
            lane,
            speed,
            acceleration: 0.0,
            desired_speed: humans.0[0].desired_speed(),
            length: 5.0,
            radar_range_m: 250.0,
            period_s: DT,
            dt_s: DT,
            leader: None,
            follower: None,
            left: None,
            right: None,
            follow: humans,
        }
    }

    fn empty(lane: usize) -> TargetLane {
        TargetLane {
            lane,
            leader: None,
            follower: None,
        }
    }

    fn model() -> Lc2013 {
        let mut m = Lc2013::new(Lc2013Params::default());
        m.start(3);
        m
    }

    /// The evaluation (1-based) at which the model first changes, within `max`.
    fn first_change(m: &mut Lc2013, s: &Situation<'_>, max: usize) -> Option<(usize, Direction)> {
        (1..=max).find_map(|k| match m.decide(s) {
            Decision::Change(d) => Some((k, d)),
            Decision::Stay => None,
        })
    }

    /// The vehicle alone in the right lane behind a slower leader at 30 m, the left lane
    /// empty (speeds 30 and 20 m/s, desired 30).
    fn behind_slow_leader(humans: &Humans) -> Situation<'_> {
        Situation {
            leader: Some(neighbour(1, 30.0, 20.0, 20.0)),
            follower: Some(neighbour(1, 9_000.0, 20.0, 20.0)),
            left: Some(empty(1)),
            ..situation(humans, 0, 30.0)
        }
    }

    #[test]
    fn a_slower_leader_makes_the_vehicle_overtake_once_the_gain_passes_the_threshold() {
        let humans = Humans::new(&[30.0, 20.0, 30.0]);
        let s = behind_slow_leader(&humans);
        // by hand, SUMO's Euler stopping form: the leader at 20 m/s braking by 0.45 m/s a
        // step stops in 0.1·(44·20 − 0.45·44·45/2) = 43.45 m, so the vehicle must stop
        // within g = 27.5 + 43.45 m (net gap 30 − 2.5): 1 s at v, then −0.45 m/s a step;
        // n = 47 whole steps cover 0.5·47·46·0.045 + 47·0.45 = 69.795 m and the remaining
        // 1.155 m over 47·0.1 + 1 s add 0.2026 m/s: v_cur = 47·0.45 + 0.2026 = 21.353
        let g: f64 = 27.5 + 43.45;
        let v_cur = 47.0 * 0.45 + (g - 69.795) / 5.7;
        assert!((v_cur - 21.353).abs() < 1e-3, "{v_cur}");
        let p = humans.0[0].params();
        let safe = euler_stopping_safe_speed(27.5, 20.0, p.decel, p.tau_s, DT);
        assert!((safe - v_cur).abs() < 1e-5, "{safe} vs {v_cur}");
        // the empty left lane offers v_max = 30: P_L grows by Δt·(30 − v_cur)/30 per
        // evaluation and passes 0.2 at the 7th (6 × 0.0288 = 0.173, 7 × = 0.202)
        let r = (30.0 - v_cur) / 30.0;
        let expected = (0.2 / (DT * r)).ceil() as usize;
        assert_eq!(expected, 7);
        let mut m = model();
        assert_eq!(
            first_change(&mut m, &s, 100),
            Some((expected, Direction::Left))
        );
    }

    #[test]
    fn a_free_right_lane_pulls_the_vehicle_right_after_five_to_six_seconds() {
        for desired_kmh in [100.0, 130.0] {
            let v = desired_kmh / 3.6;
            let humans = Humans::new(&[v]);
            let s = Situation {
                left: Some(empty(2)),
                right: Some(empty(0)),
                ..situation(&humans, 1, v)
            };
            // by hand: T_acc = 7·(v/27.78)·v; T_free = min(T_acc, (10 000 − v(1 + v/9))/v);
            // K falls by Δt·2·(T_free/T_acc)/5 per evaluation down to −2
            let t_acc = 7.0 * (desired_kmh / 100.0) * v;
            let t_free = t_acc.min((10_000.0 - v * (1.0 + v / 9.0)) / v);
            let evaluations = 2.0 / (DT * 2.0 * (t_free / t_acc) / 5.0);
            let mut m = model();
            let (k, d) = first_change(&mut m, &s, 1000).expect("moves right");
            assert_eq!(d, Direction::Right);
            assert!(
                (k as f64 - evaluations).abs() <= 1.0,
                "{desired_kmh} km/h: {k} vs {evaluations}"
            );
            let seconds = k as f64 * DT;
            assert!((4.9..=6.5).contains(&seconds), "{seconds} s");
        }
    }

    #[test]
    fn no_change_into_a_gap_below_the_secure_gap_and_the_wish_keeps_growing() {
        let humans = Humans::new(&[30.0, 20.0, 30.0]);
        // the new follower at 30 m/s behind the vehicle at 30 m/s: secure gap
        // 2.5 + 30·1/√(1 + 4.5/2.6) = 20.65 m
        let secure = 2.5 + 30.0 / (1.0 + 4.5 / 2.6f64).sqrt();
        let blocked_lane = |gap: f64| TargetLane {
            lane: 1,
            leader: None,
            follower: Some(neighbour(2, gap, 30.0, 30.0)),
        };
        let base = behind_slow_leader(&humans);
        let blocked = Situation {
            left: Some(blocked_lane(secure - 0.1)),
            ..base
        };
        let mut m = model();
        assert_eq!(first_change(&mut m, &blocked, 50), None);
        let acc = m.accumulators(VehicleId::from_index(0));
        assert!(acc.speed_gain_left > 0.9, "{acc:?}");
        // a slightly larger gap: the built-up wish changes at once
        let open = Situation {
            left: Some(blocked_lane(secure + 0.1)),
            ..base
        };
        assert_eq!(first_change(&mut m, &open, 1), Some((1, Direction::Left)));
    }

    #[test]
    fn every_accumulator_is_reset_after_a_change() {
        let humans = Humans::new(&[30.0, 20.0, 30.0]);
        let s = behind_slow_leader(&humans);
        // build K and P_R in the middle lane first (a slower right lane, no gain left)
        let middle = Situation {
            lane: 1,
            right: Some(TargetLane {
                lane: 0,
                leader: Some(neighbour(1, 40.0, 29.0, 29.0)),
                follower: Some(neighbour(2, 1.0, 29.0, 29.0)),
            }),
            left: None,
            ..s
        };
        let mut m = model();
        for _ in 0..20 {
            assert_eq!(m.decide(&middle), Decision::Stay);
        }
        let before = m.accumulators(VehicleId::from_index(0));
        assert!(before.keep_right < 0.0, "{before:?}");
        assert!(first_change(&mut m, &s, 100).is_some());
        assert_eq!(
            m.accumulators(VehicleId::from_index(0)),
            Accumulators::default()
        );
    }

    #[test]
    fn no_passing_on_the_right_caps_the_speed_above_60_kmh_only() {
        let humans = Humans::new(&[30.0, 36.0, 30.0]);
        // a slower left leader 20 m ahead, nobody ahead in the own lane
        let at = |speed: f64, left_speed: f64| Situation {
            left: Some(TargetLane {
                lane: 1,
                leader: Some(neighbour(1, 20.0, left_speed, 36.0)),
                follower: None,
            }),
            ..situation(&humans, 0, speed)
        };
        let me = VehicleId::from_index(0);
        let mut m = model();
        let fast = at(25.0, 20.0);
        m.decide(&fast);
        let cap = m.speed_cap(me).expect("capped above 60 km/h");
        // 5 m/s faster 20 m behind: following the left leader would brake harder than b,
        // so the cap is the comfortable floor v − b·Δt (above v_N and v_N − 10 km/h)
        let follow = humans.next_speed(
            me,
            25.0,
            Some(RadarTarget {
                gap: 20.0,
                speed: 20.0,
            }),
        );
        assert!(follow < 25.0 - 4.5 * DT, "{follow}");
        assert!((cap - (25.0 - 4.5 * DT)).abs() < 1e-12, "{cap}");
        assert!(cap < humans.next_speed(me, 25.0, None));
        // below 60 km/h passing on the right is allowed
        let mut m = model();
        m.decide(&at(15.0, 10.0));
        assert_eq!(m.speed_cap(me), None);
        // a faster left leader does not cap either
        let mut m = model();
        m.decide(&Situation {
            left: Some(TargetLane {
                lane: 1,
                leader: Some(neighbour(1, 20.0, 28.0, 36.0)),
                follower: None,
            }),
            ..situation(&Humans::new(&[25.0, 36.0, 30.0]), 0, 25.0)
        });
        assert_eq!(m.speed_cap(me), None);
    }

    /// The bumper gap behind a leader at `v_l` at which a human's safe speed is `v` (the
    /// inverse of [`euler_stopping_safe_speed`] with b = 4.5, τ = 1, Δt = 0.1, plus the
    /// 2.5 m standstill gap): `n = ⌊v/0.45⌋` whole braking steps after the headway and the
    /// rest `v − 0.45·n` held over `n·0.1 + 1` s, less the leader's own stopping distance.
    fn gap_for_safe_speed(v: f64, v_l: f64) -> f64 {
        let step = 4.5 * DT;
        let n = (v / step).floor();
        let stop = 0.5 * n * (n - 1.0) * step * DT + n * step + (v - n * step) * (n * DT + 1.0);
        let k = (v_l / step).floor();
        let leader_stop = DT * (k * v_l - step * k * (k + 1.0) / 2.0);
        stop - leader_stop + 1e-6 + 2.5
    }

    #[test]
    fn a_left_change_needs_a_gain_above_one_per_mille() {
        let humans = Humans::new(&[30.0, 20.0, 30.0]);
        let me = VehicleId::from_index(0);
        // build P_L above its threshold behind a slow leader with the left lane blocked
        let blocked = Situation {
            left: Some(TargetLane {
                lane: 1,
                leader: None,
                follower: Some(neighbour(2, 1.0, 30.0, 30.0)),
            }),
            ..behind_slow_leader(&humans)
        };
        let mut m = model();
        assert_eq!(first_change(&mut m, &blocked, 30), None);
        assert!(m.accumulators(me).speed_gain_left > 0.2);
        // an own leader at 20 m/s whose safe speed is `v_cur`, the left lane empty
        // (v_tgt = v_max = 30): r = (30 − v_cur)/30
        let with_gain = |v_cur: f64| Situation {
            leader: Some(neighbour(1, gap_for_safe_speed(v_cur, 20.0), 20.0, 20.0)),
            left: Some(empty(1)),
            ..situation(&humans, 0, 15.0)
        };
        // r = 0.0005: P_L grows but no change; r = 0.002: change
        let v_small = 30.0 * (1.0 - 0.0005);
        assert!(
            (humans.safe_speed(me, gap_for_safe_speed(v_small, 20.0), 20.0) - v_small).abs() < 1e-9
        );
        assert_eq!(first_change(&mut m, &with_gain(v_small), 10), None);
        let v_large = 30.0 * (1.0 - 0.002);
        assert_eq!(
            first_change(&mut m, &with_gain(v_large), 1),
            Some((1, Direction::Left))
        );
    }

    #[test]
    fn a_built_up_overtaking_wish_keeps_the_follow_speed_when_it_needs_no_hard_braking() {
        // 20 m/s (above 60 km/h), desired 30; the left leader 60 m ahead at 30 m/s but
        // desiring only 25: ΔV = max(30 − 25, 20 − 30) = 5 > 0 (no passing on the right)
        let humans = Humans::new(&[30.0, 25.0, 30.0]);
        let me = VehicleId::from_index(0);
        let s = Situation {
            left: Some(TargetLane {
                lane: 1,
                leader: Some(neighbour(1, 60.0, 30.0, 25.0)),
                follower: Some(neighbour(2, 1.0, 30.0, 30.0)),
            }),
            ..situation(&humans, 0, 20.0)
        };
        let leader = Some(RadarTarget {
            gap: 60.0,
            speed: 30.0,
        });
        let follow = humans.next_speed(me, 20.0, leader);
        // following the faster leader needs no braking, and is below v_N − 10 km/h
        assert!(
            (20.0 - 4.5 * DT..30.0 - 10.0 / 3.6).contains(&follow),
            "{follow}"
        );
        let mut m = model();
        m.decide(&s);
        // while P_L is below its threshold the cap is raised to the leader's speed
        assert_eq!(m.speed_cap(me), Some(30.0));
        // the impulse (the follow speed 8·ΔV = 40 m closer is lower) builds P_L; the
        // blocked left lane keeps the vehicle where it is
        while m.accumulators(me).speed_gain_left < 0.2 {
            assert_eq!(m.decide(&s), Decision::Stay);
        }
        m.decide(&s);
        // then the cap is the follow speed itself (SUMO's canOvertakeRight), not v_N − 10 km/h
        assert_eq!(m.speed_cap(me), Some(follow));
    }

    #[test]
    fn keep_right_cuts_the_free_distance_behind_both_leaders_in_turn() {
        // 30 m/s in the middle lane; an own leader desiring 25 m/s, now at 28 m/s, 102.5 m
        // ahead (100 m net); a right-lane leader at 29 m/s whose gap is 20 m more than the
        // secure gap at v_max = 30
        let humans = Humans::new(&[30.0, 25.0, 29.0]);
        let me = VehicleId::from_index(0);
        let secure = humans.secure_gap(me, 30.0, 29.0);
        let at = |own_speed: f64| Situation {
            leader: Some(neighbour(1, 102.5, own_speed, 25.0)),
            right: Some(TargetLane {
                lane: 0,
                leader: Some(neighbour(2, secure + 20.0, 29.0, 29.0)),
                follower: None,
            }),
            ..situation(&humans, 1, 30.0)
        };
        let t_acc = 7.0 * (30.0 / (100.0 / 3.6)) * 30.0;
        // by hand: the right leader leaves d = 20 m and T_free = 20/(30 − 29) = 20 s; the
        // own leader cuts d to min(20, 100) = 20 m and T_free to 20/(30 − 28) = 10 s
        let mut m = model();
        m.decide(&at(28.0));
        let k = m.accumulators(me).keep_right;
        let expected = -DT * 2.0 * (10.0 / t_acc) / 5.0;
        assert!((k - expected).abs() < 1e-12, "{k} vs {expected}");
        // an own leader faster than v_max gives a negative time: K moves up
        let mut m = model();
        m.decide(&at(31.0));
        let k = m.accumulators(me).keep_right;
        let expected = DT * 2.0 * ((20.0 / 1.0) / t_acc) / 5.0;
        assert!((k - expected).abs() < 1e-12, "{k} vs {expected}");
    }

    #[test]
    fn the_secure_gaps_are_each_models_own() {
        let p = EidmParams::default();
        // equal speeds: v·T/√(1 + b/a); a closing speed adds v·Δv/(2√(ab))
        let g = eidm_secure_gap(&p, 30.0, 30.0);
        assert!((g - 30.0 / (1.0 + 4.5 / 2.6f64).sqrt()).abs() < 1e-12);
        assert!(eidm_secure_gap(&p, 30.0, 20.0) > g);
        assert_eq!(eidm_secure_gap(&p, 10.0, 40.0), 0.0);
        // a human's safe speed (SUMO's Euler stopping form): τ at v, then one step of
        // each speed v − k·b·Δt > 0, covers the gap plus the leader's own stopping
        // distance, and is the speed SUMO 1.28 anticipates (measured: 20.055 m/s, see
        // `euler_stopping_safe_speed`)
        let euler_stop = |v: f64, b: f64| -> f64 {
            v * 1.0
                + (1..)
                    .map(|k| v - k as f64 * b * DT)
                    .take_while(|&u| u > 0.0)
                    .sum::<f64>()
                    * DT
        };
        for (g, v_l) in [(27.5, 20.0), (5.0, 30.0), (80.0, 0.0)] {
            let v = euler_stopping_safe_speed(g, v_l, p.decel, p.tau_s, DT);
            let leader = euler_stop(v_l, 4.5) - v_l;
            assert!(
                (euler_stop(v, 4.5) - (g + leader)).abs() < 1e-5,
                "{g} {v_l}: {v}"
            );
        }
        let v = euler_stopping_safe_speed(20.3016, 20.0, p.decel, p.tau_s, DT);
        assert!((v - 20.055).abs() < 2e-3, "{v}");
        assert_eq!(euler_stopping_safe_speed(-50.0, 5.0, 4.5, 1.0, DT), 0.0);
        // the generic stopping form: v·τ + v²/2b = g + v_l²/2b
        let v = stopping_safe_speed(30.0, 25.0, 9.0, 1.0);
        assert!((v + v * v / 18.0 - 30.0 - 625.0 / 18.0).abs() < 1e-9);
        // ... the speed SUMO 1.28 anticipates behind an ACC leader (measured: 21.807 m/s)
        assert!((stopping_safe_speed(26.0, 20.0, 9.0, 1.0) - 21.807).abs() < 2e-3);
        // Plexe's ACC secure gap at 30 m/s: 0.8·(2 + 1.2·30) = 30.4 m
        let acc = vehicles::AccParams::default();
        let eq = acc.standstill_m + acc.headway_s * 30.0;
        assert!((AUTOMATED_SECURE_GAP_FACTOR * eq - 30.4).abs() < 1e-9);
    }

    #[test]
    fn bad_parameters_name_their_field() {
        Lc2013Params::default().validate().unwrap();
        let bad = Lc2013Params {
            decay_equal: 1.5,
            ..Lc2013Params::default()
        };
        assert_eq!(bad.validate().unwrap_err().path.to_string(), "decay_equal");
        let bad = Lc2013Params {
            period_s: 0.0,
            ..Lc2013Params::default()
        };
        assert_eq!(bad.validate().unwrap_err().path.to_string(), "period_s");
    }
}
