//! The wire contract between the controller, the hardware side and the monitor.
//!
//! - [`wire`]: `#[repr(C)]` samples (command, state, telemetry), their header, flags,
//!   and the validation every receiver runs before using a sample.
//! - [`names`]: service names under a run prefix.
//! - [`scenario`]: the scenario file every process reads.
//! - [`ports`]: the iceoryx2 node, services and ports with the contract's settings.
//! - [`senders`]: per-publisher accounting; a publisher of bad samples gets ignored.
//! - [`ownership`]: one controller and one hardware side per run prefix.
//!
//! `docs/contract.md` describes the same contract for implementers in other languages.
#![warn(missing_docs)]

pub mod latency;
pub mod names;
pub mod ownership;
pub mod ports;
pub mod scenario;
pub mod senders;
pub mod wire;
