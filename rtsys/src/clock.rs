//! `CLOCK_MONOTONIC` time in nanoseconds and absolute-time sleeping.

/// Nanoseconds on `CLOCK_MONOTONIC` (the same clock in every process of the machine).
#[inline]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: valid pointer to a timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleep until the absolute `CLOCK_MONOTONIC` time `t_ns` (restarts after signals).
#[inline]
pub fn sleep_until_ns(t_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
    };
    loop {
        // SAFETY: valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let r = unsafe { libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut()) };
        if r != libc::EINTR {
            return;
        }
    }
}

/// Sleep until `t_ns - spin_ns`, then spin on the clock until `t_ns`. Returns the wake
/// time (ns). With `spin_ns = 0` this is a plain absolute sleep.
#[inline]
pub fn wait_until_ns(t_ns: u64, spin_ns: u64) -> u64 {
    if spin_ns > 0 && t_ns > spin_ns {
        let now = now_ns();
        if now + spin_ns < t_ns {
            sleep_until_ns(t_ns - spin_ns);
        }
        loop {
            let now = now_ns();
            if now >= t_ns {
                return now;
            }
            // No PAUSE: in a VM it can trap to the hypervisor (pause-loop exiting).
        }
    } else {
        sleep_until_ns(t_ns);
        now_ns()
    }
}

/// Periodic release times with an overrun policy like ros2_control's loop: a release
/// that is late by less than a period runs at once; releases more than a whole period
/// in the past are skipped (and counted as overruns) instead of being run back to
/// back, so the loop keeps its phase.
#[derive(Clone, Debug)]
pub struct Schedule {
    period_ns: u64,
    next_ns: u64,
    tick: u64,
    overruns: u64,
}

impl Schedule {
    /// First release at `start_ns`, then every `period_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        Schedule { period_ns, next_ns: start_ns, tick: 0, overruns: 0 }
    }

    /// The period (ns).
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// The next release time (ns).
    pub fn next_release_ns(&self) -> u64 {
        self.next_ns
    }

    /// Index of the next release.
    pub fn next_tick(&self) -> u64 {
        self.tick
    }

    /// Releases skipped so far.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Advance after running the tick released at `next_release_ns()`, given the time
    /// now (ns). Returns how many releases were skipped.
    pub fn advance(&mut self, now_ns: u64) -> u64 {
        self.next_ns += self.period_ns;
        self.tick += 1;
        let mut skipped = 0;
        if now_ns >= self.next_ns + self.period_ns {
            skipped = (now_ns - self.next_ns) / self.period_ns;
            self.next_ns += skipped * self.period_ns;
            self.tick += skipped;
            self.overruns += skipped;
        }
        skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_is_monotonic_and_sleep_reaches_its_target() {
        let a = now_ns();
        let target = a + 2_000_000;
        let woke = wait_until_ns(target, 0);
        assert!(woke >= target);
        let woke = wait_until_ns(now_ns() + 1_000_000, 200_000);
        assert!(woke >= a + 3_000_000);
    }

    #[test]
    fn schedule_skips_missed_periods() {
        let mut s = Schedule::new(1_000, 100);
        assert_eq!(s.advance(1_050), 0);
        assert_eq!(s.next_release_ns(), 1_100);
        // Woke at 1_450, the tick of 1_100 ran very late: 1_200 and 1_300 are more than a
        // period in the past and are skipped; 1_400 runs at once (late by less than a period).
        assert_eq!(s.advance(1_450), 2);
        assert_eq!(s.next_release_ns(), 1_400);
        assert_eq!(s.next_tick(), 4);
        assert_eq!(s.overruns(), 2);
        assert_eq!(s.advance(1_520), 0);
        assert_eq!(s.next_release_ns(), 1_500);
    }
}
