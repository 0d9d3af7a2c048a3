//! Human drivers: the Extended Intelligent Driver Model (EIDM) of Salles, Kaufmann and
//! Reuss (2020), "Extending the Intelligent Driver Model in SUMO and Verifying the Drive Off
//! Trajectories with Aerial Measurements", as implemented in SUMO
//! `src/microsim/cfmodels/MSCFModel_EIDM.cpp` (read at commit `01653d3`; docs/model.md, *Control laws*).
//!
//! [`Eidm`] is a [`Controller`] (letter `H`, radar only) that returns, once per step, the
//! acceleration a SUMO EIDM vehicle would realise in that step. It is stateful (reaction
//! time, Wiener processes, drive-off timer), so call
//! [`desired_acceleration`](Controller::desired_acceleration) exactly once per step.
//!
//! # The model, step by step
//!
//! Notation: own speed `v`, leader speed `v_l`, gap `s`, desired speed `v0`, parameters
//! of [`EidmParams`] (`a`, `b`, `T`, `s0`, `δ`, ...).
//!
//! 1. **Gap convention.** SUMO hands the model the bumper gap minus `minGap` and adds back
//!    `minGap − 0.25 m` (a tolerance for reaction time and estimation errors), so the model
//!    gap is the radar bumper gap `− 0.25 m`; the desired gap adds `s0 + 0.05 m`
//!    (`EIDM_POS_ACC_EPS`).
//! 2. **Candidates.** The free road is a phantom leader 500 m ahead driving at `v0` (SUMO's
//!    `freeSpeed` calls the core with gap 500 and the lane speed); the radar target, if any,
//!    is the other candidate. The binding candidate is the one with the lower wanted
//!    acceleration.
//! 3. **Estimation errors** (Treiber, Kesting, Helbing 2006 "Delays, inaccuracies and
//!    anticipation in microscopic traffic models"; SUMO `_v`, `finalizeSpeed`): the
//!    perceived gap is `s·exp(σ_gap·w_gap)`, the perceived leader speed
//!    `v_l − s·σ_leader·w_speed`; `w_gap`,
//!    `w_speed` are Ornstein–Uhlenbeck ("Wiener") processes with correlation time
//!    `t_PersEstimate` and innovation standard deviation 0.5, `w_error` (driving error)
//!    with `t_PersDrive` and 1:
//!    `w ← e^{−dt/τ}·w + √(2dt/τ)·σ_inc·N(0,1)`. They are advanced at the end of a step only
//!    if the next speed exceeds 3 m/s (below, they keep their value, as in SUMO).
//! 4. **Action points** (reaction time): every `t_reaction` the driver observes (own speed,
//!    leader speed, gap of the binding candidate) and stores them; in between, the situation
//!    is dead-reckoned from the stored values and the last accelerations of both vehicles:
//!    `v̂ = v_AP + a_AP·k·dt`, `v̂_l = v_l,AP + a_l,AP·k·dt − s_AP·σ_leader·w_speed`,
//!    `ŝ = s_AP·e^{σ_gap w_gap} − ((v_AP + v̂)/2 − (v_l,AP + v̂_l)/2)·k·dt`.
//!    The next step is an action point at once when the running minimum (since the last
//!    action point) of the acceleration the driver *would* want without reaction time
//!    drops by more than `ε_acc` below the one wanted at the last action point, when it is
//!    below `−emergency_decel`, or when the vehicle is slower than 3 m/s and slowing down.
//! 5. **Core: IIDM** (Treiber & Kesting, *Traffic Flow Dynamics*, 2013, the improved IDM;
//!    SUMO `_v`) with `s* = s0 + 0.05 + max(0, v̂T + v̂(v̂ − v̂_l)/(2√(ab)))`, `z = s*/ŝ`:
//!    - `v̂ ≤ v0`: `a_free = a(1 − (v̂/v0)^δ)`; `a(1 − z²)` if `z ≥ 1`, else
//!      `a_free(1 − z^{2a/a_free})`;
//!    - `v̂ > v0`: `a_free = −b(1 − (v0/v̂)^{aδ/b})`; `a_free + a(1 − z²)` if `z ≥ 1`, else
//!      `a_free`.
//!
//!    Close to a stopped leader (`ŝ < s0 + (10·dt + 1)·0.05`, `v̂ < 3 m/s`) `s*` is raised to
//!    `ŝ·√(1 + 0.1/a)` so that the vehicle settles with a gentle −0.1 m/s² instead of
//!    creeping (SUMO).
//! 6. **Constant-acceleration heuristic** (Kesting, Treiber, Helbing 2010, "Enhanced
//!    intelligent driver model to access the impact of driving strategies on traffic
//!    capacity"; SUMO `_v`): with `ã_l = min(a_l, a)` (scaled by `1.5 s*/ŝ` when
//!    `ŝ > 1.5 s*`),
//!    `a_CAH = v̂²ã_l/(v̂_l² − 2ŝã_l)` if `v̂_l(v̂ − v̂_l) ≤ −2ŝã_l`, else
//!    `ã_l − (v̂ − v̂_l)²Θ(v̂ − v̂_l)/(2ŝ)`; if `a_IIDM < a_CAH` the result is
//!    `(1 − c)a_IIDM + c(a_CAH + b·tanh((a_IIDM − a_CAH)/b))`. Not applied during the
//!    drive-off phase nor below 0.1 m/s.
//!    The radar gives no leader acceleration: it is estimated, as a human would from the
//!    optical flow, as the change of the radar leader speed between two calls divided by the
//!    elapsed time. For a noise-free radar that is exactly the leader's realised
//!    acceleration of the previous step, which is what SUMO reads
//!    (`leader->getAcceleration()`). On the first reading of a target, after a missed
//!    reading, or when the gap jumps by more than 1 m from what the two speeds predict (a
//!    new target after a lane change) the estimate is unknown and SUMO's "no leader" value
//!    `0.001 m/s²` is used.
//! 7. **Bounds** (SUMO `finalizeSpeed`): the speed after the step lies in
//!    `[v − b_emergency·dt, v + a·dt]` (and `≥ 0`); braking beyond `b` only when needed.
//! 8. **Driving error** (SUMO `patchSpeedBeforeLCEIDM`): `σ_error·w_error·I·(2.75²·κ² + 1)`
//!    is added, with intensity `I = min(a, 1.5 m/s², max(v_max − a/2, 0))` (`v_max`: the
//!    bounded next speed, SUMO's mix of units; the 1.5 m/s² bound since SUMO's pull request
//!    15066, 2024) and criticality `κ = clamp(s*_AP/s_AP − 0.5, −0.4, 0)`: more error on a
//!    free road.
//! 9. **Jerk limit** (SUMO `finalizeSpeed`): above 1 m/s and after the drive-off phase, an
//!    increase of acceleration is limited to `jerk_max·dt` per step (`2·jerk_max·dt` while
//!    still braking); when braking, only the part of a deceleration that comes from the
//!    driving error is jerk-limited — safety braking is never delayed.
//! 10. **Drive-off** (Salles et al. 2020; SUMO `slowToStartTerm`): starting below 0.5 m/s at
//!     an action point (at most every 4 s, and only if not yet accelerating,
//!     `a < min(a/4, 0.2)`), the speed gain of each step is multiplied for `t_accmax` seconds by
//!     `(tanh(((t − t_off)·2/t_accmax − M_begin)·M_flatness) + 1)/2`.
//!     The jerk limit is not active meanwhile (as in SUMO): the profile starts at
//!     `(tanh(−M_begin·M_flatness) + 1)/2` (5.7 % with the defaults) of the wanted
//!     acceleration and its slope reaches `a·M_flatness/t_accmax` (4.3 m/s³ with the
//!     defaults, above `jerk_max`).
//!
//! # Differences from SUMO
//!
//! - **Acceleration form, one call per step.** SUMO computes next speeds from several calls
//!   per step (`followSpeed` per leader, `freeSpeed` per lane ahead, `stopSpeed` per stop,
//!   and lane-change queries) and keeps order-dependent bookkeeping (`minaccel`, `realacc`)
//!   to find the call that set the speed. Here there are exactly two candidates (phantom
//!   free-road leader, radar target); the one with the lower wanted acceleration binds and
//!   its acceleration is the output. The result is `(v' − v)/dt`.
//! - **No sub-stepping.** SUMO iterates the core `max(1, ⌊dt/0.25 + 0.5⌋)` times per step
//!   (`idmStepping` 0.25 s); that is once for `dt < 0.375 s`, which is the only case
//!   implemented.
//! - **Leader acceleration** from successive radar speeds instead of read from the leader
//!   (see item 6; identical for a continuously tracked target, unknown for one step after a
//!   target change). SUMO looks the leader up within `ŝ + 25 m`; here the radar target
//!   counts if its gap is within `ŝ + 25 m`.
//! - **Driving error and jerk limit are always applied.** SUMO applies both only in its
//!   semi-implicit Euler branch of `finalizeSpeed`; its ballistic branch (marked "not
//!   done/checked" there) skips them. The model as published has them, so they are applied
//!   whatever the integration scheme.
//! - **No desired-speed adaptation, junctions, stops or speed-limit changes**
//!   (`internalspeedlimit`, `tPreview`, turning speeds, `stopSpeed`, braking for a slower
//!   lane ahead): `v0` is constant per vehicle; [`Eidm::set_desired_speed`] changes it at
//!   once. No `startupDelay` (SUMO's default is 0). The vehicle type's `maxSpeed` does not
//!   cap the next speed.
//! - **No hold at rest until the next action point.** A SUMO driver that has stood for
//!   longer than the start-up wait threshold (2 s by default) is held at 0 until its next
//!   action point and then starts with the drive-off profile (`finalizeSpeed`,
//!   `applyStartupDelay` with the time to the next action point); here it starts at the
//!   first step its dead-reckoned gap opens (about 0.26 m/s faster for a second, measured
//!   against SUMO 1.28 behind a scripted leader). Only drive-offs after such stops differ.
//! - **Guards added**: the dead-reckoned gap is floored at 0.001 m (SUMO could divide by a
//!   non-positive value); a non-positive or non-finite `dt` yields 0 without changing state.
//! - **Random numbers**: standard normal variates by the Ziggurat method
//!   (`rand_distr::StandardNormal`) on the vehicle's [`SimRng`] stream; SUMO uses
//!   Marsaglia's polar method on its own generator. Same distribution, different
//!   sequences.
//! - **Integer exponents as products**: the free-road term `(v/v0)^δ` is a product of
//!   factors when δ is a whole number (the default δ = 4: two squarings), as exact as
//!   `powf` to an ulp or two and several times cheaper.
//! - **The free-road phantom only where it can bind**: IIDM's acceleration falls as `s*/s`
//!   grows, so behind a radar target whose value lies below a cheap lower bound of the
//!   phantom's (whole powers instead of `z^(2a/a_free)`, with a margin far above rounding)
//!   the phantom can neither be the minimum nor win the action point's choice, and its
//!   `powf` is skipped. The results are the same bits.
//! - **Lane-change speed advice**: SUMO's lane-change model may lower the next speed
//!   (`patchSpeed`); the only advice modelled is LC2013's "avoid overtaking on the right"
//!   ([`Eidm::desired_acceleration_advised`]).
//! - [`Eidm::lane_change_acceleration`] is a stateless evaluation (SUMO's
//!   `CalcReason::LANE_CHANGE`: current perception with estimation errors, no reaction
//!   time, no CAH, driving error, jerk limit or drive-off).

