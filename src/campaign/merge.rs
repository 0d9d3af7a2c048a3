//! The one merge of shard folders, for every entry point (`mixplat merge`, the
//! `--merge` of the `worst_cases` and ring examples), and what a finished campaign
//! writes besides its CSVs: a sweep's worst-case table and distribution figures
//! ([`crate::campaign::sweep::Sweep::worst_cases`]), a ring campaign's figure
//! ([`RingCampaign::figure`]).
//!
//! Drawing the figures (and the worst-case table, written by the experiment) needs the
//! `plots` feature; without it a campaign that records them is refused
//! ([`CampaignError::NoPlots`]), one of plain CSVs merges as usual.
//!
//! A merge needs nothing but the shard folders: their manifests (`sweep.json`,
//! `ring.json`) record the job list and what the campaign writes. It checks everything
//! before it writes anything (every folder holds the same campaign, every chunk is intact
//! in exactly one folder, no shard stopped half-way, the output folder holds no other
//! campaign), formats every file, then writes them atomically: the manifest, the chunks
//! (so the output is a complete, resumable campaign folder), the CSVs and the rest —
//! byte for byte what one unsharded run writes.

use std::path::{Path, PathBuf};

use crate::campaign::chunked;
use crate::campaign::ring::{self, RingCampaign};
use crate::campaign::sweep::{self, Sweep};
use crate::campaign::CampaignError;
use crate::metrics::ConfigMetrics;
use crate::output::csv::volatility;
use crate::output::ring::RunRow;
use crate::output::write_atomic;
#[cfg(feature = "plots")]
use crate::{
    campaign::ring::CampaignFigure,
    output::ring::{parse_volatility, throughput_svg, volatility_svg},
};

/// The campaign a merge assembled.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per merge
pub enum Merged {
    /// A sweep and its rows, in job order.
    Sweep {
        /// The sweep its manifests record.
        sweep: Sweep,
        /// Every row.
        rows: Vec<ConfigMetrics>,
    },
    /// A ring campaign and its rows, in job order.
    Ring {
        /// The campaign its manifests record.
        campaign: RingCampaign,
        /// Every row.
        rows: Vec<RunRow>,
    },
}

/// What [`merge`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeOutcome {
    /// The campaign merged.
    pub merged: Merged,
    /// Its chunks.
    pub chunks_total: usize,
    /// The final files written (CSVs, worst-case table, figures; not the manifest and
    /// chunks).
    pub files: Vec<PathBuf>,
}

/// Merges the folders of a sharded campaign (a sweep or a ring campaign, as the first
/// folder's manifest says; or one folder the shards shared) into `out` (see the module
/// docs). On any error nothing is written.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<MergeOutcome, CampaignError> {
    let Some(first) = dirs.first() else {
        return Err(CampaignError::NoInputs);
    };
    if first.join("sweep.json").exists() {
        let plan = sweep::plan_merge(dirs, out)?;
        let mut files = plan.files;
        let mut finals: Vec<PathBuf> = files[plan.chunk_files..]
            .iter()
            .map(|(p, _)| p.clone())
            .collect();
        for (path, text) in sweep_report(&plan.sweep, &plan.rows, out)? {
            finals.push(path.clone());
            files.push((path, text.into_bytes()));
        }
        chunked::write_merge(&plan.sweep, out, &files)?;
        Ok(MergeOutcome {
            chunks_total: plan.sweep.chunk_count(),
            merged: Merged::Sweep {
                sweep: plan.sweep,
                rows: plan.rows,
            },
            files: finals,
        })
    } else if first.join("ring.json").exists() {
        let plan = ring::plan_merge(dirs, out)?;
        let mut files = plan.files;
        let mut finals: Vec<PathBuf> = files[plan.chunk_files..]
            .iter()
            .map(|(p, _)| p.clone())
            .collect();
        let volatility_path = out.join(volatility::FILE);
        let volatility_text = files[plan.chunk_files..]
            .iter()
            .find(|(p, _)| *p == volatility_path)
            .map(|(_, bytes)| String::from_utf8_lossy(bytes).into_owned());
        let figure = ring_figure(&plan.campaign, &plan.rows, volatility_text.as_deref(), out)?;
        if let Some((path, text)) = figure {
            finals.push(path.clone());
            files.push((path, text.into_bytes()));
        }
        chunked::write_merge(&plan.campaign, out, &files)?;
        Ok(MergeOutcome {
            chunks_total: plan.campaign.chunk_count(),
            merged: Merged::Ring {
                campaign: plan.campaign,
                rows: plan.rows,
            },
            files: finals,
        })
    } else {
        Err(CampaignError::NotACampaign(first.clone()))
    }
}

