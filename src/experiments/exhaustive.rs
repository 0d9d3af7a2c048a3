//! Exhaustive worst-case search over every configuration of N vehicles over a follower
//! alphabet (by default N = 16 over {P, L, G}: 3^15 = 14 348 907), which the study could
//! only sample.
//!
//! 1. **Screen** every configuration with the analytic model ([`Screen`]: exact discrete
//!    linearisation, perfect communication, steady state of the sinusoidal scenario):
//!    predicted Δa(c) against the all-ACC string and predicted Δd(c) against the
//!    homogeneous platoons. Parallel (rayon), streaming over configuration indices (the
//!    k-th configuration is built from its base-|alphabet| digits,
//!    [`kinds_from_index`]), resumable: after every chunk the progress and the current top
//!    lists are written atomically to `<out>/checkpoint.json`; a rerun continues from
//!    there (unless [`ExhaustiveParams::fresh`]).
//! 2. Keep the [`top`](ExhaustiveParams::top) configurations with the worst predicted Δa
//!    and the worst predicted Δd, **simulate** them in both scenarios with the study engine
//!    ([`run_study`], full non-linear simulator), and the same for a seeded random sample
//!    of [`sample`](ExhaustiveParams::sample) configurations; optionally refine the worst
//!    by a simulated local search.
//! 3. Report the worst simulated Δa(c) and Δd(c) of each set side by side
//!    (`<out>/summary.txt`, `<out>/{top,sample}_{sinusoidal,braking}.csv`).
//!
//! The `exhaustive16` example is a thin wrapper around [`run_logged`] (through the
//! [`Experiment`](crate::experiments::Experiment) impl of [`ExhaustiveParams`]).
//!
//! ```
//! use mixplat::experiments::exhaustive::{run, ExhaustiveParams};
//! let params = ExhaustiveParams {
//!     n: 5,
//!     top: 3,
//!     no_sim: true,
//!     fresh: true,
//!     ..ExhaustiveParams::default()
//! };
//! let out = std::env::temp_dir().join(format!("mixplat-ex-doc-{}", std::process::id()));
//! let outcome = run(&params, &out)?;
//! assert_eq!((outcome.total, outcome.screened), (81, 81));
//! assert_eq!(outcome.top_delta_a.len(), 3);
//! assert!(out.join("checkpoint.json").is_file());
//! # std::fs::remove_dir_all(&out)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::cmp::Ordering;
use std::collections::{BTreeSet, BinaryHeap};
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use sim_core::FieldError;
use vehicles::topology::{parse_alphabet, sample_configurations};
use vehicles::{Configuration, ControllerKind};

use super::experiment::ExperimentError;
use crate::analysis::{
    config_from_index, kinds_from_index, Domain, LinearModel, ModelParams, Screen, ScreenWork,
};
use crate::metrics::{worst_first, ConfigMetrics};
use crate::output::{configs_csv, write_atomic};
use crate::par::prelude::*;
use crate::platoon::scenario::MAX_VEHICLES;
use crate::platoon::scenario::{CommMode, PlatoonSetup, ScenarioKind};
use crate::platoon::study::{run_study, Scorer};

/// Configurations per parallel work item.
const BLOCK: u64 = 4096;

/// Largest [`ExhaustiveParams::top`]: each ranking keeps this many entries per rayon
/// split and simulates them.
pub const MAX_TOP: usize = 100_000;
/// Largest [`ExhaustiveParams::sample`] (the sample is simulated).
pub const MAX_SAMPLE: usize = 100_000;

/// Most configurations one screen may cover (about 1.5 h at [`SCREEN_RATE`]); a larger
/// search space needs [`ExhaustiveParams::limit`].
pub const MAX_SCREEN: u64 = 10_000_000_000;

/// Configurations the screen evaluates per second, as measured for the release build on
/// 2 cores (all 14 348 907 of N = 16 over {P, L, G} in about 7 s): the basis of the time
/// estimates of [`ExhaustiveParams`]'s description.
pub const SCREEN_RATE: f64 = 2.0e6;

