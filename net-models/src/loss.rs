//! Packet-loss models: Bernoulli, Gilbert–Elliott (bursty, per link) and a
//! distance-dependent packet delivery ratio.
//!
//! Every model decides one beacon on one [`Link`] with [`LossModel::is_lost`], drawing
//! its random numbers only from the [`SimRng`] it is handed. The number of draws per
//! beacon is fixed by the model (documented on each one), so a run is reproducible from
//! its seed alone.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use sim_core::error::{positive, probability};
use sim_core::rand::RngExt as _;
use sim_core::{FieldError, SimRng, VehicleId};

use crate::Link;

/// Parameters of independent (Bernoulli) loss: every beacon on every link is lost with
/// the same probability, independently of everything else.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BernoulliParams {
    /// Loss probability per beacon [-], in [0, 1]. Default 0.1.
    pub loss: f64,
}

impl Default for BernoulliParams {
    fn default() -> Self {
        Self { loss: 0.1 }
    }
}

impl BernoulliParams {
    /// Checks every field; errors name the field (`loss`).
    pub fn validate(&self) -> Result<(), FieldError> {
        probability("loss", self.loss)
    }
}

/// Bernoulli loss, validated (one uniform draw per beacon: lost iff `u < loss`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bernoulli {
    params: BernoulliParams,
}

impl Bernoulli {
    /// Validates `params`.
    pub fn new(params: BernoulliParams) -> Result<Self, FieldError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &BernoulliParams {
        &self.params
    }

    /// Decides one beacon.
    pub fn is_lost(&mut self, rng: &mut SimRng) -> bool {
        rng.random::<f64>() < self.params.loss
    }
}

/// Parameters of Gilbert–Elliott bursty loss: a two-state (Good/Bad) Markov chain per
/// directed link, stepping once per beacon on that link, with a loss probability per
/// state.
///
/// Closed forms (used by the tests), with `p = p_good_to_bad`, `q = p_bad_to_good`:
/// - stationary probabilities `π_B = p / (p + q)`, `π_G = q / (p + q)`;
/// - stationary loss `π_B·loss_bad + π_G·loss_good` ([`Self::stationary_loss`]);
/// - the time spent in Bad is geometric with mean `1/q` beacons, so with
///   `loss_bad = 1, loss_good = 0` a loss burst lasts `1/q` beacons on average
///   ([`Self::mean_burst_length`]);
/// - the chain's second eigenvalue `λ = 1 − p − q` ([`Self::lambda`]) is the lag-one
///   correlation of the state: `P(X_{k+m} = B | X_k) − π_B` decays as `λ^m`.
///
/// The defaults (`p = 0.02`, `q = 0.2`, `loss_good = 0`, `loss_bad = 1`) give a
/// stationary loss of 9.1 % in bursts of 5 beacons (0.5 s at 10 Hz) on average, an
/// illustrative bursty V2X channel of the kind used in platooning robustness studies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GilbertElliottParams {
    /// Probability of moving Good → Bad at a beacon [-], in [0, 1]. Default 0.02.
    pub p_good_to_bad: f64,
    /// Probability of moving Bad → Good at a beacon [-], in (0, 1] (0 would make Bad
    /// absorbing). Default 0.2.
    pub p_bad_to_good: f64,
    /// Loss probability in the Good state [-], in [0, 1]. Default 0.
    pub loss_good: f64,
    /// Loss probability in the Bad state [-], in [0, 1]. Default 1.
    pub loss_bad: f64,
}

impl Default for GilbertElliottParams {
    fn default() -> Self {
        Self {
            p_good_to_bad: 0.02,
            p_bad_to_good: 0.2,
            loss_good: 0.0,
            loss_bad: 1.0,
        }
    }
}

impl GilbertElliottParams {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        probability("p_good_to_bad", self.p_good_to_bad)?;
        probability("p_bad_to_good", self.p_bad_to_good)?;
        if self.p_bad_to_good == 0.0 {
            return Err(FieldError::new(
                "p_bad_to_good",
                0,
                "a probability in (0, 1]",
            ));
        }
        probability("loss_good", self.loss_good)?;
        probability("loss_bad", self.loss_bad)
    }

    /// Stationary probability of the Bad state, `π_B = p_gb / (p_gb + p_bg)`.
    pub fn stationary_bad(&self) -> f64 {
        self.p_good_to_bad / (self.p_good_to_bad + self.p_bad_to_good)
    }

    /// Long-run loss fraction, `π_B·loss_bad + π_G·loss_good`.
    pub fn stationary_loss(&self) -> f64 {
        let bad = self.stationary_bad();
        bad * self.loss_bad + (1.0 - bad) * self.loss_good
    }

    /// Mean number of consecutive beacons spent in the Bad state, `1 / p_bad_to_good`
    /// (the mean loss-burst length when `loss_bad = 1` and `loss_good = 0`).
    pub fn mean_burst_length(&self) -> f64 {
        1.0 / self.p_bad_to_good
    }

    /// Second eigenvalue of the transition matrix, `λ = 1 − p_gb − p_bg` ∈ (−1, 1].
    pub fn lambda(&self) -> f64 {
        1.0 - self.p_good_to_bad - self.p_bad_to_good
    }
}

