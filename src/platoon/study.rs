//! A set of single-platoon runs of one (scenario, N) with their baselines.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::sync::Arc;

use vehicles::{Configuration, Controller, ControllerKind};

pub use crate::error::StudyError;
use crate::metrics::{config_metrics, Baselines, ConfigMetrics, RunSummary};
use crate::par::prelude::*;
use crate::platoon::scenario::{PlatoonSetup, ScenarioKind};
use crate::platoon::PlatoonSimulation;

/// Metrics of every configuration of one (scenario, N), in the order given.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyResult {
    /// The scenario.
    pub scenario: ScenarioKind,
    /// N.
    pub n: usize,
    /// One entry per requested configuration, in request order.
    pub configs: Vec<ConfigMetrics>,
    /// Baselines used.
    pub baselines: Baselines,
    /// V0 followed a custom leader profile ([`PlatoonSetup::leader_profile`]) instead of
    /// the scenario's manoeuvre (the scenario's end rule still ended the runs).
    pub custom_leader: bool,
}

impl StudyResult {
    /// What V0 did, as figure titles name it: `braking scenario`, `sinusoidal scenario`
    /// or `custom leader profile`.
    pub fn manoeuvre(&self) -> String {
        if self.custom_leader {
            "custom leader profile".to_owned()
        } else {
            format!("{} scenario", self.scenario)
        }
    }

    /// Homogeneous configurations (`-XXX…`) of this study that collided.
    pub fn collided_homogeneous(&self) -> Vec<&Configuration> {
        self.configs
            .iter()
            .filter(|m| {
                let kinds = m.config.kinds();
                m.collided && kinds[1..].iter().all(|k| *k == kinds[1])
            })
            .map(|m| &m.config)
            .collect()
    }
}

/// User laws of a study: for a run's configuration and a follower index i ≥ 1, the law
/// that replaces V_i's built-in one (`None`: keep it), through
/// [`PlatoonSimulation::replace_controller`]. Asked for every run of the study, the
/// baselines included, so a letter a user law takes is that law everywhere (its
/// homogeneous baseline `-XXX…` too) and the metrics compare like with like.
///
/// ```
/// use mixplat::platoon::study::UserLaws;
/// use vehicles::{Acc, AccParams, ControllerKind};
/// // every PATH follower becomes an ACC car with a 0.8 s headway
/// let laws = UserLaws::new(|config, i| {
///     (config.kind(i) == ControllerKind::Path).then(|| {
///         let params = AccParams { headway_s: 0.8, ..AccParams::default() };
///         Box::new(Acc { params, desired_speed: 40.0 }) as _
///     })
/// });
/// # drop(laws);
/// ```
#[derive(Clone)]
pub struct UserLaws(Arc<UserLawFn>);

/// The function behind [`UserLaws`].
type UserLawFn = dyn Fn(&Configuration, usize) -> Option<Box<dyn Controller + Send>> + Send + Sync;

impl UserLaws {
    /// The laws `laws(config, i)` gives.
    pub fn new(
        laws: impl Fn(&Configuration, usize) -> Option<Box<dyn Controller + Send>>
            + Send
            + Sync
            + 'static,
    ) -> Self {
        Self(Arc::new(laws))
    }
}

impl fmt::Debug for UserLaws {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("UserLaws(..)")
    }
}

/// One run of `config`, its followers on the user laws where they give one.
fn simulate(
    setup: &PlatoonSetup,
    config: &Configuration,
    laws: Option<&UserLaws>,
) -> Result<RunSummary, StudyError> {
    let mut sim = PlatoonSimulation::new(setup, config)?;
    if let Some(laws) = laws {
        for i in 1..config.len() {
            if let Some(law) = (laws.0)(config, i) {
                sim.replace_controller(i, law)?;
            }
        }
    }
    let outcome = sim.run();
    match outcome.failure {
        Some(failure) => Err(StudyError::Controller {
            config: config.to_string(),
            failure,
        }),
        None => Ok(outcome.summary),
    }
}

/// The baseline runs of one (set-up, N), computed once, ready to score any number of
/// configurations of that N against (shared by [`run_study`] and `crate::campaign::sweep`).
#[derive(Debug, Clone)]
pub struct Scorer {
    setup: PlatoonSetup,
    n: usize,
    baselines: Baselines,
    runs: Vec<RunSummary>,
    laws: Option<UserLaws>,
}

/// One scored configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// Its metrics.
    pub metrics: ConfigMetrics,
    /// Control steps simulated for it (`None`: the run of a baseline was reused).
    pub simulated_steps: Option<u64>,
}

/// Follower controller kinds used by `configs`, sorted and deduplicated.
pub fn follower_kinds<'a>(
    configs: impl IntoIterator<Item = &'a Configuration>,
) -> Vec<ControllerKind> {
    let mut kinds: Vec<ControllerKind> = configs
        .into_iter()
        .flat_map(|c| c.kinds().iter().skip(1).copied())
        .collect();
    kinds.sort();
    kinds.dedup();
    kinds
}

