//! Linearised closed-loop model of a mixed platoon: internal stability, frequency
//! response, string stability and a microsecond "screen" of configurations.
//!
//! # The model
//! About cruising at v* every vehicle's law is linearised in the deviations from the
//! configuration's steady state (docs/model.md, *Control laws*): ACC's `min(u_cc, u_acc)` is its ACC branch
//! (u_cc sits at its +1.5 m/s² cap because the followers' set point is v* + 20 km/h),
//! GSBL is in Cruise mode with the nominal r (the override never fires at small
//! amplitude), communicated values are fresh (the *perfect-communication* limit, in which
//! PATH's prediction is off and GSBL's is the identity) and every saturation is ignored.
//!
//! Each law states its own linear terms next to its law ([`vehicles::linear::Linearise`]);
//! this module only assembles them. Two time domains are built from the same per-law
//! description ([`law_terms`]):
//! - [`Domain::Discrete`] (the default of everything that predicts simulation output): the
//!   **exact** step map of the simulator at dt. Per vehicle the state at the start of step
//!   k is (gap g_i, speed v_i, actual acceleration a_{i,k−1}, stored command u_{i,k−1});
//!   V0 has no gap. Every law reads that start-of-step state (Jacobi); received beacons
//!   carry the sender's stored u_{k−1} (PATH's u~, PLOEG's u~_{i−1}); PLOEG integrates by
//!   forward Euler on its own stored u; the lag is SUMO's `a_k = α u_k + (1−α) a_{k−1}`;
//!   speed and gap follow the ballistic update. So `s_{k+1} = A s_k + B w_k` with w_k
//!   V0's command, and the frequency response uses z = e^{jω dt}. It reproduces the
//!   perfect-communication simulation to rounding as long as nothing saturates.
//! - [`Domain::Continuous`]: the textbook model, ṡ = A s + B w, states (g, v, a) per
//!   vehicle plus PLOEG's u, lag ȧ = (u − a)/τ, communicated u = the sender's current u
//!   (solved in platoon order: laws only use u of vehicles ahead). Used for the
//!   eigenvalue story (max real part); it differs from the simulation by O(ω dt).
//!
//! V0's own states (speed, lag, stored command) form an open-loop input chain (its speed
//! integrates its acceleration), so stability is judged on the follower block of A (A is
//! block lower-triangular: V0 uses nobody's data), see [`LinearModel::follower_eigenvalues`].
//!
//! # Sparsity
//! The controller-coupling block of A (the gains of each law, [`LinearModel::gains`]) uses
//! only states owned by vehicles that the law reads: row i touches the states of vehicle j
//! only if C′\[i\]\[j\] = 1 (docs/model.md, *Configurations, egoLeader and topology*, [`vehicles::connectivity::extended_connectivity`]).
//! [`LinearModel::new`] checks this (gap g_j belongs to V_j, the radar measurement of V_j):
//! exactly in the discrete model, where a received u~ is the sender's stored-command
//! state; in the continuous model on the laws' direct dependencies
//! ([`LinearModel::coupling_pattern`]), since substituting a fresh u~ of a static law
//! (PATH, ACC) fills the gains in along the chain of vehicles ahead.
//!
//! ```
//! use mixplat::analysis::{Domain, LinearModel, ModelParams};
//! let model = LinearModel::new(&"-PLPP".parse()?, &ModelParams::default(), Domain::Discrete)?;
//! assert!(model.spectral_radius() < 1.0);
//! let response = model.frequency_response(2.0 * std::f64::consts::PI * 0.1);
//! assert_eq!(response.accel.len(), 5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::f64::consts::PI;

use nalgebra::{Complex, DMatrix, DVector};
use vehicles::connectivity::extended_connectivity;
use vehicles::linear::{Dynamics, LinearContext, Linearise};
use vehicles::{
    elect_ego_leaders, BuiltinController, Configuration, Controller, ControllerKind,
    ControllerParams, EquilibriumGap, Role,
};

use crate::platoon::scenario::{PlatoonSetup, Scenario, KMH};

/// Complex numbers of the frequency responses.
pub type C64 = Complex<f64>;

/// Why a model could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// The model needs V0 = `-` and at least one follower.
    #[error("configuration `{0}`: the platoon model needs V0 to be `-` and at least one follower")]
    NeedsIndependentHead(String),
    /// A law uses a state of a vehicle its row of C′ does not mark (a modelling bug).
    #[error("configuration `{config}`: the law of V{vehicle} uses a state of V{from}, but C′[{vehicle}][{from}] = 0")]
    Sparsity {
        /// The configuration.
        config: String,
        /// The vehicle whose law it is.
        vehicle: usize,
        /// The vehicle whose state it uses.
        from: usize,
    },
}

/// Which time domain a [`LinearModel`] is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// The exact step map of the simulator (`s_{k+1} = A s_k + B w_k`).
    Discrete,
    /// The continuous-time model (`ṡ = A s + B w`).
    Continuous,
}

pub use vehicles::linear::StateKind;

