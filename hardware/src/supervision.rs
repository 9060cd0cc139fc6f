//! The hardware's own safety state, owned by the runner (never by a driver): waiting
//! for the first command, the command watchdog, the safe stop (brakes) and faults.
//! Pure: the caller passes the time.

use contract::wire::Status;

/// Waiting, safe stop, watchdog and fault; see the module docs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Supervision {
    /// No command applied yet since start-up.
    pub waiting: bool,
    /// Brakes on; left only on a command with `RESUME`.
    pub safe_stop: bool,
    /// The safe stop came from the watchdog.
    pub watchdog_tripped: bool,
    /// The hardware failed; a resume leaves the safe stop only if it recovers.
    pub fault: bool,
    /// Safe stops entered so far.
    pub safe_stop_events: u64,
    /// No fresh command for longer than this trips the watchdog (ns).
    watchdog_ns: u64,
}

impl Supervision {
    /// Waiting for the first command, with a watchdog of `watchdog_ns`.
    pub fn new(watchdog_ns: u64) -> Self {
        Supervision {
            waiting: true,
            safe_stop: false,
            watchdog_tripped: false,
            fault: false,
            safe_stop_events: 0,
            watchdog_ns,
        }
    }

    /// A command asks to resume: leave the safe stop, and out of a fault only if
    /// `recover` succeeds.
    pub fn resume(&mut self, recover: impl FnOnce() -> bool) {
        if self.safe_stop && (!self.fault || recover()) {
            self.safe_stop = false;
            self.watchdog_tripped = false;
            self.fault = false;
        }
    }

    /// Whether the watchdog trips at `now_ns`: active (a command was applied, not in
    /// safe stop), not holding after the controller's `FINAL` command, and the newest
    /// fresh command received (`last_command_ns`, 0 for none) longer ago than the
    /// watchdog. A trip enters the safe stop.
    pub fn check_watchdog(&mut self, now_ns: u64, last_command_ns: u64, final_hold: bool) -> bool {
        let active = !self.waiting && !self.safe_stop;
        let trip =
            active && !final_hold && last_command_ns > 0 && now_ns.saturating_sub(last_command_ns) > self.watchdog_ns;
        if trip {
            self.safe_stop = true;
            self.watchdog_tripped = true;
            self.safe_stop_events += 1;
        }
        trip
    }

    /// The hardware failed: safe stop, flagged, until it recovers on a resume. Returns
    /// whether this is a new fault (to be reported once).
    pub fn failed(&mut self) -> bool {
        let new = !self.fault;
        self.fault = true;
        if !self.safe_stop {
            self.safe_stop = true;
            self.safe_stop_events += 1;
        }
        new
    }

    /// The hardware side ends (a signal, `--duration`, its controller gone for good):
    /// brakes on, in the safe stop, so that its last state says `SAFE_STOP`. Not a safe
    /// stop *event* (`safe_stop_events` counts the stops entered while serving: watchdog
    /// and faults), since a deliberate end is not a fault of the run.
    pub fn closing_stop(&mut self) {
        self.safe_stop = true;
    }

    /// The `status` bits of this state: `SAFE_STOP`, `WATCHDOG`, `WAITING`, `FAULT`.
    pub fn status_bits(&self) -> Status {
        let mut s = Status::empty();
        s.set(Status::SAFE_STOP, self.safe_stop);
        s.set(Status::WATCHDOG, self.watchdog_tripped);
        s.set(Status::WAITING, self.waiting);
        s.set(Status::FAULT, self.fault);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waits_then_trips_after_the_watchdog_and_resumes() {
        let mut s = Supervision::new(20);
        assert!(!s.check_watchdog(1000, 1, false), "waiting: no trip");
        s.waiting = false;
        assert!(!s.check_watchdog(120, 100, false), "exactly the watchdog: no trip");
        assert!(s.check_watchdog(121, 100, false));
        assert_eq!((s.safe_stop, s.watchdog_tripped, s.safe_stop_events), (true, true, 1));
        assert!(!s.check_watchdog(500, 100, false), "already stopped: one event");
        assert_eq!(s.status_bits(), Status::SAFE_STOP | Status::WATCHDOG);
        s.resume(|| unreachable!("no fault: no recovery asked"));
        assert_eq!(s.status_bits(), Status::empty());
        assert!(!s.check_watchdog(10_000, 100, true), "a final hold never trips");
    }

    #[test]
    fn a_fault_is_left_only_if_the_hardware_recovers() {
        let mut s = Supervision::new(20);
        s.waiting = false;
        assert!(s.failed());
        assert!(!s.failed(), "reported once");
        assert_eq!(s.safe_stop_events, 1);
        s.resume(|| false);
        assert!(s.safe_stop && s.fault);
        s.resume(|| true);
        assert!(!s.safe_stop && !s.fault);
    }

    #[test]
    fn the_closing_stop_is_a_safe_stop_but_not_an_event() {
        let mut s = Supervision::new(20);
        s.waiting = false;
        s.closing_stop();
        assert_eq!(s.status_bits(), Status::SAFE_STOP, "not the watchdog's");
        assert_eq!(s.safe_stop_events, 0);
    }
}