impl Scorer {
    /// Runs `-AAA…` and the homogeneous platoon of each of `kinds` for N = `n` (in
    /// parallel on the current rayon pool).
    pub fn new(
        setup: &PlatoonSetup,
        n: usize,
        kinds: &[ControllerKind],
    ) -> Result<Self, StudyError> {
        Self::with_laws(setup, n, kinds, None)
    }

    /// As [`Scorer::new`], every run (baselines and scored configurations) with the
    /// user laws `laws`.
    pub fn with_laws(
        setup: &PlatoonSetup,
        n: usize,
        kinds: &[ControllerKind],
        laws: Option<UserLaws>,
    ) -> Result<Self, StudyError> {
        let required = Baselines::required(n, kinds);
        let runs: Vec<RunSummary> = required
            .par_iter()
            .map(|c| simulate(setup, c, laws.as_ref()))
            .collect::<Result<_, StudyError>>()?;
        let baselines = Baselines::from_runs(&runs).ok_or(StudyError::MissingBaseline('A', n))?;
        Ok(Self {
            setup: setup.clone(),
            n,
            baselines,
            runs,
            laws,
        })
    }

    /// The scorer for a list of configurations: checks they share one N and runs the
    /// baselines of every follower controller they use.
    pub fn for_configs(
        setup: &PlatoonSetup,
        configs: &[Configuration],
    ) -> Result<Self, StudyError> {
        Self::for_configs_with_laws(setup, configs, None)
    }

    /// As [`Scorer::for_configs`], every run with the user laws `laws`.
    pub fn for_configs_with_laws(
        setup: &PlatoonSetup,
        configs: &[Configuration],
        laws: Option<UserLaws>,
    ) -> Result<Self, StudyError> {
        let n = configs.first().ok_or(StudyError::Empty)?.len();
        if let Some(c) = configs.iter().find(|c| c.len() != n) {
            return Err(StudyError::MixedLengths(c.to_string(), c.len(), n));
        }
        Self::with_laws(setup, n, &follower_kinds(configs), laws)
    }

    /// N.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The set-up every run uses.
    pub fn setup(&self) -> &PlatoonSetup {
        &self.setup
    }

    /// The baselines.
    pub fn baselines(&self) -> &Baselines {
        &self.baselines
    }

    /// The baseline runs, `-AAA…` first.
    pub fn baseline_runs(&self) -> &[RunSummary] {
        &self.runs
    }

    /// Control steps simulated for the baselines.
    pub fn baseline_steps(&self) -> u64 {
        self.runs.iter().map(|r| r.steps).sum()
    }

    /// Simulates `config` (or reuses the baseline run if it is one) and computes its
    /// metrics.
    pub fn score(&self, config: &Configuration) -> Result<Scored, StudyError> {
        if config.len() != self.n {
            return Err(StudyError::MixedLengths(
                config.to_string(),
                config.len(),
                self.n,
            ));
        }
        let (metrics, simulated_steps) = match self.runs.iter().find(|r| &r.config == config) {
            Some(run) => (config_metrics(run, &self.baselines)?, None),
            None => {
                let run = simulate(&self.setup, config, self.laws.as_ref())?;
                (config_metrics(&run, &self.baselines)?, Some(run.steps))
            }
        };
        Ok(Scored {
            metrics,
            simulated_steps,
        })
    }
}

/// Runs `configs` (all of the same N) and the baselines they need, each distinct
/// configuration once, on all cores; results do not depend on the thread count.
pub fn run_study(
    setup: &PlatoonSetup,
    configs: &[Configuration],
) -> Result<StudyResult, StudyError> {
    run_study_inner(setup, configs, None)
}

/// As [`run_study`], with user laws: every run (baselines included) puts the followers
/// `laws` names on the user's law (see [`UserLaws`]). A new law needs no crate change:
/// give it a built-in letter's place in the configurations.
pub fn run_study_with_laws(
    setup: &PlatoonSetup,
    configs: &[Configuration],
    laws: &UserLaws,
) -> Result<StudyResult, StudyError> {
    run_study_inner(setup, configs, Some(laws.clone()))
}

fn run_study_inner(
    setup: &PlatoonSetup,
    configs: &[Configuration],
    laws: Option<UserLaws>,
) -> Result<StudyResult, StudyError> {
    let scorer = Scorer::for_configs_with_laws(setup, configs, laws)?;
    let mut seen = BTreeSet::new();
    let distinct: Vec<&Configuration> = configs.iter().filter(|c| seen.insert(*c)).collect();
    let scored: Vec<ConfigMetrics> = distinct
        .par_iter()
        .map(|c| scorer.score(c).map(|s| s.metrics))
        .collect::<Result<_, _>>()?;
    let by_config: BTreeMap<&Configuration, &ConfigMetrics> =
        distinct.iter().copied().zip(scored.iter()).collect();
    let metrics = configs.iter().map(|c| by_config[c].clone()).collect();
    Ok(StudyResult {
        scenario: setup.scenario.kind(),
        n: scorer.n,
        configs: metrics,
        baselines: scorer.baselines,
        custom_leader: setup.leader_profile.is_some(),
    })
}