/// What the linearisation needs besides the configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelParams {
    /// Control step dt \[s\] (discrete model and PLOEG's Euler step). Default 0.01.
    pub dt_s: f64,
    /// Actuation lag τ \[s\]. Default 0.5.
    pub lag_s: f64,
    /// Control-law parameters (defaults: docs/model.md, *Control laws*).
    pub controllers: ControllerParams,
    /// egoLeader election (docs/model.md, *Configurations, egoLeader and topology*). Default true.
    pub election: bool,
}

impl Default for ModelParams {
    fn default() -> Self {
        Self {
            dt_s: 0.01,
            lag_s: 0.5,
            controllers: ControllerParams::default(),
            election: true,
        }
    }
}

impl ModelParams {
    /// The parameters of a simulation set-up (dt, lag, laws, election). Its
    /// communication settings are not used: the model is always the perfect-communication
    /// limit.
    pub fn from_setup(setup: &PlatoonSetup) -> Self {
        Self {
            dt_s: setup.dt_s,
            lag_s: setup.powertrain.lag_s,
            controllers: setup.controllers,
            election: setup.election,
        }
    }

    /// α = dt/(τ + dt) of SUMO's first-order lag.
    pub fn alpha(&self) -> f64 {
        self.dt_s / (self.lag_s + self.dt_s)
    }
}

/// One term of a linearised law: `gain ×` the `kind` state of vehicle `vehicle`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawTerm {
    /// Which state.
    pub kind: StateKind,
    /// Whose state.
    pub vehicle: usize,
    /// Its gain.
    pub gain: f64,
}

/// The linearised law of one follower, in the continuous-time, fresh-data form.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Law {
    /// `false`: `u = Σ terms` (ACC, PATH, GSBL). `true`: `u̇ = Σ terms` (PLOEG).
    pub dynamic: bool,
    /// The terms. `Command` of another vehicle is its communicated u.
    pub terms: Vec<LawTerm>,
    /// The law uses an external reference (a GSBL head without egoLeader; C′ column 0).
    pub virtual_leader: bool,
}

/// One law of each kind, built from the parameters: the source of every law's linear
/// terms and equilibrium gap. (The set point and role they are built with do not enter
/// either: the neighbours come from the [`LinearContext`].)
#[derive(Debug, Clone)]
struct KindLaws([BuiltinController; 5]);

impl KindLaws {
    fn new(params: &ControllerParams) -> Self {
        Self(
            ControllerKind::ALL
                .map(|kind| BuiltinController::for_kind(kind, Role::default(), params, 0.0)),
        )
    }

    #[inline]
    fn get(&self, kind: ControllerKind) -> &BuiltinController {
        &self.0[kind.index()]
    }
}

/// The linearised law of follower `i` of `kinds` (with its egoLeader `leader`), calling
/// `push(kind, vehicle, gain)` per term; returns `(dynamic, virtual_leader)`.
#[inline]
fn law_terms_with(
    laws: &KindLaws,
    kinds: &[ControllerKind],
    i: usize,
    leader: Option<usize>,
    mut push: impl FnMut(StateKind, usize, f64),
) -> (bool, bool) {
    let ctx = LinearContext {
        vehicle: i,
        leader,
        follower: (i + 1 < kinds.len()).then_some(i + 1),
    };
    let law = laws.get(kinds[i]);
    let dynamics = law.terms(&ctx, &mut push);
    (
        dynamics == Dynamics::Integrating,
        law.uses_external_reference(&ctx),
    )
}

/// The linearised law of every vehicle of `config` (V0's is empty: its command is the
/// input), in the continuous-time, fresh-data form.
pub fn law_terms(config: &Configuration, params: &ModelParams) -> Vec<Law> {
    let kinds = config.kinds();
    let laws = KindLaws::new(&params.controllers);
    let mut leaders = vec![None; kinds.len()];
    elect_ego_leaders(kinds, params.election, &mut leaders);
    (0..kinds.len())
        .map(|i| {
            if i == 0 {
                return Law::default();
            }
            let mut terms = Vec::new();
            let (dynamic, virtual_leader) =
                law_terms_with(&laws, kinds, i, leaders[i], |kind, vehicle, gain| {
                    terms.push(LawTerm {
                        kind,
                        vehicle,
                        gain,
                    })
                });
            Law {
                dynamic,
                terms,
                virtual_leader,
            }
        })
        .collect()
}

/// The linearised closed loop of one configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// The configuration.
    pub config: Configuration,
    /// Its time domain.
    pub domain: Domain,
    /// Step dt \[s\] (of the discrete model; PLOEG's Euler step).
    pub dt_s: f64,
    /// State matrix A.
    pub a: DMatrix<f64>,
    /// Input vector B (input: V0's acceleration command w).
    pub b: DVector<f64>,
    /// Output matrix C: rows 0..N−1 the gaps g_1 … g_(N−1), then rows N−1..2N−1 the
    /// accelerations a_0 … a_(N−1).
    pub c: DMatrix<f64>,
    /// The controller-coupling block: row i = the gains of V_i's law on the state
    /// (the discrete model: `u_k = gains·s_k + gain_input·w_k`; the continuous model:
    /// static laws `u = gains·s + gain_input·w` with communicated u substituted, PLOEG
    /// rows `u̇ = gains·s + gain_input·w`).
    pub gains: DMatrix<f64>,
    /// Input column of the coupling block.
    pub gain_input: DVector<f64>,
    /// The laws the model was built from.
    pub laws: Vec<Law>,
    /// The egoLeader election rule it was built with.
    pub election: bool,
    /// `index[i][kind]`: position of V_i's state of that kind in the state vector.
    index: Vec<[Option<usize>; 4]>,
    owner: Vec<usize>,
}

