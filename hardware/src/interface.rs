//! The interface a hardware side implements, with the lifecycle real drivers have
//! (as ros2_control's hardware components: configure, activate, read, write,
//! deactivate, and an error state with a way back).
//!
//! A driver implements [`Hardware`]; [`crate::runner`] owns everything else: the
//! iceoryx2 ports, the clock mode, the command watchdog and safe stop, and the
//! validation of every command before `write` sees it.

use crate::command::JointCommand;
use contract::scenario::Scenario;
use contract::wire::{Reject, mode};
use glam::DVec3;
use robot::{JVec, Model};

/// A failure of the hardware itself (a bus error, a fault of the drive, a diverging simulation).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{hardware}: {message}")]
pub struct HardwareError {
    /// Which hardware.
    pub hardware: &'static str,
    /// What happened.
    pub message: String,
}

/// What kind of command a hardware side takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interface {
    /// Joint torques (`TORQUE` and `IMPEDANCE` commands).
    Torque,
    /// Joint positions and velocities (`POSITION` commands).
    Position,
}

impl Interface {
    /// The wire code announced in every state (`StateSample::control_mode`).
    pub fn wire(self) -> u32 {
        match self {
            Interface::Torque => mode::TORQUE,
            Interface::Position => mode::POSITION,
        }
    }
}

/// One measurement of the hardware.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reading<const N: usize> {
    /// Joint positions (rad).
    pub q: JVec<N>,
    /// Joint velocities (rad/s).
    pub qd: JVec<N>,
    /// Torque applied in the last period (N m).
    pub tau_applied: JVec<N>,
    /// Wrench the end effector exerts on the environment `[f; m]` (N, N m; base frame).
    pub wrench: [f64; 6],
    /// End-effector position (m).
    pub ee_position: DVec3,
    /// The end effector touches the environment.
    pub contact: bool,
    /// A command was limited (torque, rate, speed) in the last period.
    pub saturated: bool,
    /// The hardware's own time (s).
    pub time_s: f64,
    /// How long before the time the runner advanced the hardware to the measurement was
    /// taken (s): a transport delay of the measurement, 0 for none. The state's
    /// `measured_at_ns` is that time minus this.
    pub age_s: f64,
}

/// A hardware side: a simulator or a driver for a real arm.
pub trait Hardware<const N: usize> {
    /// Name for messages.
    fn name(&self) -> &'static str;
    /// The command interface it takes; announced in every state, and the controller
    /// sends that kind of command.
    fn interface(&self) -> Interface;
    /// Set up (open the bus, load parameters). Called once before `activate`.
    fn configure(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
    /// Enable the drives. After this, `write`/`step`/`read` run every period.
    fn activate(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
    /// Take a command that passed the contract's validation. `Err` refuses it (counted;
    /// the previous command stays in force).
    fn write(&mut self, cmd: &JointCommand<N>, period_s: f64) -> Result<(), Reject>;
    /// Brakes on: hold the position until the next `write`.
    fn hold(&mut self);
    /// Advance one period of `period_s` (a simulator integrates; a driver exchanges
    /// with its bus).
    fn step(&mut self, period_s: f64) -> Result<(), HardwareError>;
    /// The newest measurement.
    fn read(&mut self) -> Reading<N>;
    /// Disable the drives (brakes on) at the end.
    fn deactivate(&mut self) {}
    /// Leave the error state after a `step` failure; `Err` if it cannot.
    fn recover(&mut self) -> Result<(), HardwareError> {
        Ok(())
    }
}

/// Builds a hardware side for a model; the runner does everything else.
pub trait HardwareFactory {
    /// Build it at the start configuration `q0` (rad).
    fn build<const N: usize>(&self, model: Model<N>, scenario: &Scenario, q0: JVec<N>) -> impl Hardware<N>;
}
