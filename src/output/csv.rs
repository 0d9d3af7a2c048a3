//! CSV schemas: one column list per file drives its header, its writer and its reader.
//!
//! A [`Schema`] is the ordered list of a file's [`Column`]s. Each column knows its header
//! name, how a row fills its cell and how a cell fills a row back, so the three can never
//! drift apart:
//!
//! - [`Schema::header`] joins the names;
//! - [`Schema::write`] formats rows, one loop over the columns (numbers in Rust's shortest
//!   round-trip `f64` formatting; a NaN or infinite number is an error naming the file,
//!   the column and the row, except that an undefined metric of `configs.csv` and
//!   `vehicles.csv` (NaN: the configuration or its baseline collided, see
//!   `docs/model.md`, *Metrics of a collided run*) is an empty cell, read back as NaN);
//! - [`Schema::reader`] checks the file's header against the names and reads every cell
//!   **by its column name**, so the position of a column in the file does not matter; a
//!   header with a missing, unknown or repeated column is an error naming the file and
//!   the column. A derived column (`n` of `configs.csv`, the number of vehicles of the
//!   configuration) is not read but checked against what the rest of the row implies. A
//!   column [added later](Column::may_be_absent) than the files it may meet (the lane
//!   statistics of `runs.csv`) may be missing from a header: its cells then read as empty;
//! - [`Schema::write_in_layout_of`] writes rows with the columns of an existing file's
//!   header, so a file written before a column was added can be checked byte for byte.
//!
//! The schemas: [`configs`], [`vehicles`], [`runs`], [`volatility`]; [`worst_cases`] is
//! written only.
//!
//! ```
//! use mixplat::output::csv::runs;
//! let header = runs::SCHEMA.header();
//! assert!(header.starts_with("composition,n,r,density,seed,"));
//! // a file whose header lacks a column is refused, naming the file and the column
//! let err = runs::SCHEMA.read_all("runs.csv", "composition,n,r\n").unwrap_err();
//! assert!(err.to_string().contains("runs.csv") && err.to_string().contains("`density`"));
//! ```

pub mod configs;
pub mod runs;
pub mod vehicles;
pub mod volatility;
pub mod worst_cases;

use std::path::PathBuf;
use std::str::FromStr;

use crate::output::OutputError;

/// What a row puts in one cell, before formatting.
pub(crate) enum Cell {
    /// Written as is.
    Text(String),
    /// A number that must be finite (shortest round-trip formatting).
    Num(f64),
    /// An empty cell (an absent optional value).
    Empty,
    /// A metric that may be undefined: NaN is an empty cell (read back as NaN), a
    /// finite number is written as [`Cell::Num`], an infinite one is an error.
    Metric(f64),
}

impl Cell {
    /// The cell of an optional number: empty or a finite number.
    pub(crate) fn opt_num(v: Option<f64>) -> Self {
        v.map_or(Cell::Empty, Cell::Num)
    }

    /// The cell of an optional value written as is.
    pub(crate) fn opt_text<T: std::fmt::Display>(v: Option<T>) -> Self {
        v.map_or(Cell::Empty, |x| Cell::Text(x.to_string()))
    }
}

/// How a column's cell fills a row back (`Err`: why the text is not a valid value).
type Parse<R> = fn(&mut R, &str) -> Result<(), String>;

/// One column of a [`Schema`] over rows of type `R`.
pub struct Column<R: 'static> {
    /// The header name.
    pub name: &'static str,
    /// The cell of a row.
    cell: fn(&R) -> Cell,
    /// How the cell fills a row; `None` for a column derived from the others (checked on
    /// reading, not read).
    parse: Option<Parse<R>>,
    /// A header without it is accepted and its cells read as empty ([`Column::added_later`]).
    may_be_absent: bool,
}

impl<R> Column<R> {
    /// A column that is written and read back.
    pub(crate) const fn new(name: &'static str, cell: fn(&R) -> Cell, parse: Parse<R>) -> Self {
        Self {
            name,
            cell,
            parse: Some(parse),
            may_be_absent: false,
        }
    }

    /// The same column, added to its file after files without it were written: a header
    /// that lacks it is accepted and its cells read as empty (the parser sees `""`, an
    /// optional value reads `None`).
    pub(crate) const fn added_later(column: Self) -> Self {
        Self {
            may_be_absent: true,
            ..column
        }
    }

    /// A column derived from the others: written, and on reading checked to equal what
    /// the rest of the row implies.
    pub(crate) const fn derived(name: &'static str, cell: fn(&R) -> Cell) -> Self {
        Self {
            name,
            cell,
            parse: None,
            may_be_absent: false,
        }
    }