fn slot(kind: StateKind) -> usize {
    match kind {
        StateKind::Gap => 0,
        StateKind::Speed => 1,
        StateKind::Accel => 2,
        StateKind::Command => 3,
    }
}

impl LinearModel {
    /// Builds the model of `config` and checks that its coupling block follows C′.
    pub fn new(
        config: &Configuration,
        params: &ModelParams,
        domain: Domain,
    ) -> Result<Self, AnalysisError> {
        let n = config.len();
        if n < 2 || config.kind(0) != ControllerKind::Independent {
            return Err(AnalysisError::NeedsIndependentHead(config.to_string()));
        }
        let laws = law_terms(config, params);
        // state layout
        let mut index = vec![[None; 4]; n];
        let mut owner = Vec::new();
        for (i, law) in laws.iter().enumerate() {
            let mut kinds = vec![StateKind::Speed, StateKind::Accel];
            if i > 0 {
                kinds.insert(0, StateKind::Gap);
            }
            if domain == Domain::Discrete || i == 0 || law.dynamic {
                kinds.push(StateKind::Command);
            }
            if domain == Domain::Continuous && i == 0 {
                kinds.pop(); // V0's u is the input itself
            }
            for k in kinds {
                index[i][slot(k)] = Some(owner.len());
                owner.push(i);
            }
        }
        let mut model = Self {
            config: config.clone(),
            domain,
            dt_s: params.dt_s,
            a: DMatrix::zeros(0, 0),
            b: DVector::zeros(0),
            c: DMatrix::zeros(0, 0),
            gains: DMatrix::zeros(0, 0),
            gain_input: DVector::zeros(0),
            laws,
            election: params.election,
            index,
            owner,
        };
        match domain {
            Domain::Discrete => model.build_discrete(params),
            Domain::Continuous => model.build_continuous(params),
        }
        model.check_sparsity()?;
        Ok(model)
    }

    /// Number of vehicles N.
    pub fn vehicles(&self) -> usize {
        self.config.len()
    }

    /// Number of states.
    pub fn states(&self) -> usize {
        self.owner.len()
    }

    /// Position of V_i's state of `kind` in the state vector, if it has one.
    pub fn state_index(&self, vehicle: usize, kind: StateKind) -> Option<usize> {
        self.index.get(vehicle).and_then(|s| s[slot(kind)])
    }

    /// The vehicle each state belongs to.
    pub fn state_owner(&self, state: usize) -> usize {
        self.owner[state]
    }

    fn idx(&self, vehicle: usize, kind: StateKind) -> usize {
        self.state_index(vehicle, kind)
            .expect("every law term names a state of the layout")
    }

    fn build_outputs(&mut self) {
        let n = self.vehicles();
        let mut c = DMatrix::zeros(2 * n - 1, self.states());
        for i in 1..n {
            c[(i - 1, self.idx(i, StateKind::Gap))] = 1.0;
        }
        for i in 0..n {
            c[(n - 1 + i, self.idx(i, StateKind::Accel))] = 1.0;
        }
        self.c = c;
    }

    fn build_discrete(&mut self, params: &ModelParams) {
        let n = self.vehicles();
        let ns = self.states();
        let dt = params.dt_s;
        let alpha = params.alpha();
        // u_k = K s_k + kw w_k
        let mut k = DMatrix::zeros(n, ns);
        let mut kw = DVector::zeros(n);
        kw[0] = 1.0;
        for (i, law) in self.laws.iter().enumerate().skip(1) {
            let scale = if law.dynamic { dt } else { 1.0 };
            if law.dynamic {
                k[(i, self.idx(i, StateKind::Command))] += 1.0;
            }
            for t in &law.terms {
                k[(i, self.idx(t.vehicle, t.kind))] += scale * t.gain;
            }
        }
        // new a_j = α u_j + (1−α) a_j
        let mut a_new = DMatrix::zeros(n, ns);
        let mut a_new_w = DVector::zeros(n);
        for j in 0..n {
            a_new.set_row(j, &(k.row(j) * alpha));
            a_new[(j, self.idx(j, StateKind::Accel))] += 1.0 - alpha;
            a_new_w[j] = alpha * kw[j];
        }
        let mut a = DMatrix::zeros(ns, ns);
        let mut b = DVector::zeros(ns);
        for j in 0..n {
            let ia = self.idx(j, StateKind::Accel);
            a.set_row(ia, &a_new.row(j));
            b[ia] = a_new_w[j];
            let iv = self.idx(j, StateKind::Speed);
            a.set_row(iv, &(a_new.row(j) * dt));
            a[(iv, iv)] += 1.0;
            b[iv] = dt * a_new_w[j];
            let iu = self.idx(j, StateKind::Command);
            a.set_row(iu, &k.row(j));
            b[iu] = kw[j];
            if j > 0 {
                let ig = self.idx(j, StateKind::Gap);
                let h = 0.5 * dt * dt;
                a.set_row(ig, &((a_new.row(j - 1) - a_new.row(j)) * h));
                a[(ig, ig)] += 1.0;
                a[(ig, self.idx(j - 1, StateKind::Speed))] += dt;
                a[(ig, iv)] -= dt;
                b[ig] = h * (a_new_w[j - 1] - a_new_w[j]);
            }
        }
        self.a = a;
        self.b = b;
        self.gains = k;
        self.gain_input = kw;
        self.build_outputs();
    }

