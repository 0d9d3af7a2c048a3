//! Python values to the TOML schema and back, and the library's CSV tables as columns.

use std::path::PathBuf;

use mixplat::config_file::{self, ConfigFileError, Override, ScenarioFile};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use crate::errors;

/// How a scenario given as a dict is named in messages (its `location`).
pub const DICT_FILE: &str = "<dict>";
/// The `name` of a scenario given as a dict without one.
const DICT_NAME: &str = "scenario";

/// A Python value in the TOML schema (`dict` → table, `list`/`tuple` → array, `bool`,
/// `int`, `float`, `str`); `key` is the dotted path for errors.
fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        let i: i64 = value
            .extract()
            .map_err(|_| errors::invalid(key, format!("`{key}`: {value} is too large")))?;
        return Ok(toml::Value::Integer(i));
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(value.extract()?));
    }
    if let Ok(dict) = value.cast::<PyDict>() {
        return Ok(toml::Value::Table(table_of(dict, key)?));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items = value
            .try_iter()?
            .enumerate()
            .map(|(i, item)| to_toml(&item?, &format!("{key}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    // numpy scalars and other numbers: integers first (they have `__index__`)
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = value.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    Err(errors::invalid(
        key,
        format!(
            "`{key}`: a {} has no TOML spelling (use a dict, list, bool, int, float or str; \
             leave a key out for its default)",
            value.get_type().name()?
        ),
    ))
}

/// A dict with string keys as a TOML table.
fn table_of(dict: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in dict.iter() {
        let name: String = k
            .extract()
            .map_err(|_| PyTypeError::new_err(format!("keys must be strings, got {k:?}")))?;
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        table.insert(name, to_toml(&v, &key)?);
    }
    Ok(table)
}

/// Forgets the line and column of a loader error about a dict (they would point into
/// the TOML text the dict was written as, not at anything the caller wrote).
fn without_position(mut e: ConfigFileError) -> ConfigFileError {
    match &mut e {
        ConfigFileError::Syntax { at, .. }
        | ConfigFileError::UnknownKey { at, .. }
        | ConfigFileError::InvalidValue { at, .. }
        | ConfigFileError::OutOfRange { at, .. }
        | ConfigFileError::Ring { at, .. }
        | ConfigFileError::Param { at, .. }
        | ConfigFileError::MissingKind { at }
        | ConfigFileError::NotYetSupported { at, .. }
        | ConfigFileError::Campaign { at, .. } => at.line_column = None,
        _ => {}
    }
    e
}

/// A scenario in the TOML schema (a path to a file, or a dict of the same keys),
/// validated by the library's loader (a dict's relative paths start from the current
/// folder, a file's from its folder).
pub fn load(scenario: &Bound<'_, PyAny>) -> PyResult<ScenarioFile> {
    load_with(scenario, None)
}

/// `set={dotted key: value}` as the library's overrides, each named `set["key"]` in
/// errors.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<Override>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    set.iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("set= keys are dotted key paths (str), got {k:?}"))
            })?;
            let given_as = format!("set[{key:?}]");
            let value = to_toml(&v, &key)?;
            Override::new(&key, &value, given_as).map_err(|e| errors::config_error(&e))
        })
        .collect()
}

/// As [`load`], with the overrides `set` (`{dotted key: value}`) applied by the
/// library's loader before it validates ([`mixplat::config_file::overrides`]).
pub fn load_with(
    scenario: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScenarioFile> {
    let overrides = overrides(set)?;
    if let Ok(dict) = scenario.cast::<PyDict>() {
        let mut table = table_of(dict, "")?;
        // the default name is the file's stem, which a dict does not have
        table
            .entry("name")
            .or_insert_with(|| toml::Value::String(DICT_NAME.to_owned()));
        let text = toml::to_string(&table)
            .map_err(|e| errors::invalid("", format!("the dict cannot be written as TOML: {e}")))?;
        let file = config_file::parse_str_with(&text, DICT_FILE, &overrides)
            .map_err(|e| errors::config_error(&without_position(e)))?;
        return Ok(file);
    }
    let path: PathBuf = scenario.extract().map_err(|_| {
        PyTypeError::new_err("a scenario is a path to a TOML file or a dict of its keys")
    })?;
    config_file::load_file_with(&path, &overrides).map_err(|e| errors::config_error(&e))
}

/// One column of a table, typed by what every one of its cells parses as.
enum Column {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Bool(Vec<bool>),
    Text(Vec<String>),
}

impl Column {
    /// The narrowest type that reads every cell: integers (no empty cell), floats (an
    /// empty cell, the CSVs' "none", is NaN; so is a column of empty cells), booleans,
    /// else text.
    fn of(cells: &[&str]) -> Self {
        if let Some(ints) = cells.iter().map(|c| c.parse::<i64>().ok()).collect() {
            return Self::Int(ints);
        }
        let float = |c: &&str| {
            if c.is_empty() {
                Some(f64::NAN)
            } else {
                c.parse::<f64>().ok()
            }
        };
        if let Some(floats) = cells.iter().map(float).collect() {
            return Self::Float(floats);
        }
        let boolean = |c: &&str| match *c {
            "true" => Some(true),
            "false" => Some(false),
            _ => None,
        };
        if let Some(bools) = cells.iter().map(boolean).collect() {
            return Self::Bool(bools);
        }
        Self::Text(cells.iter().map(|c| (*c).to_owned()).collect())
    }

    fn to_list<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        match self {
            Self::Int(v) => PyList::new(py, v),
            Self::Float(v) => PyList::new(py, v),
            Self::Bool(v) => PyList::new(py, v),
            Self::Text(v) => PyList::new(py, v),
        }
    }
}

/// A CSV text (header + rows) as `{column: list}`, in the file's column order.
pub fn csv_columns<'py>(py: Python<'py>, text: &str, file: &str) -> PyResult<Bound<'py, PyDict>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let bad = |e: csv::Error| errors::RunError::new_err(format!("{file}: {e}"));
    let header: Vec<String> = reader
        .headers()
        .map_err(bad)?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); header.len()];
    for record in reader.records() {
        let record = record.map_err(bad)?;
        for (column, cell) in cells.iter_mut().zip(record.iter()) {
            column.push(cell.to_owned());
        }
    }
    let out = PyDict::new(py);
    for (name, column) in header.iter().zip(&cells) {
        let refs: Vec<&str> = column.iter().map(String::as_str).collect();
        out.set_item(name, Column::of(&refs).to_list(py)?)?;
    }
    Ok(out)
}
