//! The host tools' error type: every variant names the file or input it concerns.
//!
//! Depends only on `std` and `goji-core` (the fuzz crate compiles it together with
//! [`super::images`], outside the simulator).

use std::fmt;
use std::path::{Path, PathBuf};

/// What can go wrong in the host tools.
#[derive(Debug)]
pub enum ToolError {
    /// Reading, writing or listing a file or folder failed.
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// An image could not be decoded or encoded.
    Image {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        message: String,
    },
    /// A dataset is unusable: missing mask, sizes that disagree, no frames, bad line file.
    Dataset {
        /// The file or folder at fault.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The detector rejected an input (geometry, weights blob, configuration).
    Core {
        /// The file or input concerned.
        path: PathBuf,
        /// The core's error.
        error: goji_core::Error,
    },
    /// A command-line option is out of range.
    Option(String),
    /// Some images of a batch failed (each was reported as it happened).
    Failed {
        /// How many failed.
        failed: usize,
        /// How many were given.
        total: usize,
    },
}

impl ToolError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        ToolError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub(crate) fn dataset(path: &Path, reason: impl Into<String>) -> Self {
        ToolError::Dataset {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    pub(crate) fn core(path: &Path, error: goji_core::Error) -> Self {
        ToolError::Core {
            path: path.to_path_buf(),
            error,
        }
    }
}

impl fmt::Display for ToolError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ToolError::Io { path, source } => write!(f, "{}: {source}", path.display()),
            ToolError::Image { path, message } => {
                write!(f, "{}: cannot decode image: {message}", path.display())
            }
            ToolError::Dataset { path, reason } => write!(f, "{}: {reason}", path.display()),
            ToolError::Core { path, error } => write!(f, "{}: {error}", path.display()),
            ToolError::Option(m) => write!(f, "bad option: {m}"),
            ToolError::Failed { failed, total } => {
                write!(
                    f,
                    "{failed} of {total} images failed (see the messages above)"
                )
            }
        }
    }
}

impl std::error::Error for ToolError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ToolError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
