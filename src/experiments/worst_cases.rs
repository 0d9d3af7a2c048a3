//! The study's single-platoon campaigns and their worst cases (see `docs/model.md`,
//! *Scenarios* and *Metrics*): for each scenario and platoon size N, every configuration
//! of each follower alphabet (or a seeded random sample when an alphabet has too many),
//! run on the resumable, shardable sweep engine ([`crate::campaign::sweep`]; configurations
//! shared between alphabets run once); then, per (scenario, N, alphabet), the
//! configuration with the worst Δa(c), the one with the worst Δd(c) and the one with the
//! best η_c.
//!
//! Writes into its folder `configs.csv`, `vehicles.csv` (the sweep's), `worst_cases.csv`
//! ([`worst_cases_csv`]) and `distribution_<scenario>_n<N>.svg`, strip plots of Δa(c),
//! Δd(c) and η_c over all configurations grouped by the number of G followers. The
//! `worst_cases` example is a thin wrapper around [`run_with`]; a campaign file
//! (`kind = "campaign"`, [`crate::config_file`]) plans its groups with [`plan_group`] and
//! reports with [`worst_cases_csv`] and [`worst_cases_summary`].
//!
//! ```
//! use mixplat::experiments::worst_cases::{plan, WorstCasesParams};
//! use mixplat::ScenarioKind;
//!
//! let params = WorstCasesParams {
//!     scenarios: vec![ScenarioKind::Braking],
//!     n: vec![3],
//!     alphabets: vec!["PLG".into(), "PL".into()],
//!     ..WorstCasesParams::default()
//! };
//! let (groups, selections) = plan(&params)?;
//! // N = 3 over {P, L, G}: 9 configurations; the 4 over {P, L} are among them
//! assert_eq!(groups.len(), 1);
//! assert_eq!(groups[0].configs.len(), 9);
//! assert_eq!(selections.len(), 2);
//! assert_eq!(selections[1].configs.len(), 4);
//! # Ok::<(), mixplat::FieldError>(())
//! ```

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use vehicles::topology::{
    homogeneous_configurations, parse_alphabet, sample_configurations, AllConfigurations,
};
use vehicles::{Configuration, ControllerKind};

use super::experiment::{Experiment, ExperimentError, Report};
use crate::campaign::sweep::{
    run_sweep, Shard, Sweep, SweepGroup, SweepOptions, SweepOutcome, DEFAULT_CHUNK_SIZE,
};
pub use crate::campaign::sweep::{Selection, WorstCaseReport};
use crate::campaign::MAX_CAMPAIGN_JOBS;
use crate::metrics::ConfigMetrics;
use crate::output::figure::tick_label;
use crate::output::{
    seed_spread_cells, seed_spread_line, seed_spread_picks, worst_case_cells, worst_case_line,
    worst_cases, write_atomic, MetricKey, OutputError, SeedSpread, SEED_SPREAD_HEADER,
    WORST_CASES_HEADER,
};
use crate::platoon::scenario::MAX_VEHICLES;
use crate::platoon::scenario::{CommMode, PlatoonSetup, ScenarioKind};
use sim_core::FieldError;

/// The campaigns (every field is a flag of the `worst_cases` example with its default,
/// and a key of a `kind = "worst_cases"` file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorstCasesParams {
    /// Scenarios, each run with its default parameters. Default both.
    pub scenarios: Vec<ScenarioKind>,
    /// Platoon sizes N (2..=[`MAX_VEHICLES`]). Default `[4, 8, 16]`.
    pub n: Vec<usize>,
    /// Follower alphabets; each gets its own worst cases. Default `["PLG", "PL"]`.
    pub alphabets: Vec<String>,
    /// Configurations drawn per alphabet when its exhaustive set is too large
    /// (1..=[`MAX_CAMPAIGN_JOBS`]). Default 1000.
    pub sample: usize,
    /// Exhaustive when an alphabet has at most this many configurations of N.
    /// Default 10 000.
    pub exhaustive_max: u64,
    /// Master seed: the random sample and the beacon phases. Default 1.
    pub seed: u64,
    /// Beacon-phase seeds: when given, every configuration runs once under each (the
    /// random sample is still drawn with `seed`), and `worst_cases.csv` and the printed
    /// table report each picked configuration's min / median / max over them
    /// ([`SeedSpread`], ranked by the median). Default none: one run per configuration,
    /// its beacon phases drawn with `seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Jobs per resumable chunk (at least 1). Default
    /// [`DEFAULT_CHUNK_SIZE`].
    pub chunk_size: usize,
}

