//! Whole experiments: any scenario file (or its dict) run as `mixplat run` / `mixplat
//! sweep` run it, into a folder whose CSV files come back as tables.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use mixplat::campaign::sweep::run_sweep;
use mixplat::campaign::SweepOptions;
use mixplat::config_file::{self, RingFigure, ScenarioFile};
use mixplat::platoon::study::{self, UserLaws};
use mixplat::stop::StopCheck;
use mixplat::vehicles::Controller;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{self, csv_columns};
use crate::errors;
use crate::law::{builtin_gap, take_error, ErrorSlot, PythonLaw};
use crate::stepping::run_interruptibly;

/// What a finished run left in its folder, before its tables are read.
struct Done {
    /// The text `mixplat run` prints (the study's table, the ring's runs, a report).
    report: String,
    /// The files written, in the runner's order.
    files: Vec<PathBuf>,
}

type RunFailure = Box<dyn std::error::Error + Send + Sync>;

/// The file's `kind` as written.
fn kind_of(file: &ScenarioFile) -> String {
    match file {
        ScenarioFile::Experiment(e) => e.setup.scenario.kind().to_string(),
        ScenarioFile::Campaign(_) => "campaign".to_owned(),
        ScenarioFile::Ring(r) if r.is_single() => "ring".to_owned(),
        ScenarioFile::Ring(_) => "ring_campaign".to_owned(),
        ScenarioFile::Named(n) => n.kind().as_str().to_owned(),
        _ => String::new(),
    }
}

/// Runs the file into `dir` with the runner `mixplat` uses for its kind; figures only
/// when `figures`; `stop` is asked between runs (a library experiment's kind runs to its
/// end).
fn execute(
    file: ScenarioFile,
    dir: &Path,
    figures: bool,
    stop: &StopCheck,
) -> Result<Done, RunFailure> {
    let options = SweepOptions {
        progress: false,
        stop: Some(stop.clone()),
        ..SweepOptions::default()
    };
    match file {
        ScenarioFile::Experiment(mut exp) => {
            exp.output.svg &= figures;
            let outcome = config_file::run_experiment_stoppable(&exp, dir, false, stop)?;
            Ok(Done {
                report: outcome.table,
                files: outcome.written,
            })
        }
        ScenarioFile::Ring(mut ring) => {
            if !figures {
                ring.output.figure = RingFigure::None;
                ring.campaign.figure = None;
            }
            let outcome = config_file::run_ring(&ring, dir, &options)?;
            let report = outcome
                .campaign
                .rows
                .as_deref()
                .map(mixplat::output::ring::format_runs_table)
                .unwrap_or_default();
            Ok(Done {
                report,
                files: outcome.files,
            })
        }
        ScenarioFile::Campaign(campaign) => {
            let outcome = run_sweep(&campaign.sweep, dir, &options)?;
            let mut files = outcome.files;
            let mut report = String::new();
            if let Some(rows) = &outcome.rows {
                report = config_file::worst_cases_summary(&campaign, rows);
                let path = dir.join("worst_cases.csv");
                let text = config_file::worst_cases_csv(&campaign, rows);
                mixplat::output::write_atomic(&path, text.as_bytes())?;
                files.push(path);
            }
            Ok(Done { report, files })
        }
        ScenarioFile::Named(named) => {
            let outcome = named.params.run(dir, &mut |_| {})?;
            outcome.check()?;
            let files = csv_files(dir)?;
            Ok(Done {
                report: outcome.report(),
                files,
            })
        }
        _ => Err("this kind of file cannot be run from Python".into()),
    }
}

/// The CSV files directly in `dir`, by name.
fn csv_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv") && p.is_file())
        .collect();
    files.sort();
    Ok(files)
}

/// Every CSV the run wrote as a table named by its stem; the per-configuration traces
/// `trace_<config>.csv` of an experiment are one table `trace` with a first column
/// `config`.
fn read_tables<'py>(py: Python<'py>, files: &[PathBuf]) -> PyResult<Bound<'py, PyDict>> {
    let tables = PyDict::new(py);
    let mut traces = String::new();
    for path in files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
    {
        let text = std::fs::read_to_string(path)
            .map_err(|e| errors::RunError::new_err(format!("{}: {e}", path.display())))?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(config) = stem.strip_prefix("trace_") {
            let mut lines = text.lines();
            let header = lines.next().unwrap_or_default();
            if traces.is_empty() {
                traces = format!("config,{header}\n");
            }
            for line in lines {
                traces.push_str(config);
                traces.push(',');
                traces.push_str(line);
                traces.push('\n');
            }
        } else {
            let name = path.display().to_string();
            tables.set_item(&stem, csv_columns(py, &text, &name)?)?;
        }
    }
    if !traces.is_empty() {
        tables.set_item("trace", csv_columns(py, &traces, "trace")?)?;
    }
    Ok(tables)
}