    fn build_continuous(&mut self, params: &ModelParams) {
        let n = self.vehicles();
        let ns = self.states();
        let tau = params.lag_s;
        // communicated u of every vehicle as a row over the states (+ input): the state
        // itself for V0 (input) and PLOEG, the substituted law otherwise
        let mut u_row = DMatrix::zeros(n, ns);
        let mut u_w = DVector::zeros(n);
        let mut k = DMatrix::zeros(n, ns);
        let mut kw = DVector::zeros(n);
        u_w[0] = 1.0;
        kw[0] = 1.0;
        for i in 1..n {
            let law = self.laws[i].clone();
            let mut row = DVector::<f64>::zeros(ns).transpose();
            let mut w = 0.0;
            for t in &law.terms {
                match (t.kind, self.state_index(t.vehicle, t.kind)) {
                    (StateKind::Command, None) => {
                        assert!(t.vehicle < i, "laws use u of vehicles ahead only");
                        row += u_row.row(t.vehicle) * t.gain;
                        w += u_w[t.vehicle] * t.gain;
                    }
                    (_, Some(s)) => row[s] += t.gain,
                    (kind, None) => unreachable!("no {kind:?} state for V{}", t.vehicle),
                }
            }
            k.set_row(i, &row);
            kw[i] = w;
            if law.dynamic {
                u_row[(i, self.idx(i, StateKind::Command))] = 1.0;
            } else {
                u_row.set_row(i, &row);
                u_w[i] = w;
            }
        }
        let mut a = DMatrix::zeros(ns, ns);
        let mut b = DVector::zeros(ns);
        for j in 0..n {
            let ia = self.idx(j, StateKind::Accel);
            let iv = self.idx(j, StateKind::Speed);
            a.set_row(ia, &(u_row.row(j) / tau));
            a[(ia, ia)] -= 1.0 / tau;
            b[ia] = u_w[j] / tau;
            a[(iv, ia)] = 1.0;
            if j > 0 {
                let ig = self.idx(j, StateKind::Gap);
                a[(ig, self.idx(j - 1, StateKind::Speed))] = 1.0;
                a[(ig, iv)] = -1.0;
            }
            if self.laws[j].dynamic {
                let iu = self.idx(j, StateKind::Command);
                a.set_row(iu, &k.row(j));
                b[iu] = kw[j];
            }
        }
        self.a = a;
        self.b = b;
        self.gains = k;
        self.gain_input = kw;
        self.build_outputs();
    }

    /// The direct coupling pattern of the laws, N × (N+1) in C′'s layout (column 0 the
    /// virtual leader, column j + 1 vehicle V_j): which vehicles' states each law reads,
    /// itself included.
    pub fn coupling_pattern(&self) -> DMatrix<u8> {
        let n = self.vehicles();
        let mut m = DMatrix::zeros(n, n + 1);
        for (i, law) in self.laws.iter().enumerate() {
            m[(i, i + 1)] = 1;
            for t in &law.terms {
                if t.gain != 0.0 {
                    m[(i, t.vehicle + 1)] = 1;
                }
            }
            if law.virtual_leader {
                m[(i, 0)] = 1;
            }
        }
        m
    }

    /// Checks that the coupling block follows C′: every nonzero gain of V_i's row (of
    /// [`gains`](Self::gains) in the discrete model, of the laws themselves in both) is on
    /// a state of a vehicle j with C′\[i\]\[j\] = 1, and the laws read exactly the
    /// vehicles C′ marks.
    pub fn check_sparsity(&self) -> Result<(), AnalysisError> {
        let cp = extended_connectivity(&self.config, self.election);
        let pattern = self.coupling_pattern();
        let n = self.vehicles();
        let err = |vehicle, source| AnalysisError::Sparsity {
            config: self.config.to_string(),
            vehicle,
            from: source,
        };
        for i in 0..n {
            for j in 0..n {
                if (pattern[(i, j + 1)] == 1) != cp.uses(i, j) {
                    return Err(err(i, j));
                }
            }
            if self.domain == Domain::Discrete {
                for s in 0..self.states() {
                    if self.gains[(i, s)] != 0.0 && !cp.uses(i, self.owner[s]) {
                        return Err(err(i, self.owner[s]));
                    }
                }
            }
        }
        Ok(())
    }

    /// The follower block of A (V0's open-loop input chain removed).
    pub fn follower_block(&self) -> DMatrix<f64> {
        let first = (0..self.states())
            .find(|&s| self.owner[s] > 0)
            .unwrap_or(self.states());
        let m = self.states() - first;
        self.a.view((first, first), (m, m)).into_owned()
    }

