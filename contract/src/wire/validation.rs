//! What a receiver checks before it uses a sample, and why it refused one.

use super::samples::{CommandSample, Header, StateSample, TelemetrySample};
use super::{CONTRACT_VERSION, CommandFlags, MAGIC, kind, mode};
use robot::Model;

/// A sample published more than this after the receiver's clock is refused as from the
/// future (ns). The receiver reads its clock again before it refuses one (a sample
/// published after the receiver last read the clock is not from the future).
pub const FUTURE_MARGIN_NS: u64 = 1_000_000;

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
    /// Published later than the receiver's clock plus [`FUTURE_MARGIN_NS`]: its clock
    /// is not this machine's, or the sample is forged.
    #[error(
        "published at {publish_ns} ns, {ahead_ns} ns after this machine's clock (more than the {margin_ns} ns margin)"
    )]
    FromTheFuture {
        /// The sample's `publish_time_ns`.
        publish_ns: u64,
        /// How far ahead of the receiver's clock (ns).
        ahead_ns: u64,
        /// [`FUTURE_MARGIN_NS`].
        margin_ns: u64,
    },
    /// A second commander or hardware side: the service already has an owner that is
    /// alive (see `docs/contract.md`, ownership).
    #[error("not the owner of this service: another publisher owns it (since {owner_for_ms} ms)")]
    NotOwner {
        /// How long the owner has been heard from (ms).
        owner_for_ms: u64,
    },
}

/// How far past its allowed age a command may be released and still be only late
/// ([`Reject::is_late`]), ns: 5 s, longer than any delay a link can add before Zenoh's
/// lease (2 s) gives the session up.
pub const LATE_BOUND_NS: u64 = 5_000_000_000;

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
            Reject::FromTheFuture { .. } => 10,
            Reject::NotOwner { .. } => 11,
        }
    }
    /// Number of codes.
    pub const CODES: usize = 12;

    /// A command refused only for its age: `OutOfRange` of `release_time_ns` whose value
    /// (the release) lies before its limit (the receiver's clock when it checked) by at
    /// most [`LATE_BOUND_NS`]. The link delayed it; its sender is not broken
    /// ([`crate::senders`] does not count it toward ignoring the sender). Older than the
    /// bound, the sender's clock or its data is wrong: a bad sample like any other.
    pub fn is_late(&self) -> bool {
        matches!(self, Reject::OutOfRange { field: "release_time_ns", value, limit, .. }
            if value < limit && limit - value <= LATE_BOUND_NS as f64)
    }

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
        "future_publish_time",
        "not_owner",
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

    /// Refuse a publish time more than [`FUTURE_MARGIN_NS`] after `now_ns` (the
    /// receiver's clock, read again before refusing).
    #[inline]
    pub fn check_not_future(&self, now_ns: u64) -> Result<(), Reject> {
        let t = self.publish_time_ns;
        if t <= now_ns.saturating_add(FUTURE_MARGIN_NS) {
            return Ok(());
        }
        let now = rtsys::clock::now_ns().max(now_ns);
        if t <= now.saturating_add(FUTURE_MARGIN_NS) {
            return Ok(());
        }
        Err(Reject::FromTheFuture { publish_ns: t, ahead_ns: t - now, margin_ns: FUTURE_MARGIN_NS })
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
        if !CommandFlags::all().contains(self.flags) {
            return Err(Reject::UnknownCode(self.flags.bits()));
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

impl StateSample {
    /// [`StateSample::validate`], and refuse a publish time from the future of
    /// `now_ns` (the receiver's clock; same machine).
    #[inline]
    pub fn validate_at<const N: usize>(&self, expect: &Expect, r: &Ranges<N>, now_ns: u64) -> Result<(), Reject> {
        self.validate(expect, r)?;
        self.header.check_not_future(now_ns)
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
        finite("ee_quat", &self.ee_quat)?;
        finite("ee_ref_quat", &self.ee_ref_quat)?;
        finite("ee_ref_at_ee", &self.ee_ref_at_ee)?;
        finite("ee_ref_quat_at_ee", &self.ee_ref_quat_at_ee)?;
        finite("force", &self.force)?;
        finite("errors", &[self.tracking_error_m, self.orientation_error_rad, self.joint_error_rad])?;
        finite("times", &[self.t_s, self.t_traj_s, self.planned_duration_s, self.rate_hz])?;
        Ok(())
    }
}
