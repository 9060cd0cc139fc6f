//! How the runner waits for the next command (controller clock) or its own release
//! (hardware clock).

use super::HardwareNode;
use crate::interface::Hardware;
use contract::ports::{take_events, wait_event};
use contract::scenario::ClockMode;
use rtsys::clock::{now_ns, wait_until_ns};
use std::time::Duration;

impl<const N: usize, H: Hardware<N>> HardwareNode<N, H> {
    /// Controller clock: the next command is due one period after the last one's
    /// release. Sleep until shortly before it, then poll the subscriber (about 1 us from
    /// publish to receipt instead of an event wake-up of 10-90 us), falling back to the
    /// event after half a period. Hardware clock: wait for the own release.
    #[inline]
    pub(super) fn pace(&mut self) {
        let (period, poll) = (self.timing.period_ns, self.timing.poll_ns);
        if self.timing.clock == ClockMode::Hardware {
            wait_until_ns(self.sched.next_release_ns(), 50_000.min(period / 4));
            return;
        }
        let ports = &self.ports;
        match self.last.cmd.filter(|_| poll > 0) {
            // Overdue: the controller is late or gone. Check every half period so that
            // the watchdog trips on time. A high-resolution sleep, not the listener's
            // timed wait: its timeout is a socket timeout, rounded up to kernel ticks (a
            // 0.5 ms wait took 8 ms here, and a chaos run saw safe stops 25-26 ms after
            // the last command instead of 20-22).
            Some(last) if now_ns() > last.release_time_ns.saturating_add(2 * period) => {
                rtsys::clock::sleep_until_ns(now_ns().saturating_add(period / 2));
                take_events(&ports.command_ready);
            }
            Some(last) => {
                let due = last.release_time_ns.saturating_add(period).min(now_ns().saturating_add(period));
                if now_ns() + poll < due {
                    rtsys::clock::sleep_until_ns(due - poll);
                }
                let give_up = due.saturating_add(period / 2);
                while !ports.commands.has_samples().unwrap_or(true) && now_ns() < give_up {}
                if !ports.commands.has_samples().unwrap_or(true) {
                    wait_event(&ports.command_ready, Duration::from_nanos(period));
                }
                take_events(&ports.command_ready);
            }
            None => {
                wait_event(&ports.command_ready, Duration::from_nanos(period * 3 / 2));
            }
        }
    }
}

/// The simulated clock `clock_ns` moved onto the controller's release grid: the first
/// time at or after it that is a whole number of periods from `release_ns`. A state is
/// stamped with this clock (`measured_at_ns`); off the grid, every stamp would be early
/// by the same fraction of a period and the report would compare the arm with an older
/// reference than the one it was at. Moves forward by less than a period; on the grid,
/// changes nothing.
pub(super) fn on_grid(clock_ns: u64, release_ns: u64, period_ns: u64) -> u64 {
    if period_ns == 0 {
        return clock_ns;
    }
    if clock_ns <= release_ns {
        release_ns - (release_ns - clock_ns) / period_ns * period_ns
    } else {
        release_ns + (clock_ns - release_ns).div_ceil(period_ns) * period_ns
    }
}

#[cfg(test)]
mod tests {
    use super::on_grid;

    #[test]
    fn a_clock_off_the_release_grid_moves_forward_onto_it_by_less_than_a_period() {
        let p = 1_000_000;
        let release = 50 * p + 123;
        for clock in [release, release - 3 * p, release + 2 * p, release - 850_000, release + 1, release - 7 * p - 1] {
            let t = on_grid(clock, release, p);
            assert!(t >= clock && t - clock < p, "{clock} -> {t}");
            assert_eq!((t as i128 - release as i128).rem_euclid(p as i128), 0, "{clock} -> {t}");
        }
        assert_eq!(on_grid(release - 3 * p, release, p), release - 3 * p, "on the grid: unchanged");
        assert_eq!(on_grid(release - 850_000, release, p), release, "0.85 periods behind: onto the release");
    }
}
