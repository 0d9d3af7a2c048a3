//! `mixplat`: run mixed-platoon experiments and campaigns from TOML files.
//!
//! ```text
//! mixplat run scenarios/braking_4cars.toml          # one experiment → results/braking_4cars/
//! mixplat run scenarios/ring_smoke.toml --set warmup_s=30 --set 'seeds=[1]'  # keys overridden
//! mixplat run scenarios/beacon_loss.toml            # a library experiment (ego_leader, beacon_loss, string_stability, exhaustive, worst_cases)
//! mixplat sweep scenarios/worst_cases.toml --threads 8 [--shard 2/4] [--fresh]
//! mixplat merge results/wc-1 results/wc-2 --out results/wc
//! mixplat topology -PGGP                             # connectivity matrices C and C′
//! mixplat validate scenarios/*.toml                  # check files without running
//! mixplat validate scenarios/ring_smoke.toml --resolved --set warmup_s=30 > r.toml
//! ```
//!
//! The file format is documented in `mixplat::config_file` and by the files in
//! `scenarios/`.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use mixplat::campaign::merge::{finish_sweep, merge, Merged};
use mixplat::campaign::sweep::{run_sweep, Shard, SweepOptions};
use mixplat::cli::RerunArgs;
use mixplat::config_file::{self, ScenarioFile};
use mixplat::experiments::worst_cases::worst_cases_summary;
use mixplat::output;
use vehicles::connectivity::{connectivity, extended_connectivity, ConnectivityMatrix};
use vehicles::Configuration;

/// `println!` that ignores a closed stdout (`mixplat … | head` must not panic).
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` that ignores a closed stdout.
macro_rules! put {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

/// Mixed-platoon simulator (SUMO/Plexe-faithful): experiments and campaigns from TOML
/// files.
#[derive(Debug, Parser)]
#[command(
    name = "mixplat",
    version,
    about,
    long_about = "Mixed-platoon simulator (SUMO/Plexe-faithful): experiments and campaigns \
                  from TOML files.\n\n\
                  An experiment file (`kind = \"sinusoidal\"` or `\"braking\"`) describes one \
                  single-platoon study: the configurations (`configs = [\"-PLP\", …]` or `n` \
                  and `alphabet`), every set-up parameter (defaults in docs/model.md) and the \
                  outputs. A campaign file (`kind = \"campaign\"`) describes a parameter grid \
                  run on the resumable, shardable sweep engine. A ring file (`kind = \"ring\"`: \
                  one ring-road run; `kind = \"ring_campaign\"`: densities × compositions × \
                  (N, R) × seeds on the ring campaign engine) writes runs.csv and \
                  volatility.csv. `kind = \"ego_leader\"`, `\"beacon_loss\"`, \
                  `\"string_stability\"`, `\"exhaustive\"` and `\"worst_cases\"` files run \
                  the library's experiments of the same names (the examples' runs). See \
                  `scenarios/` for examples.",
    after_help = "Examples:\n  \
                  mixplat run scenarios/braking_4cars.toml\n  \
                  mixplat sweep scenarios/worst_cases.toml --threads 8\n  \
                  mixplat topology -PGGP\n  \
                  mixplat validate scenarios/*.toml"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one experiment file: the study of its configurations with their baselines;
    /// prints the table and writes configs.csv, vehicles.csv and the SVG figure (a ring
    /// file: one ring run, runs.csv and volatility.csv; a file of one of the library's
    /// experiments, such as ego_leader or beacon_loss: that experiment and its files).
    Run(RunArgs),
    /// Run (or resume) a campaign file on the sweep engine, with a progress bar: writes
    /// configs.csv, vehicles.csv and worst_cases.csv (an experiment file runs as a
    /// one-group campaign; a ring campaign writes runs.csv, volatility.csv and its figure).
    Sweep(SweepArgs),
    /// Merge the output folders of a sharded campaign (sweep or ring campaign) into one,
    /// as one unsharded run writes it; the shards' manifests give the job list.
    Merge(MergeArgs),
    /// Print the connectivity matrices C and C′ of a configuration (docs/model.md, *Configurations, egoLeader and topology*).
    Topology(TopologyArgs),
    /// Check files without running anything (syntax, keys, types, ranges, sizes).
    Validate(ValidateArgs),
}

