//! The one error type of the library.
//!
//! Every fallible entry point returns [`Error`]; nothing in the library panics
//! on input. Variants carry enough to tell the caller what to fix.

use std::path::PathBuf;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A coordinate, delta or option was NaN or infinite.
    #[error("non-finite input: {0}")]
    NonFinite(&'static str),
    /// A numeric argument is outside its documented range.
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// Texel data whose size, stride or channel count does not fit.
    #[error("invalid texel data: {0}")]
    InvalidTexels(String),
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not a texture we can use.
    #[error("cannot decode {path}: {reason}")]
    Decode { path: PathBuf, reason: String },
    /// Vector shapes that cannot be turned into a tree.
    #[error("invalid vector texture: {0}")]
    InvalidShapes(String),
    /// The build was cancelled by the progress callback.
    #[error("tree build cancelled")]
    Cancelled,
}

/// Shorthand used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