    /// Eigenvalues of the follower block of A (the closed-loop poles; V0's block holds
    /// only its integrator and lag).
    ///
    /// A real Schur decomposition with a bounded iteration count (nalgebra's
    /// `complex_eigenvalues` iterates to machine epsilon without bound and can spin);
    /// NaN if it does not converge.
    pub fn follower_eigenvalues(&self) -> Vec<C64> {
        let block = self.follower_block();
        let m = block.nrows();
        for eps in [1e-14, 1e-12, 1e-10] {
            if let Some(schur) = nalgebra::linalg::Schur::try_new(block.clone(), eps, 100_000) {
                return schur.complex_eigenvalues().iter().copied().collect();
            }
        }
        vec![C64::new(f64::NAN, f64::NAN); m]
    }

    /// Largest |λ| of the follower block (discrete), or e^{max Re λ · dt} (continuous),
    /// so that < 1 means internally stable in both domains.
    pub fn spectral_radius(&self) -> f64 {
        let e = self.follower_eigenvalues();
        if e.iter().any(|l| l.re.is_nan()) {
            return f64::NAN;
        }
        match self.domain {
            Domain::Discrete => e.iter().map(|l| l.norm()).fold(0.0, f64::max),
            Domain::Continuous => {
                (e.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max) * self.dt_s).exp()
            }
        }
    }

    /// Slowest closed-loop decay rate as a continuous-time real part \[1/s\]: max Re λ
    /// (continuous) or ln(max |λ|)/dt (discrete). Negative = internally stable.
    pub fn max_real_part(&self) -> f64 {
        let e = self.follower_eigenvalues();
        if e.iter().any(|l| l.re.is_nan()) {
            return f64::NAN;
        }
        match self.domain {
            Domain::Continuous => e.iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max),
            Domain::Discrete => self.spectral_radius().ln() / self.dt_s,
        }
    }

    /// Steady-state phasors for V0 commanding `cos ωt` (unit acceleration amplitude):
    /// solves (zI − A)X = B, z = e^{jω dt} (discrete) or jω (continuous).
    pub fn frequency_response(&self, omega: f64) -> FrequencyResponse {
        let ns = self.states();
        let z = match self.domain {
            Domain::Discrete => C64::from_polar(1.0, omega * self.dt_s),
            Domain::Continuous => C64::new(0.0, omega),
        };
        let mut m: DMatrix<C64> = self.a.map(|x| C64::new(-x, 0.0));
        for s in 0..ns {
            m[(s, s)] += z;
        }
        let b: DVector<C64> = self.b.map(|x| C64::new(x, 0.0));
        let x = m
            .lu()
            .solve(&b)
            .unwrap_or_else(|| DVector::from_element(ns, C64::new(f64::NAN, 0.0)));
        let y = self.c.map(|x| C64::new(x, 0.0)) * x;
        let n = self.vehicles();
        let mut gap = vec![C64::new(0.0, 0.0); n];
        gap[1..n].copy_from_slice(&y.as_slice()[..n - 1]);
        FrequencyResponse {
            omega,
            accel: y.as_slice()[n - 1..].to_vec(),
            gap,
        }
    }

    /// String-stability ratios |a_i(jω)/a_(i−1)(jω)| over `grid` \[rad/s\].
    pub fn string_stability(&self, grid: &[f64]) -> StringStability {
        let n = self.vehicles();
        let mut ratios = vec![Vec::with_capacity(grid.len()); n - 1];
        let mut gains = vec![Vec::with_capacity(grid.len()); n];
        let mut worst = (f64::NEG_INFINITY, 0.0, 1);
        for &w in grid {
            let r = self.frequency_response(w);
            for (g, a) in gains.iter_mut().zip(&r.accel) {
                g.push(a.norm() / r.accel[0].norm());
            }
            for i in 1..n {
                let q = r.accel[i].norm() / r.accel[i - 1].norm();
                ratios[i - 1].push(q);
                if q > worst.0 {
                    worst = (q, w, i);
                }
            }
        }
        StringStability {
            omega: grid.to_vec(),
            ratios,
            gains,
            worst_ratio: worst.0,
            worst_omega: worst.1,
            worst_vehicle: worst.2,
        }
    }
}

/// Steady-state phasors of every vehicle for V0 commanding `cos ωt`.
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyResponse {
    /// ω \[rad/s\].
    pub omega: f64,
    /// Acceleration phasors a_0 … a_(N−1) (amplitude = norm) \[m/s² per m/s²\].
    pub accel: Vec<C64>,
    /// Gap phasors (entry 0, V0, is 0) \[m per m/s²\].
    pub gap: Vec<C64>,
}

/// String-stability ratios over a frequency grid.
#[derive(Debug, Clone, PartialEq)]
pub struct StringStability {
    /// The grid \[rad/s\].
    pub omega: Vec<f64>,
    /// `ratios[i−1][k]` = |a_i/a_(i−1)| at `omega[k]`, i = 1..N−1.
    pub ratios: Vec<Vec<f64>>,
    /// `gains[i][k]` = |a_i/a_0| at `omega[k]`, i = 0..N−1.
    pub gains: Vec<Vec<f64>>,
    /// The largest ratio on the grid.
    pub worst_ratio: f64,
    /// Where it is \[rad/s\].
    pub worst_omega: f64,
    /// Which vehicle i (ratio of V_i to V(i−1)).
    pub worst_vehicle: usize,
}

