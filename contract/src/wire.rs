//! Fixed-size `#[repr(C)]` samples exchanged zero-copy over iceoryx2, and their
//! validation. All times are `CLOCK_MONOTONIC` nanoseconds; all joint arrays hold
//! [`MAX_JOINTS`] entries of which the first `header.n_joints` are used (the rest 0).
//! Units: rad, rad/s, rad/s^2, N m, N, m.

use iceoryx2::prelude::ZeroCopySend;
use robot::Model;

/// Version of this layout and of the meaning of every field. A change of either
/// bumps it (and the iceoryx2 type names below, so old peers cannot even open).
pub const CONTRACT_VERSION: u16 = 1;
/// `"RTB1"` as a little-endian `u32`: the first bytes of every sample.
pub const MAGIC: u32 = u32::from_le_bytes(*b"RTB1");
/// Capacity of the joint arrays.
pub const MAX_JOINTS: usize = 12;

/// Sample kinds (`header.kind`).
pub mod kind {
    /// [`super::CommandSample`].
    pub const COMMAND: u16 = 1;
    /// [`super::StateSample`].
    pub const STATE: u16 = 2;
    /// [`super::TelemetrySample`].
    pub const TELEMETRY: u16 = 3;
    /// [`super::OperatorSample`].
    pub const OPERATOR: u16 = 4;
}

/// Control modes (`CommandSample::mode`, `StateSample::control_mode`).
pub mod mode {
    /// Hold still: the hardware brakes (holds its position with damping).
    pub const HOLD: u32 = 0;
    /// Apply `tau_ff + tau_fb` as computed by the controller.
    pub const TORQUE: u32 = 1;
    /// Apply `tau_ff + kp (q_d - q) + kd (qd_d - qd)`, the PD evaluated by the hardware
    /// at its own rate with its freshest measurement.
    pub const IMPEDANCE: u32 = 2;
    /// Track `q_d`, `qd_d` with the hardware's own position servo; torques are ignored.
    pub const POSITION: u32 = 3;

    /// Name of a mode, for messages.
    pub fn name(m: u32) -> &'static str {
        match m {
            HOLD => "hold",
            TORQUE => "torque",
            IMPEDANCE => "impedance",
            POSITION => "position",
            _ => "unknown",
        }
    }
}

/// `CommandSample::flags`.
pub mod command_flags {
    /// Leave a safe stop and follow commands again.
    pub const RESUME: u32 = 1;
    /// The controller is about to stop; the hardware should hold.
    pub const FINAL: u32 = 2;
}

/// `StateSample::status`.
pub mod status {
    /// The hardware is in safe stop (brakes on); it leaves only on a command with
    /// [`super::command_flags::RESUME`].
    pub const SAFE_STOP: u32 = 1;
    /// The end effector touches the environment (a wall).
    pub const CONTACT: u32 = 2;
    /// The safe stop was caused by the command watchdog.
    pub const WATCHDOG: u32 = 4;
    /// A command was rejected since the previous state.
    pub const COMMAND_REJECTED: u32 = 8;
    /// Torque was saturated to an actuator or rate limit in this period.
    pub const SATURATED: u32 = 16;
    /// The hardware has no valid command yet (just started).
    pub const WAITING: u32 = 32;
    /// The hardware failed (a drive fault, a diverging simulation); it is in safe stop
    /// and leaves it on `RESUME` only if it recovers.
    pub const FAULT: u32 = 64;
}

/// `TelemetrySample::flags`.
pub mod telemetry_flags {
    /// This tick's command was published after its deadline.
    pub const DEADLINE_MISS: u32 = 1;
    /// Releases were skipped before this tick.
    pub const OVERRUN: u32 = 2;
    /// No fresh state from the hardware: the controller holds.
    pub const HARDWARE_LOST: u32 = 4;
    /// The last sample of the run.
    pub const FINAL: u32 = 8;
    /// The newest state sample was rejected.
    pub const STATE_REJECTED: u32 = 16;
    /// A joint reference was clamped to its limit.
    pub const LIMIT_CLAMPED: u32 = 32;
    /// The hardware is in safe stop.
    pub const HARDWARE_SAFE_STOP: u32 = 64;
}

