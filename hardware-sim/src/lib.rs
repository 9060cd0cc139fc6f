//! The simulated hardware.
//!
//! [`hardware`] is the interface every hardware side implements; [`plant`] is the
//! simulator's pure physics (`Plant::step`) and [`position`] a position-controlled arm;
//! [`node`] is the generic process around any of them:
//! iceoryx2 ports, the clock (its own or the controller's), the command watchdog, and
//! the validation of every command before it is applied.

pub mod hardware;
pub mod node;
pub mod plant;
pub mod position;

pub use hardware::{Hardware, HardwareError, Reading};
pub use node::{HardwareArgs, HardwareFactory, PositionFactory, SimFactory, run, run_hardware};
