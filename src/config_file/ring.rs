//! Ring-road files (docs/model.md, *Ring road*): `kind = "ring"` (one run) and `kind = "ring_campaign"` (a
//! grid of densities × compositions × (N, R) × seeds on the ring campaign engine,
//! [`crate::campaign::ring`], chunked, resumable and shardable).
//!
//! Every [`RingSetup`] field is a top-level key with the same name, meaning and default
//! (`length_m`, `lanes`, `density_per_km`, `seed`, `start = "rest"`/`"moving"`,
//! `speed_classes_kmh`, `warmup_s`, `measure_s`, `dt_s`, …, the tables `[mobil]`,
//! `[eidm]`, `[controllers.acc]`, `[powertrain]`, `[channel.loss]`, …), except
//! `composition`, which a file gives as a label:
//!
//! - **ring** (one run): `composition = "eidm" | "acc" | "P" | "L" | "G" | "mix"`
//!   (default `eidm`), with `n` (vehicles per platoon, default 4) and `r` (penetration,
//!   default 0.25) for the platoon labels; `name`; `[output]` ([`RingOutputSpec`]).
//! - **ring_campaign**: the grid in `[grid]` ([`RingGrid`]); the durations, `dt_s` and
//!   every other set-up key at the top level apply to every run; `chunk_size` (default
//!   [`DEFAULT_RING_CHUNK`]), `name`, `[output]`. `composition`, `density_per_km` and
//!   `seed` belong in the grid (`grid.compositions`, `grid.densities`, `grid.seeds`).
//!
//! [`ring_to_toml`] writes a loaded file back with every key spelled out.
//!
//! ```
//! use mixplat::config_file::{parse_str, ScenarioFile};
//!
//! let file = parse_str(
//!     "kind = \"ring\"\nlength_m = 1000\ndensity_per_km = 20\ncomposition = \"P\"\nn = 4\nr = 0.5\n",
//!     "ring.toml",
//! )?;
//! let ScenarioFile::Ring(ring) = file else { panic!("a ring file") };
//! assert_eq!(ring.campaign.jobs.len(), 1);
//! assert_eq!(ring.campaign.jobs[0].key(), "P,4,0.5,20,1");
//!
//! let err = parse_str("kind = \"ring\"\ncomposition = \"PL\"\n", "bad.toml").unwrap_err();
//! assert!(err.to_string().starts_with("bad.toml:2:15: `composition`"));
//! # Ok::<(), mixplat::config_file::ConfigFileError>(())
//! ```

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sim_core::{FieldPath, PathSegment};

use super::{
    entry, file_header, position_of, span_of, ConfigFileError, Doc, FileKind, MAX_STEPS_PER_RUN,
};
use crate::campaign::merge::finish_ring;
use crate::campaign::ring::{
    jobs, jobs_for_pairs, run_campaign, CampaignFigure, CampaignOutcome, RingCampaign, RingJob,
    DEFAULT_RING_CHUNK,
};
use crate::campaign::sweep::SweepOptions;
use crate::campaign::CampaignError;
use crate::error::SetupError;
use crate::ring::{Composition, RingSetup, RingSimulation};

/// Most vehicles one ring run may hold (`round(density_per_km · length_m / 1000)`).
pub const MAX_RING_VEHICLES: usize = 100_000;
/// Most runs one ring campaign may hold.
pub const MAX_RING_JOBS: usize = 1_000_000;

/// Keys of a `kind = "ring"` file that are not [`RingSetup`] fields (or replace one).
pub(super) const RING_KEYS: [&str; 6] = ["kind", "name", "composition", "n", "r", "output"];
/// Keys of a `kind = "ring_campaign"` file that are not [`RingSetup`] fields.
pub(super) const RING_CAMPAIGN_KEYS: [&str; 5] = ["kind", "name", "chunk_size", "grid", "output"];

