//! The `rtbot` library: how the stack's processes are launched, for the `rtbot` binary
//! (`run`, `chaos`, `setup`) and the end-to-end tests, and the in-process closed loop of
//! the benchmarks and tests.
#![warn(missing_docs)]

pub mod closed_loop;
pub mod launch;
