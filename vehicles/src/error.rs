//! Parameter validation errors.

/// A parameter outside its allowed range. Names the field so a user can fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
#[error("invalid parameter `{field}` = {value}: {expected}")]
pub struct ParamError {
    /// Dotted field path, e.g. `acc.headway_s`.
    pub field: &'static str,
    /// The rejected value.
    pub value: f64,
    /// What would have been accepted, e.g. "must be finite and > 0".
    pub expected: &'static str,
}

/// Checks `value` is finite and strictly positive.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value,
            expected: "must be finite and > 0",
        })
    }
}

/// Checks `value` is finite and not negative.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value,
            expected: "must be finite and >= 0",
        })
    }
}

/// Checks `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value,
            expected: "must be finite",
        })
    }
}