/// The figure a ring file draws once its runs are complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RingFigure {
    /// No figure (default).
    #[default]
    None,
    /// `figure_throughput.svg`: throughput against density, one panel per (N, R)
    /// (the `ring_throughput` example's figure).
    Throughput,
    /// `figure_volatility.svg`: volatility box plots, one panel per density (the
    /// `ring_volatility` example's figure; needs `volatility = true`).
    Volatility,
}

impl RingFigure {
    /// The figure as the campaign records it, with the throughput figure's `panels`.
    pub fn of_campaign(self, panels: &[(usize, f64)]) -> Option<CampaignFigure> {
        match self {
            Self::None => None,
            Self::Throughput => Some(CampaignFigure::Throughput {
                panels: panels.to_vec(),
            }),
            Self::Volatility => Some(CampaignFigure::Volatility),
        }
    }
}

/// Which outputs a ring file writes (`[output]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RingOutputSpec {
    /// `volatility.csv` (one row per vehicle and run) next to `runs.csv`. Default true.
    pub volatility: bool,
    /// The figure. Default none.
    pub figure: RingFigure,
    /// A per-step trace CSV, `trace.csv` next to `runs.csv` (columns
    /// `time_s,vehicle,lane,x,v,a,u,gap`, one row per vehicle and control step, see
    /// [`crate::output::trace`] and [`crate::ring::RingSimulation::add_observer`]). Default
    /// false; only for `kind = "ring"` files (not yet supported for ring campaigns).
    pub trace: bool,
}

impl Default for RingOutputSpec {
    fn default() -> Self {
        Self {
            volatility: true,
            figure: RingFigure::None,
            trace: false,
        }
    }
}

/// The grid of a ring campaign (`[grid]`), expanded like the ring examples: for each
/// density, `eidm` and `acc` (if listed), then for each N and R (or each of `pairs`) the
/// platoon compositions listed, then the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RingGrid {
    /// Densities D [veh/km]. Default the ten of docs/model.md, *Ring road* (10, 20, 40, …, 180).
    pub densities: Vec<f64>,
    /// Composition labels (`eidm`, `acc`, `P`, `L`, `G`, `mix`). Default all six.
    pub compositions: Vec<String>,
    /// Platoon sizes N (crossed with `r`). Default `[4, 8, 16]`.
    pub n: Vec<usize>,
    /// Penetrations R (crossed with `n`). Default `[0.25, 0.5, 0.75]`.
    pub r: Vec<f64>,
    /// Explicit (N, R) pairs instead of `n` × `r`, e.g. `[[4, 0.25], [8, 0.5]]`.
    /// Default none.
    pub pairs: Option<Vec<(usize, f64)>>,
    /// Seeds. Default `[1]`.
    pub seeds: Vec<u64>,
}

impl Default for RingGrid {
    fn default() -> Self {
        Self {
            densities: vec![
                10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0, 180.0,
            ],
            compositions: Composition::LABELS.map(String::from).to_vec(),
            n: vec![4, 8, 16],
            r: vec![0.25, 0.5, 0.75],
            pairs: None,
            seeds: vec![1],
        }
    }
}

/// A ring file, validated: a [`RingCampaign`] (one job for `kind = "ring"`) ready for
/// [`run_ring`].
#[derive(Debug, Clone, PartialEq)]
pub struct RingFile {
    /// Its name (the default output folder is `results/<name>/`).
    pub name: String,
    /// The grid of a `kind = "ring_campaign"` file as written, defaults filled in (what
    /// [`ring_to_toml`] writes); `None` for `kind = "ring"` (one run, see
    /// [`RingFile::is_single`]).
    pub grid: Option<RingGrid>,
    /// The runs.
    pub campaign: RingCampaign,
    /// What to write.
    pub output: RingOutputSpec,
    /// The (N, R) panels of the throughput figure.
    pub panels: Vec<(usize, f64)>,
}