use serde::{Deserialize, Serialize};
use sim_core::error::{ensure, finite, non_negative, positive};
use sim_core::rand::RngExt;
use sim_core::{FieldError, RngStreams, SimRng};

use crate::controller::{ControlInputs, Controller, DataNeeds, EquilibriumGap, RadarTarget};

/// SUMO `NUMERICAL_EPS` [m, m/s or m/s² depending on use].
const NUMERICAL_EPS: f64 = 0.001;
/// Floor of the leader speed in the CAH and the least leader speed whose acceleration the
/// CAH reads (SUMO `SPEED_EPS`) [m/s]. 0.01: a deterministic SUMO 1.28 run (errors off, a
/// follower behind a leader that has just stopped) gives the follower's next speed to 13
/// digits with 0.01 and not with 0.001.
const SPEED_EPS: f64 = 0.01;
/// Below this speed estimation errors are not advanced and the driver reacts at once when
/// slowing down (SUMO `EST_REAC_THRESHOLD`) [m/s].
const EST_REAC_THRESHOLD: f64 = 3.0;
/// Drive-off is activated only below this speed; jerk limit above twice it (SUMO
/// `ClutchEngageSpeed`) [m/s].
const CLUTCH_ENGAGE_SPEED: f64 = 0.5;
/// Slack added to the desired gap (SUMO `EIDM_POS_ACC_EPS`) [m].
const POS_ACC_EPS: f64 = 0.05;
/// SUMO passes the model `minGap − 0.25 m` on top of the net gap: a tolerance [m].
const GAP_TOLERANCE: f64 = 0.25;
/// Gap of the phantom free-road leader (SUMO `freeSpeed`) [m].
const FREE_ROAD_GAP: f64 = 500.0;
/// Below this speed the CAH is not applied (SUMO `SUMO_const_haltingSpeed`) [m/s].
const HALTING_SPEED: f64 = 0.1;
/// Minimum time between two drive-off activations (SUMO literal) [s].
const DRIVE_OFF_REARM_S: f64 = 4.0;
/// Extra range beyond the perceived gap within which the leader's acceleration is used
/// (SUMO `getLeader(estGap + 25)`) [m].
const LEADER_LOOKUP_MARGIN: f64 = 25.0;
/// Standard deviation of the innovations of the estimation-error processes (SUMO
/// `randNorm(0, 0.5)`).
const ESTIMATION_INNOVATION_SD: f64 = 0.5;
/// Criticality weight of the driving error (SUMO literal 2.75).
const CRITICALITY_WEIGHT: f64 = 2.75;
/// Upper bound of the driving error's intensity [m/s²] (SUMO `patchSpeedBeforeLCEIDM`,
/// added by SUMO's pull request 15066, "Add upper boundary to drivererror-intensity in
/// EIDM", 2024, in SUMO 1.28). Statistics of SUMO 1.28 runs confirm it: a lone driver's
/// speed fluctuates 1.73 times less than without it at `accel` 2.6 (2.6/1.5), and exactly
/// as much at `accel` 1.2, where it does not bind.
const DRIVING_ERROR_INTENSITY_MAX: f64 = 1.5;
/// A radar gap further than this from the prediction means a new target [m].
const TARGET_SWITCH_TOLERANCE: f64 = 1.0;
/// How far [`EidmParams::iidm_lower_bound`] stays below the bound it derives [m/s²]: far
/// more than the rounding of the few operations that compute an IIDM acceleration, so a
/// value below the bound is below the computed value too, whatever the rounding.
const DOMINANCE_MARGIN: f64 = 1e-9;

/// EIDM parameters (defaults: SUMO's, docs/model.md, *Control laws*).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EidmParams {
    /// Maximum acceleration a [m/s²]. Default 2.6.
    pub accel: f64,
    /// Comfortable deceleration b (positive) [m/s²]. Default 4.5.
    pub decel: f64,
    /// Emergency deceleration (positive) [m/s²]. Default 9.
    pub emergency_decel: f64,
    /// Desired time headway T (SUMO `tau`) \[s\]. Default 1.0.
    pub tau_s: f64,
    /// Standstill gap s0 (SUMO `minGap`) \[m\]. Default 2.5.
    pub min_gap: f64,
    /// Free-acceleration exponent δ [-]. Default 4.
    pub delta: f64,
    /// Maximum reaction time: interval between action points (SUMO `treaction`) \[s\].
    /// Default 0.5.
    pub t_reaction_s: f64,
    /// Coolness c of the CAH blend, in [0, 1] [-]. Default 0.99.
    pub coolness: f64,
    /// Magnitude of the leader-speed estimation error σ_leader [1/s]. Default 0.02.
    pub sigma_leader: f64,
    /// Magnitude of the gap estimation error σ_gap [-]. Default 0.1.
    pub sigma_gap: f64,
    /// Magnitude of the driving error σ_error [-]. Default 0.04.
    pub sigma_error: f64,
    /// Correlation time of the estimation errors (SUMO `tPersEstimate`) \[s\]. Default 10.
    pub t_pers_estimate_s: f64,
    /// Correlation time of the driving error (SUMO `tPersDrive`) \[s\]. Default 3.
    pub t_pers_drive_s: f64,
    /// Maximum jerk (SUMO `jerkmax`) [m/s³]. Default 3.
    pub jerk_max: f64,
    /// Drop of the wanted acceleration that triggers an immediate reaction (SUMO
    /// `epsilonacc`) [m/s²]. Default 1.
    pub epsilon_acc: f64,
    /// Duration of the drive-off phase (SUMO `taccmax`) \[s\]. Default 1.2.
    pub t_acc_max_s: f64,
    /// Flatness of the drive-off profile (SUMO `Mflatness`) [-]. Default 2.
    pub m_flatness: f64,
    /// Shift of the drive-off profile (SUMO `Mbegin`) [-]. Default 0.7.
    pub m_begin: f64,
    /// Vehicle length \[m\]. Default 5.
    pub length: f64,
    /// Desired speed v0 [m/s]. Default 100 km/h (27.78 m/s); [`Eidm::new`] sets the
    /// vehicle's own value.
    pub desired_speed: f64,
}

