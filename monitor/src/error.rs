//! Typed errors of the monitor library.

use std::path::PathBuf;

/// Why the monitor could not do something.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// The run folder already holds a report: runs are never overwritten.
    #[error("{} already exists: the monitor never overwrites a run's report; use a fresh --run-dir", .0.display())]
    ReportExists(PathBuf),
    /// A file the monitor writes already exists in the run folder.
    #[error("{} already exists: the monitor never overwrites a run's files; use a fresh --run-dir", .0.display())]
    FileExists(PathBuf),
    /// Reading or writing a file failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A histogram could not be created (bad bounds).
    #[error("cannot create a histogram: {0}")]
    Histogram(#[from] hdrhistogram::CreationError),
    /// A histogram could not be serialised into an interval log.
    #[error("{}: cannot write an interval histogram: {message}", path.display())]
    IntervalLog {
        /// The `.hlog` file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The report could not be encoded as JSON.
    #[error("cannot encode the report as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The scenario's robot has a joint count the contract cannot carry.
    #[error("the robot has {dof} joints; the wire contract carries at most {max}")]
    TooManyJoints {
        /// The robot's joint count.
        dof: usize,
        /// [`contract::wire::MAX_JOINTS`].
        max: usize,
    },
    /// The scenario's robot could not be fixed to a joint count.
    #[error(transparent)]
    Dof(#[from] robot::DofMismatch),
    /// An option is out of its range.
    #[error("{0}")]
    BadOption(String),
}

impl MonitorError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MonitorError::Io { path: path.into(), error: source }
    }
}