impl StringStability {
    /// Whether every ratio is ≤ 1 + `tolerance`.
    pub fn is_string_stable(&self, tolerance: f64) -> bool {
        self.worst_ratio <= 1.0 + tolerance
    }
}

/// `points` log-spaced frequencies from `lo` to `hi` \[rad/s\] (both included).
pub fn frequency_grid(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    if points < 2 {
        return vec![lo];
    }
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .collect()
}

/// The sinusoidal scenario's input of a set-up: (V0's command amplitude A·ω \[m/s²\],
/// ω \[rad/s\]); docs/model.md, *Single-platoon scenarios* defaults (A = 10 km/h, 0.1 Hz) for a braking set-up.
pub fn sinusoid_input(setup: &PlatoonSetup) -> (f64, f64) {
    let (amp_kmh, f) = match &setup.scenario {
        Scenario::Sinusoidal(p) => (p.amplitude_kmh, p.frequency_hz),
        Scenario::Braking(_) => (10.0, 0.1),
    };
    let omega = 2.0 * PI * f;
    (amp_kmh * KMH * omega, omega)
}

/// Predicted steady-state amplitudes of the sinusoidal scenario, per vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct SinusoidPrediction {
    /// Acceleration amplitude of V0 … V(N−1) \[m/s²\].
    pub accel: Vec<f64>,
    /// Gap amplitude (swing about the mean) of V0 … V(N−1) (V0: 0) \[m\].
    pub gap: Vec<f64>,
}

impl LinearModel {
    /// Steady-state amplitudes for V0 commanding `command_amplitude·cos ωt`.
    pub fn sinusoid(&self, command_amplitude: f64, omega: f64) -> SinusoidPrediction {
        let r = self.frequency_response(omega);
        SinusoidPrediction {
            accel: r
                .accel
                .iter()
                .map(|x| x.norm() * command_amplitude)
                .collect(),
            gap: r.gap.iter().map(|x| x.norm() * command_amplitude).collect(),
        }
    }
}

/// Steady-state gaps of a configuration at speed `v` \[m/s\] (docs/model.md, *Single-platoon scenarios*: ACC, PLOEG, PATH
/// their own; GSBL that of its follower, `d` if last), V0 first (0).
pub fn equilibrium_gaps(kinds: &[ControllerKind], p: &ControllerParams, v: f64) -> Vec<f64> {
    let mut gaps = vec![0.0; kinds.len()];
    equilibrium_gaps_into(kinds, &KindLaws::new(p), v, &mut gaps);
    gaps
}

/// Each law's own [`Controller::equilibrium_gap`], resolved from the tail forward.
fn equilibrium_gaps_into(kinds: &[ControllerKind], laws: &KindLaws, v: f64, out: &mut [f64]) {
    let n = kinds.len();
    for i in (1..n).rev() {
        out[i] = match laws.get(kinds[i]).equilibrium_gap(v) {
            EquilibriumGap::Gap(gap) => gap,
            EquilibriumGap::SameAsFollower { alone } => {
                if i + 1 < n {
                    out[i + 1]
                } else {
                    alone
                }
            }
        };
    }
    out[0] = 0.0;
}

/// The k-th configuration (0-based) of [`vehicles::topology::AllConfigurations`]`(n,
/// alphabet)` (V1 the most significant base-|alphabet| digit), written into `out`
/// (`out[0]` = `-`). `alphabet` must be the deduplicated follower letters.
pub fn kinds_from_index(index: u64, alphabet: &[ControllerKind], out: &mut [ControllerKind]) {
    let base = alphabet.len() as u64;
    let mut k = index;
    for slot in out.iter_mut().skip(1).rev() {
        *slot = alphabet[(k % base) as usize];
        k /= base;
    }
    out[0] = ControllerKind::Independent;
}

/// The k-th configuration of `AllConfigurations(n, alphabet)` as a [`Configuration`].
pub fn config_from_index(n: usize, alphabet: &[ControllerKind], index: u64) -> Configuration {
    let mut kinds = vec![ControllerKind::Independent; n];
    kinds_from_index(index, alphabet, &mut kinds);
    Configuration::from_kinds(kinds).expect("followers are never `-`")
}

/// What the screen predicts for one configuration in the sinusoidal scenario (steady
/// state, discrete perfect-communication model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenResult {
    /// Largest follower acceleration amplitude \[m/s²\].
    pub max_accel: f64,
    /// Its vehicle.
    pub max_accel_vehicle: usize,
    /// Largest gap swing (amplitude) \[m\].
    pub max_gap_swing: f64,
    /// Its vehicle.
    pub max_gap_vehicle: usize,
    /// Predicted Δa(c) = min_i (amplitude_i of `-AAA…` − amplitude_i of c) \[m/s²\].
    pub delta_a: f64,
    /// Its argmin vehicle.
    pub delta_a_vehicle: usize,
    /// Predicted Δd(c) = min_i [(g*_i − swing_i) of c − (g*_i − swing_i) of the
    /// homogeneous platoon of V_i's law] \[m\].
    pub delta_d: f64,
    /// Its argmin vehicle.
    pub delta_d_vehicle: usize,
}