    /// Whether the column is derived from the others (see [`Schema::reader`]).
    pub fn is_derived(&self) -> bool {
        self.parse.is_none()
    }

    /// Whether a header may lack the column (a column added to its file after files without it were written).
    pub fn may_be_absent(&self) -> bool {
        self.may_be_absent
    }
}

/// Parses a cell's text (`Err`: `bad value `…``).
pub(crate) fn parse_cell<T: FromStr>(text: &str) -> Result<T, String> {
    text.parse().map_err(|_| format!("bad value `{text}`"))
}

/// Parses an optional cell: empty is `None`.
pub(crate) fn parse_opt<T: FromStr>(text: &str) -> Result<Option<T>, String> {
    if text.is_empty() {
        Ok(None)
    } else {
        parse_cell(text).map(Some)
    }
}

/// A column `$name` holding the field `$field` (a path like `comm.max_age_s`) as a
/// finite number, read back with [`parse_cell`].
macro_rules! num_column {
    ($name:literal, $($field:ident).+) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::Num(r.$($field).+),
            |r, s| {
                r.$($field).+ = $crate::output::csv::parse_cell(s)?;
                Ok(())
            },
        )
    };
}

/// Parses a metric's cell: empty is NaN (an undefined metric, see [`Cell::Metric`]).
pub(crate) fn parse_metric(text: &str) -> Result<f64, String> {
    if text.is_empty() {
        Ok(f64::NAN)
    } else {
        parse_cell(text)
    }
}

/// A column `$name` holding the metric `$field` (a path like `metrics.delta_d`): a finite
/// number, or an empty cell for an undefined one (NaN: a collided configuration or
/// baseline), read back with [`parse_metric`].
macro_rules! metric_column {
    ($name:literal, $($field:ident).+) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::Metric(r.$($field).+),
            |r, s| {
                r.$($field).+ = $crate::output::csv::parse_metric(s)?;
                Ok(())
            },
        )
    };
}

/// A column `$name` holding the field `$field` written with `Display` and read back with
/// `FromStr` (integers, booleans, letters, labels).
macro_rules! text_column {
    ($name:literal, $($field:ident).+) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::Text(r.$($field).+.to_string()),
            |r, s| {
                r.$($field).+ = $crate::output::csv::parse_cell(s)?;
                Ok(())
            },
        )
    };
}

/// A column `$name` holding the optional field `$field` written with `Display` (empty
/// when absent) and read back with `FromStr`.
macro_rules! opt_column {
    ($name:literal, $field:ident) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::opt_text(r.$field),
            |r, s| {
                r.$field = $crate::output::csv::parse_opt(s)?;
                Ok(())
            },
        )
    };
}

/// A column `$name` holding the optional field `$field` as a finite number (empty when
/// absent), read back with [`parse_opt`].
/// `$field[$index]` names an element of an array field.
macro_rules! opt_num_column {
    ($name:literal, $field:ident) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::opt_num(r.$field),
            |r, s| {
                r.$field = $crate::output::csv::parse_opt(s)?;
                Ok(())
            },
        )
    };
    ($name:literal, $field:ident[$index:literal]) => {
        $crate::output::csv::Column::new(
            $name,
            |r| $crate::output::csv::Cell::opt_num(r.$field[$index]),
            |r, s| {
                r.$field[$index] = $crate::output::csv::parse_opt(s)?;
                Ok(())
            },
        )
    };
}

pub(crate) use {metric_column, num_column, opt_column, opt_num_column, text_column};

/// The ordered columns of one CSV file over rows of type `R`.
pub struct Schema<R: 'static> {
    /// The file's name in errors (`configs.csv`).
    pub file: &'static str,
    /// The columns, in the file's order.
    pub columns: &'static [Column<R>],
    /// Names a row in write errors (its configuration, its run key).
    label: fn(&R) -> String,
}

impl<R> Schema<R> {
    /// A schema.
    pub(crate) const fn new(
        file: &'static str,
        columns: &'static [Column<R>],
        label: fn(&R) -> String,
    ) -> Self {
        Self {
            file,
            columns,
            label,
        }
    }

