//! The bit sets the samples carry. Each is a `#[repr(transparent)]` `u32` on the wire;
//! bits this build does not know are kept (and refused where the docs say so).

use bitflags::bitflags;
use iceoryx2::prelude::ZeroCopySend;

bitflags! {
    /// `StateSample::status`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    #[repr(transparent)]
    pub struct Status: u32 {
        /// The hardware is in safe stop (brakes on); it leaves only on a command with
        /// [`CommandFlags::RESUME`].
        const SAFE_STOP = 1;
        /// The end effector touches the environment (a contact plane).
        const CONTACT = 2;
        /// The safe stop was caused by the command watchdog.
        const WATCHDOG = 4;
        /// A command was rejected since the previous state.
        const COMMAND_REJECTED = 8;
        /// Torque was saturated to an actuator or rate limit in this period.
        const SATURATED = 16;
        /// The hardware has no valid command yet (just started).
        const WAITING = 32;
        /// The hardware failed (a drive fault, a diverging simulation); it is in safe stop
        /// and leaves it on `RESUME` only if it recovers.
        const FAULT = 64;
    }
}

bitflags! {
    /// `TelemetrySample::flags`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    #[repr(transparent)]
    pub struct TelemetryFlags: u32 {
        /// This tick's command was published after its deadline.
        const DEADLINE_MISS = 1;
        /// Releases were skipped before this tick.
        const OVERRUN = 2;
        /// No fresh state from the hardware: the controller holds. The measurement
        /// (`q`, `ee`, `ee_quat`, `force`, `measured_at_ns`, `state_age_ns`,
        /// `round_trip_ns`) and `tau` are then 0 (`ee_quat` the identity) and mean nothing.
        const HARDWARE_LOST = 4;
        /// The last sample of the run.
        const FINAL = 8;
        /// The newest state sample was rejected.
        const STATE_REJECTED = 16;
        /// A joint reference was clamped to its limit.
        const LIMIT_CLAMPED = 32;
        /// The hardware is in safe stop.
        const HARDWARE_SAFE_STOP = 64;
        /// The tracking errors are unknown this tick: no measurement at an instant the
        /// controller has a reference for (no fresh state, or one older than the kept
        /// references). `tracking_error_m` and the others are then 0 and mean nothing.
        const TRACKING_UNKNOWN = 128;
        /// This tick's reference is a joint-space move of the task (added in contract
        /// version 2 without a change of layout: an older monitor ignores it).
        const JOINT_MOVE = 256;
    }
}

bitflags! {
    /// `CommandSample::flags`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
    #[repr(transparent)]
    pub struct CommandFlags: u32 {
        /// Leave a safe stop and follow commands again.
        const RESUME = 1;
        /// The controller is about to stop; the hardware should hold.
        const FINAL = 2;
    }
}

// SAFETY: each is `#[repr(transparent)]` over a `u32`; every bit pattern is a valid
// value (unknown bits are kept), it holds no pointer and has no `Drop`.
unsafe impl ZeroCopySend for Status {}
// SAFETY: as above.
unsafe impl ZeroCopySend for TelemetryFlags {}
// SAFETY: as above.
unsafe impl ZeroCopySend for CommandFlags {}

impl Status {
    /// The names of the bits set, comma-separated (`-` for none).
    pub fn names(self) -> String {
        names(self.iter_names().map(|(n, _)| n))
    }
}

impl TelemetryFlags {
    /// The names of the bits set, comma-separated (`-` for none).
    pub fn names(self) -> String {
        names(self.iter_names().map(|(n, _)| n))
    }
}

fn names<'a>(it: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = it.collect();
    if v.is_empty() { "-".into() } else { v.join(",") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flags_are_one_u32_with_the_documented_bits() {
        assert_eq!(std::mem::size_of::<Status>(), 4);
        assert_eq!(Status::FAULT.bits(), 64);
        assert_eq!(TelemetryFlags::TRACKING_UNKNOWN.bits(), 128);
        assert_eq!((Status::SAFE_STOP | Status::WATCHDOG).names(), "SAFE_STOP,WATCHDOG");
        assert_eq!(TelemetryFlags::empty().names(), "-");
        let unknown = CommandFlags::from_bits_retain(8);
        assert!(!CommandFlags::all().contains(unknown), "an unknown bit is not one of the known");
    }
}