/// Controller phases (`TelemetrySample::phase`).
pub mod phase {
    /// Waiting for the first valid state.
    pub const WAITING: u32 = 0;
    /// Moving from where the arm is to the trajectory's start.
    pub const APPROACH: u32 = 1;
    /// Following the trajectory.
    pub const RUNNING: u32 = 2;
    /// Holding (hardware lost or in safe stop).
    pub const HOLDING: u32 = 3;
    /// Done.
    pub const FINISHED: u32 = 4;
}

/// Header of every sample (56 bytes).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.Header.v1")]
pub struct Header {
    /// [`MAGIC`].
    pub magic: u32,
    /// [`CONTRACT_VERSION`].
    pub contract_version: u16,
    /// One of [`kind`].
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
#[type_name("rtbot.ProcessInfo.v1")]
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
#[type_name("rtbot.CommandSample.v1")]
pub struct CommandSample {
    /// Header (`kind::COMMAND`).
    pub header: Header,
    /// One of [`mode`].
    pub mode: u32,
    /// [`command_flags`].
    pub flags: u32,
    /// Scheduled release of the tick (ns).
    pub release_time_ns: u64,
    /// The command must be published by this time (ns).
    pub deadline_ns: u64,
    /// Sequence of the state sample this command was computed from (0: none).
    pub answers_state_sequence: u64,
    /// That state's publish time (ns).
    pub answers_state_publish_ns: u64,
    /// Desired joint positions (rad).
    pub q_d: [f64; MAX_JOINTS],
    /// Desired joint velocities (rad/s).
    pub qd_d: [f64; MAX_JOINTS],
    /// Desired joint accelerations (rad/s^2).
    pub qdd_d: [f64; MAX_JOINTS],
    /// Feed-forward torque `RNEA(q_d, qd_d, qdd_d) + J^T w` (N m).
    pub tau_ff: [f64; MAX_JOINTS],
    /// The controller's PD torque on the measured state (N m); applied in `TORQUE` mode.
    pub tau_fb: [f64; MAX_JOINTS],
    /// Proportional gains (N m/rad); used in `IMPEDANCE` mode.
    pub kp: [f64; MAX_JOINTS],
    /// Derivative gains (N m s/rad); used in `IMPEDANCE` mode.
    pub kd: [f64; MAX_JOINTS],
    /// The wrench the feed-forward expects the end effector to exert (N, N m; base frame).
    pub wrench_ff: [f64; 6],
}

/// Hardware to controller and monitor, once per hardware period.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.StateSample.v1")]
pub struct StateSample {
    /// Header (`kind::STATE`; `tick` = the tick of the last applied command).
    pub header: Header,
    /// [`status`] flags.
    pub status: u32,
    /// The control mode the hardware accepts: `TORQUE` (also takes `IMPEDANCE`) or `POSITION`.
    pub control_mode: u32,
    /// The hardware's own time (ns since it started).
    pub hardware_time_ns: u64,
    /// Sequence of the last command applied (0: none).
    pub command_sequence: u64,
    /// That command's publish time (ns).
    pub command_publish_ns: u64,
    /// When the hardware received it (ns).
    pub command_receive_ns: u64,
    /// Commands rejected so far.
    pub rejected_commands: u64,
    /// Safe stops entered so far.
    pub safe_stop_events: u64,
    /// Hardware periods that passed without a fresh command.
    pub missed_commands: u64,
    /// Measured joint positions (rad).
    pub q: [f64; MAX_JOINTS],
    /// Measured joint velocities (rad/s).
    pub qd: [f64; MAX_JOINTS],
    /// Torque applied in the last period (N m).
    pub tau_applied: [f64; MAX_JOINTS],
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
#[type_name("rtbot.TelemetrySample.v1")]
pub struct TelemetrySample {
    /// Header (`kind::TELEMETRY`).
    pub header: Header,
    /// [`telemetry_flags`].
    pub flags: u32,
    /// One of [`phase`].
    pub phase: u32,
    /// Tick rate (Hz).
    pub rate_hz: f64,
    /// Trajectory time (s).
    pub t_s: f64,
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
    /// Desired joint positions (rad).
    pub q_d: [f64; MAX_JOINTS],
    /// Measured joint positions (rad).
    pub q: [f64; MAX_JOINTS],
    /// Commanded total torque (N m).
    pub tau: [f64; MAX_JOINTS],
    /// Reference end-effector position (m).
    pub ee_ref: [f64; 3],
    /// Measured end-effector position (m).
    pub ee: [f64; 3],
    /// Measured end-effector force on the environment (N).
    pub force: [f64; 3],
    /// `|ee_ref - ee|` (m).
    pub tracking_error_m: f64,
    /// The controller's real-time settings.
    pub process: ProcessInfo,
    /// Zero.
    pub reserved: u32,
}

/// Operator to controller: requests from a person or a supervisor.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("rtbot.OperatorSample.v1")]
pub struct OperatorSample {
    /// Header (`kind::OPERATOR`).
    pub header: Header,
    /// 1 = resume after a safe stop, 2 = hold, 3 = stop the run.
    pub request: u32,
    /// Zero.
    pub reserved: u32,
}

/// Operator requests.
pub mod operator_request {
    /// Resume after a safe stop.
    pub const RESUME: u32 = 1;
    /// Hold where you are.
    pub const HOLD: u32 = 2;
    /// End the run.
    pub const STOP: u32 = 3;
}

/// Why a received sample was not used.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum Reject {
    /// Not a sample of this contract.
    #[error("bad magic {got:#010x}")]
    BadMagic {
        /// What came.
        got: u32,
    },
    /// Another contract version.
    #[error("contract version {got}, expected {expected}")]
    ContractVersion {
        /// Peer's version.
        got: u16,
        /// Ours.
        expected: u16,
    },
    /// Another robot model.
    #[error("model hash {got:#018x}, expected {expected:#018x} (the peer computes with another robot file)")]
    ModelHash {
        /// Peer's hash.
        got: u64,
        /// Ours.
        expected: u64,
    },
    /// Another kind of sample on this service.
    #[error("sample kind {got}, expected {expected}")]
    WrongKind {
        /// What came.
        got: u16,
        /// What this service carries.
        expected: u16,
    },
    /// Another number of joints.
    #[error("{got} joints, expected {expected}")]
    JointCount {
        /// What came.
        got: u32,
        /// The model's.
        expected: u32,
    },
    /// A NaN or infinite number.
    #[error("field `{field}`[{index}] is not finite")]
    NonFinite {
        /// Field name.
        field: &'static str,
        /// Index in the field.
        index: usize,
    },
    /// A number beyond the model's limits.
    #[error("field `{field}`[{index}] = {value} is beyond its limit {limit}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Index.
        index: usize,
        /// The value.
        value: f64,
        /// The limit it passes.
        limit: f64,
    },
    /// An unknown mode or request code.
    #[error("unknown mode or request {0}")]
    UnknownCode(u32),
    /// The torque changed faster than the hardware allows.
    #[error("torque of joint {joint} jumps by {jump_nm:.3} N m in one period, above the rate limit {limit_nm:.3} N m")]
    TorqueRate {
        /// Joint index.
        joint: usize,
        /// The jump (N m).
        jump_nm: f64,
        /// The allowed jump (N m).
        limit_nm: f64,
    },
    /// The publisher sent too many bad samples in a row and is ignored for a while
    /// (see [`crate::senders`]); its samples are not even validated.
    #[error("publisher ignored after {bad_in_a_row} bad samples in a row")]
    IgnoredSender {
        /// The run of bad samples that got it ignored.
        bad_in_a_row: u32,
    },
}

