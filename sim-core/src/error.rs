//! One error for a parameter outside its range, shared by every crate of the workspace.
//!
//! A [`FieldError`] names the field by its path in the parameters' serialised layout
//! (the key a TOML or JSON file uses), the rejected value and what would have been
//! accepted. Validation of nested parameters composes outward: a struct checks its own
//! fields by their bare names and prefixes a nested struct's error with the table it sits
//! in ([`FieldError::under`]), so the error of a whole set-up carries the full key:
//!
//! ```
//! use sim_core::error::{non_negative, positive};
//! use sim_core::FieldError;
//!
//! struct Cc { gain: f64 }
//! struct Acc { headway_s: f64, cc: Cc }
//!
//! impl Cc {
//!     fn validate(&self) -> Result<(), FieldError> {
//!         non_negative("gain", self.gain)
//!     }
//! }
//! impl Acc {
//!     fn validate(&self) -> Result<(), FieldError> {
//!         positive("headway_s", self.headway_s)?;
//!         self.cc.validate().map_err(|e| e.under("cc"))
//!     }
//! }
//!
//! let acc = Acc { headway_s: 1.2, cc: Cc { gain: -1.0 } };
//! let e = acc.validate().map_err(|e| e.under("acc")).unwrap_err();
//! assert_eq!(e.path.to_string(), "acc.cc.gain");
//! assert_eq!(e.to_string(), "invalid `acc.cc.gain` = -1: expected finite and >= 0");
//! ```

use std::borrow::Cow;
use std::fmt;
use std::ops::RangeInclusive;

/// One step of a [`FieldPath`]: a table key or an array index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PathSegment {
    /// A key of a table (a struct field), e.g. `headway_s`.
    Key(&'static str),
    /// An element of an array, e.g. the `2` of `offsets[2]`.
    Index(usize),
}

/// Where a field sits in nested parameters: keys and array indices from the outermost
/// table in, displayed as `comm.offsets[2]` (keys joined by `.`, indices in brackets).
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct FieldPath {
    segments: Vec<PathSegment>,
}

impl FieldPath {
    /// The path of `key`. A dotted key (`"comm.interval_steps"`) is split into its tables.
    pub fn new(key: &'static str) -> Self {
        Self {
            segments: key.split('.').map(PathSegment::Key).collect(),
        }
    }

    /// This path followed by the table key `key` (one level further in).
    #[must_use]
    pub fn key(mut self, key: &'static str) -> Self {
        self.segments.push(PathSegment::Key(key));
        self
    }

    /// This path followed by the array index `index`: `offsets` → `offsets[2]`.
    #[must_use]
    pub fn index(mut self, index: usize) -> Self {
        self.segments.push(PathSegment::Index(index));
        self
    }

    /// Prefixes the table `table`: `cc.gain` → `acc.cc.gain`.
    pub fn push_front(&mut self, table: &'static str) {
        self.segments.insert(0, PathSegment::Key(table));
    }

    /// Prefixes the array index `index`: `gain` → `[2].gain` (then a table in front of it
    /// gives `items[2].gain`).
    pub fn push_front_index(&mut self, index: usize) {
        self.segments.insert(0, PathSegment::Index(index));
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[PathSegment] {
        &self.segments
    }

    /// `true` if the path names no field (the parameters as a whole).
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }
}

impl From<&'static str> for FieldPath {
    fn from(key: &'static str) -> Self {
        Self::new(key)
    }
}

impl FromIterator<PathSegment> for FieldPath {
    fn from_iter<I: IntoIterator<Item = PathSegment>>(segments: I) -> Self {
        Self {
            segments: segments.into_iter().collect(),
        }
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.segments.iter().enumerate() {
            match s {
                PathSegment::Key(k) if i == 0 => f.write_str(k)?,
                PathSegment::Key(k) => write!(f, ".{k}")?,
                PathSegment::Index(j) => write!(f, "[{j}]")?,
            }
        }
        Ok(())
    }
}

/// A parameter outside its range: which field, the rejected value, what is accepted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid `{path}` = {value}: expected {expected}")]
pub struct FieldError {
    /// The field's path in the serialised parameters, e.g. `acc.headway_s`.
    pub path: FieldPath,
    /// The rejected value as text.
    pub value: String,
    /// What would have been accepted, e.g. `finite and > 0` (read after "expected").
    pub expected: Cow<'static, str>,
}