/// State of one Gilbert–Elliott chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GeState {
    /// Few or no losses.
    Good,
    /// Many or all beacons lost.
    Bad,
}

/// Gilbert–Elliott loss with one chain per directed link (sender, receiver).
///
/// A link's chain starts at its first beacon, in a state drawn from the stationary
/// distribution (one uniform draw), so the loss process is stationary from the first
/// beacon on; at every later beacon it first steps (one draw) and then decides the loss
/// in the new state (one draw). Chains are kept in a `BTreeMap` keyed by
/// (sender, receiver): iteration order, should it ever matter, is deterministic.
#[derive(Debug, Clone, PartialEq)]
pub struct GilbertElliott {
    params: GilbertElliottParams,
    links: BTreeMap<(VehicleId, VehicleId), GeState>,
}

impl GilbertElliott {
    /// Validates `params`; no link has a chain yet.
    pub fn new(params: GilbertElliottParams) -> Result<Self, FieldError> {
        params.validate()?;
        Ok(Self {
            params,
            links: BTreeMap::new(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &GilbertElliottParams {
        &self.params
    }

    /// Current state of the chain of `sender → receiver` (`None`: no beacon yet).
    pub fn state(&self, sender: VehicleId, receiver: VehicleId) -> Option<GeState> {
        self.links.get(&(sender, receiver)).copied()
    }

    /// Steps the link's chain and decides one beacon.
    pub fn is_lost(&mut self, link: &Link, rng: &mut SimRng) -> bool {
        let p = &self.params;
        let state = match self.links.get_mut(&(link.sender, link.receiver)) {
            Some(state) => {
                let u = rng.random::<f64>();
                *state = match *state {
                    GeState::Good if u < p.p_good_to_bad => GeState::Bad,
                    GeState::Bad if u < p.p_bad_to_good => GeState::Good,
                    s => s,
                };
                *state
            }
            None => {
                let state = if rng.random::<f64>() < p.stationary_bad() {
                    GeState::Bad
                } else {
                    GeState::Good
                };
                self.links.insert((link.sender, link.receiver), state);
                state
            }
        };
        let loss = match state {
            GeState::Good => p.loss_good,
            GeState::Bad => p.loss_bad,
        };
        rng.random::<f64>() < loss
    }
}

/// Parameters of a distance-dependent packet delivery ratio, a logistic fit
/// `PDR(d) = 1 / (1 + exp((d − d50) / s))`.
///
/// The curve is 1 at short range, falls through 0.5 at `d = d50` and reaches 0 far away;
/// `s` sets the width of the transition (PDR goes from 0.73 to 0.27 between
/// `d50 − s` and `d50 + s`, and from 0.95 to 0.05 over `d50 ± 2.94·s`). This sigmoid is
/// the usual shape of measured and simulated 802.11p/DSRC PDR-versus-distance curves;
/// the defaults (`d50` = 300 m, `s` = 30 m) are illustrative of a highway channel, not a
/// fit to one measurement. The distance is the link's front-bumper to front-bumper
/// distance at send time ([`Link::distance_m`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistancePdrParams {
    /// Distance at which PDR = 0.5 \[m\], finite and > 0. Default 300.
    pub d50_m: f64,
    /// Steepness (logistic scale) `s` \[m\], finite and > 0. Default 30.
    pub steepness_m: f64,
}

impl Default for DistancePdrParams {
    fn default() -> Self {
        Self {
            d50_m: 300.0,
            steepness_m: 30.0,
        }
    }
}

impl DistancePdrParams {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        positive("d50_m", self.d50_m)?;
        positive("steepness_m", self.steepness_m)
    }

    /// Packet delivery ratio at distance `d` \[m\]: `1 / (1 + exp((d − d50)/s))`,
    /// non-increasing in `d`, in [0, 1].
    pub fn pdr(&self, distance_m: f64) -> f64 {
        1.0 / (1.0 + ((distance_m - self.d50_m) / self.steepness_m).exp())
    }
}

/// Distance-dependent loss, validated (one uniform draw per beacon: lost iff
/// `u ≥ PDR(d)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DistancePdr {
    params: DistancePdrParams,
}

impl DistancePdr {
    /// Validates `params`.
    pub fn new(params: DistancePdrParams) -> Result<Self, FieldError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> &DistancePdrParams {
        &self.params
    }