/// Writes what a finished `sweep` (all its `rows`, in job order) writes into `out`
/// besides its CSVs (the worst-case table and figures its report asks for), each file
/// formatted before the first is written; returns their paths.
pub fn finish_sweep(
    sweep: &Sweep,
    rows: &[ConfigMetrics],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    write_all(sweep_report(sweep, rows, out)?)
}

/// What a finished sweep writes besides its CSVs, formatted
/// ([`crate::experiments::worst_cases::report_files`]).
#[cfg(feature = "plots")]
fn sweep_report(
    sweep: &Sweep,
    rows: &[ConfigMetrics],
    out: &Path,
) -> Result<Vec<(PathBuf, String)>, CampaignError> {
    Ok(crate::experiments::worst_cases::report_files(
        sweep, rows, out,
    )?)
}

/// Without `plots`: nothing for a sweep of plain CSVs, else an error.
#[cfg(not(feature = "plots"))]
fn sweep_report(
    sweep: &Sweep,
    _rows: &[ConfigMetrics],
    _out: &Path,
) -> Result<Vec<(PathBuf, String)>, CampaignError> {
    match sweep.worst_cases() {
        None => Ok(Vec::new()),
        Some(_) => Err(CampaignError::NoPlots(
            "a worst-case table and distribution figures",
        )),
    }
}

/// Without `plots`: nothing for a campaign without a figure, else an error.
#[cfg(not(feature = "plots"))]
fn ring_figure(
    campaign: &RingCampaign,
    _rows: &[RunRow],
    _volatility: Option<&str>,
    _out: &Path,
) -> Result<Option<(PathBuf, String)>, CampaignError> {
    match campaign.figure {
        None => Ok(None),
        Some(_) => Err(CampaignError::NoPlots("a figure")),
    }
}

/// The figure of a finished ring campaign, formatted, if it draws one; the volatility
/// figure reads `volatility` (the text of `volatility.csv`).
#[cfg(feature = "plots")]
fn ring_figure(
    campaign: &RingCampaign,
    rows: &[RunRow],
    volatility: Option<&str>,
    out: &Path,
) -> Result<Option<(PathBuf, String)>, CampaignError> {
    let Some(figure) = &campaign.figure else {
        return Ok(None);
    };
    let path = out.join(figure.file_name());
    let svg = match figure {
        CampaignFigure::Throughput { panels } => throughput_svg(&path, rows, panels)?,
        CampaignFigure::Volatility => {
            let csv = out.join(volatility::FILE);
            let unreadable = |message: String| CampaignError::Volatility {
                path: csv.clone(),
                message,
            };
            let text = volatility.ok_or_else(|| unreadable("not written".into()))?;
            let vol = parse_volatility(text).map_err(|e| unreadable(e.to_string()))?;
            volatility_svg(&path, &vol)?
        }
    };
    Ok(Some((path, svg)))
}

/// Writes the figure a finished ring `campaign` (all its `rows`, in job order) draws into
/// `out` (read from the `volatility.csv` there for the volatility figure), if it draws
/// one; returns its path.
pub fn finish_ring(
    campaign: &RingCampaign,
    rows: &[RunRow],
    out: &Path,
) -> Result<Vec<PathBuf>, CampaignError> {
    let text = match campaign.figure {
        Some(ring::CampaignFigure::Volatility) => {
            let path = out.join(volatility::FILE);
            Some(
                std::fs::read_to_string(&path).map_err(|e| CampaignError::Volatility {
                    path,
                    message: e.to_string(),
                })?,
            )
        }
        _ => None,
    };
    write_all(ring_figure(campaign, rows, text.as_deref(), out)?)
}

fn write_all(
    files: impl IntoIterator<Item = (PathBuf, String)>,
) -> Result<Vec<PathBuf>, CampaignError> {
    let mut written = Vec::new();
    for (path, text) in files {
        write_atomic(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