/// The screen time of `configurations` at [`SCREEN_RATE`], in plain words.
fn screen_time(configurations: u64) -> String {
    let s = configurations as f64 / SCREEN_RATE;
    let when = if s < 1.0 {
        "under a second".to_owned()
    } else if s < 120.0 {
        format!("about {s:.0} s")
    } else if s < 7200.0 {
        format!("about {:.0} min", s / 60.0)
    } else if s < 48.0 * 3600.0 {
        format!("about {:.1} h", s / 3600.0)
    } else if s < 730.0 * 86_400.0 {
        format!("about {:.0} days", s / 86_400.0)
    } else {
        let years = s / (365.25 * 86_400.0);
        if years < 1e6 {
            format!("about {years:.0} years")
        } else {
            format!("about {years:.1e} years")
        }
    };
    format!("{when} of screening on 2 cores")
}

/// Parameters of the exhaustive search. Plain data; check with [`Self::validate`]
/// ([`run`] does).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExhaustiveParams {
    /// Number of vehicles N (2..=[`MAX_VEHICLES`]; |alphabet|^(N−1) must fit in a
    /// `u64`). Default 16.
    pub n: usize,
    /// Follower letters (duplicates ignored). Default `PLG`.
    pub alphabet: String,
    /// Screen only the first K configurations (a timing slice; ≥ 1). Default `None`
    /// (all of them).
    pub limit: Option<u64>,
    /// Worker threads (≥ 1) of a pool made for this run. Default `None`: rayon's global
    /// pool (all cores). Without the `parallel` feature the search runs on the calling
    /// thread whatever this is.
    pub threads: Option<usize>,
    /// Configurations per checkpointed chunk (≥ 1). Default 2^19.
    pub chunk: u64,
    /// How many worst configurations to keep per ranking (1..=[`MAX_TOP`]). Default
    /// 1000.
    pub top: usize,
    /// Size of the random comparison sample (1..=[`MAX_SAMPLE`]). Default 1000.
    pub sample: usize,
    /// Seed of the random sample. Default 1.
    pub seed: u64,
    /// Communication of the simulations. Default [`CommMode::Plexe`].
    pub comm: CommMode,
    /// Ignore an existing checkpoint and start over. Default `false`.
    pub fresh: bool,
    /// Stop after the screen (no simulations). Default `false`.
    pub no_sim: bool,
    /// Rounds of simulated local search (single-letter changes, steepest descent) from
    /// the worst simulated configurations of the screened set, per scenario and metric;
    /// 0 disables it. Default 50.
    pub refine: usize,
    /// Starting points of the local search: the this-many worst simulated
    /// configurations of the screened set, per scenario and metric (0 counts as 1).
    /// Default 4.
    pub refine_starts: usize,
}

impl Default for ExhaustiveParams {
    fn default() -> Self {
        Self {
            n: 16,
            alphabet: "PLG".into(),
            limit: None,
            threads: None,
            chunk: 1 << 19,
            top: 1000,
            sample: 1000,
            seed: 1,
            comm: CommMode::Plexe,
            fresh: false,
            no_sim: false,
            refine: 50,
            refine_starts: 4,
        }
    }
}