/// Reusable buffers of [`Screen::evaluate`] (one per thread; no allocation per call).
#[derive(Debug, Clone, Default)]
pub struct ScreenWork {
    m: Vec<C64>,
    rhs: Vec<C64>,
    accel: Vec<C64>,
    leaders: Vec<Option<usize>>,
    eq_gaps: Vec<f64>,
    gap_amp: Vec<f64>,
    accel_amp: Vec<f64>,
}

/// Fast analytic ranking of configurations of one N at one frequency: the discrete model
/// of [`LinearModel`] reduced to one complex unknown per follower (the phasor of its
/// current acceleration), a lower-Hessenberg system (only GSBL reads from behind, one
/// position) solved in O(N²) — 1–2 µs per configuration and thread at N = 16.
#[derive(Debug, Clone)]
pub struct Screen {
    n: usize,
    params: ModelParams,
    omega: f64,
    amplitude: f64,
    speed: f64,
    // phasor coefficients at z = e^{jω dt}
    zinv: C64,
    ell: C64,
    cv: C64,
    cg: C64,
    acc_amp: Vec<f64>,
    /// homogeneous min-gap prediction per follower kind (by `ControllerKind::index`)
    hom_min_gap: [Vec<f64>; 5],
    laws: KindLaws,
}

impl Screen {
    /// The screen of N = `n` for V0 commanding `amplitude·cos ωt` \[m/s², rad/s\] about
    /// cruising at `speed` \[m/s\] (used only for the equilibrium gaps of Δd).
    pub fn new(n: usize, params: &ModelParams, amplitude: f64, omega: f64, speed: f64) -> Self {
        let dt = params.dt_s;
        let z = C64::from_polar(1.0, omega * dt);
        let zinv = z.inv();
        let alpha = params.alpha();
        let one = C64::new(1.0, 0.0);
        let ell = (one - zinv * (1.0 - alpha)) / alpha;
        let cv = C64::new(dt, 0.0) / (z - one);
        let cg = (cv * dt + 0.5 * dt * dt) / (z - one);
        let mut screen = Self {
            n,
            params: *params,
            omega,
            amplitude,
            speed,
            zinv,
            ell,
            cv,
            cg,
            acc_amp: Vec::new(),
            hom_min_gap: Default::default(),
            laws: KindLaws::new(&params.controllers),
        };
        let mut work = ScreenWork::default();
        for kind in ControllerKind::FOLLOWERS {
            let h = Configuration::homogeneous(n, kind);
            screen.solve(h.kinds(), &mut work);
            if kind == ControllerKind::Acc {
                screen.acc_amp = work.accel_amp.clone();
            }
            screen.hom_min_gap[kind.index()] =
                (0..n).map(|i| work.eq_gaps[i] - work.gap_amp[i]).collect();
        }
        screen
    }

    /// The screen of a set-up's sinusoidal scenario (its A, ω, v*, dt, laws) for N = `n`.
    pub fn for_setup(n: usize, setup: &PlatoonSetup) -> Self {
        let (amplitude, omega) = sinusoid_input(setup);
        Self::new(
            n,
            &ModelParams::from_setup(setup),
            amplitude,
            omega,
            setup.cruise_speed(),
        )
    }

    /// N.
    pub fn n(&self) -> usize {
        self.n
    }

    /// ω \[rad/s\].
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Predicted acceleration amplitudes of the all-ACC string \[m/s²\], V0 first.
    pub fn acc_amplitudes(&self) -> &[f64] {
        &self.acc_amp
    }

