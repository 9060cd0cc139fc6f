//! Fixed-size `#[repr(C)]` samples exchanged zero-copy over iceoryx2, and their
//! validation. All times are `CLOCK_MONOTONIC` nanoseconds; all joint arrays hold
//! [`MAX_JOINTS`] entries of which the first `header.n_joints` are used (the rest 0).
//! Units: rad, rad/s, rad/s^2, N m, N, m; quaternions `[x, y, z, w]`.
//!
//! - [`samples`]: the sample layouts (`docs/contract.md` has their byte tables);
//! - [`flags`]: the bit sets the samples carry ([`Status`], [`TelemetryFlags`],
//!   [`CommandFlags`]);
//! - [`validation`]: what a receiver checks before it uses a sample, and why it refused one;
//! - [`sequence`]: sequence accounting and sender ids.

pub mod flags;
pub mod samples;
pub mod sequence;
pub mod validation;

pub use flags::{CommandFlags, Status, TelemetryFlags};
pub use samples::{CommandSample, Header, OperatorSample, ProcessInfo, StateSample, TelemetrySample};
pub use sequence::{SequenceTracker, new_sender_id};
pub use validation::{Expect, FUTURE_MARGIN_NS, Ranges, Reject};

/// Version of this layout and of the meaning of every field. A change of either
/// bumps it (and the iceoryx2 type names, so old peers cannot even open).
pub const CONTRACT_VERSION: u16 = 2;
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

/// Controller phases (`TelemetrySample::phase`).
pub mod phase {
    /// Waiting for the first valid state.
    pub const WAITING: u32 = 0;
    /// Moving from where the arm is to the trajectory's start.
    pub const APPROACH: u32 = 1;
    /// Following the trajectory.
    pub const RUNNING: u32 = 2;
    /// Holding (hardware lost, in safe stop, or an operator hold).
    pub const HOLDING: u32 = 3;
    /// Done.
    pub const FINISHED: u32 = 4;

    /// Name of a phase, for messages and files.
    pub fn name(p: u32) -> &'static str {
        match p {
            WAITING => "waiting",
            APPROACH => "approach",
            RUNNING => "running",
            HOLDING => "holding",
            FINISHED => "finished",
            _ => "unknown",
        }
    }
}

/// Why the controller ended the run (`TelemetrySample::stop_cause` of its `FINAL`
/// sample; 0 in every other sample).
pub mod stop_cause {
    /// Not the end (every sample but the last).
    pub const NONE: u32 = 0;
    /// The run's duration elapsed: it did what it was asked.
    pub const DURATION: u32 = 1;
    /// An operator asked to stop.
    pub const OPERATOR: u32 = 2;
    /// SIGINT or SIGTERM.
    pub const SIGNAL: u32 = 3;

    /// Name of a stop cause, for messages and files.
    pub fn name(c: u32) -> &'static str {
        match c {
            NONE => "none",
            DURATION => "duration",
            OPERATOR => "operator",
            SIGNAL => "signal",
            _ => "unknown",
        }
    }
}

/// Operator requests (`OperatorSample::request`).
pub mod operator_request {
    /// Resume after a safe stop or an operator hold.
    pub const RESUME: u32 = 1;
    /// Hold where you are.
    pub const HOLD: u32 = 2;
    /// End the run.
    pub const STOP: u32 = 3;

    /// Name of a request, for messages and files.
    pub fn name(r: u32) -> &'static str {
        match r {
            RESUME => "resume",
            HOLD => "hold",
            STOP => "stop",
            _ => "unknown",
        }
    }
}
