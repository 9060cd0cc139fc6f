//! The samples (contract version 2). Every type is `#[repr(C)]`, plain old data, and
//! named `rtbot.<Type>.v2` for iceoryx2, which refuses to connect peers whose type
//! name, size or alignment differ.

use super::flags::{CommandFlags, Status, TelemetryFlags};
use iceoryx2::prelude::ZeroCopySend;

/// Header of every sample (56 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.Header.v2")]
pub struct Header {
    /// [`super::MAGIC`].
    pub magic: u32,
    /// [`super::CONTRACT_VERSION`].
    pub contract_version: u16,
    /// One of [`super::kind`].
    pub kind: u16,
    /// [`robot::Model::hash`] of the robot the sender computes with.
    pub model_hash: u64,
    /// Random id of the sending process, new at every start.
    pub sender_id: u64,
    /// Per-sender counter, +1 per sample, from 1.
    pub sequence: u64,
    /// The controller tick this sample belongs to or answers.
    pub tick: u64,
    /// When it was published (ns, CLOCK_MONOTONIC).
    pub publish_time_ns: u64,
    /// Joints used in the arrays.
    pub n_joints: u32,
    /// Zero.
    pub reserved: u32,
}

/// Real-time settings a process got, carried in its samples for reports (24 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.ProcessInfo.v2")]
pub struct ProcessInfo {
    /// Process id.
    pub pid: u32,
    /// Pinned core, or -1.
    pub core: i32,
    /// 0 = SCHED_OTHER, 1 = SCHED_FIFO.
    pub sched_policy: u32,
    /// SCHED_FIFO priority (0 for SCHED_OTHER).
    pub sched_priority: i32,
    /// 1 when mlockall succeeded.
    pub memory_locked: u32,
    /// 1 while /dev/cpu_dma_latency is held at 0.
    pub dma_latency_held: u32,
}

impl ProcessInfo {
    /// This process's settings as `rtsys::setup` granted them.
    pub fn from_granted(g: &rtsys::setup::RtGranted) -> Self {
        ProcessInfo {
            pid: std::process::id(),
            core: g.core.map_or(-1, |c| c as i32),
            sched_policy: g.policy_code(),
            sched_priority: g.fifo_priority.unwrap_or(0),
            memory_locked: u32::from(g.memory_locked),
            dma_latency_held: u32::from(g.dma_latency.is_some()),
        }
    }
}

/// Controller to hardware, once per tick.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.CommandSample.v2")]
pub struct CommandSample {
    /// Header (`kind::COMMAND`).
    pub header: Header,
    /// One of [`super::mode`].
    pub mode: u32,
    /// [`CommandFlags`].
    pub flags: CommandFlags,
    /// Scheduled release of the tick (ns).
    pub release_time_ns: u64,
    /// The command must be published by this time (ns).
    pub deadline_ns: u64,
    /// Sequence of the state sample this command was computed from (0: none).
    pub answers_state_sequence: u64,
    /// That state's publish time (ns).
    pub answers_state_publish_ns: u64,
    /// Desired joint positions (rad).
    pub q_d: [f64; super::MAX_JOINTS],
    /// Desired joint velocities (rad/s).
    pub qd_d: [f64; super::MAX_JOINTS],
    /// Desired joint accelerations (rad/s^2).
    pub qdd_d: [f64; super::MAX_JOINTS],
    /// The law's feed-forward torque (N m); in `IMPEDANCE` mode its whole torque at the
    /// answered state less the joint PD there (`docs/contract.md`).
    pub tau_ff: [f64; super::MAX_JOINTS],
    /// The law's feedback torque on the measured state (N m); applied in `TORQUE` mode;
    /// in `IMPEDANCE` the joint PD at the answered state, not applied.
    pub tau_fb: [f64; super::MAX_JOINTS],
    /// Proportional gains (N m/rad); used in `IMPEDANCE` mode.
    pub kp: [f64; super::MAX_JOINTS],
    /// Derivative gains (N m s/rad); used in `IMPEDANCE` mode.
    pub kd: [f64; super::MAX_JOINTS],
    /// The wrench the feed-forward expects the end effector to exert (N, N m; base frame).
    pub wrench_ff: [f64; 6],
}

/// Hardware to controller and monitor, once per hardware period.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.StateSample.v2")]
pub struct StateSample {
    /// Header (`kind::STATE`; `tick` = the tick of the last applied command, 0 before any).
    pub header: Header,
    /// [`Status`] bits.
    pub status: Status,
    /// The control mode the hardware accepts: `TORQUE` (also takes `IMPEDANCE`) or `POSITION`.
    pub control_mode: u32,
    /// The hardware's own time (ns since it started).
    pub hardware_time_ns: u64,
    /// The instant the measurement describes (ns, CLOCK_MONOTONIC of the hardware's
    /// machine): when the encoders were read, or the simulated time the physics reached.
    pub measured_at_ns: u64,
    /// Sequence of the last command applied (0: none).
    pub command_sequence: u64,
    /// That command's publish time (ns; 0: none).
    pub command_publish_ns: u64,
    /// When the hardware received the newest fresh command (ns; 0: none).
    pub command_receive_ns: u64,
    /// Commands rejected so far (every reason, those of ignored publishers included).
    pub rejected_commands: u64,
    /// Of those, commands dropped unread because their publisher was ignored.
    pub ignored_commands: u64,
    /// Safe stops entered so far.
    pub safe_stop_events: u64,
    /// Hardware periods that passed without a fresh command while active.
    pub missed_commands: u64,
    /// Measured joint positions (rad).
    pub q: [f64; super::MAX_JOINTS],
    /// Measured joint velocities (rad/s).
    pub qd: [f64; super::MAX_JOINTS],
    /// Torque applied in the last period (N m).
    pub tau_applied: [f64; super::MAX_JOINTS],
    /// Measured wrench the end effector exerts on the environment (N, N m; base frame).
    pub wrench: [f64; 6],
    /// End-effector position (m), from the hardware's kinematics.
    pub ee_position: [f64; 3],
    /// The hardware process's real-time settings.
    pub process: ProcessInfo,
    /// Zero.
    pub reserved: u32,
}

