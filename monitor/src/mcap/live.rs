//! The live view's share of the samples. The live server has a foxglove context of its
//! own, apart from the recording's, and gets at most one sample per stream every period
//! (`--foxglove-hz`, [`DEFAULT_LIVE_HZ`] by default: a screen shows no more), plus every sample that changes
//! what its logs say (a deadline miss, hardware lost or back, the run's end, a status
//! change, a rejected command), so its log channels are the recording's. `run.mcap`
//! keeps every sample. On a machine whose cores the loop uses, a client on every
//! channel at the full rate cost the loop measurable wake-up latency
//! (`docs/foxglove.md`); a tenth of the messages costs a tenth of the encoding.

use super::writer::Event;
use contract::wire::{Status, TelemetryFlags};

/// The live view's rate per stream by default (Hz).
pub const DEFAULT_LIVE_HZ: f64 = 100.0;
/// The highest `--foxglove-hz` (Hz): the loop's highest rate.
pub const MAX_LIVE_HZ: f64 = 10_000.0;

/// `--foxglove-hz` must be in (0, [`MAX_LIVE_HZ`]] Hz.
pub fn check_rate(hz: f64) -> Result<(), String> {
    if hz.is_finite() && hz > 0.0 && hz <= MAX_LIVE_HZ {
        Ok(())
    } else {
        Err(format!("--foxglove-hz must be in (0, {MAX_LIVE_HZ}] Hz, got {hz}"))
    }
}

/// Decides which samples the live view gets (pure).
#[derive(Clone, Debug)]
pub struct Decimator {
    period_ns: u64,
    next_telemetry_ns: u64,
    next_state_ns: u64,
    next_command_ns: u64,
    last_flags: Option<TelemetryFlags>,
    last_status: Option<Status>,
    last_rejected: u64,
    /// Samples passed to the live view.
    pub passed: u64,
    /// Samples kept from it (all of them are in the recording).
    pub skipped: u64,
}

/// Whether a sample at `t_ns` is due on a stream whose next slot is `next_ns`; moves the
/// slot on. Slots lie on a grid of `period_ns`, and a sample within half a period
/// before its slot takes it, so publish-time jitter does not drop samples (a 1 kHz
/// stream at 1000 Hz passes whole). A first sample, one more than a period past its
/// slot (after a gap) or two periods before it (a clock that went back) starts the
/// grid again from itself.
fn due(next_ns: &mut u64, t_ns: u64, period_ns: u64) -> bool {
    let resync =
        *next_ns == 0 || t_ns >= next_ns.saturating_add(period_ns) || t_ns.saturating_add(2 * period_ns) < *next_ns;
    if resync {
        *next_ns = t_ns.saturating_add(period_ns);
        true
    } else if t_ns.saturating_add(period_ns / 2) >= *next_ns {
        *next_ns = next_ns.saturating_add(period_ns);
        true
    } else {
        false
    }
}

impl Decimator {
    /// At most `hz` samples per second of each stream (see [`check_rate`]).
    pub fn new(hz: f64) -> Self {
        Decimator {
            period_ns: (1e9 / hz).round() as u64,
            next_telemetry_ns: 0,
            next_state_ns: 0,
            next_command_ns: 0,
            last_flags: None,
            last_status: None,
            last_rejected: 0,
            passed: 0,
            skipped: 0,
        }
    }

    /// The rate it passes each stream at (Hz).
    pub fn rate_hz(&self) -> f64 {
        1e9 / self.period_ns as f64
    }