impl ExhaustiveParams {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), FieldError> {
        self.search_space().map(|_| ())
    }

    /// The follower letters (deduplicated, in order) and the number of configurations.
    fn search_space(&self) -> Result<(Vec<ControllerKind>, u64), FieldError> {
        let alphabet = parse_alphabet(&self.alphabet).map_err(|error| {
            FieldError::new(
                "alphabet",
                &self.alphabet,
                format!("follower letters ({error})"),
            )
        })?;
        let mut letters: Vec<ControllerKind> = Vec::new();
        for k in alphabet {
            if !letters.contains(&k) {
                letters.push(k);
            }
        }
        if letters.is_empty() {
            return Err(FieldError::new(
                "alphabet",
                "\"\"",
                "at least one follower letter",
            ));
        }
        if !(2..=MAX_VEHICLES).contains(&self.n) {
            return Err(FieldError::new(
                "n",
                self.n,
                format!("2..={MAX_VEHICLES} vehicles"),
            ));
        }
        let total = u32::try_from(self.n - 1)
            .ok()
            .and_then(|e| (letters.len() as u64).checked_pow(e))
            .ok_or_else(|| {
                FieldError::new(
                    "n",
                    self.n,
                    format!(
                        "fewer vehicles: {} letters to the power N − 1 is more configurations \
                         than can be numbered",
                        letters.len()
                    ),
                )
            })?;
        if self.limit == Some(0) {
            return Err(FieldError::new("limit", 0, "at least 1 configuration"));
        }
        let screened = self.limit.map_or(total, |l| l.min(total));
        if screened > MAX_SCREEN {
            return Err(FieldError::new(
                "limit",
                self.limit
                    .map_or_else(|| "none".to_owned(), |l| l.to_string()),
                format!(
                    "at most {MAX_SCREEN} configurations per screen (N = {} over {} letters has \
                     {total}: {}); set `limit` to screen the first ones",
                    self.n,
                    letters.len(),
                    screen_time(screened)
                ),
            ));
        }
        if self.threads == Some(0) {
            return Err(FieldError::new("threads", 0, "at least 1 worker"));
        }
        if self.chunk == 0 {
            return Err(FieldError::new(
                "chunk",
                0,
                "at least 1 configuration per chunk",
            ));
        }
        if !(1..=MAX_TOP).contains(&self.top) {
            return Err(FieldError::new(
                "top",
                self.top,
                format!("1..={MAX_TOP} configurations per ranking"),
            ));
        }
        if !(1..=MAX_SAMPLE).contains(&self.sample) {
            return Err(FieldError::new(
                "sample",
                self.sample,
                format!("1..={MAX_SAMPLE} configurations"),
            ));
        }
        Ok((letters, total))
    }

    /// The simulation set-up of `kind` with this communication.
    pub fn setup(&self, kind: ScenarioKind) -> PlatoonSetup {
        let mut s = PlatoonSetup::new(kind);
        s.comm.mode = self.comm;
        s
    }
}

/// A screened configuration with its predicted score (lower = worse).
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    /// Its index in the enumeration ([`config_from_index`]).
    pub index: u64,
    /// The configuration.
    pub config: Configuration,
    /// Predicted Δa \[m/s²\] or Δd \[m\], by ranking.
    pub predicted: f64,
}

/// What [`run`] computed and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct ExhaustiveOutcome {
    /// Configurations of the search space.
    pub total: u64,
    /// Configurations screened so far, over all runs (`0..screened`).
    pub screened: u64,
    /// Configurations screened by this run.
    pub screened_this_run: u64,
    /// The worst predicted Δa, worst first.
    pub top_delta_a: Vec<Ranked>,
    /// The worst predicted Δd, worst first.
    pub top_delta_d: Vec<Ranked>,
    /// The summary (`summary.txt`; it contains wall-clock timings).
    pub summary: String,
    /// Everything reported (what the `exhaustive16` example prints).
    pub text: String,
}

/// A configuration index with its predicted score (lower = worse).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Entry {
    value: f64,
    index: u64,
}

impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.value
            .total_cmp(&other.value)
            .then(self.index.cmp(&other.index))
    }
}

/// The `k` lowest entries (max-heap of the kept ones).
#[derive(Debug, Clone, Default)]
struct Lowest {
    k: usize,
    heap: BinaryHeap<Entry>,
}

impl Lowest {
    fn new(k: usize) -> Self {
        Self {
            k,
            // grown on demand: `k` may be far more than the entries ever offered
            heap: BinaryHeap::new(),
        }
    }
    fn offer(&mut self, e: Entry) {
        if self.heap.len() < self.k {
            self.heap.push(e);
        } else if self.heap.peek().is_some_and(|top| e < *top) {
            self.heap.pop();
            self.heap.push(e);
        }
    }
    fn merge(mut self, other: Self) -> Self {
        for e in other.heap {
            self.offer(e);
        }
        self
    }
    fn sorted(&self) -> Vec<Entry> {
        let mut v: Vec<Entry> = self.heap.iter().copied().collect();
        v.sort();
        v
    }
}

/// Progress written after every chunk (`checkpoint.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    n: usize,
    alphabet: String,
    total: u64,
    next: u64,
    screen_seconds: f64,
    top_delta_a: Vec<Entry>,
    top_delta_d: Vec<Entry>,
}

struct Accum {
    work: ScreenWork,
    kinds: Vec<ControllerKind>,
    da: Lowest,
    dd: Lowest,
}

/// Appends a formatted line to a `String` (which cannot fail).
macro_rules! line {
    ($s:expr, $($arg:tt)*) => {{
        let _ = writeln!($s, $($arg)*);
    }};
}