impl RingFile {
    /// `kind = "ring"` (one run) rather than `"ring_campaign"`.
    pub fn is_single(&self) -> bool {
        self.grid.is_none()
    }

    /// One paragraph for `mixplat validate`.
    pub fn describe(&self) -> String {
        if self.is_single() {
            let j = &self.campaign.jobs[0];
            let s = j.setup(&self.campaign.base);
            format!(
                "ring run `{}`: {} on {} m × {} lanes, D = {} veh/km ({} vehicles), seed {}, \
                 {} s + {} s at dt = {} s",
                self.name,
                j.composition,
                s.length_m,
                s.lanes,
                s.density_per_km,
                s.vehicle_count(),
                s.seed,
                s.warmup_s,
                s.measure_s,
                s.dt_s
            )
        } else {
            format!(
                "ring campaign `{}`: {} in {} of {}, {} s + {} s at dt = {} s",
                self.name,
                crate::output::plural(self.campaign.jobs.len(), "run"),
                crate::output::plural(self.campaign.chunk_count(), "chunk"),
                self.campaign.chunk_size,
                self.campaign.base.warmup_s,
                self.campaign.base.measure_s,
                self.campaign.base.dt_s
            )
        }
    }
}

/// What [`run_ring`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct RingRunOutcome {
    /// The campaign engine's report (rows once every chunk exists).
    pub campaign: CampaignOutcome,
    /// Every final file written: `runs.csv`, `volatility.csv`, the figure, `trace.csv`.
    pub files: Vec<PathBuf>,
}

/// Runs (or resumes) a ring file into `out` on the ring campaign engine
/// ([`run_campaign`]): `runs.csv`, `volatility.csv` (if asked) and the figure once every
/// chunk exists. The files are byte for byte those of the ring examples for the same
/// parameters. With `output.trace` (single runs only), the run is then done once more
/// (the same deterministic run) streaming `trace.csv` atomically into place.
pub fn run_ring(
    file: &RingFile,
    out: &Path,
    options: &SweepOptions,
) -> Result<RingRunOutcome, CampaignError> {
    let campaign = run_campaign(&file.campaign, out, options)?;
    let mut files = campaign.files.clone();
    if let Some(rows) = &campaign.rows {
        files.extend(finish_ring(&file.campaign, rows, out)?);
        if file.is_single() && file.output.trace {
            files.push(write_trace(file, out)?);
        }
    }
    Ok(RingRunOutcome { campaign, files })
}

/// Re-runs the single job of `file` with a [`crate::output::trace::TraceFile`] on `trace.csv`.
fn write_trace(file: &RingFile, out: &Path) -> Result<PathBuf, CampaignError> {
    let path = out.join("trace.csv");
    let setup = file.campaign.jobs[0].setup(&file.campaign.base);
    let mut sim = RingSimulation::new(&setup).map_err(CampaignError::Trace)?;
    let trace = crate::output::trace::TraceFile::create(&path)?;
    sim.add_observer(Box::new(trace.clone()));
    drop(sim.run());
    trace.finish()?;
    Ok(path)
}