/// A fresh folder under the system's temporary directory.
fn scratch_dir() -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    std::env::temp_dir().join(format!(
        "mixplat-py-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ))
}

/// Runs a scenario: a path to a TOML file or a dict of its keys (see `mixplat.run`),
/// with the overrides `set` (`{dotted key: value}`) applied before it is validated.
/// Ctrl-C stops it between runs (KeyboardInterrupt). Returns `{kind, name, report,
/// files, tables}`, the tables as `{column: list}`.
#[pyfunction]
#[pyo3(signature = (scenario, out = None, set = None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    out: Option<PathBuf>,
    set: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let file = convert::load_with(scenario, set)?;
    let kind = kind_of(&file);
    let name = file.name().to_owned();
    let (dir, scratch) = match &out {
        Some(dir) => (dir.clone(), false),
        None => (scratch_dir(), true),
    };
    let outcome = run_interruptibly(py, |stop| execute(file, &dir, !scratch, stop));
    let read = outcome
        .and_then(|outcome| outcome.map_err(|e| errors::run_error(e.as_ref())))
        .and_then(|done| {
            let tables = read_tables(py, &done.files)?;
            Ok((done, tables))
        });
    if scratch {
        // a scratch folder is only ours; nothing of it is kept
        let _ = std::fs::remove_dir_all(&dir);
    }
    let (done, tables) = read?;
    let result = PyDict::new(py);
    result.set_item("kind", kind)?;
    result.set_item("name", name)?;
    result.set_item("report", done.report)?;
    let files: Vec<String> = if scratch {
        Vec::new()
    } else {
        done.files.iter().map(|p| p.display().to_string()).collect()
    };
    result.set_item("files", PyList::new(py, files)?)?;
    result.set_item("tables", tables)?;
    Ok(result)
}

/// The scenario with every key spelled out, as `mixplat validate --resolved` prints it
/// (validating it on the way), with the overrides `set` applied.
#[pyfunction]
#[pyo3(signature = (scenario, set = None))]
pub fn resolve(scenario: &Bound<'_, PyAny>, set: Option<&Bound<'_, PyDict>>) -> PyResult<String> {
    let file = convert::load_with(scenario, set)?;
    file.to_toml()
        .map_err(|e| errors::RunError::new_err(e.to_string()))
}

/// The study of an experiment (a dict in the TOML schema) with Python laws: `laws(config,
/// vehicle)` is asked for every follower of every run (baselines included) and returns
/// a law to run there, or None for the built-in one. Returns what [`run`] returns, with
/// the tables `configs` and `vehicles`.
#[pyfunction]
#[pyo3(signature = (scenario, laws, out = None))]
pub fn study_with_laws<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    laws: Py<PyAny>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let ScenarioFile::Experiment(exp) = convert::load(scenario)? else {
        return Err(errors::invalid(
            "kind",
            "a study with Python laws needs `kind = \"braking\"` or `\"sinusoidal\"`".to_owned(),
        ));
    };
    let slot: ErrorSlot = Arc::new(Mutex::new(None));
    let user_laws = {
        let (setup, slot) = (exp.setup.clone(), slot.clone());
        UserLaws::new(move |config, vehicle| {
            Python::attach(|py| -> PyResult<Option<Box<dyn Controller + Send>>> {
                let law = laws.bind(py).call1((config.to_string(), vehicle))?;
                if law.is_none() {
                    return Ok(None);
                }
                let gap = builtin_gap(&setup, config, vehicle);
                Ok(Some(Box::new(PythonLaw::new(&law, gap, slot.clone())?)))
            })
            .unwrap_or_else(|e| {
                if let Ok(mut kept) = slot.lock() {
                    kept.get_or_insert(e);
                }
                // the run goes on with the built-in law; its error is raised after
                None
            })
        })
    };
    // the runs call the laws from the pool's threads: they take the GIL in turn
    let outcome = run_interruptibly(py, |stop| -> Result<_, RunFailure> {
        let result = study::run_study_stoppable(&exp.setup, &exp.configs, Some(&user_laws), stop)?;
        let written = match &out {
            Some(dir) => mixplat::output::write_study_outputs(dir, std::slice::from_ref(&result))?,
            None => Vec::new(),
        };
        let configs = mixplat::output::configs_csv(&result.configs)?;
        let vehicles = mixplat::output::vehicles_csv(&result.configs)?;
        Ok((
            mixplat::output::format_table(&result),
            written,
            configs,
            vehicles,
        ))
    });
    let outcome = outcome?;
    if let Some(e) = take_error(&slot) {
        return Err(e);
    }
    let (report, written, configs, vehicles) =
        outcome.map_err(|e| errors::run_error(e.as_ref()))?;
    let tables = PyDict::new(py);
    tables.set_item("configs", csv_columns(py, &configs, "configs.csv")?)?;
    tables.set_item("vehicles", csv_columns(py, &vehicles, "vehicles.csv")?)?;
    let result = PyDict::new(py);
    result.set_item("kind", exp.setup.scenario.kind().to_string())?;
    result.set_item("name", exp.name)?;
    result.set_item("report", report)?;
    let files: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    result.set_item("files", PyList::new(py, files)?)?;
    result.set_item("tables", tables)?;
    Ok(result)
}
