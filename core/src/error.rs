//! The one error type of the detector.

use core::fmt;

/// Why a call into the detector could not give a result.
///
/// Small and `Copy` so a firmware can log it without formatting machinery.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Error {
    /// Width or height is zero, too small for the pipeline, or beyond the
    /// workspace's capacity.
    BadGeometry { width: usize, height: usize },
    /// The row stride is shorter than one row of pixels.
    BadStride { stride: usize, min: usize },
    /// A caller-provided buffer is shorter than the geometry needs.
    BufferTooSmall { needed: usize, got: usize },
    /// Two inputs that must share a geometry do not.
    GeometryMismatch,
    /// A configuration value is out of its documented range.
    BadConfig(&'static str),
    /// A mask has more provisional regions than the labeller's fixed table.
    TooManyRegions { capacity: usize },
    /// The weights blob failed validation.
    Weights(WeightsError),
}

/// What is wrong with a weights blob.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightsError {
    /// Fewer bytes than the header or the declared payload needs.
    Truncated { needed: usize, got: usize },
    /// The first four bytes are not the format's magic.
    BadMagic,
    /// A version this build cannot read.
    UnsupportedVersion(u16),
    /// Layer sizes other than 27-27-1.
    BadShape,
    /// A fixed-point shift outside the supported range.
    BadScale,
    /// The stored checksum does not match the payload.
    BadChecksum { stored: u32, computed: u32 },
    /// Bytes after the declared end of the blob.
    TrailingBytes,
    /// A reserved header field is not zero (a newer writer's extension).
    ReservedNotZero,
    /// A float weight cannot be quantised (NaN, infinite or too large).
    NotQuantisable,
    /// A version-2 input mode this build does not know.
    BadInputMode(u8),
}

impl From<WeightsError> for Error {
    fn from(e: WeightsError) -> Self {
        Error::Weights(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::BadGeometry { width, height } => {
                write!(f, "unsupported frame geometry {width}x{height}")
            }
            Error::BadStride { stride, min } => {
                write!(f, "row stride {stride} is shorter than a row ({min} bytes)")
            }
            Error::BufferTooSmall { needed, got } => {
                write!(f, "buffer too small: need {needed} bytes, got {got}")
            }
            Error::GeometryMismatch => write!(f, "inputs have different geometries"),
            Error::BadConfig(what) => write!(f, "bad configuration: {what}"),
            Error::TooManyRegions { capacity } => {
                write!(f, "mask has more than {capacity} provisional regions")
            }
            Error::Weights(e) => write!(f, "weights blob: {e}"),
        }
    }
}

impl fmt::Display for WeightsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WeightsError::Truncated { needed, got } => {
                write!(f, "truncated: need {needed} bytes, got {got}")
            }
            WeightsError::BadMagic => write!(f, "not a goji weights blob (bad magic)"),
            WeightsError::UnsupportedVersion(v) => write!(f, "unsupported version {v}"),
            WeightsError::BadShape => write!(f, "layer sizes are not 27-27-1"),
            WeightsError::BadScale => write!(f, "fixed-point scale out of range"),
            WeightsError::BadChecksum { stored, computed } => {
                write!(
                    f,
                    "checksum mismatch: stored {stored:#010x}, computed {computed:#010x}"
                )
            }
            WeightsError::TrailingBytes => write!(f, "trailing bytes after the blob"),
            WeightsError::ReservedNotZero => write!(f, "reserved header field is not zero"),
            WeightsError::NotQuantisable => {
                write!(f, "a weight is NaN, infinite or too large to quantise")
            }
            WeightsError::BadInputMode(m) => {
                write!(
                    f,
                    "unknown input mode {m} (0 = raw, 1 = gain-normalised, 2 = affine-normalised)"
                )
            }
        }
    }
}

impl core::error::Error for Error {}
impl core::error::Error for WeightsError {}