/// The ring file as a complete file (every [`RingSetup`] field spelled out; a campaign's
/// `[grid]` with its defaults), which loads back to the same [`RingFile`].
pub fn ring_to_toml(file: &RingFile) -> Result<String, toml::ser::Error> {
    let base = &file.campaign.base;
    let mut setup = toml::Table::try_from(base)?;
    // a file names the composition by its label (and `n`, `r`, or the grid's lists)
    setup.remove("composition");
    let mut out = match &file.grid {
        None => {
            let mut out = file_header(FileKind::Ring, &file.name)?;
            let label = base.composition.label();
            out.insert("composition".into(), toml::Value::String(label.into()));
            if let Some((n, r)) = base.composition.platoon_shape() {
                out.insert("n".into(), toml::Value::try_from(n)?);
                out.insert("r".into(), toml::Value::Float(r));
            }
            out
        }
        Some(grid) => {
            let mut out = file_header(FileKind::RingCampaign, &file.name)?;
            out.insert(
                "chunk_size".into(),
                toml::Value::try_from(file.campaign.chunk_size)?,
            );
            let mut table = toml::Table::try_from(grid)?;
            if grid.pairs.is_some() {
                // either the pairs or the sizes and penetrations
                table.remove("n");
                table.remove("r");
            }
            out.insert("grid".into(), toml::Value::Table(table));
            // the grid's `densities` and `seeds`
            setup.remove("density_per_km");
            setup.remove("seed");
            out
        }
    };
    out.insert("output".into(), toml::Value::try_from(file.output)?);
    out.extend(setup);
    toml::to_string(&out)
}

/// The file-level keys of a `kind = "ring"` file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RingKeys {
    #[allow(dead_code)]
    kind: FileKind,
    name: Option<String>,
    composition: Option<String>,
    n: Option<usize>,
    r: Option<f64>,
    #[serde(default)]
    output: RingOutputSpec,
}

/// The file-level keys of a `kind = "ring_campaign"` file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RingCampaignKeys {
    #[allow(dead_code)]
    kind: FileKind,
    name: Option<String>,
    #[serde(default = "default_ring_chunk")]
    chunk_size: usize,
    #[serde(default)]
    grid: RingGrid,
    #[serde(default)]
    output: RingOutputSpec,
}

fn default_ring_chunk() -> usize {
    DEFAULT_RING_CHUNK
}

/// Where a ring set-up error points in the file.
#[derive(Clone, Copy)]
enum Ctx<'k> {
    /// A `kind = "ring"` file (or the grid as a whole).
    Single,
    /// A campaign's job (index and key cells).
    Job(usize, &'k str),
}

impl<'a> Doc<'a> {
    fn composition_label(
        &self,
        key: &str,
        index: Option<usize>,
        label: &str,
    ) -> Result<(), ConfigFileError> {
        if Composition::LABELS.contains(&label) {
            return Ok(());
        }
        let at = self.at(match index {
            Some(i) => super::element_start(self.root, key, i),
            None => span_of(self.root, key).map(|(s, _)| s.start),
        });
        Err(ConfigFileError::InvalidValue {
            at,
            key: index.map_or_else(|| key.to_owned(), |i| format!("{key}[{i}]")),
            message: format!(
                "unknown composition `{label}`: expected one of eidm, acc, P (PATH followers), \
                 L (PLOEG), G (GSBL), mix"
            ),
            suggestion: super::nearest(label, Composition::LABELS).or_else(|| {
                Composition::LABELS
                    .iter()
                    .find(|l| l.eq_ignore_ascii_case(label))
                    .map(|l| (*l).to_owned())
            }),
        })
    }

