//! Errors of the simulator and its host tools: one enum, readable messages, no panics on bad specs.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong when building a garden, rendering or exporting a dataset.
#[derive(Debug)]
pub enum SimError {
    /// A spec field is out of its allowed range (or NaN / infinite).
    InvalidSpec {
        /// Which field, e.g. `row_spacing`.
        field: &'static str,
        /// Why it was rejected, with the allowed range.
        reason: String,
    },
    /// Reading or writing a file failed.
    Io {
        /// The file or folder involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Encoding or decoding an image failed.
    Image {
        /// The file involved (empty for in-memory round trips).
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
    /// Serialising JSON failed.
    Json(String),
}

impl SimError {
    /// Shorthand for an [`SimError::InvalidSpec`].
    pub fn spec(field: &'static str, reason: impl Into<String>) -> Self {
        SimError::InvalidSpec {
            field,
            reason: reason.into(),
        }
    }
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::InvalidSpec { field, reason } => write!(f, "invalid spec: {field}: {reason}"),
            SimError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            SimError::Image { path, message } => write!(f, "{}: image: {message}", path.display()),
            SimError::Json(m) => write!(f, "json: {m}"),
        }
    }
}

impl std::error::Error for SimError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SimError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Checks that `value` is finite and inside `[lo, hi]`; the error names the field and the range.
pub(crate) fn check_range(
    field: &'static str,
    value: f32,
    lo: f32,
    hi: f32,
) -> Result<(), SimError> {
    if !value.is_finite() {
        return Err(SimError::spec(
            field,
            format!("must be a finite number, got {value}"),
        ));
    }
    if value < lo || value > hi {
        return Err(SimError::spec(
            field,
            format!("must be in [{lo}, {hi}], got {value}"),
        ));
    }
    Ok(())
}