    /// The column names in order.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.columns.iter().map(|c| c.name)
    }

    /// The header line: the column names joined by `,` (no line end).
    pub fn header(&self) -> String {
        self.names().collect::<Vec<_>>().join(",")
    }

    /// The CSV text of `rows`, header line first if `header`; every line ends in `\n`.
    /// A NaN or infinite number is an error naming the file, the column and the row.
    pub fn write<'a>(
        &self,
        rows: impl IntoIterator<Item = &'a R>,
        header: bool,
    ) -> Result<String, OutputError>
    where
        R: 'a,
    {
        let all: Vec<&Column<R>> = self.columns.iter().collect();
        self.write_columns(&all, rows, header)
    }

    /// The CSV text of `rows`, header first, with the columns `text`'s header names, in
    /// its order (a file written before a column was [added](Column::may_be_absent) gets no
    /// cell for it): what the schema writes for those rows in that file's layout. A
    /// header naming a column the schema lacks, or none, is an error naming the file.
    pub fn write_in_layout_of<'a>(
        &self,
        rows: impl IntoIterator<Item = &'a R>,
        text: &str,
    ) -> Result<String, OutputError>
    where
        R: 'a,
    {
        let mut csv = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let mut header = ::csv::StringRecord::new();
        match csv.read_record(&mut header) {
            Ok(true) => {}
            Ok(false) => {
                return Err(OutputError::Read {
                    file: self.file.to_owned(),
                    line: 1,
                    column: None,
                    reason: "no header".into(),
                })
            }
            Err(e) => return Err(read_error(self.file, 1, e)),
        }
        let columns = header
            .iter()
            .map(|name| {
                self.columns
                    .iter()
                    .find(|c| c.name == name)
                    .ok_or_else(|| OutputError::Read {
                        file: self.file.to_owned(),
                        line: 1,
                        column: Some(name.to_owned()),
                        reason: format!("unknown column `{name}` in the header"),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        self.write_columns(&columns, rows, true)
    }

    /// The CSV text of `rows` under `columns` (header line first if `header`).
    fn write_columns<'a>(
        &self,
        columns: &[&Column<R>],
        rows: impl IntoIterator<Item = &'a R>,
        header: bool,
    ) -> Result<String, OutputError>
    where
        R: 'a,
    {
        let mut records: Vec<Vec<String>> = Vec::new();
        if header {
            records.push(columns.iter().map(|c| c.name.to_owned()).collect());
        }
        for row in rows {
            let mut record = Vec::with_capacity(columns.len());
            for column in columns {
                record.push(match (column.cell)(row) {
                    Cell::Text(text) => text,
                    Cell::Empty => String::new(),
                    Cell::Metric(x) if x.is_nan() => String::new(),
                    Cell::Num(x) | Cell::Metric(x) => {
                        number(self.file, column.name, || (self.label)(row), x)?
                    }
                });
            }
            records.push(record);
        }
        csv_text(self.file, &records)
    }

    /// A reader of `text` (a whole file, header first), named `file` in errors. Checks
    /// the header: every column of the schema exactly once (a column
    /// [added later](Column::may_be_absent) at most once: absent, its cells read as empty)
    /// and no other; the order may differ, cells are found by column name.
    pub fn reader<'s, 't>(
        &'s self,
        file: &str,
        text: &'t str,
    ) -> Result<Reader<'s, 't, R>, OutputError> {
        let mut csv = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let mut header = ::csv::StringRecord::new();
        let bad = |line: u64, column: &str, reason: String| OutputError::Read {
            file: file.to_owned(),
            line,
            column: Some(column.to_owned()),
            reason,
        };
        let found = match csv.read_record(&mut header) {
            Ok(true) => header.iter().collect::<Vec<_>>(),
            Ok(false) => Vec::new(),
            Err(e) => return Err(read_error(file, 1, e)),
        };
        let mut positions = vec![None; self.columns.len()];
        for (at, name) in found.iter().enumerate() {
            let Some(k) = self.columns.iter().position(|c| c.name == *name) else {
                return Err(bad(
                    1,
                    name,
                    format!("unknown column `{name}` in the header"),
                ));
            };
            if positions[k].replace(at).is_some() {
                return Err(bad(1, name, format!("column `{name}` appears twice")));
            }
        }
        let positions = self
            .columns
            .iter()
            .zip(positions)
            .map(|(c, at)| match at {
                Some(at) => Ok(Some(at)),
                None if c.may_be_absent => Ok(None),
                None => Err(bad(
                    1,
                    c.name,
                    format!("no column `{}` in the header", c.name),
                )),
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Reader {
            schema: self,
            file: file.to_owned(),
            positions,
            csv,
            record: ::csv::StringRecord::new(),
            pending: false,
        })
    }

    /// Every row of `text` (a whole file, header first; see [`Schema::reader`]), each
    /// read into a default row.
    pub fn read_all(&self, file: &str, text: &str) -> Result<Vec<R>, OutputError>
    where
        R: Default,
    {
        let mut reader = self.reader(file, text)?;
        let mut rows = Vec::new();
        loop {
            let mut row = R::default();
            if !reader.read_into(&mut row)? {
                return Ok(rows);
            }
            rows.push(row);
        }
    }
}

/// Reads the rows of one file under its [`Schema`] (made by [`Schema::reader`]).
pub struct Reader<'s, 't, R: 'static> {
    schema: &'s Schema<R>,
    file: String,
    /// `positions[k]`: where column k of the schema is in the file (`None`: a column
    /// added later, absent from this file).
    positions: Vec<Option<usize>>,
    csv: ::csv::Reader<&'t [u8]>,
    record: ::csv::StringRecord,
    /// `record` holds a row not yet handed out.
    pending: bool,
}

impl<R> Reader<'_, '_, R> {
    /// Reads the next record into the buffer, unless one is pending; `Ok(false)` at the
    /// end of the file.
    fn fill(&mut self) -> Result<bool, OutputError> {
        if !self.pending {
            let line = self.csv.position().line();
            self.pending = self
                .csv
                .read_record(&mut self.record)
                .map_err(|e| read_error(&self.file, line, e))?;
        }
        Ok(self.pending)
    }

    /// Whether every row has been read.
    pub fn at_end(&mut self) -> Result<bool, OutputError> {
        Ok(!self.fill()?)
    }

    /// Reads the next row into `row`: every read column's cell fills its field, then every
    /// derived column is checked against the row. `Ok(false)` at the end of the file
    /// (`row` untouched). Errors name the file, the line and the column.
    pub fn read_into(&mut self, row: &mut R) -> Result<bool, OutputError> {
        if !self.fill()? {
            return Ok(false);
        }
        self.pending = false;
        let line = self.record.position().map_or(0, ::csv::Position::line);
        let bad = |column: &str, reason: String| OutputError::Read {
            file: self.file.clone(),
            line,
            column: Some(column.to_owned()),
            reason,
        };
        for (column, &at) in self.schema.columns.iter().zip(&self.positions) {
            let text = at.and_then(|at| self.record.get(at)).unwrap_or_default();
            if let Some(parse) = column.parse {
                parse(row, text)
                    .map_err(|e| bad(column.name, format!("`{}`: {e}", column.name)))?;
            }
        }
        for (column, &at) in self.schema.columns.iter().zip(&self.positions) {
            if column.parse.is_none() {
                let text = at.and_then(|at| self.record.get(at)).unwrap_or_default();
                let implied = match (column.cell)(row) {
                    Cell::Text(t) => t,
                    Cell::Metric(x) if x.is_nan() => String::new(),
                    Cell::Num(x) | Cell::Metric(x) => x.to_string(),
                    Cell::Empty => String::new(),
                };
                if implied != text {
                    return Err(bad(
                        column.name,
                        format!("`{}` is `{text}`, the row implies `{implied}`", column.name),
                    ));
                }
            }
        }
        Ok(true)
    }
}

/// The read error for a CSV record that cannot be read at all (wrong number of cells,
/// not UTF-8).
fn read_error(file: &str, line: u64, e: ::csv::Error) -> OutputError {
    let reason = match e.kind() {
        ::csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} cells, expected {expected_len}"),
        _ => e.to_string(),
    };
    OutputError::Read {
        file: file.to_owned(),
        line,
        column: None,
        reason,
    }
}

/// Formats a CSV number, refusing NaN and infinities (`row` names the row in the error).
pub(crate) fn number(
    file: &'static str,
    column: &'static str,
    row: impl FnOnce() -> String,
    value: f64,
) -> Result<String, OutputError> {
    if value.is_nan() {
        Err(OutputError::NotANumber {
            file,
            column,
            config: row(),
        })
    } else if value.is_infinite() {
        Err(OutputError::Infinite {
            file,
            column,
            config: row(),
        })
    } else {
        Ok(format!("{value}"))
    }
}

/// Writes records to an in-memory CSV and returns its text (`file` names the CSV in
/// errors).
pub(crate) fn csv_text(file: &'static str, records: &[Vec<String>]) -> Result<String, OutputError> {
    let to_io = |e: ::csv::Error| OutputError::Io {
        path: PathBuf::from(file),
        source: e.into(),
    };
    let mut writer = ::csv::Writer::from_writer(Vec::new());
    for record in records {
        writer.write_record(record).map_err(to_io)?;
    }
    let bytes = writer.into_inner().map_err(|e| OutputError::Io {
        path: PathBuf::from(file),
        source: e.into_error(),
    })?;
    String::from_utf8(bytes).map_err(|e| OutputError::Io {
        path: PathBuf::from(file),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}