impl Default for WorstCasesParams {
    fn default() -> Self {
        Self {
            scenarios: vec![ScenarioKind::Sinusoidal, ScenarioKind::Braking],
            n: vec![4, 8, 16],
            alphabets: vec!["PLG".into(), "PL".into()],
            sample: 1000,
            exhaustive_max: 10_000,
            seed: 1,
            seeds: None,
            chunk_size: DEFAULT_CHUNK_SIZE,
        }
    }
}

/// Drops repeats, keeping the first occurrence.
fn first_occurrences<T: PartialEq + Clone>(v: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(v.len());
    for x in v {
        if !out.contains(x) {
            out.push(x.clone());
        }
    }
    out
}

impl WorstCasesParams {
    /// Checks every field; errors name the field. Returns the parsed alphabets.
    fn letters(&self) -> Result<Vec<Vec<ControllerKind>>, FieldError> {
        if self.scenarios.is_empty() {
            return Err(FieldError::new(
                "scenarios",
                "[]",
                "\"sinusoidal\" and/or \"braking\"",
            ));
        }
        if self.n.is_empty() {
            return Err(FieldError::new("n", "[]", "platoon sizes such as [4, 8]"));
        }
        if let Some(n) = self.n.iter().find(|n| !(2..=MAX_VEHICLES).contains(*n)) {
            return Err(FieldError::new(
                "n",
                n,
                format!("2..={MAX_VEHICLES} vehicles (V0 and at least one follower)"),
            ));
        }
        if self.alphabets.is_empty() {
            return Err(FieldError::new(
                "alphabets",
                "[]",
                "alphabets such as [\"PLG\", \"PL\"]",
            ));
        }
        let mut letters = Vec::with_capacity(self.alphabets.len());
        for a in &self.alphabets {
            let parsed =
                parse_alphabet(a).map_err(|e| FieldError::new("alphabets", a, e.to_string()))?;
            if parsed.is_empty() {
                return Err(FieldError::new(
                    "alphabets",
                    format!("\"{a}\""),
                    "follower letters such as \"PLG\" (A, L, P, G)",
                ));
            }
            letters.push(parsed);
        }
        if !(1..=MAX_CAMPAIGN_JOBS).contains(&self.sample) {
            return Err(FieldError::new(
                "sample",
                self.sample,
                format!("1..={MAX_CAMPAIGN_JOBS}"),
            ));
        }
        for (a, l) in self.alphabets.iter().zip(&letters) {
            for &n in &self.n {
                let count = AllConfigurations::new(n, l).remaining();
                if count <= u128::from(self.exhaustive_max) && count > MAX_CAMPAIGN_JOBS as u128 {
                    return Err(FieldError::new(
                        "exhaustive_max",
                        self.exhaustive_max,
                        format!(
                            "at most {count} − 1: N = {n} over `{a}` has {count} \
                             configurations, more than a campaign may hold \
                             ({MAX_CAMPAIGN_JOBS})"
                        ),
                    ));
                }
            }
        }
        if self.chunk_size == 0 {
            return Err(FieldError::new("chunk_size", 0, "at least 1"));
        }
        if let Some(seeds) = &self.seeds {
            if seeds.is_empty() || first_occurrences(seeds).len() != seeds.len() {
                return Err(FieldError::new(
                    "seeds",
                    format!("{seeds:?}"),
                    "distinct beacon-phase seeds such as [1, 2, 3]",
                ));
            }
        }
        Ok(letters)
    }
}

