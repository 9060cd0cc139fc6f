//! The `rtbot` library: how the stack's processes are launched, for the `rtbot` binary
//! (`run`, `chaos`, `setup`) and the end-to-end tests.
#![warn(missing_docs)]

pub mod launch;