/// `mixplat run`.
#[derive(Debug, Args)]
struct RunArgs {
    /// The experiment file (`kind = "sinusoidal"`, `"braking"`, `"ring"`, or one of the
    /// library's experiments: `"ego_leader"`, `"beacon_loss"`, `"string_stability"`,
    /// `"exhaustive"`, `"worst_cases"`).
    scenario: PathBuf,
    /// Output folder (default `results/<name>/`, name = the file's `name` or its stem).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Master seed (beacon phases; an exhaustive screen's or a worst_cases campaign's
    /// random sample), overriding the file's `seed` (not for beacon_loss files, which run
    /// seeds 1..=`seeds`, nor for string_stability reports, which have no randomness).
    #[arg(long)]
    seed: Option<u64>,
    /// `--set KEY=VALUE`.
    #[command(flatten)]
    set: SetArgs,
    /// `--fresh`.
    #[command(flatten)]
    rerun: RerunArgs,
    /// No progress report on stderr.
    #[arg(long)]
    quiet: bool,
}

/// `--set KEY=VALUE` of `run`, `sweep` and `validate`.
#[derive(Debug, Args)]
struct SetArgs {
    /// Override a key of the file without editing it: a dotted TOML path and a TOML
    /// value (`--set warmup_s=30 --set 'seeds=[1]' --set lane_change.model=mobil`; a
    /// value that is not TOML is a string). Several are allowed, a later one wins; each
    /// is checked like the file's keys and an error names it.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<config_file::Override>,
}

/// `mixplat sweep`.
#[derive(Debug, Args)]
struct SweepArgs {
    /// The campaign file (`kind = "campaign"` or `"ring_campaign"`), or an experiment
    /// file.
    campaign: PathBuf,
    /// Output folder (default `results/<name>/`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Compute only shard K/M (1-based K: chunk c belongs to shard c mod M + 1); merge
    /// the shard folders afterwards with `mixplat merge`.
    #[arg(long)]
    shard: Option<Shard>,
    /// `--set KEY=VALUE`.
    #[command(flatten)]
    set: SetArgs,
    /// `--fresh` (not with --shard).
    #[command(flatten)]
    rerun: RerunArgs,
    /// No progress report on stderr.
    #[arg(long)]
    quiet: bool,
    /// Accepted for old scripts, no effect: the same campaign always resumes.
    #[arg(long, hide = true)]
    resume: bool,
}

/// `mixplat merge`.
#[derive(Debug, Args)]
struct MergeArgs {
    /// The shard folders (each written by `mixplat sweep --shard K/M`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The merged folder: a complete, resumable campaign folder with every file an
    /// unsharded run writes (configs.csv, vehicles.csv, worst_cases.csv and the figures;
    /// a ring campaign: runs.csv, volatility.csv and its figure). Nothing is written
    /// unless every shard is there and finished.
    #[arg(long)]
    out: PathBuf,
    /// Accepted for old scripts, no effect: the shards' manifests describe the campaign.
    #[arg(long, hide = true)]
    campaign: Option<PathBuf>,
}

/// `mixplat topology`.
#[derive(Debug, Args)]
struct TopologyArgs {
    /// Configuration, one letter per vehicle, V0 first (e.g. `-PGGP`, `GGGGG`): `-`
    /// independent, A ACC, L PLOEG, P PATH, G GSBL.
    #[arg(allow_hyphen_values = true)]
    config: String,
    /// Disable the egoLeader election (everyone uses V0).
    #[arg(long)]
    no_election: bool,
    /// Print CSV (`vehicle,controller,V0,…`) instead of the aligned matrices.
    #[arg(long)]
    csv: bool,
}

/// `mixplat validate`.
#[derive(Debug, Args)]
struct ValidateArgs {
    /// Files to check.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Print the file (one) with every parameter spelled out, its overrides applied:
    /// pure TOML on stdout (status and warnings on stderr), a complete file that loads
    /// back to the same experiment, campaign or ring set-up (`> resolved.toml`).
    #[arg(long)]
    resolved: bool,
    /// `--set KEY=VALUE`, applied to every file.
    #[command(flatten)]
    set: SetArgs,
}

type Result<T> = std::result::Result<T, Box<dyn Error>>;

/// Prints a finished ring run's rows and the files written.
fn print_ring(outcome: &config_file::RingRunOutcome) {
    let c = &outcome.campaign;
    say!(
        "{} ({} computed, {} reused), {:.3e} vehicle-updates",
        output::plural(c.chunks_total, "chunk"),
        c.chunks_computed,
        c.chunks_reused,
        c.vehicle_updates as f64
    );
    if let Some(rows) = &c.rows {
        put!("{}", mixplat::output::ring::format_runs_table(rows));
    }
    for p in &outcome.files {
        say!("wrote {}", p.display());
    }
}

/// Runs one of the library's experiments (a `kind` of the registry in
/// `mixplat::experiments`), printing what the matching example prints.
fn run_named(args: &RunArgs, mut named: config_file::NamedExperiment, out: &Path) -> Result<()> {
    if let Some(seed) = args.seed {
        named
            .params
            .set_seed(seed)
            .map_err(|why| format!("{}: {why}", args.scenario.display()))?;
    }
    named.params.run_printing(out, args.rerun.fresh)?;
    Ok(())
}

