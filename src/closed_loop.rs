//! The controller and a simulated arm in one process (benchmarks, `rtbot plan`-style
//! replays and tests): the command a step's output asks of torque-controlled hardware.

use contract::scenario::ControllerSettings;
use contract::wire::CommandSample;
use controller::step::{Measured, Output};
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

/// The command the controller process sends for `out` in the scenario's `[controller]
/// mode` (torque or impedance, with its joint gains), answering `measured`: written
/// into a wire sample as the process does ([`Output::write_command`]) and decoded as a
/// driver does.
pub fn command<const N: usize>(out: &Output<N>, measured: &Measured<N>, c: &ControllerSettings) -> JointCommand<N> {
    let wire_mode = out.wire_mode(c.mode, false);
    let (kp, kd): ([f64; N], [f64; N]) = (std::array::from_fn(|i| c.kp[i]), std::array::from_fn(|i| c.kd[i]));
    let mut sample = CommandSample::default();
    out.write_command(&mut sample, wire_mode, (&kp, &kd), false, Some(measured));
    JointCommand::try_from(&sample).expect("the controller writes only known modes")
}