    /// Maps a ring set-up error to the file's key path and position. A field's key is
    /// its path in the set-up, except where a file spells the set-up differently: a single
    /// run gives the platoon shape as top-level `n` and `r`, a campaign gives shapes,
    /// densities and seeds in `[grid]`.
    fn ring_error(&self, e: SetupError, ctx: Ctx<'_>) -> ConfigFileError {
        use PathSegment::Key;
        let campaign = matches!(ctx, Ctx::Job(..));
        let pairs = entry_in_grid(self, "pairs");
        let (n_key, r_key) = match (campaign, pairs) {
            (false, _) => ("n", "r"),
            (true, true) => ("grid.pairs", "grid.pairs"),
            (true, false) => ("grid.n", "grid.r"),
        };
        let density_key = if campaign {
            "grid.densities"
        } else {
            "density_per_km"
        };
        let (path, detail) = match &e {
            SetupError::Field(f) => {
                let renamed = match f.path.segments() {
                    [Key("composition"), Key("n")] => Some(n_key),
                    [Key("composition"), Key("r")] => Some(r_key),
                    [Key("density_per_km")] => Some(density_key),
                    [Key("seed")] if campaign => Some("grid.seeds"),
                    _ => None,
                };
                let mut f = f.clone();
                if let Some(key) = renamed {
                    f.path = FieldPath::new(key);
                }
                (f.path.clone(), f.to_string())
            }
            SetupError::PlatoonTooLong { .. } => (FieldPath::new(n_key), e.to_string()),
            SetupError::TooDense { .. } => (FieldPath::new(density_key), e.to_string()),
            other => (FieldPath::default(), other.to_string()),
        };
        let offset = match position_of(self.root, &path) {
            Some((at, true)) => Some(at),
            // a platoon or a density that does not fit: when the count is a default, the
            // ring's length (the other side) is what the file gives
            at if matches!(
                e,
                SetupError::PlatoonTooLong { .. } | SetupError::TooDense { .. }
            ) =>
            {
                match position_of(self.root, &FieldPath::new("length_m")) {
                    Some((l, true)) => Some(l),
                    _ => at.map(|(o, _)| o),
                }
            }
            at => at.map(|(o, _)| o),
        };
        let message = match ctx {
            Ctx::Single => detail,
            Ctx::Job(j, key) => format!("{detail} (run {j}: {key})"),
        };
        ConfigFileError::Ring {
            at: self.at(offset),
            key: if path.is_empty() {
                "(file)".into()
            } else {
                path.to_string()
            },
            message,
            source: Box::new(e),
        }
    }

    /// Range checks, size limits and a dry construction of the run (no steps).
    fn check_ring(&self, setup: &RingSetup, ctx: Ctx<'_>) -> Result<(), ConfigFileError> {
        setup.validate().map_err(|e| self.ring_error(e, ctx))?;
        let vehicles = setup.density_per_km * setup.length_m / 1000.0;
        if vehicles.round() > MAX_RING_VEHICLES as f64 {
            let key = match ctx {
                Ctx::Single => "density_per_km",
                Ctx::Job(..) => "grid.densities",
            };
            return Err(self.invalid(
                key,
                format!(
                    "D = {} veh/km on {} m is {vehicles:.3e} vehicles; at most \
                     {MAX_RING_VEHICLES} are allowed",
                    setup.density_per_km, setup.length_m
                ),
            ));
        }
        if let Some((n, r)) = setup.composition.platoon_shape() {
            if r > 0.0 && n > setup.vehicle_count() {
                let key = match ctx {
                    Ctx::Single => "n",
                    Ctx::Job(..) if entry_in_grid(self, "pairs") => "grid.pairs",
                    Ctx::Job(..) => "grid.n",
                };
                return Err(self.invalid(
                    key,
                    format!(
                        "a platoon of N = {n} vehicles is longer than the ring's whole traffic: \
                         D = {} veh/km on {} m is {} vehicles",
                        setup.density_per_km,
                        setup.length_m,
                        setup.vehicle_count()
                    ),
                ));
            }
        }
        let steps = (setup.warmup_s + setup.measure_s) / setup.dt_s;
        if steps.is_nan() || steps > MAX_STEPS_PER_RUN {
            return Err(self.invalid(
                "dt_s",
                format!(
                    "a run of warmup_s + measure_s = {} s at dt_s = {} s is {steps:.3e} steps; at \
                     most {MAX_STEPS_PER_RUN:.0e} are allowed",
                    setup.warmup_s + setup.measure_s,
                    setup.dt_s
                ),
            ));
        }
        RingSimulation::new(setup)
            .map(drop)
            .map_err(|e| self.ring_error(e, ctx))
    }

    /// The set-up keys of the root (everything but `file_keys`), as a [`RingSetup`].
    fn ring_setup(&self, file_keys: &[&str]) -> Result<RingSetup, ConfigFileError> {
        let rest = self.root_subset(|k| !file_keys.contains(&k));
        self.de(rest, file_keys)
    }