/// Reads a file to run with its overrides, printing its warnings on stderr.
fn load_warned(path: &Path, set: &SetArgs) -> Result<ScenarioFile> {
    let (file, warnings) = config_file::load_file_warned_with(path, &set.set)?;
    for w in warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    Ok(file)
}

fn run(args: &RunArgs) -> Result<()> {
    let file = load_warned(&args.scenario, &args.set)?;
    let out = args.out.clone().unwrap_or_else(|| file.default_out_dir());
    if let ScenarioFile::Named(named) = file {
        return run_named(args, named, &out);
    }
    if let ScenarioFile::Ring(mut ring) = file {
        if !ring.is_single() {
            return Err(format!(
                "{}: a ring campaign file: run it with `mixplat sweep {}`",
                args.scenario.display(),
                args.scenario.display()
            )
            .into());
        }
        if let Some(seed) = args.seed {
            ring.campaign.base.seed = seed;
            ring.campaign.jobs[0].seed = seed;
        }
        let options = SweepOptions {
            fresh: args.rerun.fresh,
            progress: !args.quiet,
            ..SweepOptions::default()
        };
        let outcome = config_file::run_ring(&ring, &out, &options)?;
        print_ring(&outcome);
        return Ok(());
    }
    let ScenarioFile::Experiment(mut exp) = file else {
        return Err(format!(
            "{}: a campaign file: run it with `mixplat sweep {}`",
            args.scenario.display(),
            args.scenario.display()
        )
        .into());
    };
    if let Some(seed) = args.seed {
        exp.setup.seed = seed;
    }
    let outcome = config_file::run_experiment(&exp, &out, args.rerun.fresh)?;
    put!("{}", outcome.table);
    for p in &outcome.written {
        say!("wrote {}", p.display());
    }
    let collided = outcome.result.collided_homogeneous();
    if !collided.is_empty() {
        eprintln!("warning: homogeneous platoons collided: {collided:?}");
    }
    Ok(())
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            return Err("--threads must be at least 1".into());
        }
        b = b.num_threads(t);
    }
    Ok(b.build()?)
}

fn sweep(args: &SweepArgs) -> Result<()> {
    let file = load_warned(&args.campaign, &args.set)?;
    let out = args.out.clone().unwrap_or_else(|| file.default_out_dir());
    if let ScenarioFile::Named(named) = &file {
        return Err(format!(
            "{}: an experiment file (`kind = {}`): run it with `mixplat run {}`",
            args.campaign.display(),
            toml::Value::try_from(named.kind())?,
            args.campaign.display()
        )
        .into());
    }
    let options = SweepOptions {
        shard: args.shard,
        fresh: args.rerun.fresh,
        progress: !args.quiet,
        ..SweepOptions::default()
    };
    if let ScenarioFile::Ring(ring) = &file {
        let pool = thread_pool(args.threads)?;
        let started = Instant::now();
        let outcome = pool.install(|| config_file::run_ring(ring, &out, &options))?;
        say!(
            "{} on {}: {:.2} s wall",
            output::plural(ring.campaign.jobs.len(), "ring run"),
            output::plural(pool.current_num_threads(), "thread"),
            started.elapsed().as_secs_f64()
        );
        print_ring(&outcome);
        if outcome.campaign.rows.is_none() {
            let shard = args
                .shard
                .map_or_else(String::new, |s| format!("shard {s} "));
            say!(
                "{shard}done in `{}`; combine the shard folders with `mixplat merge DIR... \
                 --out DIR`",
                out.display()
            );
        }
        return Ok(());
    }
    let (sweep, campaign) = match file {
        ScenarioFile::Campaign(c) => (c.sweep.clone(), Some(c)),
        other => (other.into_sweep()?, None),
    };
    let pool = thread_pool(args.threads)?;
    let started = Instant::now();
    let outcome = pool.install(|| run_sweep(&sweep, &out, &options))?;
    let wall = started.elapsed().as_secs_f64();
    say!(
        "{} in {} ({} computed, {} reused) on {}: {wall:.2} s wall, {} \
         simulations",
        output::plural(sweep.job_count(), "job"),
        output::plural(outcome.chunks_total, "chunk"),
        outcome.chunks_computed,
        outcome.chunks_reused,
        output::plural(pool.current_num_threads(), "thread"),
        outcome.simulations,
    );
    if let Some(rows) = &outcome.rows {
        let mut files = outcome.files.clone();
        if let Some(c) = &campaign {
            put!("{}", config_file::worst_cases_summary(c, rows));
        }
        // worst_cases.csv and the distribution figures, as the worst_cases example
        // writes them (a campaign file's sweep reports its worst cases)
        files.extend(finish_sweep(&sweep, rows, &out)?);
        for p in &files {
            say!("wrote {}", p.display());
        }
    } else {
        let shard = args
            .shard
            .map_or_else(String::new, |s| format!("shard {s} "));
        say!(
            "{shard}done in `{}`; combine the shard folders with `mixplat merge DIR... --out DIR`",
            out.display()
        );
    }
    Ok(())
}