/// Runs (or resumes) the search into `out_dir` (created if missing); see the
/// [module docs](self).
pub fn run(
    params: &ExhaustiveParams,
    out_dir: &Path,
) -> Result<ExhaustiveOutcome, ExperimentError> {
    run_logged(params, out_dir, &mut |_| {})
}

/// [`run`], handing every piece of the report (progress after each chunk, the summary)
/// to `log` as soon as it is known (the pieces concatenate to
/// [`ExhaustiveOutcome::text`]).
pub fn run_logged(
    params: &ExhaustiveParams,
    out_dir: &Path,
    log: &mut (dyn FnMut(&str) + Send),
) -> Result<ExhaustiveOutcome, ExperimentError> {
    let (letters, total) = params.search_space()?;
    match params.threads {
        Some(threads) => {
            crate::par::install(threads, || search(params, &letters, total, out_dir, log))
                .map_err(|message| ExperimentError::ThreadPool { threads, message })?
        }
        None => search(params, &letters, total, out_dir, log),
    }
}

/// The search on the current rayon pool.
fn search(
    params: &ExhaustiveParams,
    letters: &[ControllerKind],
    total: u64,
    out_dir: &Path,
    log: &mut (dyn FnMut(&str) + Send),
) -> Result<ExhaustiveOutcome, ExperimentError> {
    let mut text = String::new();
    let mut emit = |piece: &str| {
        log(piece);
        text.push_str(piece);
    };
    let n = params.n;
    let end = params.limit.map_or(total, |l| l.min(total));
    let sin = params.setup(ScenarioKind::Sinusoidal);
    let screen = Screen::for_setup(n, &sin);
    let ckpt_path = out_dir.join("checkpoint.json");
    let read = if params.fresh {
        None
    } else {
        match std::fs::read_to_string(&ckpt_path) {
            Ok(text) => Some(text),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => {
                return Err(ExperimentError::Checkpoint {
                    path: ckpt_path,
                    message: e.to_string(),
                })
            }
        }
    };
    let mut ckpt = match read {
        Some(text) => {
            let c: Checkpoint =
                serde_json::from_str(&text).map_err(|e| ExperimentError::Checkpoint {
                    path: ckpt_path.clone(),
                    message: e.to_string(),
                })?;
            if !(c.n == n && c.alphabet == params.alphabet && c.total == total) {
                return Err(ExperimentError::CheckpointMismatch {
                    path: ckpt_path,
                    n: c.n,
                    alphabet: c.alphabet,
                });
            }
            emit(&format!(
                "resuming at configuration {} of {total} ({:.1} s screened so far)\n",
                c.next, c.screen_seconds
            ));
            c
        }
        None => Checkpoint {
            n,
            alphabet: params.alphabet.clone(),
            total,
            next: 0,
            screen_seconds: 0.0,
            top_delta_a: Vec::new(),
            top_delta_d: Vec::new(),
        },
    };
    let mut da = Lowest::new(params.top);
    let mut dd = Lowest::new(params.top);
    {
        // re-score the kept indices: JSON does not round-trip every f64 to the bit, and
        // ties are broken by index, so exact values keep a resumed search identical to
        // an uninterrupted one
        let mut work = ScreenWork::default();
        let mut kinds = vec![ControllerKind::Independent; n];
        let kept: BTreeSet<u64> = ckpt
            .top_delta_a
            .iter()
            .chain(&ckpt.top_delta_d)
            .map(|e| e.index)
            .filter(|&index| index < total)
            .collect();
        for index in kept {
            kinds_from_index(index, letters, &mut kinds);
            let r = screen.evaluate(&kinds, &mut work);
            da.offer(Entry {
                value: r.delta_a,
                index,
            });
            dd.offer(Entry {
                value: r.delta_d,
                index,
            });
        }
    }
    let started_at = ckpt.next;
    let clock = Instant::now();
    let base_seconds = ckpt.screen_seconds;
    while ckpt.next < end {
        let lo = ckpt.next;
        let hi = lo.saturating_add(params.chunk).min(end);
        let t = Instant::now();
        let blocks = (hi - lo).div_ceil(BLOCK);
        let acc = (0..blocks)
            .into_par_iter()
            .fold(
                || Accum {
                    work: ScreenWork::default(),
                    kinds: vec![ControllerKind::Independent; n],
                    da: Lowest::new(params.top),
                    dd: Lowest::new(params.top),
                },
                |mut a, block| {
                    let first = lo + block * BLOCK;
                    for index in first..(first + BLOCK).min(hi) {
                        kinds_from_index(index, letters, &mut a.kinds);
                        let r = screen.evaluate(&a.kinds, &mut a.work);
                        a.da.offer(Entry {
                            value: r.delta_a,
                            index,
                        });
                        a.dd.offer(Entry {
                            value: r.delta_d,
                            index,
                        });
                    }
                    a
                },
            )
            .map(|a| (a.da, a.dd))
            .reduce(
                || (Lowest::new(params.top), Lowest::new(params.top)),
                |x, y| (x.0.merge(y.0), x.1.merge(y.1)),
            );
        da = da.merge(acc.0);
        dd = dd.merge(acc.1);
        ckpt.next = hi;
        ckpt.screen_seconds = base_seconds + clock.elapsed().as_secs_f64();
        ckpt.top_delta_a = da.sorted();
        ckpt.top_delta_d = dd.sorted();
        let json = serde_json::to_string(&ckpt).map_err(|e| ExperimentError::Checkpoint {
            path: ckpt_path.clone(),
            message: e.to_string(),
        })?;
        write_atomic(&ckpt_path, json.as_bytes())?;
        let rate = (hi - lo) as f64 / t.elapsed().as_secs_f64();
        emit(&format!(
            "screened {hi}/{total} ({:.1} %), {:.2} M configs/s, worst predicted Δa {:.4}, Δd {:.3}\n",
            100.0 * hi as f64 / total as f64,
            rate * 1e-6,
            ckpt.top_delta_a.first().map_or(f64::NAN, |e| e.value),
            ckpt.top_delta_d.first().map_or(f64::NAN, |e| e.value),
        ));
    }
    let ranked = |entries: &[Entry]| -> Vec<Ranked> {
        entries
            .iter()
            .map(|e| Ranked {
                index: e.index,
                config: config_from_index(n, letters, e.index),
                predicted: e.value,
            })
            .collect()
    };
    let screened_now = ckpt.next - started_at;
    let elapsed_now = clock.elapsed().as_secs_f64();
    let threads = crate::par::current_num_threads();
    let mut summary = String::new();
    line!(
        summary,
        "N = {n} over {}: {total} configurations; screened {} ({} in this run, {:.2} s, {threads} threads)",
        params.alphabet, ckpt.next, screened_now, elapsed_now
    );
    if screened_now > 0 {
        let per = elapsed_now / screened_now as f64;
        line!(
            summary,
            "screen: {:.3} µs per configuration per thread-pool ({:.2} M/s); full screen of {total}: {:.1} s (extrapolated from this run's rate)",
            per * 1e6,
            1e-6 / per,
            per * total as f64
        );
    }
    line!(
        summary,
        "screen time accumulated over all runs: {:.1} s",
        ckpt.screen_seconds
    );
    emit(&summary);
    let summary_path = out_dir.join("summary.txt");
    // the exact values (the checkpoint's may be off by rounding, or hold another `top`'s
    // lists, if nothing was screened in this run)
    let (top_a, top_d) = (da.sorted(), dd.sorted());
    if !params.no_sim {
        let simulated = simulate(params, letters, [&top_a, &top_d], &screen, out_dir)?;
        emit(&simulated);
        summary.push_str(&simulated);
    }
    write_atomic(&summary_path, summary.as_bytes())?;
    if !params.no_sim {
        emit(&format!("wrote {}\n", summary_path.display()));
    }
    Ok(ExhaustiveOutcome {
        total,
        screened: ckpt.next,
        screened_this_run: screened_now,
        top_delta_a: ranked(&top_a),
        top_delta_d: ranked(&top_d),
        summary,
        text,
    })
}