    fn trace_not_supported(
        &self,
        output: &RingOutputSpec,
        single: bool,
    ) -> Result<(), ConfigFileError> {
        if output.trace && !single {
            return Err(ConfigFileError::NotYetSupported {
                at: self.at(span_of(self.root, "output.trace").map(|(s, _)| s.start)),
                what: "`output.trace = true` for ring campaign files (the per-step trace CSV)"
                    .into(),
            });
        }
        if output.figure == RingFigure::Volatility && !output.volatility {
            return Err(self.invalid(
                "output.figure",
                "the volatility figure needs `output.volatility = true`".into(),
            ));
        }
        Ok(())
    }

    pub(super) fn ring(&self, default_name: String) -> Result<RingFile, ConfigFileError> {
        let keys: RingKeys = self.de(self.root_subset(|k| RING_KEYS.contains(&k)), &[])?;
        let mut setup = self.ring_setup(&RING_KEYS)?;
        let label = keys.composition.as_deref().unwrap_or("eidm");
        self.composition_label("composition", None, label)?;
        let platoon = !matches!(label, "eidm" | "acc");
        if !platoon {
            for k in ["n", "r"] {
                if entry(self.root, k).is_some() {
                    return Err(self.invalid(
                        k,
                        format!(
                            "`{k}` applies to platoon compositions (P, L, G, mix), not `{label}`"
                        ),
                    ));
                }
            }
        }
        let composition =
            Composition::from_label(label, keys.n.unwrap_or(4), keys.r.unwrap_or(0.25))
                .ok_or_else(|| {
                    self.invalid("composition", format!("unknown composition `{label}`"))
                })?;
        setup.composition = composition;
        self.trace_not_supported(&keys.output, true)?;
        self.check_ring(&setup, Ctx::Single)?;
        let job = RingJob {
            composition,
            density_per_km: setup.density_per_km,
            seed: setup.seed,
        };
        let panels: Vec<(usize, f64)> = composition.platoon_shape().into_iter().collect();
        let mut campaign = RingCampaign::new(setup, vec![job]);
        campaign.volatility = keys.output.volatility;
        campaign.figure = keys.output.figure.of_campaign(&panels);
        Ok(RingFile {
            name: self.name(keys.name, default_name)?,
            grid: None,
            campaign,
            output: keys.output,
            panels,
        })
    }