impl Default for EidmParams {
    fn default() -> Self {
        // SUMO MSCFModel_EIDM constructor defaults and SUMO's passenger vType (docs/model.md, *Control laws*)
        Self {
            accel: 2.6,
            decel: 4.5,
            emergency_decel: 9.0,
            tau_s: 1.0,
            min_gap: 2.5,
            delta: 4.0,
            t_reaction_s: 0.5,
            coolness: 0.99,
            sigma_leader: 0.02,
            sigma_gap: 0.1,
            sigma_error: 0.04,
            t_pers_estimate_s: 10.0,
            t_pers_drive_s: 3.0,
            jerk_max: 3.0,
            epsilon_acc: 1.0,
            t_acc_max_s: 1.2,
            m_flatness: 2.0,
            m_begin: 0.7,
            length: 5.0,
            desired_speed: 100.0 / 3.6,
        }
    }
}

impl EidmParams {
    /// The same parameters with every error source off (σ_leader = σ_gap = σ_error = 0):
    /// a deterministic driver that still has reaction time, CAH, jerk limit and drive-off.
    pub fn without_errors(self) -> Self {
        Self {
            sigma_leader: 0.0,
            sigma_gap: 0.0,
            sigma_error: 0.0,
            ..self
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("accel", self.accel)?;
        positive("decel", self.decel)?;
        positive("emergency_decel", self.emergency_decel)?;
        non_negative("tau_s", self.tau_s)?;
        non_negative("min_gap", self.min_gap)?;
        positive("delta", self.delta)?;
        non_negative("t_reaction_s", self.t_reaction_s)?;
        ensure(
            (0.0..=1.0).contains(&self.coolness),
            "coolness",
            self.coolness,
            "in [0, 1]",
        )?;
        non_negative("sigma_leader", self.sigma_leader)?;
        non_negative("sigma_gap", self.sigma_gap)?;
        non_negative("sigma_error", self.sigma_error)?;
        positive("t_pers_estimate_s", self.t_pers_estimate_s)?;
        positive("t_pers_drive_s", self.t_pers_drive_s)?;
        positive("jerk_max", self.jerk_max)?;
        non_negative("epsilon_acc", self.epsilon_acc)?;
        positive("t_acc_max_s", self.t_acc_max_s)?;
        non_negative("m_flatness", self.m_flatness)?;
        finite("m_begin", self.m_begin)?;
        positive("length", self.length)?;
        positive("desired_speed", self.desired_speed)
    }

    /// `2√(ab)` [m/s²].
    fn two_sqrt_ab(&self) -> f64 {
        2.0 * (self.accel * self.decel).sqrt()
    }

    /// The model gap for a bumper-to-bumper gap: SUMO's net gap (`gap − minGap`) plus
    /// `max(ε, minGap − 0.25)` [m].
    fn model_gap(&self, bumper_gap: f64) -> f64 {
        (bumper_gap - self.min_gap + (self.min_gap - GAP_TOLERANCE).max(NUMERICAL_EPS))
            .max(NUMERICAL_EPS)
    }

    /// The bumper gap for a model gap (inverse of [`Self::model_gap`] above ε) [m].
    fn bumper_gap(&self, model_gap: f64) -> f64 {
        model_gap + self.min_gap - (self.min_gap - GAP_TOLERANCE).max(NUMERICAL_EPS)
    }

    /// Desired gap s*(v, v_l) including `s0 + 0.05` [m].
    fn desired_gap(&self, speed: f64, leader_speed: f64) -> f64 {
        (speed * self.tau_s + speed * (speed - leader_speed) / self.two_sqrt_ab()).max(0.0)
            + self.min_gap
            + POS_ACC_EPS
    }

    /// IIDM acceleration for speed `v`, model gap `gap` and desired gap `s`
    /// (Treiber & Kesting 2013, improved IDM).
    #[cfg(test)]
    fn iidm(&self, v: f64, gap: f64, s: f64, v0: f64) -> f64 {
        self.iidm_with_free_road(self.free_road_acceleration(v, v0), v, gap, s, v0)
    }

    /// IIDM's free-road acceleration `a_free` for speed `v` and desired speed `v0` (the
    /// part of [`Self::iidm`] that does not depend on the leader).
    fn free_road_acceleration(&self, v: f64, v0: f64) -> f64 {
        let (a, b) = (self.accel, self.decel);
        if v <= v0 {
            a * (1.0 - power(v / v0, self.delta))
        } else {
            -b * (1.0 - (v0 / v).powf(a * self.delta / b))
        }
    }

    /// [`Self::iidm`] with its free-road acceleration `a_free` already computed.
    fn iidm_with_free_road(&self, a_free: f64, v: f64, gap: f64, s: f64, v0: f64) -> f64 {
        let a = self.accel;
        let z = s / gap;
        if v <= v0 {
            if z >= 1.0 {
                a * (1.0 - z * z)
            } else {
                a_free * (1.0 - z.powf(2.0 * a / a_free))
            }
        } else if z >= 1.0 {
            a_free + a * (1.0 - z * z)
        } else {
            a_free
        }
    }

    /// A lower bound of [`Self::iidm_with_free_road`] for the same arguments, without
    /// `powf`, at least [`DOMINANCE_MARGIN`] below the value as computed (`-∞` where no
    /// cheap bound holds). For `z < 1` below `v0` the value is `a_free·(1 − z^e)` with
    /// `e = 2a/a_free`; for `0 < z < 1`, `z^e ≤ z^k` for any whole `k ≤ e`.
    fn iidm_lower_bound(&self, a_free: f64, v: f64, gap: f64, s: f64, v0: f64) -> f64 {
        let a = self.accel;
        let z = s / gap;
        if !(z > 0.0 && z < 1.0 && a_free > 0.0 && v <= v0) {
            return f64::NEG_INFINITY;
        }
        // a whole exponent up to 4 (z^e ≤ z^4 for e ≥ 4): the phantom's z is small, so
        // z^4 already makes the bound almost a_free
        let e = 2.0 * a / a_free;
        let power = if e >= 4.0 {
            (z * z) * (z * z)
        } else if e >= 3.0 {
            z * z * z
        } else if e >= 2.0 {
            z * z
        } else if e >= 1.0 {
            z
        } else {
            1.0
        };
        a_free * (1.0 - power) - DOMINANCE_MARGIN
    }

    /// IIDM with SUMO's raised desired gap close to a stopped leader (item 5 of the module
    /// docs).
    fn interaction(&self, p: &Perception, dt: f64, v0: f64) -> f64 {
        let s = self.interaction_gap(p, dt);
        self.iidm_with_free_road(
            self.free_road_acceleration(p.speed, v0),
            p.speed,
            p.gap,
            s,
            v0,
        )
    }

    /// The desired gap [`Self::interaction`] uses: s*, raised to the floor close to a
    /// stopped leader.
    fn interaction_gap(&self, p: &Perception, dt: f64) -> f64 {
        let s = self.desired_gap(p.speed, p.leader_speed);
        let floor = p.gap * (1.0 + 2.0 * POS_ACC_EPS / self.accel).sqrt();
        if p.gap < self.min_gap + (dt * 10.0 + 1.0) * POS_ACC_EPS
            && p.speed < EST_REAC_THRESHOLD
            && s < floor
        {
            floor
        } else {
            s
        }
    }

    /// The CAH blend (Kesting, Treiber, Helbing 2010) of `acc` for perception `p` and leader
    /// acceleration `a_leader`.
    fn cah_blend(&self, acc: f64, p: &Perception, a_leader: f64) -> f64 {
        let (v, s) = (p.speed, p.gap);
        let v_l = p.leader_speed.max(SPEED_EPS);
        let a_cah = if v_l * (v - v_l) <= -2.0 * s * a_leader {
            v * v * a_leader / (v_l * v_l - 2.0 * s * a_leader)
        } else if v >= v_l {
            a_leader - (v - v_l) * (v - v_l) / (2.0 * s)
        } else {
            a_leader
        };
        if acc >= a_cah {
            acc
        } else {
            let c = self.coolness;
            (1.0 - c) * acc + c * (a_cah + self.decel * ((acc - a_cah) / self.decel).tanh())
        }
    }
}

/// What the driver believes: own speed, leader speed and model gap.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Perception {
    speed: f64,
    leader_speed: f64,
    gap: f64,
}

/// A candidate constraint: the (true) model gap and speed of a real or phantom leader.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Candidate {
    gap: f64,
    speed: f64,
}

/// The previous radar reading, for the leader-acceleration estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RadarMemory {
    time_s: f64,
    gap: f64,
    leader_speed: f64,
    ego_speed: f64,
}

/// A lane-change model's speed advice for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Advice {
    /// Keep behind this slower leader on the lane to the left (MOBIL's no passing on the
    /// right).
    SlowerLeftLeader(RadarTarget),
    /// At most this next speed [m/s] (LC2013's wanted speed).
    SpeedCap(f64),
}

/// A standard normal variate (Ziggurat, `rand_distr::StandardNormal`).
fn standard_normal(rng: &mut SimRng) -> f64 {
    rng.sample(rand_distr::StandardNormal)
}