/// Step 2 and 3: simulates the top lists (worst Δa, worst Δd) and the random sample in
/// both scenarios, writes the CSVs and returns the summary's simulation part.
fn simulate(
    params: &ExhaustiveParams,
    letters: &[ControllerKind],
    top_lists: [&[Entry]; 2],
    screen: &Screen,
    out_dir: &Path,
) -> Result<String, ExperimentError> {
    let n = params.n;
    let mut summary = String::new();
    let mut top: Vec<Configuration> = Vec::new();
    let mut seen = BTreeSet::new();
    for e in top_lists.into_iter().flatten() {
        if seen.insert(e.index) {
            top.push(config_from_index(n, letters, e.index));
        }
    }
    if top.is_empty() {
        return Err(ExperimentError::Empty("screened-worst set"));
    }
    let sample = sample_configurations(n, letters, params.sample, params.seed);
    line!(
        summary,
        "\nsimulated ({:?} communication): {} distinct screened-worst configurations, {} random (seed {})",
        params.comm,
        top.len(),
        sample.len(),
        params.seed
    );
    // the frequency response is a steady state only for internally stable platoons
    let model_params = ModelParams::from_setup(&params.setup(ScenarioKind::Sinusoidal));
    for (name, set) in [("screened-worst", &top), ("random", &sample)] {
        let radii: Vec<f64> = set
            .par_iter()
            .map(|c| {
                LinearModel::new(c, &model_params, Domain::Discrete)
                    .map_or(f64::NAN, |m| m.spectral_radius())
            })
            .collect();
        let unstable = radii.iter().filter(|r| r.is_nan() || **r >= 1.0).count();
        let slowest = radii.iter().copied().fold(0.0, f64::max);
        line!(
            summary,
            "internal stability of the {name} set: {unstable} of {} not stable; largest |λ| = {slowest:.6} (σ = {:.4} 1/s)",
            set.len(),
            slowest.ln() / model_params.dt_s
        );
    }
    line!(
        summary,
        "{:<11} {:<7} {:>10} {:<18} {:>10} {:<18} {:>9}",
        "scenario",
        "set",
        "worst Δa",
        "config",
        "worst Δd",
        "config",
        "collided"
    );
    for kind in [ScenarioKind::Sinusoidal, ScenarioKind::Braking] {
        let s = params.setup(kind);
        let t = Instant::now();
        let top_result = run_study(&s, &top)?;
        let sample_result = run_study(&s, &sample)?;
        let sim_s = t.elapsed().as_secs_f64();
        for (name, result) in [("screen", &top_result), ("sample", &sample_result)] {
            let rows = &result.configs;
            let wa = worst(rows, |m| m.delta_a).ok_or(ExperimentError::Empty("simulated set"))?;
            let wd = worst(rows, |m| m.delta_d).ok_or(ExperimentError::Empty("simulated set"))?;
            line!(
                summary,
                "{:<11} {:<7} {:>10.4} {:<18} {:>10.3} {:<18} {:>9}",
                kind.to_string(),
                name,
                wa.delta_a,
                wa.config.to_string(),
                wd.delta_d,
                wd.config.to_string(),
                rows.iter().filter(|m| m.collided).count()
            );
            let file = out_dir.join(format!(
                "{}_{kind}.csv",
                if name == "screen" { "top" } else { "sample" }
            ));
            write_atomic(&file, configs_csv(rows)?.as_bytes())?;
        }
        // simulated local search from the screened set's worst cases
        if params.refine > 0 {
            let scorer = Scorer::for_configs(&s, &top)?;
            let t = Instant::now();
            let mut simulated = 0usize;
            let mut found = Vec::new();
            for metric in [Metric::DeltaA, Metric::DeltaD] {
                let mut starts: Vec<&ConfigMetrics> = top_result
                    .configs
                    .iter()
                    .filter(|m| m.collided || !metric.of(m).is_nan())
                    .collect();
                starts.sort_by(|a, b| worst_first(a, b, |m| metric.of(m)));
                let mut best: Option<ConfigMetrics> = None;
                for start in starts.into_iter().take(params.refine_starts.max(1)) {
                    let (m, runs) =
                        local_search(&scorer, start.clone(), metric, letters, params.refine)?;
                    simulated += runs;
                    if best
                        .as_ref()
                        .is_none_or(|b| worst_first(&m, b, |x| metric.of(x)).is_lt())
                    {
                        best = Some(m);
                    }
                }
                found.push(best.ok_or(ExperimentError::Empty("set of local-search starts"))?);
            }
            line!(
                summary,
                "{:<11} {:<7} {:>10.4} {:<18} {:>10.3} {:<18} {:>9}",
                kind.to_string(),
                "refined",
                found[0].delta_a,
                found[0].config.to_string(),
                found[1].delta_d,
                found[1].config.to_string(),
                found.iter().filter(|m| m.collided).count()
            );
            line!(
                summary,
                "  (local search: {simulated} simulations in {:.1} s, from the {} worst, up to {} \
                 rounds of 1-letter changes)",
                t.elapsed().as_secs_f64(),
                params.refine_starts.max(1),
                params.refine
            );
        }
        // how well the screen ranks the random sample in this scenario
        let mut work = ScreenWork::default();
        let predicted: Vec<_> = sample
            .iter()
            .map(|c| screen.evaluate(c.kinds(), &mut work))
            .collect();
        let rows = &sample_result.configs;
        let rho_a = spearman(
            &predicted.iter().map(|p| p.delta_a).collect::<Vec<_>>(),
            &rows.iter().map(|m| m.delta_a).collect::<Vec<_>>(),
        );
        let rho_d = spearman(
            &predicted.iter().map(|p| p.delta_d).collect::<Vec<_>>(),
            &rows.iter().map(|m| m.delta_d).collect::<Vec<_>>(),
        );
        line!(
            summary,
            "  ({kind}: {sim_s:.1} s of simulation; Spearman rank correlation of predicted vs \
             simulated over the random sample: Δa {rho_a:.3}, Δd {rho_d:.3})"
        );
    }
    Ok(summary)
}