    /// Whether the live view gets `ev`.
    pub fn pass(&mut self, ev: &Event) -> bool {
        let pass = match ev {
            Event::Telemetry(s) => {
                let lost = TelemetryFlags::HARDWARE_LOST;
                let changed = self.last_flags.is_none_or(|f| f.contains(lost) != s.flags.contains(lost));
                self.last_flags = Some(s.flags);
                let event = s.flags.intersects(TelemetryFlags::DEADLINE_MISS | TelemetryFlags::FINAL) || changed;
                due(&mut self.next_telemetry_ns, s.header.publish_time_ns, self.period_ns) || event
            }
            Event::State(s) => {
                let event = self.last_status != Some(s.status) || s.rejected_commands != self.last_rejected;
                self.last_status = Some(s.status);
                self.last_rejected = s.rejected_commands;
                due(&mut self.next_state_ns, s.header.publish_time_ns, self.period_ns) || event
            }
            Event::Command(c) => due(&mut self.next_command_ns, c.header.publish_time_ns, self.period_ns),
            Event::Operator(..) => true,
        };
        if pass {
            self.passed += 1
        } else {
            self.skipped += 1
        }
        pass
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use contract::wire::{StateSample, TelemetrySample};

    fn telemetry(t_ns: u64, flags: TelemetryFlags) -> Event {
        let mut s = TelemetrySample::default();
        s.header.publish_time_ns = t_ns;
        s.flags = flags;
        Event::Telemetry(s)
    }

    fn state(t_ns: u64, status: Status, rejected: u64) -> Event {
        let mut s = StateSample::default();
        s.header.publish_time_ns = t_ns;
        s.status = status;
        s.rejected_commands = rejected;
        Event::State(s)
    }

    #[test]
    fn a_1_khz_stream_reaches_the_live_view_at_100_hz() {
        let mut d = Decimator::new(DEFAULT_LIVE_HZ);
        let passed =
            (0..1000u64).filter(|k| d.pass(&telemetry(1_000_000 + k * 1_000_000, TelemetryFlags::empty()))).count();
        // One per 10 ms slot from the first sample on; the slot at 1 s is taken half a
        // period early, inside the second.
        assert_eq!(passed, 101);
        assert_eq!((d.passed, d.skipped), (101, 899));
        let mut all = Decimator::new(1000.0);
        assert!((0..1000u64).all(|k| all.pass(&telemetry(1_000_000 + k * 1_000_000, TelemetryFlags::empty()))));
    }

    /// Publish times jitter by microseconds: the rate holds and no sample is lost at the
    /// stream's own rate.
    #[test]
    fn jittered_publish_times_keep_the_rate() {
        let mut rng = robot::rng::XorShift::from_state(7);
        let times: Vec<u64> = (0..10_000u64)
            .map(|k| 1_000_000 + k * 1_000_000 + (rng.uniform(-5e3, 5e3) as i64 + 5_000) as u64)
            .collect();
        let mut d = Decimator::new(DEFAULT_LIVE_HZ);
        let n = times.iter().filter(|t| d.pass(&telemetry(**t, TelemetryFlags::empty()))).count();
        // One per 10 ms slot from the first sample on (the last slot, at 10 s, is taken
        // half a period early).
        assert!((1000..=1001).contains(&n), "100 Hz over 10 s: {n}");
        let mut all = Decimator::new(1000.0);
        assert!(
            times.iter().all(|t| all.pass(&telemetry(*t, TelemetryFlags::empty()))),
            "1000 Hz passes a 1 kHz stream whole"
        );
    }

    #[test]
    fn a_gap_or_a_clock_that_went_back_starts_the_grid_again() {
        let mut d = Decimator::new(DEFAULT_LIVE_HZ);
        assert!(d.pass(&telemetry(1_000_000_000, TelemetryFlags::empty())));
        assert!(!d.pass(&telemetry(1_001_000_000, TelemetryFlags::empty())));
        assert!(d.pass(&telemetry(5_000_000_000, TelemetryFlags::empty())), "after a 4 s gap");
        assert!(d.pass(&telemetry(2_000_000_000, TelemetryFlags::empty())), "a clock 3 s back");
        assert!(!d.pass(&telemetry(2_001_000_000, TelemetryFlags::empty())));
        assert!(d.pass(&telemetry(2_010_000_000, TelemetryFlags::empty())));
    }

    #[test]
    fn the_rate_is_checked() {
        assert!(check_rate(100.0).is_ok() && check_rate(MAX_LIVE_HZ).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 20_000.0] {
            assert!(check_rate(bad).unwrap_err().contains("--foxglove-hz"), "{bad}");
        }
    }

    #[test]
    fn every_sample_that_changes_the_logs_reaches_the_live_view() {
        let mut d = Decimator::new(DEFAULT_LIVE_HZ);
        assert!(d.pass(&telemetry(1_000_000, TelemetryFlags::empty())));
        assert!(!d.pass(&telemetry(2_000_000, TelemetryFlags::empty())));
        assert!(d.pass(&telemetry(3_000_000, TelemetryFlags::DEADLINE_MISS)), "a miss");
        assert!(d.pass(&telemetry(4_000_000, TelemetryFlags::HARDWARE_LOST)), "hardware lost");
        assert!(!d.pass(&telemetry(5_000_000, TelemetryFlags::HARDWARE_LOST)), "still lost: nothing new");
        assert!(d.pass(&telemetry(6_000_000, TelemetryFlags::empty())), "hardware back");
        assert!(d.pass(&telemetry(7_000_000, TelemetryFlags::FINAL)), "the run's end");
        assert!(d.pass(&state(1_000_000, Status::empty(), 0)));
        assert!(!d.pass(&state(2_000_000, Status::empty(), 0)));
        assert!(d.pass(&state(3_000_000, Status::SAFE_STOP | Status::WATCHDOG, 0)), "a safe stop");
        assert!(d.pass(&state(4_000_000, Status::SAFE_STOP | Status::WATCHDOG, 1)), "a rejected command");
        assert!(!d.pass(&state(5_000_000, Status::SAFE_STOP | Status::WATCHDOG, 1)));
    }
}
