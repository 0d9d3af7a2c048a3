//! Flags shared by the single-platoon examples (`braking_4cars`, `sinusoidal_4cars`, …).

pub mod ring;

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use vehicles::topology::{parse_alphabet, AllConfigurations};
use vehicles::Configuration;

use crate::campaign::rerun::RunFolder;
use crate::error::SetupError;
use crate::experiments::ExperimentError;
use crate::platoon::scenario::{CommMode, PlatoonSetup, ScenarioKind};

/// `--comm` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CommArg {
    /// 10 Hz beacons with per-vehicle phases, PATH prediction on (Plexe's defaults).
    Plexe,
    /// A beacon every step, no prediction.
    Perfect,
}

impl From<CommArg> for CommMode {
    fn from(arg: CommArg) -> Self {
        match arg {
            CommArg::Plexe => Self::Plexe,
            CommArg::Perfect => Self::Perfect,
        }
    }
}

/// The rerun flag of every example and `mixplat` command that writes a folder (the
/// policy of `crate::campaign::rerun`, README *Running again*).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Args)]
pub struct RerunArgs {
    /// Start over in the output folder: remove what an earlier run wrote there (only its
    /// files), then run. Without it the same job resumes (or writes the same bytes again)
    /// and a folder of another job is refused.
    #[arg(long)]
    pub fresh: bool,
}

/// Flags of the single-platoon examples.
#[derive(Debug, Clone, Args)]
pub struct SinglePlatoonArgs {
    /// Output folder (default `results/<example>/`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// `--fresh`.
    #[command(flatten)]
    pub rerun: RerunArgs,
    /// Master seed (beacon phases).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Communication preset.
    #[arg(long, value_enum, default_value_t = CommArg::Plexe)]
    pub comm: CommArg,
    /// Explicit first-beacon offsets V0..V(N−1) in steps (1..=10), overriding the seed.
    #[arg(long, value_delimiter = ',')]
    pub beacon_offsets: Option<Vec<u32>>,
    /// Letters the followers range over (e.g. `PL` for the 8 {P, L} configurations).
    #[arg(long, default_value = "PLG")]
    pub alphabet: String,
    /// Just these configurations (comma-separated, e.g. `-PLP,-LLL`).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub configs: Option<Vec<String>>,
    /// Number of vehicles N (with the alphabet: all 3^(N−1) configurations).
    #[arg(long, default_value_t = 4)]
    pub n: usize,
    /// Disable the egoLeader election: everyone uses V0 as leader.
    #[arg(long)]
    pub no_election: bool,
    /// Manoeuvre start t0, in seconds.
    #[arg(long, default_value_t = 5.0)]
    pub settle: f64,
}

impl SinglePlatoonArgs {
    /// The set-up these flags describe for a scenario.
    pub fn setup(&self, kind: ScenarioKind) -> PlatoonSetup {
        let mut setup = PlatoonSetup::new(kind);
        setup.seed = self.seed;
        setup.comm.mode = self.comm.into();
        setup.comm.offsets = self.beacon_offsets.clone();
        setup.election = !self.no_election;
        setup.start_s = self.settle;
        setup
    }

    /// The configurations to run: `--configs`, or every configuration of N over the
    /// alphabet.
    pub fn configurations(&self) -> Result<Vec<Configuration>, SetupError> {
        match &self.configs {
            Some(list) => list
                .iter()
                .map(|c| c.trim().parse().map_err(SetupError::from))
                .collect(),
            None => {
                let alphabet = parse_alphabet(&self.alphabet)?;
                Ok(AllConfigurations::new(self.n, &alphabet).collect())
            }
        }
    }

    /// The output folder for an example.
    pub fn out_dir(&self, example: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(example))
    }
}

/// What a single-platoon example did.
#[derive(Debug)]
pub struct ExampleOutcome {
    /// Study result.
    pub result: crate::platoon::study::StudyResult,
    /// Files written.
    pub written: Vec<PathBuf>,
}

/// Runs one single-platoon example end to end: the study of the flags' configurations,
/// the printed table, and `configs.csv`, `vehicles.csv`, the SVG in the output folder
/// (under the rerun policy, `--fresh`; `run.json` records the run).
pub fn run_single_platoon_example(
    kind: ScenarioKind,
    example: &str,
    args: &SinglePlatoonArgs,
) -> Result<ExampleOutcome, ExperimentError> {
    let setup = args.setup(kind);
    let configs = args.configurations()?;
    let out = args.out_dir(example);
    let names: Vec<String> = configs.iter().map(ToString::to_string).collect();
    let description = serde_json::json!({ "setup": &setup, "configs": names }).to_string();
    let folder = RunFolder::claim(&out, example, &description, args.rerun.fresh)
        .map_err(ExperimentError::Campaign)?;
    let result = crate::platoon::study::run_study(&setup, &configs)?;
    print!("{}", crate::output::format_table(&result));
    let written = crate::output::write_study_outputs(&out, std::slice::from_ref(&result))?;
    folder.record().map_err(ExperimentError::Campaign)?;
    for p in &written {
        println!("wrote {}", p.display());
    }
    Ok(ExampleOutcome { result, written })
}

/// A rayon pool of `threads` workers (default: one per core), for the examples'
/// `--threads` flag.
pub fn thread_pool(
    threads: Option<usize>,
) -> Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        b = b.num_threads(t);
    }
    b.build()
}
