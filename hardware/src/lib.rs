//! The one hardware boundary of the stack, as ros2_control's `hardware_interface`:
//!
//! - [`interface`]: the [`Hardware`] trait a driver implements (configure, activate,
//!   write, step, read, deactivate, recover) and its [`HardwareFactory`];
//! - [`command`]: the typed [`JointCommand`] a driver's `write` receives, decoded
//!   from the wire only after validation;
//! - [`gate`]: the validation of every received command (header, ranges, release
//!   time, publishers of bad commands ignored);
//! - [`supervision`]: waiting, the command watchdog, safe stop, faults;
//! - [`runner`]: the generic process around any [`Hardware`] ([`HardwareNode`]:
//!   ports, clock modes, the state it publishes, `hardware.json`).
//!
//! The simulators live in `hardware-sim/`; a driver for a real arm is a [`Hardware`]
//! implementation and a factory. `docs/drivers.md` has the walk-through.
#![warn(missing_docs)]

pub mod command;
pub mod gate;
pub mod interface;
pub mod runner;
pub mod supervision;

pub use command::{CommandMode, JointCommand};
pub use interface::{Hardware, HardwareError, HardwareFactory, Interface, Reading};
pub use runner::{HardwareArgs, HardwareNode, run_hardware};