impl Reject {
    /// A small code per reason, for counters: 0..[`Reject::CODES`].
    pub fn code(&self) -> usize {
        match self {
            Reject::BadMagic { .. } => 0,
            Reject::ContractVersion { .. } => 1,
            Reject::ModelHash { .. } => 2,
            Reject::WrongKind { .. } => 3,
            Reject::JointCount { .. } => 4,
            Reject::NonFinite { .. } => 5,
            Reject::OutOfRange { .. } => 6,
            Reject::UnknownCode(_) => 7,
            Reject::TorqueRate { .. } => 8,
            Reject::IgnoredSender { .. } => 9,
        }
    }
    /// Number of codes.
    pub const CODES: usize = 10;

    /// `(reason name, count)` for per-code counters, for reports.
    pub fn by_reason(counts: &[u64; Reject::CODES]) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        Reject::CODE_NAMES.iter().copied().zip(counts.iter().copied())
    }
    /// Names of the codes, for reports.
    pub const CODE_NAMES: [&'static str; Reject::CODES] = [
        "bad_magic",
        "contract_version",
        "model_hash",
        "wrong_kind",
        "joint_count",
        "non_finite",
        "out_of_range",
        "unknown_code",
        "torque_rate",
        "ignored_sender",
    ];
}

/// What a receiver expects of every header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Expect {
    /// Hash of our model.
    pub model_hash: u64,
    /// Our joint count.
    pub n_joints: u32,
}

