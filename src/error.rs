//! Typed errors. Every variant carries the values a user needs to act on it.

use std::path::PathBuf;

/// Everything that can go wrong in `slap`. Outcomes of planning that are not failures of
/// the program (an iteration limit, no collision-free candidate) are statuses on the plan,
/// not errors.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scenario file is malformed or inconsistent.
    #[error("{}: `{key}`: {message}", file.display())]
    Scenario {
        /// The scenario file.
        file: PathBuf,
        /// The offending key, dotted (`belief.initial[1].std`), or `<file>` for syntax errors.
        key: String,
        /// What is wrong with it.
        message: String,
    },
    /// The goal cannot be reached within the horizon under saturation.
    #[error(
        "goal unreachable: it is {distance:.4} m away but at most {reach:.4} m can be covered \
         in K = {horizon} steps of dt = {dt} s at {max_speed} m/s"
    )]
    GoalUnreachable {
        /// Planar distance from the MAP estimate to the goal (m).
        distance: f64,
        /// `K·dt·v_max` (m).
        reach: f64,
        /// Horizon `K`.
        horizon: usize,
        /// Time step (s).
        dt: f64,
        /// Largest planar speed under saturation (m/s).
        max_speed: f64,
    },
    /// Inputs to a library call that do not fit together (sizes, signs, finiteness).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// A NaN or infinity appeared in a computed quantity.
    #[error("numerical failure: {quantity} is not finite ({value}) at step {step}")]
    NonFinite {
        /// Which quantity (`"planned cost"`, `"particle weight"`, …).
        quantity: String,
        /// Closed-loop step (or horizon step) where it appeared.
        step: usize,
        /// The offending value.
        value: f64,
    },
    /// A map or world file that cannot be imported (`slap import`, `[world]`).
    #[error(transparent)]
    Import(#[from] ImportError),
    /// Degenerate obstacle geometry.
    #[error(transparent)]
    Geometry(#[from] crate::geometry::GeometryError),
    /// The optimiser itself failed (not merely stopped early).
    #[error("solver failure: {0}")]
    Solver(String),
    /// An output directory already holds files the command would write (from an earlier
    /// run); nothing was written or run.
    #[error("{}: already holds `{file}` from an earlier run; {hint}", dir.display())]
    OutputExists {
        /// The output directory.
        dir: PathBuf,
        /// The first file found that the command would overwrite.
        file: String,
        /// What to pass instead (`--force`, `--resume`).
        hint: String,
    },
    /// An output path that cannot hold the results (a file where a directory is needed, a
    /// directory where a file is needed); refused before any work, nothing was written.
    #[error("{}: {message}", path.display())]
    OutputPath {
        /// The offending path.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}{source}", path_prefix(path))]
    Io {
        /// The file or directory (empty when the error came without one, through `?` on a
        /// plain [`std::io::Error`]).
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// `"path: "`, or nothing for an empty path.
fn path_prefix(path: &std::path::Path) -> String {
    if path.as_os_str().is_empty() {
        String::new()
    } else {
        format!("{}: ", path.display())
    }
}

/// A plain I/O error (no path known): `?` on `std::fs` calls in a function returning
/// [`Result`].
impl From<std::io::Error> for Error {
    fn from(source: std::io::Error) -> Self {
        Error::Io {
            path: PathBuf::new(),
            source,
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A map or world file that cannot be imported (`slap::import`). Defined here, with
/// [`Error`], so that the error type depends on no module above it.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file cannot be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file is malformed or inconsistent; `at` names the key, line or element.
    #[error("{}: {at}: {message}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Where: `line 3`, `` `resolution` ``, `model 'box_2' <box><size>`, `header`, …
        at: String,
        /// What is wrong.
        message: String,
    },
}

impl ImportError {
    pub(crate) fn invalid(
        file: &std::path::Path,
        at: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            file: file.to_path_buf(),
            at: at.into(),
            message: message.into(),
        }
    }
}