/// `x^e`, by repeated multiplication (`powi`) when `e` is a whole number of modest size,
/// else `powf`.
#[inline]
fn power(x: f64, e: f64) -> f64 {
    if e == e.trunc() && e.abs() <= 16.0 {
        x.powi(e as i32)
    } else {
        x.powf(e)
    }
}

/// One EIDM driver with its own state (SUMO's `VehicleVariables`) and random stream.
///
/// ```
/// use vehicles::{ControlInputs, Controller, EgoState, Eidm, EidmParams};
///
/// let mut driver = Eidm::new(EidmParams::default(), 120.0 / 3.6, 42)?;
/// assert_eq!(driver.letter(), 'H');
/// let inputs = ControlInputs {
///     time_s: 0.0, dt_s: 0.01,
///     ego: EgoState { speed: 0.0, ..EgoState::default() },
///     radar: None, predecessor: None, leader: None, follower: None,
/// };
/// // from rest the drive-off profile starts gently: 5.7 % of a = 2.6 m/s²
/// let u = driver.desired_acceleration(&inputs);
/// assert!((u - 0.149).abs() < 1e-3);
/// # Ok::<(), vehicles::FieldError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Eidm {
    params: EidmParams,
    rng: SimRng,
    /// Wiener process of the gap estimation error (SUMO `myw_gap`).
    w_gap: f64,
    /// The factor on perceived gaps it gives, `exp(σ_gap·w_gap)` [-] (kept with `w_gap`).
    gap_error: f64,
    /// Wiener process of the leader-speed estimation error (SUMO `myw_speed`).
    w_speed: f64,
    /// Wiener process of the driving error (SUMO `myw_error`).
    w_error: f64,
    /// Steps since the last action point; 0 = this step is one (SUMO `myap_update`).
    ap_counter: u32,
    /// Situation stored at the last action point (SUMO `myv_est`, `myv_est_l`, `mys_est`).
    stored: Perception,
    /// Wanted acceleration at the last action point (SUMO `lastacc`) [m/s²].
    last_wanted_acc: f64,
    /// Running minimum since the last action point of the acceleration wanted without
    /// reaction time (SUMO `wouldacc`) [m/s²].
    min_would_acc: f64,
    /// Output acceleration at the last action point (SUMO `lastrealacc`) [m/s²].
    last_real_acc: f64,
    /// Leader acceleration used at the last action point (SUMO `lastleaderacc`) [m/s²].
    last_leader_acc: f64,
    /// Start of the last drive-off (SUMO `t_off`) [s].
    t_off: f64,
    /// Previous radar reading.
    radar_memory: Option<RadarMemory>,
    /// Latest leader-acceleration estimate (`None`: unknown).
    leader_acc_estimate: Option<f64>,
    /// The Wiener processes' decay and gain factors for the step they were last computed
    /// for (they depend on the step and the parameters only).
    wiener: WienerFactors,
}

/// Decay `exp(−dt/τ)` and gain `√(2dt/τ)` of the Wiener processes for one step `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct WienerFactors {
    dt: f64,
    decay_estimate: f64,
    gain_estimate: f64,
    decay_drive: f64,
    gain_drive: f64,
}

impl WienerFactors {
    fn new(p: &EidmParams, dt: f64) -> Self {
        Self {
            dt,
            decay_estimate: (-dt / p.t_pers_estimate_s).exp(),
            gain_estimate: (2.0 * dt / p.t_pers_estimate_s).sqrt() * ESTIMATION_INNOVATION_SD,
            decay_drive: (-dt / p.t_pers_drive_s).exp(),
            gain_drive: (2.0 * dt / p.t_pers_drive_s).sqrt(),
        }
    }
}

impl Eidm {
    /// The letter a human driver broadcasts and is listed by (`H`; the automated laws'
    /// letters are [`ControllerKind::letter`](crate::ControllerKind::letter)).
    pub const LETTER: char = 'H';

    /// A driver with desired speed `desired_speed` [m/s] (overrides
    /// `params.desired_speed`) whose random stream is `RngStreams::new(seed).stream("eidm")`.
    pub fn new(params: EidmParams, desired_speed: f64, seed: u64) -> Result<Self, FieldError> {
        Self::with_rng(
            EidmParams {
                desired_speed,
                ..params
            },
            RngStreams::new(seed).stream("eidm"),
        )
    }

    /// A driver with `params` (including its desired speed) drawing from `rng`.
    pub fn with_rng(params: EidmParams, rng: SimRng) -> Result<Self, FieldError> {
        params.validate()?;
        Ok(Self {
            params,
            rng,
            w_gap: 0.0,
            gap_error: (params.sigma_gap * 0.0).exp(),
            w_speed: 0.0,
            w_error: 0.0,
            ap_counter: 0,
            stored: Perception {
                speed: 0.0,
                leader_speed: 0.0,
                gap: FREE_ROAD_GAP,
            },
            last_wanted_acc: 0.0,
            min_would_acc: 0.0,
            last_real_acc: 0.0,
            last_leader_acc: 0.0,
            t_off: -10.0,
            radar_memory: None,
            leader_acc_estimate: None,
            wiener: WienerFactors::new(&params, f64::NAN),
        })
    }

    /// The parameters (with this vehicle's desired speed).
    pub fn params(&self) -> &EidmParams {
        &self.params
    }

    /// Desired speed v0 [m/s].
    pub fn desired_speed(&self) -> f64 {
        self.params.desired_speed
    }

    /// Changes the desired speed at once (SUMO would ramp its internal v0 over `tPreview`).
    pub fn set_desired_speed(&mut self, desired_speed: f64) -> Result<(), FieldError> {
        positive("desired_speed", desired_speed)?;
        self.params.desired_speed = desired_speed;
        Ok(())
    }

    /// The latest estimate of the radar leader's acceleration [m/s²] (`None` until the
    /// target has been tracked for two consecutive calls).
    pub fn estimated_leader_acceleration(&self) -> Option<f64> {
        self.leader_acc_estimate
    }

    /// Stateless acceleration the driver would want now for own `speed` [m/s] and a
    /// hypothetical `leader` (SUMO's lane-change evaluation): IIDM with the current
    /// estimation errors, minimum of the free road and the leader, at most `accel`. No
    /// reaction time, CAH, driving error, jerk limit or drive-off; the state is unchanged.
    pub fn lane_change_acceleration(&self, speed: f64, leader: Option<RadarTarget>) -> f64 {
        let [a] = self.lane_change_accelerations(speed, [leader]);
        a
    }

    /// [`Self::lane_change_acceleration`] behind each of `leaders` at the same own `speed`
    /// [m/s]: the same numbers, with the free-road part and the perception error computed
    /// once for all of them.
    pub fn lane_change_accelerations<const N: usize>(
        &self,
        speed: f64,
        leaders: [Option<RadarTarget>; N],
    ) -> [f64; N] {
        let p = &self.params;
        let v0 = p.desired_speed.max(NUMERICAL_EPS);
        let speed = speed.max(0.0);
        let a_free = p.free_road_acceleration(speed, v0);
        let gap_error = self.gap_error();
        let accel_behind = |c: &Candidate| {
            let perceived = self.perceive_with(speed, c, gap_error);
            p.iidm_with_free_road(
                a_free,
                speed,
                perceived.gap,
                p.desired_gap(speed, perceived.leader_speed),
                v0,
            )
        };
        let [free, _] = self.candidates(None);
        // the free-road candidate first, then the leader's, as the minimum over both
        let free_road = free.map_or(f64::INFINITY, |c| f64::INFINITY.min(accel_behind(&c)));
        leaders.map(|leader| {
            let [_, target] = self.candidates(leader);
            target
                .map_or(free_road, |c| free_road.min(accel_behind(&c)))
                .min(p.accel)
        })
    }

    /// Free-road phantom and radar target as model-gap candidates.
    fn candidates(&self, radar: Option<RadarTarget>) -> [Option<Candidate>; 2] {
        let p = &self.params;
        let free = Candidate {
            gap: p.model_gap(FREE_ROAD_GAP + p.min_gap),
            speed: p.desired_speed,
        };
        let target = radar.map(|r| Candidate {
            gap: p.model_gap(r.gap),
            speed: r.speed.max(0.0),
        });
        [Some(free), target]
    }

    /// Current perception of a candidate, with the estimation errors (SUMO
    /// `current_est*`).
    fn perceive(&self, speed: f64, c: &Candidate) -> Perception {
        self.perceive_with(speed, c, self.gap_error())
    }

    /// The current factor on perceived gaps, `exp(σ_gap·w_gap)` [-].
    fn gap_error(&self) -> f64 {
        self.gap_error
    }

