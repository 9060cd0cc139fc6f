//! The simulated hardware sides, behind the one hardware boundary (`hardware` crate):
//!
//! - [`plant`]: the simulated torque-controlled arm (`Plant::step`, pure) and its factory;
//! - [`position`]: a position-controlled arm (first-order servo) and its factory;
//! - [`registry`]: every hardware kind the launcher, the command line and the tests know.
#![warn(missing_docs)]

pub mod plant;
pub mod position;
pub mod registry;

pub use hardware::{Hardware, HardwareArgs, HardwareError, HardwareFactory, Reading, run_hardware};
pub use plant::SimFactory;
pub use position::PositionFactory;

/// Run the simulator process (`rtbot hardware-sim`).
pub fn run(args: HardwareArgs) -> anyhow::Result<std::process::ExitCode> {
    run_hardware(args, SimFactory)
}