impl Expect {
    /// For a model.
    pub fn for_model<const N: usize>(m: &Model<N>) -> Self {
        Expect { model_hash: m.hash, n_joints: N as u32 }
    }
}

impl Header {
    /// A header for our samples.
    pub fn new(kind: u16, expect: &Expect, sender_id: u64) -> Header {
        Header {
            magic: MAGIC,
            contract_version: CONTRACT_VERSION,
            kind,
            model_hash: expect.model_hash,
            sender_id,
            sequence: 0,
            tick: 0,
            publish_time_ns: 0,
            n_joints: expect.n_joints,
            reserved: 0,
        }
    }

    /// Check magic, version, kind, model and joint count.
    #[inline]
    pub fn check(&self, kind: u16, expect: &Expect) -> Result<(), Reject> {
        if self.magic != MAGIC {
            return Err(Reject::BadMagic { got: self.magic });
        }
        if self.contract_version != CONTRACT_VERSION {
            return Err(Reject::ContractVersion { got: self.contract_version, expected: CONTRACT_VERSION });
        }
        if self.kind != kind {
            return Err(Reject::WrongKind { got: self.kind, expected: kind });
        }
        if self.model_hash != expect.model_hash {
            return Err(Reject::ModelHash { got: self.model_hash, expected: expect.model_hash });
        }
        if self.n_joints != expect.n_joints {
            return Err(Reject::JointCount { got: self.n_joints, expected: expect.n_joints });
        }
        Ok(())
    }
}

#[inline]
fn finite(field: &'static str, v: &[f64]) -> Result<(), Reject> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(Reject::NonFinite { field, index }),
        None => Ok(()),
    }
}

#[inline]
fn within(field: &'static str, v: &[f64], lo: impl Fn(usize) -> f64, hi: impl Fn(usize) -> f64) -> Result<(), Reject> {
    for (i, &x) in v.iter().enumerate() {
        if x < lo(i) {
            return Err(Reject::OutOfRange { field, index: i, value: x, limit: lo(i) });
        }
        if x > hi(i) {
            return Err(Reject::OutOfRange { field, index: i, value: x, limit: hi(i) });
        }
    }
    Ok(())
}