/// The worst configuration on `f` ([`worst_first`]: a collided one first, NaN last);
/// `None` for no rows.
fn worst(rows: &[ConfigMetrics], f: impl Fn(&ConfigMetrics) -> f64) -> Option<&ConfigMetrics> {
    rows.iter().min_by(|a, b| worst_first(a, b, &f))
}

/// Spearman rank correlation of two equally long series (ties by position).
fn spearman(a: &[f64], b: &[f64]) -> f64 {
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&x, &y| v[x].total_cmp(&v[y]));
        let mut r = vec![0.0; v.len()];
        for (k, &i) in idx.iter().enumerate() {
            r[i] = k as f64;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let mean = (n - 1.0) / 2.0;
    let cov: f64 = ra
        .iter()
        .zip(&rb)
        .map(|(x, y)| (x - mean) * (y - mean))
        .sum();
    let var: f64 = ra.iter().map(|x| (x - mean).powi(2)).sum();
    cov / var
}

/// Which simulated metric a local search minimises.
#[derive(Debug, Clone, Copy)]
enum Metric {
    DeltaA,
    DeltaD,
}

impl Metric {
    fn of(self, m: &ConfigMetrics) -> f64 {
        match self {
            Self::DeltaA => m.delta_a,
            Self::DeltaD => m.delta_d,
        }
    }
}