fn merge_dirs(args: &MergeArgs) -> Result<()> {
    let outcome = merge(&args.dirs, &args.out)?;
    say!(
        "merged {} from {}",
        output::plural(outcome.chunks_total, "chunk"),
        output::plural(args.dirs.len(), "folder")
    );
    match &outcome.merged {
        Merged::Sweep { sweep, rows } => {
            if let Some(report) = sweep.worst_cases() {
                put!(
                    "{}",
                    worst_cases_summary(
                        sweep.groups(),
                        &report.selections,
                        report.varied_axes,
                        rows
                    )
                );
            }
        }
        Merged::Ring { rows, .. } => put!("{}", output::ring::format_runs_table(rows)),
    }
    for p in &outcome.files {
        say!("wrote {}", p.display());
    }
    Ok(())
}

fn print_matrix(title: &str, m: &ConnectivityMatrix) {
    say!("{title}");
    let n = m.vehicles();
    let labels: Vec<String> = if m.is_extended() {
        std::iter::once("VL".to_owned())
            .chain((0..n).map(|j| format!("V{j}")))
            .collect()
    } else {
        (0..n).map(|j| format!("V{j}")).collect()
    };
    let width = labels.iter().map(String::len).max().unwrap_or(2).max(3);
    put!("{:>8}", "");
    for l in &labels {
        put!(" {l:>width$}");
    }
    say!();
    let kinds = m.configuration().kinds().to_vec();
    for (i, row) in m.rows().iter().enumerate() {
        put!("{:>8}", format!("V{i} {}", kinds[i].letter()));
        for c in row.chars() {
            put!(" {c:>width$}");
        }
        say!();
    }
}

fn topology(args: &TopologyArgs) -> Result<()> {
    let config: Configuration = args.config.trim().parse()?;
    let election = !args.no_election;
    let c = connectivity(&config, election);
    let ext = extended_connectivity(&config, election);
    if args.csv {
        put!("{}", c.to_csv());
        say!();
        put!("{}", ext.to_csv());
        return Ok(());
    }
    say!(
        "configuration {config} (N = {}, egoLeader election {})\n",
        config.len(),
        if election { "on" } else { "off" }
    );
    print_matrix(
        "C: row i marks the vehicles whose data V_i uses (itself included)",
        &c,
    );
    say!(
        "rows: {}; lower-triangular: {}\n",
        c.rows().join(" / "),
        if c.is_lower_triangular() { "yes" } else { "no" }
    );
    print_matrix(
        "C′: C with a first column VL for the virtual leader (external reference)",
        &ext,
    );
    say!("rows: {}", ext.rows().join(" / "));
    Ok(())
}

fn validate(args: &ValidateArgs) -> Result<()> {
    if args.resolved {
        return print_resolved(args);
    }
    let mut failed = 0;
    for f in &args.files {
        match config_file::load_file_warned_with(f, &args.set.set) {
            Ok((file, warnings)) => {
                say!("ok   {}: {}", f.display(), file.describe());
                for w in warnings {
                    say!("     warning: {w}");
                }
            }
            Err(e) => {
                failed += 1;
                say!("FAIL {e}");
            }
        }
    }
    if failed > 0 {
        return Err(format!("{failed} of {} files invalid", args.files.len()).into());
    }
    Ok(())
}

/// `validate --resolved FILE`: the resolved file alone on stdout, the rest on stderr.
fn print_resolved(args: &ValidateArgs) -> Result<()> {
    let [f] = args.files.as_slice() else {
        return Err("--resolved prints one file as TOML: give exactly one FILE".into());
    };
    let (file, warnings) = config_file::load_file_warned_with(f, &args.set.set)?;
    eprintln!("ok   {}: {}", f.display(), file.describe());
    for w in warnings {
        eprintln!("warning: {}: {w}", f.display());
    }
    put!("{}", file.to_toml()?);
    Ok(())
}

fn print_error(e: &dyn Error) {
    eprintln!("error: {e}");
    let mut source = e.source();
    let shown = e.to_string();
    while let Some(s) = source {
        // transparent and `{source}`-formatting wrappers already show their cause
        if !shown.contains(&s.to_string()) {
            eprintln!("  caused by: {s}");
        }
        source = s.source();
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(a) => run(a),
        Command::Sweep(a) => sweep(a),
        Command::Merge(a) => merge_dirs(a),
        Command::Topology(a) => topology(a),
        Command::Validate(a) => validate(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            print_error(e.as_ref());
            ExitCode::FAILURE
        }
    }
}