/// The jobs of one group of N vehicles and its per-alphabet selections: each alphabet's
/// every configuration if it has at most `exhaustive_max`, else `sample` configurations
/// drawn with `seed` plus the alphabet's homogeneous platoons (`-PPP…`, `-LLL…`) the draw
/// missed, so that a sampled campaign's "best" and "worst" are always measured against
/// them; the jobs are their union in order of first occurrence.
pub fn plan_group<'a>(
    n: usize,
    alphabets: impl IntoIterator<Item = (&'a str, &'a [ControllerKind])>,
    sample: usize,
    exhaustive_max: u64,
    seed: u64,
) -> (Vec<Configuration>, Vec<(String, BTreeSet<Configuration>)>) {
    let mut jobs = Vec::new();
    let mut seen = BTreeSet::new();
    let mut selections = Vec::new();
    for (name, letters) in alphabets {
        let all = AllConfigurations::new(n, letters);
        let these: Vec<Configuration> = if all.remaining() <= u128::from(exhaustive_max) {
            all.collect()
        } else {
            let mut drawn = sample_configurations(n, letters, sample, seed);
            for h in homogeneous_configurations(n, letters) {
                if !drawn.contains(&h) {
                    drawn.push(h);
                }
            }
            drawn
        };
        for c in &these {
            if seen.insert(c.clone()) {
                jobs.push(c.clone());
            }
        }
        selections.push((name.to_owned(), these.into_iter().collect()));
    }
    (jobs, selections)
}

/// The sweep groups (one per (scenario, N), in that nesting order, with the default
/// set-up of the scenario and `seed`; with `seeds`, one per (scenario, N, seed), the
/// seed innermost, each of the same configurations) and the selections to report, in
/// group order.
pub fn plan(params: &WorstCasesParams) -> Result<(Vec<SweepGroup>, Vec<Selection>), FieldError> {
    let letters = params.letters()?;
    let phase_seeds = params.seeds.clone().unwrap_or_else(|| vec![params.seed]);
    let mut groups = Vec::new();
    let mut selections = Vec::new();
    for kind in first_occurrences(&params.scenarios) {
        for n in first_occurrences(&params.n) {
            let alphabets = params
                .alphabets
                .iter()
                .zip(&letters)
                .map(|(a, l)| (a.as_str(), l.as_slice()));
            let (jobs, picked) = plan_group(
                n,
                alphabets,
                params.sample,
                params.exhaustive_max,
                params.seed,
            );
            for &seed in &phase_seeds {
                for (alphabet, configs) in &picked {
                    selections.push(Selection {
                        group: groups.len(),
                        alphabet: alphabet.clone(),
                        configs: configs.clone(),
                    });
                }
                let setup = PlatoonSetup {
                    seed,
                    ..PlatoonSetup::new(kind)
                };
                groups.push(SweepGroup::new(setup, jobs.clone()));
            }
        }
    }
    Ok((groups, selections))
}

/// The configuration picked by one criterion within one [`Selection`].
pub type Pick<'a> = (&'a Selection, &'static str, &'a ConfigMetrics);

/// The rows of each selection (`rows`: the sweep's rows in job order), in selection
/// order.
fn selected<'a>(
    groups: &[SweepGroup],
    selections: &'a [Selection],
    rows: &'a [ConfigMetrics],
) -> Vec<(&'a Selection, Vec<&'a ConfigMetrics>)> {
    let mut starts = vec![0];
    for g in groups {
        starts.push(starts[starts.len() - 1] + g.configs.len());
    }
    let mut out = Vec::new();
    for sel in selections {
        let (Some(&a), Some(&b)) = (starts.get(sel.group), starts.get(sel.group + 1)) else {
            continue;
        };
        let group_rows = rows.get(a..b).unwrap_or(&[]);
        let picked = group_rows
            .iter()
            .filter(|m| sel.configs.contains(&m.config))
            .collect();
        out.push((sel, picked));
    }
    out
}

/// The extremes of every selection: worst Δa(c), worst Δd(c), best η_c (NaN ignored,
/// ties to the first in job order). `rows` are the sweep's rows in job order.
pub fn extremes<'a>(
    groups: &[SweepGroup],
    selections: &'a [Selection],
    rows: &'a [ConfigMetrics],
) -> Vec<Pick<'a>> {
    let mut out = Vec::new();
    for (sel, picked) in selected(groups, selections, rows) {
        for (criterion, m) in worst_cases(picked) {
            out.push((sel, criterion, m));
        }
    }
    out
}

