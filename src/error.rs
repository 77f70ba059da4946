//! Errors at the library boundary.
//!
//! Every error names what went wrong, where (file, and line:column for scene files) and
//! what was expected, so the CLI can print it as one clear line.

use std::path::PathBuf;

/// Result alias used throughout mappa.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// What can go wrong in mappa.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No GPU adapter (not even a software one) could be found.
    #[error(
        "no GPU adapter found ({details}).\n\
         mappa needs a Vulkan, Metal, DX12 or GL driver; without a GPU, install Mesa's software \
         Vulkan driver (Debian/Ubuntu: `apt-get install mesa-vulkan-drivers`)"
    )]
    NoAdapter {
        /// What the adapter search reported.
        details: String,
    },
    /// The adapter asked for with `--adapter` / `MAPPA_ADAPTER` does not exist.
    #[error("no adapter matches {wanted:?}; available adapters: {available}")]
    AdapterNotFound {
        /// The requested name (substring, case-insensitive).
        wanted: String,
        /// Names of the adapters that do exist.
        available: String,
    },
    /// The device could not be created or was lost.
    #[error("GPU device error: {0}")]
    Device(String),
    /// wgpu reported validation errors.
    #[error("wgpu validation error(s):\n{0}")]
    Validation(String),
    /// A scene file is malformed or inconsistent.
    #[error("{}:{line}:{column}: {message}", shown(file))]
    Scene {
        /// The scene file.
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// An asset (image, mesh) is missing, unreadable or corrupt.
    #[error("{}: {message}", shown(path))]
    Asset {
        /// The asset file.
        path: PathBuf,
        /// What was wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", shown(path))]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A parameter is out of range (sizes, counts, names).
    #[error("{0}")]
    InvalidArgument(String),
    /// The viewer could not open or drive its window.
    #[error("window: {0}")]
    Window(String),
}

/// A path as printed in messages: control and direction-override characters escaped.
fn shown(path: &std::path::Path) -> String {
    crate::assets::escape_for_message(&path.display().to_string())
}

impl Error {
    /// Builds an [`Error::Asset`].
    pub fn asset(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Asset {
            path: path.into(),
            message: message.into(),
        }
    }

    /// Builds an [`Error::Io`].
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// The process exit code the CLI uses for this error: 2 when no GPU adapter exists
    /// (an environment problem), 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::NoAdapter { .. } | Error::AdapterNotFound { .. } => 2,
            _ => 1,
        }
    }
}
