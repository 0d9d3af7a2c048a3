//! A set of single-platoon runs of one (scenario, N) with their baselines.

use std::collections::BTreeMap;

use rayon::prelude::*;
use vehicles::{Configuration, ControllerKind};

use crate::error::SetupError;
use crate::metrics::{config_metrics, Baselines, ConfigMetrics, MetricsError, RunSummary};
use crate::platoon::PlatoonSimulation;
use crate::scenario::{PlatoonSetup, ScenarioKind};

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

/// Runs `configs` (all of the same N) and the baselines they need, each distinct
/// configuration once, on all cores; results do not depend on the thread count.
pub fn run_study(
    setup: &PlatoonSetup,
    configs: &[Configuration],
) -> Result<StudyResult, StudyError> {
    let n = configs.first().ok_or(StudyError::Empty)?.len();
    if let Some(c) = configs.iter().find(|c| c.len() != n) {
        return Err(StudyError::MixedLengths(c.to_string(), c.len(), n));
    }
    let mut kinds: Vec<ControllerKind> = configs
        .iter()
        .flat_map(|c| c.kinds().iter().skip(1).copied())
        .collect();
    kinds.sort();
    kinds.dedup();
    let mut distinct: Vec<Configuration> = Baselines::required(n, &kinds);
    let baseline_count = distinct.len();
    for c in configs {
        if !distinct.contains(c) {
            distinct.push(c.clone());
        }
    }
    let summaries: Vec<RunSummary> = distinct
        .par_iter()
        .map(|c| Ok(PlatoonSimulation::new(setup, c)?.run().summary))
        .collect::<Result<_, SetupError>>()?;
    let by_config: BTreeMap<&Configuration, &RunSummary> =
        distinct.iter().zip(summaries.iter()).collect();
    let baselines = Baselines::from_runs(&summaries[..baseline_count])
        .ok_or(MetricsError::MissingBaseline('A', n))?;
    let metrics = configs
        .iter()
        .map(|c| config_metrics(by_config[c], &baselines))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(StudyResult {
        scenario: setup.scenario.kind(),
        n,
        configs: metrics,
        baselines,
    })
}