/// `worst_cases.csv`: for each selection the configuration with the worst Δa(c), the one
/// with the worst Δd(c) and the one with the best η_c (NaN ignored, ties to the first in
/// job order); `rows` are the sweep's rows in job order
/// ([`SweepOutcome::rows`]). Header
/// `scenario,n,alphabet,criterion,config,delta_a,delta_a_vehicle,delta_d,delta_d_vehicle,eta`,
/// followed by `seed,comm,election` when `varied_axes` (the groups differ in them).
pub fn worst_cases_csv(
    groups: &[SweepGroup],
    selections: &[Selection],
    varied_axes: bool,
    rows: &[ConfigMetrics],
) -> String {
    let mut csv = String::from(WORST_CASES_HEADER);
    if varied_axes {
        csv.push_str(",seed,comm,election");
    }
    csv.push('\n');
    for (sel, criterion, m) in extremes(groups, selections, rows) {
        let g = &groups[sel.group];
        csv.push_str(&worst_case_cells(
            g.setup.scenario.kind(),
            g.n(),
            &sel.alphabet,
            criterion,
            m,
        ));
        if varied_axes {
            let comm = match g.setup.comm.mode {
                CommMode::Plexe => "plexe",
                CommMode::Perfect => "perfect",
            };
            csv.push_str(&format!(",{},{comm},{}", g.setup.seed, g.setup.election));
        }
        csv.push('\n');
    }
    csv
}

/// The selections of `groups` that differ only in their beacon-phase seed, reported
/// together: for each (set-up but the seed, N, alphabet), in order of first appearance,
/// its first selection and each of its configurations' [`SeedSpread`] over the seeds (in
/// that selection's job order; [`SeedSpread::seeds`] counts the seeds it ran under).
pub fn seed_spreads<'a>(
    groups: &[SweepGroup],
    selections: &'a [Selection],
    rows: &'a [ConfigMetrics],
) -> Vec<(&'a Selection, Vec<SeedSpread>)> {
    let key = |sel: &Selection| {
        let g = &groups[sel.group];
        (
            PlatoonSetup {
                seed: 0,
                ..g.setup.clone()
            },
            g.n(),
            sel.alphabet.clone(),
        )
    };
    // (key, first selection, each seed's rows of it)
    type Together<'a, 'r> = (
        (PlatoonSetup, usize, String),
        &'a Selection,
        Vec<Vec<&'r ConfigMetrics>>,
    );
    let mut together: Vec<Together<'a, 'a>> = Vec::new();
    for (sel, picked) in selected(groups, selections, rows) {
        let k = key(sel);
        match together.iter_mut().find(|t| t.0 == k) {
            Some(t) => t.2.push(picked),
            None => together.push((k, sel, vec![picked])),
        }
    }
    let mut out = Vec::with_capacity(together.len());
    for (_, sel, per_seed) in together {
        let mut spreads = Vec::with_capacity(sel.configs.len());
        for m in &per_seed[0] {
            let runs: Vec<&ConfigMetrics> = per_seed
                .iter()
                .filter_map(|seed_rows| seed_rows.iter().copied().find(|r| r.config == m.config))
                .collect();
            spreads.extend(SeedSpread::of(&runs));
        }
        out.push((sel, spreads));
    }
    out
}

/// `worst_cases.csv` over several seeds (header [`SEED_SPREAD_HEADER`]): for each
/// selection reported together ([`seed_spreads`]) the configuration with the worst
/// median Δa(c), the one with the worst median Δd(c) and the one with the best median
/// η_c, then every configuration that collided under some seed, each with its min /
/// median / max over the seeds.
pub fn seed_spread_csv(
    groups: &[SweepGroup],
    selections: &[Selection],
    rows: &[ConfigMetrics],
) -> String {
    let mut csv = format!("{SEED_SPREAD_HEADER}\n");
    for (sel, spreads) in seed_spreads(groups, selections, rows) {
        let g = &groups[sel.group];
        for (criterion, s) in seed_spread_picks(&spreads) {
            csv.push_str(&seed_spread_cells(
                g.setup.scenario.kind(),
                g.n(),
                &sel.alphabet,
                criterion,
                s,
            ));
            csv.push('\n');
        }
    }
    csv
}

