//! The rtbot monitor: subscribes to the controller's telemetry, the hardware's states
//! and the controller's commands of one run prefix, shows a live view, and at the end
//! writes the run report into the run folder.
//!
//! It never slows the loop down: it runs at normal priority, unpinned unless asked,
//! and blocks between drains; what it misses (sequence gaps) is counted and reported.
//!
//! - [`aggregate`]: the pure [`Aggregator`] (histograms, continuity, misses, stats).
//! - [`check`]: validation against the scenario's robot, for any joint count.
//! - [`report`]: `report.json` (keys documented there), `report.md`, `.hgrm` files.
//! - [`hdr`]: HdrHistogram interval logs (`.hlog`) and percentile distributions.
//! - [`peers`]: who sends bad samples, named; a run of them gets a publisher ignored.
//! - [`record`]: `samples.csv` and `states.csv`.
//! - [`mcap`]: `run.mcap` and the live Foxglove WebSocket view (the Foxglove SDK).
//! - [`view`]: the live terminal view (ratatui) and the one-line status.
//! - [`node`]: the process: [`MonitorArgs`] and [`run`].
//!
//! Files of a run folder: `report.json`, `report.md`, `<latency>.hgrm`,
//! `<latency>.hlog` for `wake`, `compute`, `command_delivery`, `round_trip`,
//! `state_age`, and `samples.csv`, `states.csv`, `run.mcap`.
#![warn(missing_docs)]

pub mod aggregate;
pub mod check;
mod error;
pub mod hdr;
pub mod mcap;
pub mod node;
pub mod peers;
pub mod record;
pub mod report;
pub mod sinks;
pub mod verdict;
pub mod view;

pub use aggregate::{Aggregator, LatencyKind, LatencySummary};
pub use check::{ModelCheck, SampleCheck, checker_for_chain};
pub use error::MonitorError;
pub use node::{MonitorArgs, run};
pub use report::{Report, RunMeta, Verdict, verdict};
pub use verdict::{Judgement, VerdictRules};
pub use view::ViewMode;