/// Limits a receiver checks numbers against, from the model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ranges<const N: usize> {
    /// Position bounds with margin (rad).
    pub q_lo: [f64; N],
    /// Upper position bounds with margin (rad).
    pub q_hi: [f64; N],
    /// Speed bound (rad/s).
    pub qd_max: [f64; N],
    /// Acceleration bound (rad/s^2).
    pub qdd_max: f64,
    /// Torque bound (N m).
    pub tau_max: [f64; N],
    /// Gain bounds (N m/rad, N m s/rad).
    pub kp_max: f64,
    /// Derivative gain bound.
    pub kd_max: f64,
    /// Force bound (N).
    pub force_max: f64,
}

impl<const N: usize> Ranges<N> {
    /// Bounds from a model: positions within the limits plus `margin_rad` (and within
    /// +/- 4 pi for unlimited joints), speeds up to `speed_factor` times the limit, torques
    /// up to the effort limit.
    pub fn from_model(m: &Model<N>, margin_rad: f64, speed_factor: f64) -> Self {
        let bound = 4.0 * std::f64::consts::PI;
        Ranges {
            q_lo: std::array::from_fn(|i| (m.joints[i].limit.lower_rad - margin_rad).max(-bound)),
            q_hi: std::array::from_fn(|i| (m.joints[i].limit.upper_rad + margin_rad).min(bound)),
            qd_max: std::array::from_fn(|i| m.joints[i].limit.velocity_rad_s * speed_factor),
            qdd_max: 1e4,
            tau_max: std::array::from_fn(|i| m.joints[i].limit.effort_nm),
            kp_max: 1e6,
            kd_max: 1e5,
            force_max: 1e4,
        }
    }
}

impl CommandSample {
    /// Full check of a received command: header, then every number against `r`.
    pub fn validate<const N: usize>(&self, expect: &Expect, r: &Ranges<N>) -> Result<(), Reject> {
        self.header.check(kind::COMMAND, expect)?;
        if self.mode > mode::POSITION {
            return Err(Reject::UnknownCode(self.mode));
        }
        if self.flags & !(command_flags::RESUME | command_flags::FINAL) != 0 {
            return Err(Reject::UnknownCode(self.flags));
        }
        for (name, v) in [
            ("q_d", &self.q_d),
            ("qd_d", &self.qd_d),
            ("qdd_d", &self.qdd_d),
            ("tau_ff", &self.tau_ff),
            ("tau_fb", &self.tau_fb),
            ("kp", &self.kp),
            ("kd", &self.kd),
        ] {
            finite(name, &v[..N])?;
        }
        finite("wrench_ff", &self.wrench_ff)?;
        within("q_d", &self.q_d[..N], |i| r.q_lo[i], |i| r.q_hi[i])?;
        within("qd_d", &self.qd_d[..N], |i| -r.qd_max[i], |i| r.qd_max[i])?;
        within("qdd_d", &self.qdd_d[..N], |_| -r.qdd_max, |_| r.qdd_max)?;
        within("tau_ff", &self.tau_ff[..N], |i| -r.tau_max[i], |i| r.tau_max[i])?;
        let total: [f64; N] = std::array::from_fn(|i| self.tau_ff[i] + self.tau_fb[i]);
        within("tau_ff+tau_fb", &total, |i| -r.tau_max[i], |i| r.tau_max[i])?;
        within("kp", &self.kp[..N], |_| 0.0, |_| r.kp_max)?;
        within("kd", &self.kd[..N], |_| 0.0, |_| r.kd_max)?;
        within("wrench_ff", &self.wrench_ff[..3], |_| -r.force_max, |_| r.force_max)?;
        Ok(())
    }
}

