//! The fixed-rate controller.
//!
//! [`step`] holds the pure algorithm (`Controller::step`: the [`supervisor`]'s run
//! phases and reference, then the scenario's control [`law`]); [`setup`] builds it from a scenario and runs the preflight
//! check; [`node`] is the thin real-time shell: absolute-time scheduling on
//! CLOCK_MONOTONIC, iceoryx2 ports, latency histograms, telemetry.
#![warn(missing_docs)]

pub mod joint_move;
pub mod law;
pub mod node;
pub mod replay;
pub mod setup;
pub mod step;
pub mod supervisor;
pub mod timescale;

pub use node::{ControllerArgs, run};