/// What a finished `sweep` (all its `rows`, in job order) writes into `out` besides its
/// CSVs, formatted: with a worst-case report ([`Sweep::worst_cases`]), `worst_cases.csv`
/// ([`worst_cases_csv`]) and the distribution figures ([`distribution_figures`]); nothing
/// without.
pub fn report_files(
    sweep: &Sweep,
    rows: &[ConfigMetrics],
    out: &Path,
) -> Result<Vec<(PathBuf, String)>, OutputError> {
    let Some(report) = sweep.worst_cases() else {
        return Ok(Vec::new());
    };
    let groups = sweep.groups();
    let table = if report.over_seeds {
        seed_spread_csv(groups, &report.selections, rows)
    } else {
        worst_cases_csv(groups, &report.selections, report.varied_axes, rows)
    };
    let mut files = vec![(out.join("worst_cases.csv"), table)];
    files.extend(distribution_figures(groups, rows, out)?);
    Ok(files)
}

/// A readable summary of [`worst_cases_csv`]: one line per selection and criterion.
pub fn worst_cases_summary(
    groups: &[SweepGroup],
    selections: &[Selection],
    varied_axes: bool,
    rows: &[ConfigMetrics],
) -> String {
    let mut out = String::new();
    for (sel, criterion, m) in extremes(groups, selections, rows) {
        let g = &groups[sel.group];
        let mut label = format!("{} N={}", g.setup.scenario.kind(), g.n());
        if !sel.alphabet.is_empty() {
            label.push_str(&format!(" {}", sel.alphabet));
        }
        if varied_axes {
            label.push_str(&format!(
                " seed {} {:?}{}",
                g.setup.seed,
                g.setup.comm.mode,
                if g.setup.election { "" } else { " no-election" }
            ));
        }
        out.push_str(&format!(
            "{label:<28} {criterion:<13} {}\n",
            worst_case_line(m)
        ));
    }
    out
}

/// What [`run_with`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstCasesOutcome {
    /// The sweep's outcome (its `rows` are `None` when only a shard was computed).
    pub sweep: SweepOutcome,
    /// Jobs of the whole campaign.
    pub jobs: usize,
    /// Worker threads of the rayon pool it ran on.
    pub threads: usize,
    /// Wall time of the sweep \[s\].
    pub wall_s: f64,
    /// The shard computed, if only one was.
    pub shard: Option<Shard>,
    /// The files written (none of this experiment's own when only a shard was computed).
    pub written: Vec<PathBuf>,
}

impl WorstCasesOutcome {
    /// Whether every chunk is done (and so the worst cases reported).
    pub fn is_complete(&self) -> bool {
        self.sweep.rows.is_some()
    }
}

/// Runs the campaigns into `out` with the sweep engine's `options` (a shard, the
/// progress bar), on the current rayon pool, resuming the chunks already in `out`. The
/// timing line and the per-selection worst cases go to `log` as they are known. Once
/// every chunk is done (not after computing only a shard: merge the shard folders with
/// [`crate::campaign::merge::merge`] first), writes `worst_cases.csv` and the
/// distribution figures, all formatted before the first is written and each written
/// atomically. Invalid parameters are rejected before anything runs.
pub fn run_with(
    params: &WorstCasesParams,
    out: &Path,
    options: &SweepOptions,
    log: &mut (dyn FnMut(&str) + Send),
) -> Result<WorstCasesOutcome, ExperimentError> {
    let (groups, selections) = plan(params)?;
    let jobs: usize = groups.iter().map(|g| g.configs.len()).sum();
    let sweep = Sweep::new(groups, params.chunk_size)?.with_worst_cases(WorstCaseReport {
        selections,
        varied_axes: false,
        over_seeds: params.seeds.is_some(),
    });
    let started = Instant::now();
    let outcome = run_sweep(&sweep, out, options)?;
    let wall_s = started.elapsed().as_secs_f64();
    let threads = crate::par::current_num_threads();
    log(&format!(
        "{jobs} jobs in {} ({} computed, {} reused) on {}: {wall_s:.2} s \
         wall, {} simulations ({:.0}/s), {:.3e} vehicle updates/s\n",
        crate::output::plural(outcome.chunks_total, "chunk"),
        outcome.chunks_computed,
        outcome.chunks_reused,
        crate::output::plural(threads, "thread"),
        outcome.simulations,
        outcome.simulations as f64 / wall_s,
        outcome.vehicle_updates as f64 / wall_s,
    ));
    let mut done = WorstCasesOutcome {
        sweep: outcome,
        jobs,
        threads,
        wall_s,
        shard: options.shard,
        written: Vec::new(),
    };
    let Some(rows) = &done.sweep.rows else {
        return Ok(done);
    };
    log(&selection_report(&sweep, rows)?);
    done.written = vec![out.join("configs.csv"), out.join("vehicles.csv")];
    for (path, text) in report_files(&sweep, rows, out)? {
        write_atomic(&path, text.as_bytes())?;
        done.written.push(path);
    }
    Ok(done)
}