    /// [`Self::perceive`] with the gap factor ([`Self::gap_error`]) already computed.
    fn perceive_with(&self, speed: f64, c: &Candidate, gap_error: f64) -> Perception {
        let p = &self.params;
        Perception {
            speed,
            leader_speed: (c.speed - c.gap * p.sigma_leader * self.w_speed).max(0.0),
            gap: c.gap * gap_error,
        }
    }

    /// Updates the radar memory and the leader-acceleration estimate: the change of the
    /// radar leader speed since the previous call, if that call (at most two steps ago)
    /// saw the same target.
    fn observe_leader(&mut self, time_s: f64, dt: f64, speed: f64, radar: Option<RadarTarget>) {
        self.leader_acc_estimate = match (radar, self.radar_memory) {
            (Some(r), Some(m)) => {
                let elapsed = time_s - m.time_s;
                let expected_gap = m.gap
                    + elapsed * ((m.leader_speed + r.speed) / 2.0 - (m.ego_speed + speed) / 2.0);
                (elapsed > 0.0
                    && elapsed <= 2.0 * dt
                    && (r.gap - expected_gap).abs() <= TARGET_SWITCH_TOLERANCE)
                    .then(|| (r.speed - m.leader_speed) / elapsed)
            }
            _ => None,
        };
        self.radar_memory = radar.map(|r| RadarMemory {
            time_s,
            gap: r.gap,
            leader_speed: r.speed,
            ego_speed: speed,
        });
    }

    /// Advances the three Wiener processes by `dt`.
    fn advance_wiener(&mut self, dt: f64) {
        let p = self.params;
        // `!=` also catches the NaN step of a fresh driver
        if self.wiener.dt != dt {
            self.wiener = WienerFactors::new(&p, dt);
        }
        let f = self.wiener;
        self.w_gap =
            f.decay_estimate * self.w_gap + f.gain_estimate * standard_normal(&mut self.rng);
        self.gap_error = (p.sigma_gap * self.w_gap).exp();
        self.w_speed =
            f.decay_estimate * self.w_speed + f.gain_estimate * standard_normal(&mut self.rng);
        self.w_error = f.decay_drive * self.w_error + f.gain_drive * standard_normal(&mut self.rng);
    }

    /// One step with a lane-change speed advice (SUMO 1.28 `MSLCM_LC2013::_wantsChange`,
    /// "avoid overtaking on the right", default `lcOvertakeRight = 0`): the next speed is
    /// also at most `max(v_follow, v_l, v − b·dt)`, where `v_l` is the speed of
    /// `slower_left_leader` (the leader on the lane to the left) and `v_follow` the speed
    /// after one step of the stateless car-following evaluation behind it
    /// ([`Self::lane_change_acceleration`]). So the driver does not get faster than the
    /// slower left leader once it comes close, without braking below its speed. The advice
    /// enters where SUMO's lane-change model patches the speed: after the driving error,
    /// before the jerk limit (the braking it causes is jerk-limited, braking for the own
    /// radar target is not). Simplification: SUMO lets the speed fall to
    /// `max(v − b·dt, v_l − 10 km/h)` when its speed-gain wish to overtake on the left has
    /// built up; that state is not modelled (the `v_l` floor always holds).
    /// Whether the advice applies (the left leader is slower, the vehicle not congested)
    /// is the caller's decision; `None` is [`Controller::desired_acceleration`].
    /// Call exactly once per step instead of `desired_acceleration`.
    pub fn desired_acceleration_advised(
        &mut self,
        inputs: &ControlInputs<'_>,
        slower_left_leader: Option<RadarTarget>,
    ) -> f64 {
        self.step(inputs, slower_left_leader.map(Advice::SlowerLeftLeader))
    }

    /// One step with a lane-change model's wanted speed `speed_cap` [m/s] (`None`:
    /// [`Controller::desired_acceleration`]): the next speed is at most the cap, but never
    /// below what the comfortable deceleration allows. As SUMO's EIDM treats the speed
    /// its lane-change model patches in (`MSCFModel_EIDM::patchSpeedBeforeLCEIDM` hands
    /// the lane-change model the speed after the driving error; `finalizeSpeed` then
    /// applies the jerk limit to the patched speed), the cap enters after the driving
    /// error and before the jerk limit, so slowing down for it is jerk-limited.
    /// Call exactly once per step instead of `desired_acceleration`.
    pub fn desired_acceleration_capped(
        &mut self,
        inputs: &ControlInputs<'_>,
        speed_cap: Option<f64>,
    ) -> f64 {
        self.step(inputs, speed_cap.map(Advice::SpeedCap))
    }

