//! The typed command a driver's [`crate::Hardware::write`] receives: decoded from the
//! wire's [`CommandSample`] once, after the sample passed validation.

use contract::wire::{CommandFlags, CommandSample, Reject, mode};
use robot::JVec;
use robot::dynamics::Wrench;

/// What the hardware is asked to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandMode {
    /// Hold still: brakes on (hold the position with damping).
    Hold,
    /// Apply `tau_ff + tau_fb`.
    Torque,
    /// Apply `tau_ff + kp (q_d - q) + kd (qd_d - qd)`, evaluated by the hardware at its
    /// own rate with its newest measurement.
    Impedance,
    /// Track `q_d`, `qd_d` with the hardware's own servo; torques are not applied.
    Position,
}

impl CommandMode {
    /// Decode the wire's `mode` code.
    pub fn from_wire(code: u32) -> Result<Self, Reject> {
        match code {
            mode::HOLD => Ok(CommandMode::Hold),
            mode::TORQUE => Ok(CommandMode::Torque),
            mode::IMPEDANCE => Ok(CommandMode::Impedance),
            mode::POSITION => Ok(CommandMode::Position),
            other => Err(Reject::UnknownCode(other)),
        }
    }

    /// The wire's `mode` code.
    pub fn wire(self) -> u32 {
        match self {
            CommandMode::Hold => mode::HOLD,
            CommandMode::Torque => mode::TORQUE,
            CommandMode::Impedance => mode::IMPEDANCE,
            CommandMode::Position => mode::POSITION,
        }
    }
}

/// A validated command (rad, rad/s, rad/s^2, N m, N m/rad, N m s/rad, N; times in
/// CLOCK_MONOTONIC ns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointCommand<const N: usize> {
    /// What to do.
    pub mode: CommandMode,
    /// Leave a safe stop and follow commands again.
    pub resume: bool,
    /// The controller ends the run (with `Hold`: hold without tripping the watchdog).
    pub final_sample: bool,
    /// Desired positions (rad).
    pub q_d: JVec<N>,
    /// Desired velocities (rad/s).
    pub qd_d: JVec<N>,
    /// Desired accelerations (rad/s^2).
    pub qdd_d: JVec<N>,
    /// Feed-forward torque (N m).
    pub tau_ff: JVec<N>,
    /// The controller's PD torque (N m).
    pub tau_fb: JVec<N>,
    /// Stiffness for `Impedance` (N m/rad).
    pub kp: JVec<N>,
    /// Damping for `Impedance` (N m s/rad).
    pub kd: JVec<N>,
    /// The wrench the feed-forward expects the end effector to exert (N, N m; base frame).
    pub wrench_ff: Wrench,
    /// The tick's scheduled release (ns).
    pub release_time_ns: u64,
    /// When the command was published (ns).
    pub publish_ns: u64,
    /// The controller tick.
    pub tick: u64,
    /// The sender's sequence number.
    pub sequence: u64,
}

impl<const N: usize> JointCommand<N> {
    /// A `Hold` command (everything else zero).
    pub fn hold() -> Self {
        let z = JVec::<N>::zeros();
        JointCommand {
            mode: CommandMode::Hold,
            resume: false,
            final_sample: false,
            q_d: z,
            qd_d: z,
            qdd_d: z,
            tau_ff: z,
            tau_fb: z,
            kp: z,
            kd: z,
            wrench_ff: Wrench::ZERO,
            release_time_ns: 0,
            publish_ns: 0,
            tick: 0,
            sequence: 0,
        }
    }

    /// A `Torque` command following `q_d`, `qd_d` with `tau_ff + tau_fb` (rad, rad/s, N m).
    pub fn torque(q_d: JVec<N>, qd_d: JVec<N>, tau_ff: JVec<N>, tau_fb: JVec<N>) -> Self {
        JointCommand { mode: CommandMode::Torque, q_d, qd_d, tau_ff, tau_fb, ..Self::hold() }
    }

    /// `tau_ff + tau_fb` (N m).
    pub fn total_torque(&self) -> JVec<N> {
        self.tau_ff + self.tau_fb
    }
}

impl<const N: usize> TryFrom<&CommandSample> for JointCommand<N> {
    type Error = Reject;
    /// Decode a sample that passed [`CommandSample::validate`].
    fn try_from(c: &CommandSample) -> Result<Self, Reject> {
        let v = |a: &[f64]| JVec::<N>::from_fn(|i, _| a[i]);
        Ok(JointCommand {
            mode: CommandMode::from_wire(c.mode)?,
            resume: c.flags.contains(CommandFlags::RESUME),
            final_sample: c.flags.contains(CommandFlags::FINAL),
            q_d: v(&c.q_d),
            qd_d: v(&c.qd_d),
            qdd_d: v(&c.qdd_d),
            tau_ff: v(&c.tau_ff),
            tau_fb: v(&c.tau_fb),
            kp: v(&c.kp),
            kd: v(&c.kd),
            wrench_ff: Wrench::from_array(c.wrench_ff),
            release_time_ns: c.release_time_ns,
            publish_ns: c.header.publish_time_ns,
            tick: c.header.tick,
            sequence: c.header.sequence,
        })
    }
}