/// The worst cases of every selection of a finished `sweep`'s report, as the
/// `worst_cases` example prints them: a heading per (scenario, N, alphabet) with its
/// count of configurations (and of collided ones), then a line per pick. Errors if a
/// selection's rows are not all there.
pub fn selection_report(sweep: &Sweep, rows: &[ConfigMetrics]) -> Result<String, ExperimentError> {
    let Some(report) = sweep.worst_cases() else {
        return Ok(String::new());
    };
    let groups = sweep.groups();
    let mut text = String::new();
    if report.over_seeds {
        for (sel, spreads) in seed_spreads(groups, &report.selections, rows) {
            let g = &groups[sel.group];
            let collided = spreads.iter().filter(|s| s.collided()).count();
            let _ = write!(
                text,
                "\n{} scenario, N = {}, alphabet {} ({} configurations over {}{}):\n",
                g.setup.scenario.kind(),
                g.n(),
                sel.alphabet,
                spreads.len(),
                crate::output::plural(spreads.first().map_or(0, |s| s.seeds), "seed"),
                if collided > 0 {
                    format!(", {collided} COLLIDED under some seed")
                } else {
                    String::new()
                }
            );
            for (criterion, s) in seed_spread_picks(&spreads) {
                let _ = writeln!(text, "  {criterion:<13} {}", seed_spread_line(s));
            }
        }
        return Ok(text);
    }
    for (sel, picked) in selected(groups, &report.selections, rows) {
        let g = &groups[sel.group];
        let (scenario, n) = (g.setup.scenario.kind(), g.n());
        if picked.len() != sel.configs.len() {
            return Err(ExperimentError::Result(format!(
                "{scenario} N={n} {}: {} rows for {} configurations",
                sel.alphabet,
                picked.len(),
                sel.configs.len()
            )));
        }
        let collided = picked.iter().filter(|m| m.collided).count();
        let _ = write!(
            text,
            "\n{scenario} scenario, N = {n}, alphabet {} ({} configurations{}):\n",
            sel.alphabet,
            picked.len(),
            if collided > 0 {
                format!(", {collided} COLLIDED")
            } else {
                String::new()
            }
        );
        for (criterion, m) in worst_cases(picked.iter().copied()) {
            let _ = writeln!(text, "  {criterion:<13} {}", worst_case_line(m));
        }
    }
    Ok(text)
}

impl Experiment for WorstCasesParams {
    const KIND: &'static str = "worst_cases";
    type Outcome = WorstCasesOutcome;

    fn validate(&self) -> Result<(), FieldError> {
        self.letters().map(drop)
    }

    fn describe(&self, name: &str) -> String {
        let jobs = plan(self).map_or(0, |(groups, _)| {
            groups.iter().map(|g| g.configs.len()).sum::<usize>()
        });
        format!(
            "worst_cases campaigns `{name}`: {} × N {:?} over {:?} (a {}-configuration sample \
             above {} configurations), seed {}: {jobs} jobs in chunks of {}; writes \
             configs.csv, vehicles.csv, worst_cases.csv and one distribution SVG per \
             (scenario, N)",
            self.scenarios
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            self.n,
            self.alphabets,
            self.sample,
            self.exhaustive_max,
            match &self.seeds {
                None => self.seed.to_string(),
                Some(seeds) => format!("{} (beacon phases {seeds:?})", self.seed),
            },
            self.chunk_size
        )
    }

    fn set_seed(&mut self, seed: u64) -> Result<(), String> {
        self.seed = seed;
        Ok(())
    }