impl StateSample {
    /// Full check of a received state: header, then every number against `r`.
    pub fn validate<const N: usize>(&self, expect: &Expect, r: &Ranges<N>) -> Result<(), Reject> {
        self.header.check(kind::STATE, expect)?;
        if self.control_mode != mode::TORQUE && self.control_mode != mode::POSITION {
            return Err(Reject::UnknownCode(self.control_mode));
        }
        finite("q", &self.q[..N])?;
        finite("qd", &self.qd[..N])?;
        finite("tau_applied", &self.tau_applied[..N])?;
        finite("wrench", &self.wrench)?;
        finite("ee_position", &self.ee_position)?;
        within("q", &self.q[..N], |i| r.q_lo[i], |i| r.q_hi[i])?;
        within("qd", &self.qd[..N], |i| -r.qd_max[i], |i| r.qd_max[i])?;
        within("tau_applied", &self.tau_applied[..N], |i| -r.tau_max[i] * 1.001, |i| r.tau_max[i] * 1.001)?;
        within("wrench", &self.wrench[..3], |_| -r.force_max, |_| r.force_max)?;
        Ok(())
    }
}

impl TelemetrySample {
    /// Header check of a received telemetry sample, and finiteness of its numbers.
    pub fn validate(&self, expect: &Expect) -> Result<(), Reject> {
        self.header.check(kind::TELEMETRY, expect)?;
        let n = expect.n_joints as usize;
        finite("q_d", &self.q_d[..n])?;
        finite("q", &self.q[..n])?;
        finite("tau", &self.tau[..n])?;
        finite("ee", &self.ee)?;
        finite("ee_ref", &self.ee_ref)?;
        Ok(())
    }
}

/// Tracks one sender's sequence numbers: gaps (missed samples) and restarts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SequenceTracker {
    /// Sender of the last sample.
    pub sender_id: u64,
    /// Its last sequence number.
    pub last: u64,
    /// Samples missed (gaps) so far.
    pub missed: u64,
    /// Senders seen (restarts of the peer count here).
    pub senders: u64,
    /// Samples that came out of order or twice.
    pub out_of_order: u64,
}

impl SequenceTracker {
    /// Account for a sample; returns the number missed just before it.
    #[inline]
    pub fn observe(&mut self, h: &Header) -> u64 {
        if h.sender_id != self.sender_id || self.senders == 0 {
            self.sender_id = h.sender_id;
            self.senders += 1;
            self.last = h.sequence;
            return 0;
        }
        if h.sequence <= self.last {
            self.out_of_order += 1;
            return 0;
        }
        let gap = h.sequence - self.last - 1;
        self.missed += gap;
        self.last = h.sequence;
        gap
    }
}

/// A fresh, random sender id (time and pid mixed through splitmix64).
pub fn new_sender_id() -> u64 {
    let mut x = rtsys::clock::now_ns() ^ ((std::process::id() as u64) << 32);
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (x ^ (x >> 31)) | 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_what_docs_contract_md_says() {
        assert_eq!(std::mem::size_of::<Header>(), 56);
        assert_eq!(std::mem::size_of::<ProcessInfo>(), 24);
        assert_eq!(std::mem::size_of::<CommandSample>(), 56 + 8 + 32 + 7 * 96 + 48);
        assert_eq!(std::mem::align_of::<CommandSample>(), 8);
        assert_eq!(std::mem::size_of::<StateSample>(), 56 + 8 + 56 + 3 * 96 + 48 + 24 + 24 + 8);
        assert_eq!(std::mem::size_of::<TelemetrySample>(), 56 + 8 + 16 + 96 + 3 * 96 + 72 + 8 + 24 + 8);
        assert_eq!(std::mem::size_of::<OperatorSample>(), 64);
    }

    #[test]
    fn sequence_tracker_counts_gaps_and_restarts() {
        let mut t = SequenceTracker::default();
        let mut h = Header { sender_id: 7, sequence: 1, ..Default::default() };
        assert_eq!(t.observe(&h), 0);
        h.sequence = 2;
        assert_eq!(t.observe(&h), 0);
        h.sequence = 5;
        assert_eq!(t.observe(&h), 2);
        h.sequence = 5;
        t.observe(&h);
        assert_eq!(t.out_of_order, 1);
        h.sender_id = 8;
        h.sequence = 1;
        assert_eq!(t.observe(&h), 0);
        assert_eq!((t.missed, t.senders), (2, 2));
    }
}
