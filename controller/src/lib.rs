//! The fixed-rate controller.
//!
//! [`step`] holds the pure algorithm (`Controller::step`: trajectory, CLIK, RNEA
//! feed-forward, PD); [`setup`] builds it from a scenario and runs the preflight
//! check; [`node`] is the thin real-time shell: absolute-time scheduling on
//! CLOCK_MONOTONIC, iceoryx2 ports, latency histograms, telemetry.
#![warn(missing_docs)]

pub mod node;
pub mod setup;
pub mod step;
pub mod timescale;

pub use node::{ControllerArgs, run};