    pub(super) fn ring_campaign(&self, default_name: String) -> Result<RingFile, ConfigFileError> {
        // a single ring's keys that a campaign's grid varies
        const GRID_AXES: [(&str, &str); 5] = [
            ("composition", "grid.compositions"),
            ("density_per_km", "grid.densities"),
            ("seed", "grid.seeds"),
            ("n", "grid.n"),
            ("r", "grid.r"),
        ];
        for (k, to) in GRID_AXES {
            if entry(self.root, k).is_some() {
                return Err(ConfigFileError::UnknownKey {
                    at: self.at(span_of(self.root, k).map(|(s, _)| s.start)),
                    key: k.to_owned(),
                    suggestion: Some(to.to_owned()),
                    valid_here: Box::default(),
                });
            }
        }
        let keys: RingCampaignKeys =
            self.de(self.root_subset(|k| RING_CAMPAIGN_KEYS.contains(&k)), &[])?;
        let base = self.ring_setup(&RING_CAMPAIGN_KEYS).map_err(|e| match e {
            // a near miss of a grid axis (`seeds`): the grid's key, not the refused one
            ConfigFileError::UnknownKey {
                at,
                key,
                suggestion: Some(near),
                valid_here,
            } => {
                let suggestion = GRID_AXES
                    .iter()
                    .find(|(k, _)| *k == near)
                    .map_or(near, |(_, to)| (*to).to_owned());
                ConfigFileError::UnknownKey {
                    at,
                    key,
                    suggestion: Some(suggestion),
                    valid_here,
                }
            }
            other => other,
        })?;
        if keys.chunk_size == 0 {
            return Err(self.invalid("chunk_size", "must be at least 1".into()));
        }
        self.trace_not_supported(&keys.output, false)?;
        let grid = &keys.grid;
        for (k, empty) in [
            ("grid.densities", grid.densities.is_empty()),
            ("grid.compositions", grid.compositions.is_empty()),
            ("grid.seeds", grid.seeds.is_empty()),
        ] {
            if empty {
                return Err(self.invalid(k, "the list is empty".into()));
            }
        }
        for (i, c) in grid.compositions.iter().enumerate() {
            self.composition_label("grid.compositions", Some(i), c)?;
        }
        let platoon = grid
            .compositions
            .iter()
            .any(|c| !matches!(c.as_str(), "eidm" | "acc"));
        let shapes = match &grid.pairs {
            Some(p) => {
                if entry_in_grid(self, "n") || entry_in_grid(self, "r") {
                    return Err(self.invalid(
                        "grid.pairs",
                        "give either `grid.pairs` or `grid.n`/`grid.r`, not both".into(),
                    ));
                }
                if platoon && p.is_empty() {
                    return Err(self.invalid("grid.pairs", "the list is empty".into()));
                }
                p.len()
            }
            None => {
                if platoon && grid.n.is_empty() {
                    return Err(self.invalid("grid.n", "the list is empty".into()));
                }
                if platoon && grid.r.is_empty() {
                    return Err(self.invalid("grid.r", "the list is empty".into()));
                }
                grid.n.len().saturating_mul(grid.r.len())
            }
        };
        let bound = grid
            .densities
            .len()
            .saturating_mul(grid.compositions.len())
            .saturating_mul(shapes.max(1))
            .saturating_mul(grid.seeds.len());
        if bound > MAX_RING_JOBS {
            return Err(self.invalid(
                "grid",
                format!("up to {bound} runs; a ring campaign may hold at most {MAX_RING_JOBS}"),
            ));
        }
        let list = match &grid.pairs {
            Some(p) => jobs_for_pairs(&grid.densities, &grid.compositions, p, &grid.seeds),
            None => jobs(
                &grid.densities,
                &grid.compositions,
                &grid.n,
                &grid.r,
                &grid.seeds,
            ),
        }
        .map_err(|e| match e {
            // the job list's fields are the grid's
            SetupError::Field(f) => self.ring_error(f.under("grid").into(), Ctx::Single),
            other => self.ring_error(other, Ctx::Single),
        })?;
        if list.is_empty() {
            return Err(self.invalid("grid", "the grid has no runs".into()));
        }
        // each distinct set-up once (seeds matter: the population is seeded)
        let mut seen = BTreeSet::new();
        for (j, job) in list.iter().enumerate() {
            let key = job.key();
            if !seen.contains(&key) {
                self.check_ring(&job.setup(&base), Ctx::Job(j, &key))?;
                seen.insert(key);
            }
        }
        let panels = match &grid.pairs {
            Some(p) => p.clone(),
            None => grid
                .n
                .iter()
                .flat_map(|&n| grid.r.iter().map(move |&r| (n, r)))
                .collect(),
        };
        let mut campaign = RingCampaign::new(base, list);
        campaign.chunk_size = keys.chunk_size;
        campaign.volatility = keys.output.volatility;
        campaign.figure = keys.output.figure.of_campaign(&panels);
        Ok(RingFile {
            name: self.name(keys.name, default_name)?,
            campaign,
            output: keys.output,
            panels,
            grid: Some(keys.grid),
        })
    }
}

fn entry_in_grid(doc: &Doc<'_>, key: &str) -> bool {
    matches!(span_of(doc.root, &format!("grid.{key}")), Some((_, true)))
}
