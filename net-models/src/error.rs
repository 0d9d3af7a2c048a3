//! Errors of the channel-model parameters.

/// A channel parameter outside its range. The error names the field, prefixed by its
/// model (e.g. `gilbert_elliott.p_bad_to_good`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChannelError {
    /// A field outside its range.
    #[error("invalid `{field}` = {value}: expected {expected}")]
    Invalid {
        /// Field path, `model.field`.
        field: &'static str,
        /// The rejected value as text.
        value: String,
        /// What is accepted.
        expected: &'static str,
    },
}

/// `Ok` if `v` is a probability in [0, 1].
pub(crate) fn probability(field: &'static str, v: f64) -> Result<(), ChannelError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(ChannelError::Invalid {
            field,
            value: v.to_string(),
            expected: "a probability in [0, 1]",
        })
    }
}

/// `Ok` if `v` is finite and > 0.
pub(crate) fn positive(field: &'static str, v: f64) -> Result<(), ChannelError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ChannelError::Invalid {
            field,
            value: v.to_string(),
            expected: "finite and > 0",
        })
    }
}