    /// One step of the model (see the module docs); returns the acceleration.
    fn step(&mut self, inputs: &ControlInputs<'_>, advice: Option<Advice>) -> f64 {
        let dt = inputs.dt_s;
        if !(dt.is_finite() && dt > 0.0) {
            return 0.0;
        }
        let t = inputs.time_s;
        let v = inputs.ego.speed.max(0.0);
        let a_prev = inputs.ego.acceleration;
        self.observe_leader(t, dt, v, inputs.radar);
        let p = self.params;
        let v0 = p.desired_speed.max(NUMERICAL_EPS);
        let candidates = self.candidates(inputs.radar);
        // the free-road term at the true speed, shared by every evaluation at that speed
        let a_free = p.free_road_acceleration(v, v0);

        // acceleration wanted without reaction time (SUMO `wouldacc`): current perception,
        // plain desired gap, never a negative speed; the minimum over the free-road phantom
        // and the radar target. IIDM falls as s*/s grows, so the phantom's value is
        // computed only where its cheap lower bound does not already lie above the
        // target's (it cannot be the minimum, nor win the action point's choice, then)
        let floor_acc = -v / dt;
        let [free, target] = candidates;
        let free = free.unwrap_or_else(|| unreachable!("the free road is always a candidate"));
        let q_free = self.perceive(v, &free);
        let s_free = p.desired_gap(v, q_free.leader_speed);
        let target = target.map(|c| {
            let q = self.perceive(v, &c);
            let s = p.desired_gap(v, q.leader_speed);
            let acc = p.iidm_with_free_road(a_free, v, q.gap, s, v0);
            (c, q, s, acc)
        });
        let free_bound = p
            .iidm_lower_bound(a_free, v, q_free.gap, s_free, v0)
            .max(floor_acc);
        let free_acc = match target {
            Some((.., acc)) if acc.max(floor_acc) < free_bound => None,
            _ => Some(p.iidm_with_free_road(a_free, v, q_free.gap, s_free, v0)),
        };
        let would_acc = [free_acc, target.map(|(.., acc)| acc)]
            .into_iter()
            .flatten()
            .map(|acc| acc.max(floor_acc))
            .fold(f64::INFINITY, f64::min);

        // the perception the driver acts on, the binding candidate's true values and the
        // IIDM acceleration for it: at an action point the candidate with the lowest
        // (non-negative-speed) acceleration, the first one on a tie (the phantom's desired
        // gap is never raised: its gap is the free-road distance)
        let at_action_point = self.ap_counter == 0;
        let (perceived, observed, iidm) = if at_action_point {
            let mut best: Option<(f64, f64, Perception, Candidate)> = None;
            let interactions = [free_acc.map(|acc| (free, q_free, s_free, acc)), target];
            for (c, q, s_plain, plain) in interactions.into_iter().flatten() {
                let s = p.interaction_gap(&q, dt);
                let acc = if s.to_bits() == s_plain.to_bits() {
                    plain
                } else {
                    p.iidm_with_free_road(a_free, v, q.gap, s, v0)
                };
                let key = acc.max(-q.speed / dt);
                if best.is_none_or(|b| key.total_cmp(&b.0).is_lt()) {
                    best = Some((key, acc, q, c));
                }
            }
            let (_, acc, q, c) =
                best.unwrap_or_else(|| unreachable!("the free road is always a candidate"));
            (q, Some(c), acc)
        } else {
            let elapsed = f64::from(self.ap_counter) * dt;
            let s = self.stored;
            let speed = (s.speed + self.last_real_acc * elapsed).max(0.0);
            let leader_speed = (s.leader_speed + self.last_leader_acc * elapsed
                - s.gap * p.sigma_leader * self.w_speed)
                .max(0.0);
            let gap = (s.gap * self.gap_error()
                - ((s.speed + speed) / 2.0 - (s.leader_speed + leader_speed) / 2.0) * elapsed)
                .max(NUMERICAL_EPS);
            let q = Perception {
                speed,
                leader_speed,
                gap,
            };
            let acc = p.interaction(&q, dt, v0);
            (q, None, acc)
        };

        let wanted_acc = iidm.max(-perceived.speed / dt);

        // leader acceleration for the CAH: the radar target if within ŝ + 25 m
        let mut a_leader = NUMERICAL_EPS;
        if let Some(r) = inputs.radar {
            if perceived.leader_speed >= SPEED_EPS && r.gap <= perceived.gap + LEADER_LOOKUP_MARGIN
            {
                let s_star = p.desired_gap(perceived.speed, perceived.leader_speed);
                a_leader = self
                    .leader_acc_estimate
                    .unwrap_or(NUMERICAL_EPS)
                    .min(p.accel);
                if perceived.gap > 1.5 * s_star {
                    a_leader *= 1.5 * s_star / perceived.gap;
                }
            }
        }
        let mut acc = iidm;
        if self.t_off + p.t_acc_max_s + NUMERICAL_EPS < t && v > HALTING_SPEED {
            acc = p.cah_blend(acc, &perceived, a_leader);
        }
        // applied to the true speed, never negative, at most `accel`
        let model_acc = (((v + acc * dt).max(0.0)).min(v + p.accel * dt) - v) / dt;

        if let Some(c) = observed {
            self.stored = Perception {
                speed: v,
                leader_speed: c.speed,
                gap: c.gap,
            };
        }

        // bounds (SUMO finalizeSpeed): normal and emergency deceleration, acceleration
        let v_pos = v + model_acc * dt;
        let v_min_emergency = (v - p.emergency_decel * dt).max(0.0);
        let v_min = (v - p.decel * dt).max(0.0).min(v_pos.max(v_min_emergency));
        let v_max = v_min.max((v + p.accel * dt).min(v_pos));

        // driving error, stronger when the stored situation is uncritical
        let s = self.stored;
        let s_star = p.desired_gap(s.speed, s.leader_speed);
        let intensity = p
            .accel
            .min(DRIVING_ERROR_INTENSITY_MAX)
            .min((v_max - 0.5 * p.accel).max(0.0));
        let criticality = (s_star / s.gap - 0.5).clamp(-0.4, 0.0);
        let driving_error = p.sigma_error
            * self.w_error
            * intensity
            * (CRITICALITY_WEIGHT * CRITICALITY_WEIGHT * criticality * criticality + 1.0);
        let mut v_next = v_min.max(v_max + driving_error * dt);

        // lane-change speed advice (SUMO 1.28 LC2013 "avoid overtaking on the right"): the
        // speed following the left leader, but never below the left leader's speed nor
        // below what the comfortable deceleration allows; then bounded below by `v_min`
        match advice {
            Some(Advice::SlowerLeftLeader(left)) => {
                let v_follow = (v + self.lane_change_acceleration(v, Some(left)) * dt).max(0.0);
                let v_safe = v_follow.max(v - p.decel * dt).max(left.speed.max(0.0));
                v_next = v_next.min(v_safe).max(v_min);
            }
            Some(Advice::SpeedCap(cap)) => v_next = v_next.min(cap).max(v_min),
            None => {}
        }

        // jerk limit
        let drive_off_over = self.t_off + p.t_acc_max_s + NUMERICAL_EPS < t;
        if v_next > v && v > 2.0 * CLUTCH_ENGAGE_SPEED && drive_off_over {
            let jerk = if p.jerk_max * dt + a_prev < 0.0 {
                2.0 * p.jerk_max
            } else {
                p.jerk_max
            };
            v_next = (v + (v_next - v).min((jerk * dt + a_prev) * dt)).max(0.0);
        } else if v_next <= v && v_next < v_max - NUMERICAL_EPS && v > 2.0 * CLUTCH_ENGAGE_SPEED {
            let floor = (a_prev - p.jerk_max * dt) * dt;
            v_next = (v + (v_max - v).min((v_next - v).max(floor))).max(0.0);
        }

        // drive-off profile
        if v_next > 0.0 && v_next > v {
            if v < CLUTCH_ENGAGE_SPEED
                && self.t_off + DRIVE_OFF_REARM_S - NUMERICAL_EPS < t
                && at_action_point
                && a_prev < (p.accel / 4.0).min(0.2)
            {
                self.t_off = t;
            }
            if self.t_off + p.t_acc_max_s + NUMERICAL_EPS > t {
                let phase = ((t - self.t_off) * 2.0 / p.t_acc_max_s - p.m_begin) * p.m_flatness;
                v_next = v + (v_next - v) * (phase.tanh() + 1.0) / 2.0;
            }
        }

        if v_next > EST_REAC_THRESHOLD {
            self.advance_wiener(dt);
        }

        // action-point bookkeeping
        self.min_would_acc = self.min_would_acc.min(would_acc);
        if at_action_point {
            self.last_wanted_acc = wanted_acc;
            self.min_would_acc = wanted_acc;
            self.last_real_acc = model_acc;
            self.last_leader_acc = a_leader;
        }
        if f64::from(self.ap_counter) >= p.t_reaction_s / dt - 1.0 - NUMERICAL_EPS {
            self.ap_counter = 0;
        } else {
            self.ap_counter += 1;
        }
        if self.min_would_acc - self.last_wanted_acc < -p.epsilon_acc
            || self.min_would_acc < -p.emergency_decel
            || (v < EST_REAC_THRESHOLD && v_next < v)
        {
            self.ap_counter = 0;
        }

        (v_next - v) / dt
    }
}

impl Controller for Eidm {
    fn desired_acceleration(&mut self, inputs: &ControlInputs<'_>) -> f64 {
        self.step(inputs, None)
    }

    fn data_needs(&self) -> DataNeeds {
        DataNeeds {
            radar: true,
            ..DataNeeds::default()
        }
    }

