//! The latency histograms of the run files and their summary (`report.json`,
//! `controller.json`, the bridge's network section, `rtbot bench`): HdrHistograms of
//! nanoseconds, 1 ns to [`HIGH_NS`] with [`SIGFIG`] significant digits, summarized as
//! `{count, p50_ns, p90_ns, p99_ns, p999_ns, p9999_ns, max_ns}`.

use hdrhistogram::{CreationError, Histogram};
use serde::{Deserialize, Serialize};

/// Highest value a latency histogram holds (ns): 100 s.
pub const HIGH_NS: u64 = 100_000_000_000;
/// Significant digits of a latency histogram.
pub const SIGFIG: u8 = 3;

/// A new latency histogram (ns): 1 ns to [`HIGH_NS`], [`SIGFIG`] digits.
pub fn histogram() -> Result<Histogram<u64>, CreationError> {
    Histogram::new_with_bounds(1, HIGH_NS, SIGFIG)
}

/// Percentiles of one latency (ns); all 0 when `count` is 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Values recorded.
    pub count: u64,
    /// Median (ns).
    pub p50_ns: u64,
    /// 90th percentile (ns).
    pub p90_ns: u64,
    /// 99th percentile (ns).
    pub p99_ns: u64,
    /// 99.9th percentile (ns).
    pub p999_ns: u64,
    /// 99.99th percentile (ns).
    pub p9999_ns: u64,
    /// Largest value (ns).
    pub max_ns: u64,
}

impl LatencySummary {
    /// Summary of a histogram of nanoseconds.
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return LatencySummary::default();
        }
        LatencySummary {
            count: h.len(),
            p50_ns: h.value_at_quantile(0.5),
            p90_ns: h.value_at_quantile(0.9),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            p9999_ns: h.value_at_quantile(0.9999),
            max_ns: h.max(),
        }
    }
}
