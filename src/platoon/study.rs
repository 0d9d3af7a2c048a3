//! A set of single-platoon runs of one (scenario, N) with their baselines.

use std::collections::{BTreeMap, BTreeSet};

use rayon::prelude::*;
use vehicles::{Configuration, ControllerKind};

use crate::error::SetupError;
use crate::kernel::ControllerFailure;
use crate::metrics::{config_metrics, Baselines, ConfigMetrics, MetricsError, RunSummary};
use crate::platoon::scenario::{PlatoonSetup, ScenarioKind};
use crate::platoon::PlatoonSimulation;

/// Why a study could not be completed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A run could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// Metrics could not be computed.
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    /// Configurations of different lengths in one study.
    #[error(
        "all configurations of a study must have the same N: `{0}` has {1} vehicles, expected {2}"
    )]
    MixedLengths(String, usize, usize),
    /// Nothing to run.
    #[error("no configurations given")]
    Empty,
    /// A law returned a non-finite acceleration: the run has no metrics.
    #[error("configuration `{config}`: {failure}")]
    Controller {
        /// The configuration that failed.
        config: String,
        /// Which vehicle, when, and what it returned.
        failure: ControllerFailure,
    },
}

/// The summary of a run of `config`, or the error of a failed one.
fn summary_of(setup: &PlatoonSetup, config: &Configuration) -> Result<RunSummary, StudyError> {
    let outcome = PlatoonSimulation::new(setup, config)?.run();
    match outcome.failure {
        Some(failure) => Err(StudyError::Controller {
            config: config.to_string(),
            failure,
        }),
        None => Ok(outcome.summary),
    }
}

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
}

impl StudyResult {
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

/// The baseline runs of one (set-up, N), computed once, ready to score any number of
/// configurations of that N against (shared by [`run_study`] and [`crate::campaign::sweep`]).
#[derive(Debug, Clone)]
pub struct Scorer {
    setup: PlatoonSetup,
    n: usize,
    baselines: Baselines,
    runs: Vec<RunSummary>,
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
        let required = Baselines::required(n, kinds);
        let runs: Vec<RunSummary> = required
            .par_iter()
            .map(|c| summary_of(setup, c))
            .collect::<Result<_, StudyError>>()?;
        let baselines = Baselines::from_runs(&runs).ok_or(MetricsError::MissingBaseline('A', n))?;
        Ok(Self {
            setup: setup.clone(),
            n,
            baselines,
            runs,
        })
    }

    /// The scorer for a list of configurations: checks they share one N and runs the
    /// baselines of every follower controller they use.
    pub fn for_configs(
        setup: &PlatoonSetup,
        configs: &[Configuration],
    ) -> Result<Self, StudyError> {
        let n = configs.first().ok_or(StudyError::Empty)?.len();
        if let Some(c) = configs.iter().find(|c| c.len() != n) {
            return Err(StudyError::MixedLengths(c.to_string(), c.len(), n));
        }
        Self::new(setup, n, &follower_kinds(configs))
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
                let run = summary_of(&self.setup, config)?;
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
    let scorer = Scorer::for_configs(setup, configs)?;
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
    })
}