/// Steepest descent on `metric` over single-letter changes, simulated; returns the worst
/// configuration reached and the number of simulations run.
fn local_search(
    scorer: &Scorer,
    start: ConfigMetrics,
    metric: Metric,
    letters: &[ControllerKind],
    rounds: usize,
) -> Result<(ConfigMetrics, usize), ExperimentError> {
    let mut current = start;
    let mut seen: BTreeSet<Configuration> = BTreeSet::new();
    seen.insert(current.config.clone());
    let mut runs = 0;
    for _ in 0..rounds {
        let kinds = current.config.kinds().to_vec();
        let mut neighbours: Vec<Configuration> = Vec::new();
        for i in 1..kinds.len() {
            for l in letters.iter().filter(|l| **l != kinds[i]) {
                let mut k = kinds.clone();
                k[i] = *l;
                let c = Configuration::from_kinds(k).map_err(ExperimentError::Alphabet)?;
                if seen.insert(c.clone()) {
                    neighbours.push(c);
                }
            }
        }
        runs += neighbours.len();
        let scored: Vec<ConfigMetrics> = neighbours
            .par_iter()
            .map(|c| scorer.score(c).map(|s| s.metrics))
            .collect::<Result<_, _>>()?;
        let Some(best) = scored
            .into_iter()
            .filter(|m| m.collided || !metric.of(m).is_nan())
            .min_by(|a, b| worst_first(a, b, |m| metric.of(m)))
        else {
            break;
        };
        if worst_first(&best, &current, |m| metric.of(m)).is_lt() {
            current = best;
        } else {
            break;
        }
    }
    Ok((current, runs))
}

impl super::experiment::Experiment for ExhaustiveParams {
    const KIND: &'static str = "exhaustive";
    type Outcome = ExhaustiveOutcome;