/// Controller to monitor, once per tick: timings and what the loop did.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.TelemetrySample.v2")]
pub struct TelemetrySample {
    /// Header (`kind::TELEMETRY`).
    pub header: Header,
    /// [`TelemetryFlags`].
    pub flags: TelemetryFlags,
    /// One of [`super::phase`].
    pub phase: u32,
    /// Tick rate (Hz).
    pub rate_hz: f64,
    /// Run time: this tick's wake-up since the controller's clock started (s).
    pub t_s: f64,
    /// Trajectory time: where along its task the reference is (s); it stops during
    /// holds and restarts after a new approach.
    pub t_traj_s: f64,
    /// The run's planned duration (s).
    pub planned_duration_s: f64,
    /// Scheduled release (ns).
    pub release_ns: u64,
    /// Actual wake-up (ns).
    pub wake_ns: u64,
    /// Command publish time (ns).
    pub publish_ns: u64,
    /// Wake-up latency: wake minus release (ns); in hardware-clock mode, wake minus the
    /// state's publish time.
    pub wake_latency_ns: u64,
    /// Tick compute (ns).
    pub compute_ns: u64,
    /// Age of the state used, at wake-up (ns).
    pub state_age_ns: u64,
    /// State publish to the publish of the command that answers it (ns).
    pub round_trip_ns: u64,
    /// Command delivery latency reported by the newest state (ns; 0 if unknown).
    pub command_delivery_ns: u64,
    /// Releases skipped so far.
    pub overruns_total: u64,
    /// Deadline misses so far.
    pub deadline_misses_total: u64,
    /// State samples rejected so far.
    pub rejected_states_total: u64,
    /// Ticks without a fresh state so far.
    pub stale_states_total: u64,
    /// `measured_at_ns` of the state this tick used (ns; 0: none).
    pub measured_at_ns: u64,
    /// Desired joint positions (rad).
    pub q_d: [f64; super::MAX_JOINTS],
    /// Measured joint positions (rad).
    pub q: [f64; super::MAX_JOINTS],
    /// Commanded total torque (N m).
    pub tau: [f64; super::MAX_JOINTS],
    /// This tick's reference tip position (m).
    pub ee_ref: [f64; 3],
    /// This tick's reference tip orientation (quaternion `[x, y, z, w]`).
    pub ee_ref_quat: [f64; 4],
    /// Measured tip position (m): FK of the measured q.
    pub ee: [f64; 3],
    /// Measured tip orientation (quaternion `[x, y, z, w]`).
    pub ee_quat: [f64; 4],
    /// The reference tip position at the instant `ee` was measured (m).
    pub ee_ref_at_ee: [f64; 3],
    /// The reference tip orientation at that instant (quaternion `[x, y, z, w]`).
    pub ee_ref_quat_at_ee: [f64; 4],
    /// Measured end-effector force on the environment (N).
    pub force: [f64; 3],
    /// `|ee_ref_at_ee - ee|` (m); meaningless with [`TelemetryFlags::TRACKING_UNKNOWN`].
    pub tracking_error_m: f64,
    /// Angle between `ee_ref_quat_at_ee` and `ee_quat` (rad); as above.
    pub orientation_error_rad: f64,
    /// Largest `|q_d - q|` over the joints at the measurement's instant (rad); as above.
    pub joint_error_rad: f64,
    /// The controller's real-time settings.
    pub process: ProcessInfo,
    /// One of [`super::stop_cause`] in the `FINAL` sample, else 0.
    pub stop_cause: u32,
    /// Zero.
    pub reserved: u32,
}

/// Operator to controller: requests from a person or a supervisor.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.OperatorSample.v2")]
pub struct OperatorSample {
    /// Header (`kind::OPERATOR`).
    pub header: Header,
    /// One of [`super::operator_request`].
    pub request: u32,
    /// Zero.
    pub reserved: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{align_of, size_of};

    #[test]
    fn layout_is_what_docs_contract_md_says() {
        assert_eq!(size_of::<Header>(), 56);
        assert_eq!(size_of::<ProcessInfo>(), 24);
        assert_eq!(size_of::<CommandSample>(), 56 + 8 + 32 + 7 * 96 + 48);
        assert_eq!(align_of::<CommandSample>(), 8);
        assert_eq!(size_of::<StateSample>(), 56 + 8 + 16 + 24 + 32 + 3 * 96 + 48 + 24 + 24 + 8);
        assert_eq!(size_of::<TelemetrySample>(), 56 + 8 + 32 + 96 + 8 + 3 * 96 + 3 * 56 + 24 + 24 + 24 + 8);
        assert_eq!(size_of::<OperatorSample>(), 64);
    }
}
