//! The mapping from the samples' publish times (CLOCK_MONOTONIC ns) to the wall-clock
//! log times of `run.mcap` (ns since the Unix epoch), taken once at start and written in
//! the file's metadata (record `clock`) so that a reader can undo it.

use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

/// One pair of readings of the two clocks, taken together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClockMap {
    /// CLOCK_MONOTONIC at the mapping (ns).
    pub monotonic_ns: u64,
    /// Wall clock at the same instant (ns since the Unix epoch).
    pub unix_ns: u64,
}

impl ClockMap {
    /// Read both clocks now.
    pub fn now() -> ClockMap {
        let unix_ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
        ClockMap { monotonic_ns: rtsys::clock::now_ns(), unix_ns }
    }

    /// The wall-clock time of a CLOCK_MONOTONIC instant (ns since the epoch):
    /// `unix_ns + (t - monotonic_ns)`, saturating at 0 and `u64::MAX`.
    pub fn to_unix_ns(&self, monotonic_ns: u64) -> u64 {
        if monotonic_ns >= self.monotonic_ns {
            self.unix_ns.saturating_add(monotonic_ns - self.monotonic_ns)
        } else {
            self.unix_ns.saturating_sub(self.monotonic_ns - monotonic_ns)
        }
    }

    /// The inverse of [`ClockMap::to_unix_ns`] (CLOCK_MONOTONIC ns).
    pub fn to_monotonic_ns(&self, unix_ns: u64) -> u64 {
        if unix_ns >= self.unix_ns {
            self.monotonic_ns.saturating_add(unix_ns - self.unix_ns)
        } else {
            self.monotonic_ns.saturating_sub(self.unix_ns - unix_ns)
        }
    }

    /// The metadata record `clock`: `monotonic_ns`, `unix_ns` and the rule, in words.
    pub fn metadata(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("monotonic_ns".to_string(), self.monotonic_ns.to_string()),
            ("unix_ns".to_string(), self.unix_ns.to_string()),
            (
                "rule".to_string(),
                "log_time_ns = unix_ns + (publish_ns - monotonic_ns); publish_ns is the sample's CLOCK_MONOTONIC publish time, kept in every rtbot.* message"
                    .to_string(),
            ),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mapping_is_a_shift_and_its_inverse_undoes_it() {
        let m = ClockMap { monotonic_ns: 5_000_000_000, unix_ns: 1_700_000_000_000_000_000 };
        assert_eq!(m.to_unix_ns(5_000_000_000), m.unix_ns);
        assert_eq!(m.to_unix_ns(5_000_000_123), m.unix_ns + 123);
        assert_eq!(m.to_unix_ns(4_000_000_000), m.unix_ns - 1_000_000_000);
        for t in [0, 1, 4_999_999_999, 5_000_000_001, 90_000_000_000] {
            assert_eq!(m.to_monotonic_ns(m.to_unix_ns(t)), t);
        }
        let early = ClockMap { monotonic_ns: 10, unix_ns: 3 };
        assert_eq!(early.to_unix_ns(0), 0, "saturates before the epoch");
    }

    #[test]
    fn two_readings_agree_with_the_wall_clock_within_a_second() {
        let m = ClockMap::now();
        let unix = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos() as u64;
        let mapped = m.to_unix_ns(rtsys::clock::now_ns());
        assert!(mapped.abs_diff(unix) < 1_000_000_000, "{mapped} vs {unix}");
    }
}
