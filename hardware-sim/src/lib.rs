//! The simulated hardware.
//!
//! [`plant`] is the pure physics (`Plant::step`); [`node`] is the process around it:
//! iceoryx2 ports, the clock (its own or the controller's), the command watchdog, and
//! the validation of every command before it is applied.

pub mod node;
pub mod plant;

pub use node::{HardwareArgs, run};
