//! The controller and a simulated arm in one process (benchmarks, `rtbot plan`-style
//! replays and tests): the command a step's output asks of torque-controlled hardware.

use controller::step::Output;
use hardware::JointCommand;

/// The command of `out` for torque-controlled hardware: the brakes in a hold, else its
/// torques (`tau_ff + tau_fb` about `q_d`, `qd_d`), with its resume request.
#[inline]
pub fn torque_command<const N: usize>(out: &Output<N>) -> JointCommand<N> {
    let mut cmd =
        if out.hold { JointCommand::hold() } else { JointCommand::torque(out.q_d, out.qd_d, out.tau_ff, out.tau_fb) };
    cmd.resume = out.resume;
    cmd
}