impl FieldError {
    /// The error of the field at `path` (a dotted key or a [`FieldPath`]) holding `value`.
    pub fn new(
        path: impl Into<FieldPath>,
        value: impl fmt::Display,
        expected: impl Into<Cow<'static, str>>,
    ) -> Self {
        Self {
            path: path.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error one table further out: `cc.gain` → `acc.cc.gain`.
    #[must_use]
    pub fn under(mut self, table: &'static str) -> Self {
        self.path.push_front(table);
        self
    }

    /// The same error as element `index` of an array: `gain` → `[2].gain`; follow with
    /// [`FieldError::under`] to name the array.
    #[must_use]
    pub fn under_index(mut self, index: usize) -> Self {
        self.path.push_front_index(index);
        self
    }
}

/// `Ok` if `ok`, else the error of `field` holding `value`.
pub fn ensure(
    ok: bool,
    field: &'static str,
    value: impl fmt::Display,
    expected: impl Into<Cow<'static, str>>,
) -> Result<(), FieldError> {
    if ok {
        Ok(())
    } else {
        Err(FieldError::new(field, value, expected))
    }
}

/// `Ok` if `value` is finite and > 0.
pub fn positive(field: &'static str, value: f64) -> Result<(), FieldError> {
    ensure(
        value.is_finite() && value > 0.0,
        field,
        value,
        "finite and > 0",
    )
}

/// `Ok` if `value` is finite and >= 0.
pub fn non_negative(field: &'static str, value: f64) -> Result<(), FieldError> {
    ensure(
        value.is_finite() && value >= 0.0,
        field,
        value,
        "finite and >= 0",
    )
}

/// `Ok` if `value` is finite.
pub fn finite(field: &'static str, value: f64) -> Result<(), FieldError> {
    ensure(value.is_finite(), field, value, "finite")
}

/// `Ok` if `value` is a probability in [0, 1].
pub fn probability(field: &'static str, value: f64) -> Result<(), FieldError> {
    ensure(
        (0.0..=1.0).contains(&value),
        field,
        value,
        "a probability in [0, 1]",
    )
}

/// `Ok` if `value` lies in `range` (a NaN never does); the message reads `lo..=hi`.
pub fn in_range<T: PartialOrd + fmt::Display>(
    field: &'static str,
    value: T,
    range: RangeInclusive<T>,
) -> Result<(), FieldError> {
    if range.contains(&value) {
        Ok(())
    } else {
        let expected = format!("{}..={}", range.start(), range.end());
        Err(FieldError::new(field, value, expected))
    }
}

/// `Ok` if `value` <= `max` (a NaN never is).
pub fn at_most<T: PartialOrd + fmt::Display>(
    field: &'static str,
    value: T,
    max: T,
) -> Result<(), FieldError> {
    if value <= max {
        Ok(())
    } else {
        let expected = format!("at most {max}");
        Err(FieldError::new(field, value, expected))
    }
}

/// `Ok` if `value` >= `min` (a NaN never is).
pub fn at_least<T: PartialOrd + fmt::Display>(
    field: &'static str,
    value: T,
    min: T,
) -> Result<(), FieldError> {
    if value >= min {
        Ok(())
    } else {
        let expected = format!("at least {min}");
        Err(FieldError::new(field, value, expected))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_display_keys_dotted_and_indices_bracketed() {
        assert_eq!(
            FieldPath::new("comm.offsets").index(2).to_string(),
            "comm.offsets[2]"
        );
        let e = FieldError::new("gain", 3, "x")
            .under_index(1)
            .under("items")
            .under("a");
        assert_eq!(e.path.to_string(), "a.items[1].gain");
        assert_eq!(
            e.path.segments(),
            &[
                PathSegment::Key("a"),
                PathSegment::Key("items"),
                PathSegment::Index(1),
                PathSegment::Key("gain")
            ]
        );
        let renamed: FieldPath = std::iter::once(PathSegment::Key("b"))
            .chain(e.path.segments()[1..].iter().copied())
            .collect();
        assert_eq!(renamed.to_string(), "b.items[1].gain");
        assert!(FieldPath::default().is_empty());
        assert_eq!(FieldPath::default().to_string(), "");
    }

    #[test]
    fn helpers_reject_out_of_range_and_non_finite_values() {
        assert!(positive("x", 1e-300).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(positive("x", bad).is_err(), "{bad}");
        }
        assert!(non_negative("x", 0.0).is_ok());
        assert!(non_negative("x", -0.1).is_err());
        assert!(non_negative("x", f64::NAN).is_err());
        assert!(finite("x", -1e300).is_ok());
        assert!(finite("x", f64::NEG_INFINITY).is_err());
        assert!(probability("x", 0.0).is_ok() && probability("x", 1.0).is_ok());
        assert!(probability("x", 1.5).is_err() && probability("x", f64::NAN).is_err());
        assert!(in_range("n", 3, 3..=12).is_ok());
        assert_eq!(
            in_range("n", 13, 3..=12).unwrap_err().to_string(),
            "invalid `n` = 13: expected 3..=12"
        );
        assert!(in_range("r", f64::NAN, 0.0..=1.0).is_err());
        assert_eq!(
            at_most("top", 7u64, 5).unwrap_err().to_string(),
            "invalid `top` = 7: expected at most 5"
        );
        assert!(at_most("top", 5u64, 5).is_ok());
        assert!(at_least("k", 0, 1).is_err() && at_least("k", 1, 1).is_ok());
        assert!(at_least("k", f64::NAN, 0.0).is_err());
    }

    #[test]
    fn the_message_names_the_full_path_value_and_range() {
        let e = positive("headway_s", -1.0).unwrap_err().under("acc");
        assert_eq!(
            e.to_string(),
            "invalid `acc.headway_s` = -1: expected finite and > 0"
        );
        let e = probability("loss", 1.5)
            .unwrap_err()
            .under("loss")
            .under("channel");
        assert_eq!(
            e.to_string(),
            "invalid `channel.loss.loss` = 1.5: expected a probability in [0, 1]"
        );
    }
}
