//! rtbot's streams across machines, over Zenoh (`rtbot bridge`; `docs/distributed.md`).
//!
//! iceoryx2 ends at the machine's edge. A bridge forwards chosen iceoryx2 services of one
//! run prefix to the Zenoh key expressions of the same names, `rtbot/<prefix>/<service>`,
//! and back, sample bytes unchanged; what arrives is checked (size, header, one sender per
//! stream) before it is published into the local iceoryx2. On one machine nothing
//! changes: without a bridge no Zenoh code runs.
//!
//! - [`services`]: the services, their keys, the per-direction lists and the role presets.
//! - [`bridge`]: the running bridge ([`Bridge::start`]), its threads and the checks.
//! - [`operator`]: a remote operator request, confirmed from telemetry.
//! - `export`: the exports, as tasks on Zenoh's runtime (commands, states) or threads.
//! - [`owner`]: one sender per imported command or state stream.
//! - [`netconf`]: the Zenoh configuration: endpoints, mutual TLS, access control.
//! - [`certs`]: a CA and per-machine certificates (for tests and labs).
//! - [`refusals`]: refused peers (TLS, access control) counted and logged.
//! - [`runtime`]: Zenoh's runtimes in a bridge process (one worker).
//! - [`stats`]: counters and latency histograms.
//! - [`report`]: `bridge.json`, typed.
#![warn(missing_docs)]

pub mod bridge;
pub mod certs;
mod export;
pub mod netconf;
pub mod operator;
pub mod owner;
pub mod refusals;
pub mod report;
pub mod runtime;
pub mod services;
pub mod stats;

pub use bridge::{Bridge, BridgeError, Options};
pub use netconf::{Access, NetConfig, TlsFiles};
pub use services::{Directions, Role, Service};