    fn validate(&self) -> Result<(), FieldError> {
        ExhaustiveParams::validate(self)
    }

    fn rerun_ignores(&self) -> &'static [&'static str] {
        // a screen goes on in slices (`limit`) from its checkpoint
        &["threads", "limit", "fresh"]
    }

    fn describe(&self, name: &str) -> String {
        let screened = self
            .search_space()
            .map(|(_, total)| {
                let k = self.limit.map_or(total, |l| l.min(total));
                let which = if k < total {
                    format!("the first {k} of {total}")
                } else {
                    format!("all {total}")
                };
                format!(": {which} configurations ({})", screen_time(k))
            })
            .unwrap_or_default();
        format!(
            "exhaustive screen `{name}`: N = {} over {{{}}}{screened}, top {} by predicted Δa and Δd{}; \
             resumable checkpoint every {} configurations",
            self.n,
            self.alphabet,
            self.top,
            if self.no_sim {
                String::new()
            } else {
                format!(
                    ", simulated with a {}-configuration random sample ({} runs in both \
                     scenarios)",
                    self.sample,
                    2 * (2 * self.top + self.sample)
                )
            },
            self.chunk
        )
    }

    fn set_seed(&mut self, seed: u64) -> Result<(), String> {
        self.seed = seed;
        Ok(())
    }

    /// [`run_logged`]: the whole report goes to `log`.
    fn run(
        &self,
        out: &Path,
        log: &mut (dyn FnMut(&str) + Send),
    ) -> Result<ExhaustiveOutcome, ExperimentError> {
        run_logged(self, out, log)
    }
}

/// Empty: the whole report went to the run's log.
impl super::experiment::Report for ExhaustiveOutcome {
    fn report(&self) -> String {
        String::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::experiments::Experiment;

    /// A search space beyond [`MAX_SCREEN`] needs a `limit` (and says how long it would
    /// take); the description gives the count and the time.
    #[test]
    fn a_huge_search_needs_a_limit_and_says_how_long_it_takes() {
        let huge = ExhaustiveParams {
            n: 40,
            ..ExhaustiveParams::default()
        };
        let e = huge.validate().unwrap_err().to_string();
        // 3^39 configurations at 2 million a second: about 64 000 years
        assert!(
            e.contains("`limit`") && e.contains("4052555153018976267"),
            "{e}"
        );
        assert!(e.contains("years"), "{e}");
        let sliced = ExhaustiveParams {
            limit: Some(1_000_000),
            ..huge.clone()
        };
        assert!(sliced.validate().is_ok());
        let d = Experiment::describe(&sliced, "x");
        assert!(
            d.contains("the first 1000000 of 4052555153018976267 configurations"),
            "{d}"
        );
        assert!(d.contains("under a second"), "{d}");
        let too_big = ExhaustiveParams {
            limit: Some(MAX_SCREEN + 1),
            ..huge
        };
        assert!(too_big.validate().is_err());
        // 3^15 = 14 348 907 at 2 million a second
        let d = Experiment::describe(&ExhaustiveParams::default(), "x");
        assert!(d.contains("all 14348907 configurations (about 7 s"), "{d}");
        // beyond what a u64 counts: plain words
        let e = ExhaustiveParams {
            n: 64,
            ..ExhaustiveParams::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(!e.contains("u64") && e.contains("fewer vehicles"), "{e}");
    }

    #[test]
    fn defaults_are_valid() {
        ExhaustiveParams::default().validate().unwrap();
    }

    #[test]
    fn lowest_keeps_the_k_smallest_with_index_tie_break() {
        let mut l = Lowest::new(2);
        for (value, index) in [(3.0, 0), (1.0, 1), (1.0, 2), (0.5, 3)] {
            l.offer(Entry { value, index });
        }
        let kept: Vec<u64> = l.sorted().iter().map(|e| e.index).collect();
        assert_eq!(kept, [3, 1]);
    }

    #[test]
    fn lowest_does_not_allocate_k_up_front() {
        // `BinaryHeap::with_capacity(k + 1)` overflowed (or reserved k entries)
        let mut l = Lowest::new(usize::MAX);
        l.offer(Entry {
            value: 1.0,
            index: 7,
        });
        assert_eq!(l.sorted().len(), 1);
    }
}