    /// The IIDM equilibrium bumper gap behind a leader at the same constant speed `v`:
    /// `0.25 + s*(v, v)` with `s* = s0 + 0.05 + vT` (SUMO's 0.25 m tolerance and 0.05 m
    /// slack, module docs item 1). For `v ≤ v0` the IIDM has zero acceleration exactly
    /// there (unlike the IDM's `s*/√(1 − (v/v0)^δ)`). Above `v0` the IIDM has no
    /// equilibrium (it always decelerates towards `v0`); the same gap is returned, the one
    /// beyond which the driver behaves as on a free road.
    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        let p = &self.params;
        let v = speed.max(0.0);
        EquilibriumGap::Gap(p.bumper_gap(p.desired_gap(v, v)))
    }

    fn letter(&self) -> char {
        Self::LETTER
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::EgoState;
    use crate::powertrain::integrate_ballistic;

    const DT: f64 = 0.01;

    /// Simple closed loop: ego behind an optional leader moving with a given acceleration
    /// profile; ballistic integration of the clamped EIDM output.
    struct Run {
        eidm: Eidm,
        ego: (f64, f64, f64),       // position, speed, realised acceleration
        leader: Option<(f64, f64)>, // rear position, speed
        t: f64,
    }

    impl Run {
        fn new(eidm: Eidm, ego_speed: f64, leader: Option<(f64, f64)>) -> Self {
            Self {
                eidm,
                ego: (0.0, ego_speed, 0.0),
                leader,
                t: 0.0,
            }
        }

        /// One step; returns (command, gap after the step).
        fn step(&mut self, leader_accel: f64) -> (f64, Option<f64>) {
            let radar = self.leader.map(|(x, v)| RadarTarget {
                gap: x - self.ego.0,
                speed: v,
            });
            let inputs = ControlInputs {
                time_s: self.t,
                dt_s: DT,
                ego: EgoState {
                    position: self.ego.0,
                    speed: self.ego.1,
                    acceleration: self.ego.2,
                    command: 0.0,
                    length: 5.0,
                },
                radar,
                predecessor: None,
                leader: None,
                follower: None,
            };
            let u = self.eidm.desired_acceleration(&inputs);
            assert!(u.is_finite());
            let a = u.clamp(-9.0, 2.6);
            self.ego = integrate_ballistic(self.ego.0, self.ego.1, a, DT);
            if let Some((x, v)) = self.leader {
                let (x, v, _) = integrate_ballistic(x, v, leader_accel, DT);
                self.leader = Some((x, v));
            }
            self.t += DT;
            (u, self.leader.map(|(x, _)| x - self.ego.0))
        }
    }

    fn quiet() -> EidmParams {
        EidmParams::default().without_errors()
    }

    #[test]
    fn normal_variates_have_unit_variance_and_normal_tails() {
        let mut rng = RngStreams::new(11).stream("normal");
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the variance
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "variance {var}");
        // P(|X| > 2) = 0.0455 and P(|X| > 3) = 0.0027 for a standard normal
        let beyond = |k: f64| xs.iter().filter(|x| x.abs() > k).count() as f64 / n as f64;
        assert!((beyond(2.0) - 0.0455).abs() < 0.002, "{}", beyond(2.0));
        assert!((beyond(3.0) - 0.0027).abs() < 0.0005, "{}", beyond(3.0));
    }

    /// The inputs of a driver alone on the road at `time_s` with speed `v` and realised
    /// acceleration `a`.
    fn free_road_inputs(time_s: f64, dt_s: f64, v: f64, a: f64) -> ControlInputs<'static> {
        ControlInputs {
            time_s,
            dt_s,
            ego: EgoState {
                speed: v,
                acceleration: a,
                ..EgoState::default()
            },
            radar: None,
            predecessor: None,
            leader: None,
            follower: None,
        }
    }

    /// The standard deviation of a lone driver's speed over 3600 s at dt 0.1 s after 100 s,
    /// the mean over `seeds` drivers.
    fn free_road_speed_sd(params: EidmParams, desired: f64, seeds: u64) -> f64 {
        let dt = 0.1;
        let mut total = 0.0;
        for seed in 0..seeds {
            let mut eidm = Eidm::new(params, desired, seed).unwrap();
            let (mut v, mut a, mut t) = (desired, 0.0, 0.0);
            let (mut n, mut sum, mut sum_sq) = (0.0, 0.0, 0.0);
            for k in 0..37_000 {
                let u = eidm.desired_acceleration(&free_road_inputs(t, dt, v, a));
                let v1 = (v + u * dt).max(0.0);
                a = (v1 - v) / dt;
                v = v1;
                t += dt;
                if k >= 1000 {
                    n += 1.0;
                    sum += v;
                    sum_sq += v * v;
                }
            }
            total += (sum_sq / n - (sum / n) * (sum / n)).sqrt();
        }
        total / seeds as f64
    }

    #[test]
    fn a_lone_driver_s_speed_fluctuates_as_in_sumo() {
        // SUMO 1.28, one EIDM driver alone at 30 m/s with its default errors, dt 0.1 s, the
        // speed's standard deviation over 3600 s: 0.305 m/s (80 seeds; 0.010 from seed to
        // seed), 0.402 m/s with accel 1.2 (where the intensity bound does not bind)
        let sd = free_road_speed_sd(EidmParams::default(), 30.0, 8);
        assert!((sd - 0.305).abs() < 0.03, "{sd} against SUMO's 0.305");
        let gentle = EidmParams {
            accel: 1.2,
            ..EidmParams::default()
        };
        let sd = free_road_speed_sd(gentle, 30.0, 8);
        assert!((sd - 0.402).abs() < 0.04, "{sd} against SUMO's 0.402");
    }

    #[test]
    fn behind_a_just_stopped_leader_the_cah_floors_its_speed_at_one_centimetre_per_second() {
        // One step of SUMO 1.28's EIDM (errors off, desired speed 30 m/s, dt 0.1 s), read
        // back from a deterministic run: the follower at 2.7602942288727128 m/s, 4.6475889589598864 m
        // (bumper) behind a leader that has just stopped, wants -2.8114805143754484 m/s².
        // The leader is below the floor, so its acceleration is SUMO's "none" (0.001 m/s²)
        // and its speed enters the CAH as the floor; 0.001 m/s as the floor gives -2.81253.
        let p = EidmParams {
            desired_speed: 30.0,
            ..EidmParams::default()
        }
        .without_errors();
        let perceived = Perception {
            speed: 2.760_294_228_872_713,
            leader_speed: 0.0,
            gap: p.model_gap(4.647_588_958_959_886),
        };
        let iidm = p.interaction(&perceived, 0.1, 30.0);
        let wanted = p.cah_blend(iidm, &perceived, NUMERICAL_EPS);
        assert!(
            (wanted - -2.8114805143754484).abs() < 1e-12,
            "{wanted} against SUMO's -2.8114805143754484"
        );
    }

    #[test]
    fn the_free_road_bound_lies_below_every_iidm_value_it_stands_for() {
        // a sweep over speeds, desired speeds and gap ratios, the phantom's small ones and
        // a leader's large ones: the bound is below the value by at least the margin
        let p = EidmParams::default();
        let mut checked = 0;
        for v0 in [5.0, 20.0, 27.8, 36.1] {
            for k in 0..=60 {
                let v = v0 * f64::from(k) / 60.0;
                let a_free = p.free_road_acceleration(v, v0);
                for j in 1..200 {
                    let z = f64::from(j) / 200.0;
                    let (gap, s) = (500.0, 500.0 * z);
                    let bound = p.iidm_lower_bound(a_free, v, gap, s, v0);
                    let value = p.iidm_with_free_road(a_free, v, gap, s, v0);
                    assert!(
                        bound <= value - DOMINANCE_MARGIN / 2.0,
                        "v {v} v0 {v0} z {z}: bound {bound} value {value}"
                    );
                    checked += usize::from(bound.is_finite());
                }
            }
        }
        // the bound exists wherever z < 1 below v0 with a positive free-road term
        assert!(checked > 40_000, "{checked}");
        // and it is close where it matters: the phantom's z = 0.1 far below v0
        let a_free = p.free_road_acceleration(10.0, 36.1);
        let bound = p.iidm_lower_bound(a_free, 10.0, 500.0, 50.0, 36.1);
        assert!((p.iidm_with_free_road(a_free, 10.0, 500.0, 50.0, 36.1) - bound) < 1e-3);
    }

    #[test]
    fn whole_exponents_are_products_within_an_ulp_or_two_of_powf() {
        for &x in &[0.0, 0.1, 0.5, 0.999, 1.0, 1.3] {
            for &e in &[0.0, 1.0, 2.0, 4.0, 7.0] {
                let (p, q) = (power(x, e), f64::powf(x, e));
                assert!(
                    (p - q).abs() <= 4.0 * f64::EPSILON * q.abs(),
                    "{x}^{e}: {p} vs {q}"
                );
            }
        }
        assert_eq!(power(0.5, 4.0), 0.0625);
        assert_eq!(power(2.0, 2.5), 2.0f64.powf(2.5));
    }

    #[test]
    fn defaults_are_sumo_and_validate() {
        let p = EidmParams::default();
        assert_eq!((p.accel, p.decel, p.emergency_decel), (2.6, 4.5, 9.0));
        assert_eq!((p.tau_s, p.min_gap, p.delta), (1.0, 2.5, 4.0));
        assert_eq!((p.t_reaction_s, p.coolness), (0.5, 0.99));
        assert_eq!(
            (p.sigma_leader, p.sigma_gap, p.sigma_error),
            (0.02, 0.1, 0.04)
        );
        assert_eq!((p.t_pers_estimate_s, p.t_pers_drive_s), (10.0, 3.0));
        assert_eq!((p.jerk_max, p.epsilon_acc, p.t_acc_max_s), (3.0, 1.0, 1.2));
        assert_eq!((p.m_flatness, p.m_begin, p.length), (2.0, 0.7, 5.0));
        p.validate().unwrap();
        let bad = EidmParams { coolness: 1.5, ..p };
        assert_eq!(bad.validate().unwrap_err().path.to_string(), "coolness");
        let bad = EidmParams { decel: 0.0, ..p };
        assert_eq!(bad.validate().unwrap_err().path.to_string(), "decel");
        assert!(Eidm::new(p, -1.0, 1).is_err());
    }

    #[test]
    fn free_road_from_rest_reaches_v0_without_overshoot() {
        let v0 = 30.0;
        let mut run = Run::new(Eidm::new(quiet(), v0, 7).unwrap(), 0.0, None);
        let mut v_max: f64 = 0.0;
        for _ in 0..(150.0 / DT) as usize {
            run.step(0.0);
            v_max = v_max.max(run.ego.1);
        }
        assert!(run.ego.1 > 0.99 * v0, "v = {}", run.ego.1);
        assert!(v_max <= v0 + 0.01, "v_max = {v_max}");
    }

    #[test]
    fn settles_at_iidm_equilibrium_behind_constant_speed_leader() {
        let (v0, v_l) = (30.0, 20.0);
        // independent: s* = s0 + 0.05 (SUMO slack) + v T, plus SUMO's 0.25 m tolerance
        let expected = 0.25 + 2.5 + 0.05 + v_l * 1.0;
        let eidm = Eidm::new(quiet(), v0, 3).unwrap();
        assert_eq!(eidm.equilibrium_gap(v_l), EquilibriumGap::Gap(expected));
        let mut run = Run::new(eidm, v_l, Some((60.0, v_l)));
        let mut gap = 0.0;
        for _ in 0..(300.0 / DT) as usize {
            gap = run.step(0.0).1.unwrap();
        }
        assert!((gap - expected).abs() < 0.05, "gap {gap} vs {expected}");
        assert!((run.ego.1 - v_l).abs() < 0.01, "v = {}", run.ego.1);
    }

    #[test]
    fn iidm_has_no_equilibrium_above_v0() {
        let eidm = Eidm::new(quiet(), 20.0, 1).unwrap();
        let p = eidm.params();
        let v = 22.0;
        let EquilibriumGap::Gap(g) = eidm.equilibrium_gap(v) else {
            panic!("EIDM equilibrium is a gap")
        };
        assert!((g - (0.25 + 2.55 + v)).abs() < 1e-12);
        // the free-road deceleration −b(1 − (v0/v)^(aδ/b)) at and beyond that gap
        let a_free = -4.5 * (1.0 - (20.0f64 / v).powf(2.6 * 4.0 / 4.5));
        let s = p.desired_gap(v, v);
        for gap in [g - 0.25, 2.0 * g, 100.0 * g] {
            assert!((p.iidm(v, gap, s, 20.0) - a_free).abs() < 1e-12);
        }
        assert!(a_free < 0.0);
    }

    #[test]
    fn drive_off_and_jerk_limit_from_standstill() {
        let p = quiet();
        let mut run = Run::new(Eidm::new(p, 30.0, 11).unwrap(), 0.0, None);
        let mut prev = 0.0;
        let mut first = true;
        // analytic maximum slope of the drive-off profile: a·M_flatness/t_accmax
        let drive_off_jerk = p.accel * p.m_flatness / p.t_acc_max_s;
        for k in 0..(40.0 / DT) as usize {
            let t = k as f64 * DT;
            let (u, _) = run.step(0.0);
            let jerk = (u - prev) / DT;
            if first {
                // the profile starts at (tanh(−M_begin·M_flatness) + 1)/2 of the IIDM value
                let start = ((-p.m_begin * p.m_flatness).tanh() + 1.0) / 2.0;
                assert!((u - start * p.accel).abs() < 1e-3, "first u = {u}");
                first = false;
            } else if t <= p.t_acc_max_s + 1e-9 {
                assert!(jerk <= drive_off_jerk + 1e-6, "t = {t}: jerk {jerk}");
            } else {
                assert!(jerk <= p.jerk_max + 1e-6, "t = {t}: jerk {jerk}");
            }
            prev = u;
        }
    }

    fn trace(seed: u64) -> Vec<f64> {
        let mut run = Run::new(
            Eidm::new(EidmParams::default(), 33.0, seed).unwrap(),
            25.0,
            Some((50.0, 25.0)),
        );
        (0..3000)
            .map(|k| {
                run.step(if (1000..1500).contains(&k) { -1.0 } else { 0.0 })
                    .0
            })
            .collect()
    }

    #[test]
    fn same_seed_same_sequence_different_seed_different() {
        let a = trace(5);
        assert_eq!(a, trace(5));
        assert_ne!(a, trace(6));
    }

    #[test]
    fn emergency_stop_behind_stopped_car_without_collision() {
        let cases = [
            (quiet(), 0),
            (EidmParams::default(), 1),
            (EidmParams::default(), 2),
            (EidmParams::default(), 3),
        ];
        for (params, seed) in cases {
            let mut run = Run::new(
                Eidm::new(params, 30.0, seed).unwrap(),
                20.0,
                Some((60.0, 0.0)),
            );
            let mut min_gap = f64::INFINITY;
            for _ in 0..(60.0 / DT) as usize {
                let gap = run.step(0.0).1.unwrap();
                min_gap = min_gap.min(gap);
            }
            assert!(min_gap > 0.0, "seed {seed}: min gap {min_gap}");
            assert!(
                run.ego.1 < 0.05,
                "seed {seed}: still moving at {}",
                run.ego.1
            );
        }
    }

    #[test]
    fn leader_acceleration_is_estimated_from_radar_speed() {
        let mut run = Run::new(
            Eidm::new(quiet(), 30.0, 1).unwrap(),
            20.0,
            Some((40.0, 20.0)),
        );
        run.step(-2.0);
        assert_eq!(run.eidm.estimated_leader_acceleration(), None);
        run.step(-2.0);
        let a = run.eidm.estimated_leader_acceleration().unwrap();
        assert!((a + 2.0).abs() < 1e-9, "a_l = {a}");
        // a new target far from the predicted gap: unknown again
        run.leader = Some((run.leader.unwrap().0 + 10.0, 20.0));
        run.step(0.0);
        assert_eq!(run.eidm.estimated_leader_acceleration(), None);
    }

    #[test]
    fn trait_surface_and_lane_change_evaluation() {
        let eidm = Eidm::new(EidmParams::default(), 30.0, 1).unwrap();
        assert_eq!(eidm.letter(), 'H');
        assert_eq!(
            eidm.data_needs(),
            DataNeeds {
                radar: true,
                ..DataNeeds::default()
            }
        );
        // far leader: close to free acceleration; close slow leader: braking
        let free = eidm.lane_change_acceleration(20.0, None);
        assert!((free - 2.6 * (1.0 - (20.0f64 / 30.0).powi(4))).abs() < 0.05);
        let close = eidm.lane_change_acceleration(
            20.0,
            Some(RadarTarget {
                gap: 10.0,
                speed: 15.0,
            }),
        );
        assert!(close < -2.0);
    }

    #[test]
    fn survives_leader_emergency_braking_from_equilibrium() {
        for seed in 0..6u64 {
            let params = if seed == 0 {
                quiet()
            } else {
                EidmParams::default()
            };
            let eidm = Eidm::new(params, 30.0, seed).unwrap();
            let EquilibriumGap::Gap(g0) = eidm.equilibrium_gap(25.0) else {
                panic!("EIDM equilibrium is a gap")
            };
            let mut run = Run::new(eidm, 25.0, Some((g0, 25.0)));
            let mut min_gap = f64::INFINITY;
            for k in 0..3000 {
                let (_, gap) = run.step(if k >= 1000 { -9.0 } else { 0.0 });
                min_gap = min_gap.min(gap.unwrap());
            }
            assert!(min_gap > 1.0, "seed {seed}: min gap {min_gap}");
        }
    }

    #[test]
    fn reacts_before_the_next_action_point_when_the_situation_worsens() {
        // reaction time 2 s: action points at 0, 2, 4, ... s; the leader brakes at 10.3 s
        let params = EidmParams {
            t_reaction_s: 2.0,
            ..quiet()
        };
        let eidm = Eidm::new(params, 30.0, 1).unwrap();
        let EquilibriumGap::Gap(g0) = eidm.equilibrium_gap(25.0) else {
            panic!("EIDM equilibrium is a gap")
        };
        let mut run = Run::new(eidm, 25.0, Some((g0, 25.0)));
        let start = 1030;
        let mut reacted_at = None;
        for k in 0..1200 {
            let (u, _) = run.step(if k >= start { -9.0 } else { 0.0 });
            if k >= start && u < -1.0 && reacted_at.is_none() {
                reacted_at = Some(k);
            }
        }
        let delay = (reacted_at.expect("the follower brakes") - start) as f64 * DT;
        assert!(delay < 0.5, "reaction after {delay} s");
    }

    #[test]
    fn slower_left_leader_advice_caps_speed_without_hard_braking() {
        let driver = || Eidm::new(EidmParams::default(), 130.0 / 3.6, 7).unwrap();
        let inputs = |t: f64, v: f64, a: f64| free_road_inputs(t, 0.1, v, a);
        // no advice: identical to the plain controller, step by step
        let (mut plain, mut advised) = (driver(), driver());
        let (mut v, mut a) = (30.0, 0.0);
        for k in 0..50 {
            let i = inputs(f64::from(k) * 0.1, v, a);
            let u = plain.desired_acceleration(&i);
            assert_eq!(u, advised.desired_acceleration_advised(&i, None));
            (v, a) = (v + u * 0.1, u);
        }
        // a slower left leader close ahead: the driver stops accelerating and brakes
        // gently (jerk-limited), never harder than b, never below the leader's speed
        let left = RadarTarget {
            gap: 8.0,
            speed: 29.0,
        };
        let mut d = driver();
        let (mut v, mut a) = (30.0, 0.0);
        for k in 0..100 {
            let u = d.desired_acceleration_advised(&inputs(f64::from(k) * 0.1, v, a), Some(left));
            assert!((-4.5 - 1e-9..=1e-9).contains(&u), "{u}");
            (v, a) = (v + u * 0.1, u);
            assert!(v >= 29.0 - 0.45 - 1e-9, "{v}");
        }
        assert!(v < 29.5, "{v}");
        // far behind the slower left leader the advice does not bind
        let far = RadarTarget {
            gap: 240.0,
            speed: 29.0,
        };
        let (mut plain, mut advised) = (driver(), driver());
        let i = inputs(0.0, 30.0, 0.0);
        assert_eq!(
            plain.desired_acceleration(&i),
            advised.desired_acceleration_advised(&i, Some(far))
        );
    }

    #[test]
    fn a_speed_cap_is_reached_jerk_limited_and_then_held() {
        let dt = 0.1;
        let mut d = Eidm::new(quiet(), 130.0 / 3.6, 3).unwrap();
        let cap = 25.0;
        let (mut v, mut a) = (30.0, 0.0);
        for k in 0..200 {
            let inputs = free_road_inputs(f64::from(k) * dt, dt, v, a);
            let u = d.desired_acceleration_capped(&inputs, Some(cap));
            // braking for the cap grows by at most jerk_max·dt per step, never beyond b
            assert!(
                u >= a - 3.0 * dt - 1e-9 && u >= -4.5 - 1e-9,
                "step {k}: {a} -> {u}"
            );
            (v, a) = (v + u * dt, u);
        }
        assert!(v <= cap + 1e-6 && v > cap - 0.5, "{v}");
    }
}