    /// Solves for the acceleration phasors of `kinds` (length N); fills `work.accel`,
    /// `work.accel_amp`, `work.gap_amp`, `work.eq_gaps`.
    fn solve(&self, kinds: &[ControllerKind], work: &mut ScreenWork) {
        let n = kinds.len();
        assert!(n >= 2 && kinds[0] == ControllerKind::Independent);
        let m = n - 1;
        let zero = C64::new(0.0, 0.0);
        work.m.clear();
        work.m.resize(m * m, zero);
        work.rhs.clear();
        work.rhs.resize(m, zero);
        work.accel.resize(n, zero);
        work.leaders.resize(n, None);
        work.eq_gaps.resize(n, 0.0);
        work.gap_amp.resize(n, 0.0);
        work.accel_amp.resize(n, 0.0);
        elect_ego_leaders(kinds, self.params.election, &mut work.leaders);
        let a0 = C64::new(self.amplitude, 0.0) / self.ell;
        let (ell, zinv, cv, cg) = (self.ell, self.zinv, self.cv, self.cg);
        let dt = self.params.dt_s;
        for i in 1..n {
            let row = (i - 1) * m;
            let (mat, rhs) = (&mut work.m, &mut work.rhs);
            // coefficient of Â_j in the law's right-hand side, moved to the left
            let mut add = |j: usize, c: C64| {
                if j == 0 {
                    rhs[i - 1] += c * a0;
                } else {
                    mat[row + j - 1] -= c;
                }
            };
            let (dynamic, _) = law_terms_with(
                &self.laws,
                kinds,
                i,
                work.leaders[i],
                |kind, j, gain| match kind {
                    StateKind::Speed => add(j, cv * gain),
                    StateKind::Accel => add(j, zinv * gain),
                    StateKind::Command => add(j, zinv * ell * gain),
                    StateKind::Gap => {
                        add(j - 1, cg * gain);
                        add(j, -cg * gain);
                    }
                },
            );
            // left-hand side: u_k (static) or (u_k − u_{k−1})/dt (dynamic), times ...
            let lhs = if dynamic {
                ell * (C64::new(1.0, 0.0) - zinv) / dt
            } else {
                ell
            };
            work.m[row + i - 1] += lhs;
        }
        // lower Hessenberg: eliminate the superdiagonal from the bottom up
        for col in (1..m).rev() {
            let sup = work.m[(col - 1) * m + col];
            if sup == zero {
                continue;
            }
            let f = sup / work.m[col * m + col];
            for c in 0..=col {
                let v = work.m[col * m + c];
                work.m[(col - 1) * m + c] -= f * v;
            }
            let r = work.rhs[col];
            work.rhs[col - 1] -= f * r;
        }
        work.accel[0] = a0;
        for r in 0..m {
            let mut s = work.rhs[r];
            for c in 0..r {
                s -= work.m[r * m + c] * work.accel[c + 1];
            }
            work.accel[r + 1] = s / work.m[r * m + r];
        }
        for i in 0..n {
            work.accel_amp[i] = work.accel[i].norm();
            work.gap_amp[i] = if i == 0 {
                0.0
            } else {
                (cg * (work.accel[i - 1] - work.accel[i])).norm()
            };
        }
        equilibrium_gaps_into(kinds, &self.laws, self.speed, &mut work.eq_gaps);
    }

    /// Predicted steady-state amplitudes of `kinds` (acceleration, gap), V0 first.
    pub fn amplitudes(
        &self,
        kinds: &[ControllerKind],
        work: &mut ScreenWork,
    ) -> SinusoidPrediction {
        self.solve(kinds, work);
        SinusoidPrediction {
            accel: work.accel_amp.clone(),
            gap: work.gap_amp.clone(),
        }
    }

    /// Screens one configuration (`kinds`, length N, V0 = `-`).
    pub fn evaluate(&self, kinds: &[ControllerKind], work: &mut ScreenWork) -> ScreenResult {
        assert_eq!(
            kinds.len(),
            self.n,
            "the screen was built for N = {}",
            self.n
        );
        self.solve(kinds, work);
        let mut r = ScreenResult {
            max_accel: f64::NEG_INFINITY,
            max_accel_vehicle: 1,
            max_gap_swing: f64::NEG_INFINITY,
            max_gap_vehicle: 1,
            delta_a: f64::INFINITY,
            delta_a_vehicle: 1,
            delta_d: f64::INFINITY,
            delta_d_vehicle: 1,
        };
        for (i, kind) in kinds.iter().enumerate().skip(1) {
            let a = work.accel_amp[i];
            let g = work.gap_amp[i];
            if a > r.max_accel {
                r.max_accel = a;
                r.max_accel_vehicle = i;
            }
            if g > r.max_gap_swing {
                r.max_gap_swing = g;
                r.max_gap_vehicle = i;
            }
            let da = self.acc_amp[i] - a;
            if da < r.delta_a {
                r.delta_a = da;
                r.delta_a_vehicle = i;
            }
            let dd = (work.eq_gaps[i] - g) - self.hom_min_gap[kind.index()][i];
            if dd < r.delta_d {
                r.delta_d = dd;
                r.delta_d_vehicle = i;
            }
        }
        r
    }
}

/// Amplitude of a sampled oscillation: (max − min)/2 of the samples given (pass the
/// steady-state part only, e.g. the last 3 periods).
pub fn measured_amplitude(samples: impl IntoIterator<Item = f64>) -> f64 {
    let (lo, hi) = samples
        .into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    0.5 * (hi - lo)
}

/// Simulated steady-state amplitudes (acceleration, gap; V0 first) of a run with a trace,
/// over the samples at t ≥ `from_s`.
pub fn trace_amplitudes(trace: &crate::Trace, from_s: f64) -> SinusoidPrediction {
    let first = trace
        .time_s
        .iter()
        .position(|&t| t >= from_s - 1e-9)
        .unwrap_or(trace.time_s.len());
    let n = trace.states.first().map_or(0, Vec::len);
    let rows = &trace.states[first..];
    let gaps = &trace.gaps[first..];
    SinusoidPrediction {
        accel: (0..n)
            .map(|i| measured_amplitude(rows.iter().map(|s| s[i].acceleration)))
            .collect(),
        gap: (0..n)
            .map(|i| {
                if i == 0 {
                    0.0
                } else {
                    measured_amplitude(gaps.iter().map(|g| g[i]))
                }
            })
            .collect(),
    }
}
