//! What the loop counts and measures: preallocated latency histograms and counters
//! (recording never allocates).

use contract::wire::Reject;
use hdrhistogram::Histogram;

/// Per-tick latency histograms (ns).
pub(crate) struct Histograms {
    /// Actual minus scheduled release.
    pub wake: Histogram<u64>,
    /// State intake + step.
    pub compute: Histogram<u64>,
    /// The step alone (the law's feedback where its reference half was prepared; the
    /// whole step otherwise).
    pub step: Histogram<u64>,
    /// [`crate::step::Controller::prepare`] in the spin before the release (the
    /// reference half: the supervisor, IK, the reference's own terms, and the warm-up
    /// of the feedback), off the path from the state to the command.
    pub prepare: Histogram<u64>,
    /// Age of the state used, at wake-up.
    pub state_age: Histogram<u64>,
    /// State publish to the answering command's publish.
    pub round_trip: Histogram<u64>,
}

impl Histograms {
    pub fn new() -> Result<Self, hdrhistogram::CreationError> {
        let h = contract::latency::histogram;
        Ok(Histograms { wake: h()?, compute: h()?, step: h()?, prepare: h()?, state_age: h()?, round_trip: h()? })
    }
}

/// `{count, p50_ns, ..., max_ns}` of a histogram, for `controller.json`.
pub(crate) fn summary(h: &Histogram<u64>) -> serde_json::Value {
    serde_json::to_value(contract::latency::LatencySummary::of(h)).unwrap_or_default()
}

/// Counters of the loop.
#[derive(Default, Debug)]
pub(crate) struct Counters {
    pub ticks: u64,
    pub deadline_misses: u64,
    pub rejected_states: u64,
    pub rejected_operator: u64,
    pub rejected_by_code: [u64; Reject::CODES],
    /// Ticks without a fresh state after the hardware's first one (hardware lost).
    pub stale_ticks: u64,
    /// Ticks before the hardware's first fresh state (waiting for it to start).
    pub waiting_ticks: u64,
    pub limit_clamped_ticks: u64,
    pub first_reject: Option<Reject>,
    pub running_ticks: u64,
    /// Running ticks whose tracking error is unknown (no measurement at a known instant).
    pub tracking_unknown_ticks: u64,
    pub tracking_max_m: f64,
    pub tracking_sq_sum: f64,
    pub force_sum_n: f64,
    pub force_sq_sum: f64,
}

impl Counters {
    /// Count a rejected state by reason, keeping the first reason.
    pub fn reject_state(&mut self, r: Reject) {
        self.rejected_states += 1;
        self.rejected_by_code[r.code()] += 1;
        self.first_reject.get_or_insert(r);
    }

    /// Fold one running tick's tracking error (m) and contact force magnitude (N) in.
    pub fn running_tick(&mut self, tracking_error_m: f64, force_n: f64) {
        self.running_ticks += 1;
        self.tracking_max_m = self.tracking_max_m.max(tracking_error_m);
        self.tracking_sq_sum += tracking_error_m * tracking_error_m;
        self.force_sum_n += force_n;
        self.force_sq_sum += force_n * force_n;
    }

    /// `(max, rms)` tracking error (m) and `(mean, std)` force (N) over running ticks.
    pub fn task_summary(&self) -> ((f64, f64), (f64, f64)) {
        let n = self.running_ticks.max(1) as f64;
        let mean = self.force_sum_n / n;
        let std = (self.force_sq_sum / n - mean * mean).max(0.0).sqrt();
        ((self.tracking_max_m, (self.tracking_sq_sum / n).sqrt()), (mean, std))
    }
}