    /// [`run_with`] every chunk, with the sweep engine's default options.
    fn run(
        &self,
        out: &Path,
        log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<WorstCasesOutcome, ExperimentError> {
        run_with(self, out, &SweepOptions::default(), log)
    }
}

/// The files written, after a blank line (or, after only a shard, how to go on).
impl Report for WorstCasesOutcome {
    fn report(&self) -> String {
        if !self.is_complete() {
            let shard = self
                .shard
                .map_or_else(String::new, |s| format!("shard {s} "));
            return format!(
                "{shard}done; merge the shard folders with --merge DIR1,DIR2,… to get the final \
                 files\n"
            );
        }
        let mut out = String::from("\n");
        for p in &self.written {
            let _ = writeln!(out, "wrote {}", p.display());
        }
        out
    }
}

/// Number of GSBL followers.
fn g_count(c: &Configuration) -> usize {
    c.kinds()
        .iter()
        .filter(|k| **k == ControllerKind::Gsbl)
        .count()
}

/// The distribution figures of a finished campaign (the `worst_cases` example's and
/// `mixplat sweep`'s on a campaign file), formatted, not written: for each (scenario, N)
/// of `groups`, in order of first appearance, `distribution_<scenario>_n<N>.svg` in `out`
/// over every row of that (scenario, N).
pub fn distribution_figures(
    groups: &[SweepGroup],
    rows: &[ConfigMetrics],
    out: &Path,
) -> Result<Vec<(PathBuf, String)>, OutputError> {
    let mut files = Vec::new();
    let mut seen = Vec::new();
    for group in groups {
        let key = (group.setup.scenario.kind(), group.n());
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        let (scenario, n) = key;
        let picked: Vec<&ConfigMetrics> = rows
            .iter()
            .filter(|m| m.scenario == scenario && m.n() == n)
            .collect();
        let path = out.join(format!("distribution_{scenario}_n{n}.svg"));
        let svg = distribution_svg(scenario, n, &picked).map_err(|message| OutputError::Plot {
            path: path.clone(),
            message,
        })?;
        files.push((path, svg));
    }
    Ok(files)
}

/// Strip plots of Δa(c), Δd(c), η_c over `rows` grouped by the number of G followers.
fn distribution_svg(
    scenario: ScenarioKind,
    n: usize,
    rows: &[&ConfigMetrics],
) -> Result<String, String> {
    let mut svg = String::new();
    draw_distribution(&mut svg, scenario, n, rows).map_err(|e| e.to_string())?;
    Ok(svg)
}

fn draw_distribution(
    svg: &mut String,
    scenario: ScenarioKind,
    n: usize,
    rows: &[&ConfigMetrics],
) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::with_string(svg, (1200, 1200)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((3, 1));
    let metrics: [(&str, &str, MetricKey); 3] = [
        ("Comfort Δa(c)", "Δa(c) [m/s²]", |m| m.delta_a),
        ("Safety Δd(c)", "Δd(c) [m]", |m| m.delta_d),
        ("Efficiency η_c", "η_c", |m| m.eta),
    ];
    let groups = n.saturating_sub(1);
    for (panel, (title, y_desc, key)) in panels.iter().zip(metrics) {
        let values: Vec<f64> = rows
            .iter()
            .map(|m| key(m))
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.08).max(1e-3);
        let collided = rows.iter().filter(|m| m.collided).count();
        // several beacon-phase seeds: a point per run
        let distinct = rows
            .iter()
            .map(|m| &m.config)
            .collect::<BTreeSet<_>>()
            .len();
        let counted = if distinct < rows.len() {
            format!("{distinct} configurations, {} runs", rows.len())
        } else {
            format!("{} configurations", rows.len())
        };
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!(
                    "{title}, {scenario} scenario, N = {n}: {counted}{}",
                    if collided > 0 {
                        format!(", {collided} collided (red ×, no value)")
                    } else {
                        String::new()
                    }
                ),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..(groups as f64 + 0.5), (lo - pad)..(hi + pad))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .light_line_style(WHITE.mix(0.0))
            .x_labels(groups + 1)
            .x_label_formatter(&|x| {
                if (x - x.round()).abs() < 1e-6 {
                    format!("{:.0}", x.round())
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&tick_label)
            .x_desc("number of GSBL (G) followers")
            .y_desc(y_desc)
            .label_style(("sans-serif", 15))
            .draw()?;
        let jitter = |i: usize| ((i as f64 * 0.618_033_988_75).fract() - 0.5) * 0.6;
        chart.draw_series(
            rows.iter()
                .enumerate()
                .filter(|(_, m)| key(m).is_finite())
                .map(|(i, m)| {
                    Circle::new(
                        (g_count(&m.config) as f64 + jitter(i), key(m)),
                        2,
                        BLUE.mix(0.45).filled(),
                    )
                }),
        )?;
        // a collided configuration has no value: a red cross on the panel's lower edge
        chart.draw_series(
            rows.iter()
                .enumerate()
                .filter(|(_, m)| m.collided)
                .map(|(i, m)| {
                    Cross::new(
                        (g_count(&m.config) as f64 + jitter(i), lo - pad),
                        5,
                        RED.stroke_width(2),
                    )
                }),
        )?;
        // median of each group
        for g in 0..=groups {
            let mut v: Vec<f64> = rows
                .iter()
                .filter(|m| g_count(&m.config) == g)
                .map(|m| key(m))
                .filter(|v| v.is_finite())
                .collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let median = v[v.len() / 2];
            let x = g as f64;
            chart.draw_series(LineSeries::new(
                [(x - 0.35, median), (x + 0.35, median)],
                BLACK.stroke_width(2),
            ))?;
        }
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_shares_configurations_between_alphabets_and_samples_large_sets() {
        let params = WorstCasesParams {
            scenarios: vec![ScenarioKind::Sinusoidal, ScenarioKind::Sinusoidal],
            n: vec![3, 5, 3],
            alphabets: vec!["PL".into(), "PLG".into()],
            sample: 7,
            exhaustive_max: 10,
            ..WorstCasesParams::default()
        };
        let (groups, selections) = plan(&params).unwrap();
        // repeats dropped: one scenario, N = 3 and 5
        assert_eq!(groups.len(), 2);
        // N = 3: 2² + 3² configurations, the 4 {P, L} ones among the 9
        assert_eq!(groups[0].configs.len(), 9);
        // N = 5: 2⁴ = 16 > 10 and 3⁴ = 81 > 10: two samples of 7 plus the homogeneous
        // platoons they missed, the union run
        for (selection, letters) in [(&selections[2], "PL"), (&selections[3], "PLG")] {
            let letters = parse_alphabet(letters).unwrap();
            let mut expected: BTreeSet<Configuration> =
                sample_configurations(5, &letters, 7, params.seed)
                    .into_iter()
                    .collect();
            let homogeneous = homogeneous_configurations(5, &letters);
            assert_eq!(homogeneous.len(), letters.len());
            expected.extend(homogeneous.iter().cloned());
            assert_eq!(selection.configs, expected);
            assert!(homogeneous.iter().all(|h| selection.configs.contains(h)));
        }
        let union: BTreeSet<_> = selections[2]
            .configs
            .union(&selections[3].configs)
            .collect();
        assert_eq!(groups[1].configs.len(), union.len());
        assert_eq!(
            selections.iter().map(|s| s.group).collect::<Vec<_>>(),
            [0, 0, 1, 1]
        );
    }

    #[test]
    fn invalid_fields_are_named() {
        let field = |p: WorstCasesParams| p.validate().unwrap_err().path.to_string();
        let d = WorstCasesParams::default;
        assert_eq!(
            field(WorstCasesParams {
                n: vec![4, 1],
                ..d()
            }),
            "n"
        );
        assert_eq!(field(WorstCasesParams { n: vec![], ..d() }), "n");
        assert_eq!(
            field(WorstCasesParams {
                alphabets: vec!["PX".into()],
                ..d()
            }),
            "alphabets"
        );
        assert_eq!(field(WorstCasesParams { sample: 0, ..d() }), "sample");
        assert_eq!(
            field(WorstCasesParams {
                chunk_size: 0,
                ..d()
            }),
            "chunk_size"
        );
        assert_eq!(
            field(WorstCasesParams {
                scenarios: vec![],
                ..d()
            }),
            "scenarios"
        );
        // N = 16 over {P, L, G} is 3^15 ≈ 1.4e7 configurations, above the campaign limit
        assert_eq!(
            field(WorstCasesParams {
                exhaustive_max: u64::MAX,
                ..d()
            }),
            "exhaustive_max"
        );
        assert!(d().validate().is_ok());
    }
}