    /// Packet delivery ratio at `distance_m` (see [`DistancePdrParams::pdr`]).
    pub fn pdr(&self, distance_m: f64) -> f64 {
        self.params.pdr(distance_m)
    }

    /// Decides one beacon on `link`.
    pub fn is_lost(&mut self, link: &Link, rng: &mut SimRng) -> bool {
        rng.random::<f64>() >= self.pdr(link.distance_m)
    }
}

/// The loss half of a [`crate::ComposedChannel`].
#[derive(Debug, Clone, PartialEq)]
pub enum LossModel {
    /// Nothing is lost (no random draw).
    None,
    /// Independent loss.
    Bernoulli(Bernoulli),
    /// Bursty loss, one chain per link.
    GilbertElliott(GilbertElliott),
    /// Loss growing with the sender–receiver distance.
    DistancePdr(DistancePdr),
}

impl Default for LossModel {
    /// No loss.
    fn default() -> Self {
        Self::None
    }
}

impl LossModel {
    /// Decides whether `link` loses its current beacon (stepping per-link state).
    pub fn is_lost(&mut self, link: &Link, rng: &mut SimRng) -> bool {
        match self {
            Self::None => false,
            Self::Bernoulli(m) => m.is_lost(rng),
            Self::GilbertElliott(m) => m.is_lost(link, rng),
            Self::DistancePdr(m) => m.is_lost(link, rng),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::RngStreams;

    const N: usize = 100_000;

    fn link(s: u32, r: u32, d: f64) -> Link {
        Link {
            sender: VehicleId(s),
            receiver: VehicleId(r),
            distance_m: d,
        }
    }

    fn rng(name: &str) -> SimRng {
        RngStreams::new(20_261_214).stream(name)
    }

    /// |x − mean| ≤ 3σ, with a readable failure.
    fn within_3_sigma(what: &str, x: f64, mean: f64, sigma: f64) {
        println!(
            "{what}: {x:.5} vs closed form {mean:.5}, σ = {sigma:.2e}, z = {:+.2}",
            (x - mean) / sigma
        );
        assert!(
            (x - mean).abs() <= 3.0 * sigma,
            "{what}: {x} vs {mean} ± 3·{sigma}"
        );
    }

    #[test]
    fn bernoulli_loss_rate_is_p_within_3_sigma() {
        for p in [0.1, 0.5] {
            let mut m = Bernoulli::new(BernoulliParams { loss: p }).unwrap();
            let mut r = rng("bernoulli");
            let lost = (0..N).filter(|_| m.is_lost(&mut r)).count();
            let sigma = (p * (1.0 - p) / N as f64).sqrt();
            within_3_sigma("bernoulli loss", lost as f64 / N as f64, p, sigma);
        }
    }

    #[test]
    fn bernoulli_extremes_are_exact() {
        let mut r = rng("extremes");
        let mut never = Bernoulli::new(BernoulliParams { loss: 0.0 }).unwrap();
        let mut always = Bernoulli::new(BernoulliParams { loss: 1.0 }).unwrap();
        assert!((0..1000).all(|_| !never.is_lost(&mut r) && always.is_lost(&mut r)));
    }

    /// Loss indicators and Bad-state run lengths of one link over `N` beacons.
    fn ge_sample(params: GilbertElliottParams, seed_name: &str) -> (Vec<bool>, Vec<usize>) {
        let mut m = GilbertElliott::new(params).unwrap();
        let mut r = rng(seed_name);
        let l = link(0, 1, 10.0);
        let mut lost = Vec::with_capacity(N);
        let mut states = Vec::with_capacity(N);
        for _ in 0..N {
            lost.push(m.is_lost(&l, &mut r));
            states.push(m.state(l.sender, l.receiver) == Some(GeState::Bad));
        }
        (lost, complete_runs(&states))
    }

    /// Lengths of the runs of `true`, leaving out a run cut by the end of the sample. A
    /// run already under way at the start is kept: the chain starts stationary and the
    /// time left in Bad is geometric with the same law (memorylessness), so it is not
    /// biased. The burst-length σ is then that of a mean of i.i.d. geometric lengths,
    /// sqrt((1 − p_bg)/p_bg² / bursts).
    fn complete_runs(xs: &[bool]) -> Vec<usize> {
        let mut runs = Vec::new();
        let mut current = 0;
        for &x in xs {
            if x {
                current += 1;
            } else if current > 0 {
                runs.push(current);
                current = 0;
            }
        }
        runs
    }

    /// σ of the loss fraction of a stationary Gilbert–Elliott link over n beacons.
    ///
    /// The loss indicator L_k has variance q(1 − q), q = stationary loss, and lag-m
    /// covariance Δ²·π_B·π_G·λ^m (Δ = loss_bad − loss_good, λ = 1 − p_gb − p_bg): the
    /// per-state Bernoulli draws are independent given the states, and the state
    /// indicator's autocovariance is π_B·π_G·λ^m. Summing, for large n,
    /// Var(mean) ≈ [q(1 − q) + 2Δ²·π_B·π_G·λ/(1 − λ)] / n. With loss_bad = 1 and
    /// loss_good = 0 this is the familiar π_B·π_G/n · (1 + λ)/(1 − λ), i.e. the
    /// i.i.d. variance times the variance inflation factor (1 + λ)/(1 − λ).
    fn ge_loss_sigma(p: &GilbertElliottParams, n: usize) -> f64 {
        let q = p.stationary_loss();
        let b = p.stationary_bad();
        let lambda = p.lambda();
        let delta = p.loss_bad - p.loss_good;
        let var = q * (1.0 - q) + 2.0 * delta * delta * b * (1.0 - b) * lambda / (1.0 - lambda);
        (var / n as f64).sqrt()
    }

    #[test]
    fn gilbert_elliott_closed_forms() {
        let p = GilbertElliottParams {
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        assert!((p.stationary_bad() - 1.0 / 6.0).abs() < 1e-15);
        assert!((p.stationary_loss() - 1.0 / 6.0).abs() < 1e-15);
        assert!((p.mean_burst_length() - 4.0).abs() < 1e-15);
        assert!((p.lambda() - 0.7).abs() < 1e-15);
        // the general σ formula reduces to the variance-inflation form for Δ = 1
        let b = p.stationary_bad();
        let vif = (1.0 + p.lambda()) / (1.0 - p.lambda());
        let expected = (b * (1.0 - b) * vif / N as f64).sqrt();
        assert!((ge_loss_sigma(&p, N) - expected).abs() < 1e-15);
        let d = GilbertElliottParams::default();
        assert!((d.stationary_loss() - 0.02 / 0.22).abs() < 1e-15);
        assert!((d.mean_burst_length() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn gilbert_elliott_stationary_loss_and_burst_length_within_3_sigma() {
        let p = GilbertElliottParams {
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        let (lost, bursts) = ge_sample(p, "ge-pure");
        let loss = lost.iter().filter(|&&l| l).count() as f64 / N as f64;
        within_3_sigma("GE loss", loss, p.stationary_loss(), ge_loss_sigma(&p, N));
        // with loss_bad = 1, loss_good = 0 the loss bursts are the Bad runs
        assert_eq!(complete_runs(&lost), bursts);
        let q = p.p_bad_to_good;
        let mean = bursts.iter().sum::<usize>() as f64 / bursts.len() as f64;
        let sigma = ((1.0 - q) / (q * q) / bursts.len() as f64).sqrt();
        within_3_sigma("GE burst length", mean, p.mean_burst_length(), sigma);
        assert!(bursts.len() > 3000, "{} bursts", bursts.len());
    }

    #[test]
    fn gilbert_elliott_lossy_states_match_the_stationary_loss() {
        let p = GilbertElliottParams {
            p_good_to_bad: 0.1,
            p_bad_to_good: 0.3,
            loss_good: 0.05,
            loss_bad: 0.7,
        };
        let (lost, _) = ge_sample(p, "ge-mixed");
        let loss = lost.iter().filter(|&&l| l).count() as f64 / N as f64;
        within_3_sigma("GE loss", loss, p.stationary_loss(), ge_loss_sigma(&p, N));
    }

    /// Two links interleaved beacon by beacon: each keeps its own chain, so each sees
    /// bursts of mean 1/p_bg (a shared chain stepped twice per round would not).
    #[test]
    fn gilbert_elliott_chains_are_per_directed_link() {
        let p = GilbertElliottParams {
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        };
        let mut m = GilbertElliott::new(p).unwrap();
        let mut r = rng("ge-links");
        let (ab, ba) = (link(0, 1, 5.0), link(1, 0, 5.0));
        let (mut lost_ab, mut lost_ba) = (Vec::new(), Vec::new());
        for _ in 0..N / 2 {
            lost_ab.push(m.is_lost(&ab, &mut r));
            lost_ba.push(m.is_lost(&ba, &mut r));
        }
        assert!(m.state(VehicleId(0), VehicleId(1)).is_some());
        assert!(m.state(VehicleId(0), VehicleId(2)).is_none());
        for lost in [lost_ab, lost_ba] {
            let bursts = complete_runs(&lost);
            let q = p.p_bad_to_good;
            let mean = bursts.iter().sum::<usize>() as f64 / bursts.len() as f64;
            let sigma = ((1.0 - q) / (q * q) / bursts.len() as f64).sqrt();
            within_3_sigma("per-link burst length", mean, 1.0 / q, sigma);
        }
    }

    #[test]
    fn gilbert_elliott_is_reproducible() {
        let run = || {
            let mut m = GilbertElliott::new(GilbertElliottParams::default()).unwrap();
            let mut r = rng("ge-repro");
            (0..1000)
                .map(|k| m.is_lost(&link(k % 3, 3, 1.0), &mut r))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn pdr_curve_is_the_logistic_and_non_increasing() {
        let p = DistancePdrParams::default();
        let s = p.steepness_m;
        assert_eq!(p.pdr(p.d50_m), 0.5);
        // d50 ± s·ln 3 → 1/(1 + 3^{±1}) = 0.25, 0.75
        assert!((p.pdr(p.d50_m + s * 3f64.ln()) - 0.25).abs() < 1e-12);
        assert!((p.pdr(p.d50_m - s * 3f64.ln()) - 0.75).abs() < 1e-12);
        // and the formula itself at 20 m
        let expected = 1.0 / (1.0 + ((20.0 - 300.0) / 30.0f64).exp());
        assert_eq!(p.pdr(20.0), expected);
        assert!(p.pdr(20.0) > 0.9999);
        let mut previous = p.pdr(0.0);
        for k in 1..=100_000 {
            let d = k as f64 * 0.1;
            let now = p.pdr(d);
            assert!(now <= previous, "PDR rose at {d} m");
            assert!((0.0..=1.0).contains(&now));
            previous = now;
        }
        assert_eq!(p.pdr(1e6), 0.0);
    }

    #[test]
    fn pdr_empirical_delivery_within_3_sigma() {
        let mut m = DistancePdr::new(DistancePdrParams::default()).unwrap();
        let mut r = rng("pdr");
        let d = 330.0;
        let pdr = m.pdr(d);
        assert!((pdr - 1.0 / (1.0 + 1f64.exp())).abs() < 1e-15);
        let l = link(0, 1, d);
        let delivered = (0..N).filter(|_| !m.is_lost(&l, &mut r)).count();
        let sigma = (pdr * (1.0 - pdr) / N as f64).sqrt();
        within_3_sigma("PDR", delivered as f64 / N as f64, pdr, sigma);
    }

    #[test]
    fn validation_names_the_field() {
        let field = |e: FieldError| e.path.to_string();
        let e = BernoulliParams { loss: 1.5 }.validate().unwrap_err();
        assert_eq!(field(e), "loss");
        assert!(BernoulliParams { loss: f64::NAN }.validate().is_err());
        let ge = |f: fn(&mut GilbertElliottParams)| {
            let mut p = GilbertElliottParams::default();
            f(&mut p);
            field(p.validate().unwrap_err())
        };
        assert_eq!(ge(|p| p.p_good_to_bad = -0.1), "p_good_to_bad");
        assert_eq!(ge(|p| p.p_bad_to_good = 0.0), "p_bad_to_good");
        assert_eq!(ge(|p| p.loss_good = 2.0), "loss_good");
        assert_eq!(ge(|p| p.loss_bad = f64::NAN), "loss_bad");
        let e = DistancePdrParams {
            steepness_m: 0.0,
            ..DistancePdrParams::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(field(e), "steepness_m");
        let e = DistancePdrParams {
            d50_m: f64::INFINITY,
            ..DistancePdrParams::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(field(e), "d50_m");
        assert!(GilbertElliott::new(GilbertElliottParams::default()).is_ok());
        assert!(Bernoulli::new(BernoulliParams { loss: -0.1 }).is_err());
    }
}
