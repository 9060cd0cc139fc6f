//! `controller.json`: the controller's own histograms and counters, written at the end
//! of the run into the run folder (only with `--run-dir`).

use super::stats::{Counters, Histograms, summary};
use contract::senders::SenderReport;
use contract::wire::{ProcessInfo, Reject};
use robot::preflight::PreflightReport;
use std::path::Path;

/// What `controller.json` holds besides the counters and histograms.
pub(crate) struct ReportContext<'a, const N: usize> {
    pub rate_hz: f64,
    /// The control law that ran (`[controller] law`).
    pub law: &'static str,
    pub clock: &'static str,
    pub overruns: u64,
    /// Steps whose reference half was computed before the release (`Controller::prepare`).
    pub prepared_steps: u64,
    pub bad_senders: &'a [SenderReport],
    pub info: ProcessInfo,
    pub granted: String,
    pub preflight: &'a PreflightReport<N>,
    /// Each joint's kind: the preflight's range in degrees only for revolute joints.
    pub kinds: [robot::JointKind; N],
}

/// The document.
pub(crate) fn document<const N: usize>(cx: &ReportContext<N>, c: &Counters, h: &Histograms) -> serde_json::Value {
    let rejected: serde_json::Map<String, serde_json::Value> =
        Reject::by_reason(&c.rejected_by_code).map(|(n, v)| (n.to_string(), serde_json::json!(v))).collect();
    let info = &cx.info;
    serde_json::json!({
        "rate_hz": cx.rate_hz,
        "law": cx.law,
        "clock": cx.clock,
        "ticks": c.ticks,
        "deadline_misses": c.deadline_misses,
        "overruns": cx.overruns,
        "prepared_steps": cx.prepared_steps,
        "stale_state_ticks": c.stale_ticks,
        "waiting_ticks": c.waiting_ticks,
        "rejected_states": c.rejected_states,
        "rejected_states_by_reason": rejected,
        "rejected_operator_requests": c.rejected_operator,
        "bad_senders": cx.bad_senders,
        "limit_clamped_ticks": c.limit_clamped_ticks,
        "latency": {
            "wake": summary(&h.wake),
            "compute": summary(&h.compute),
            "step": summary(&h.step),
            "prepare": summary(&h.prepare),
            "state_age": summary(&h.state_age),
            "round_trip": summary(&h.round_trip),
        },
        "process": {
            "pid": info.pid, "core": info.core,
            "policy": if info.sched_policy == 1 { "SCHED_FIFO" } else { "SCHED_OTHER" },
            "priority": info.sched_priority, "memory_locked": info.memory_locked == 1,
            "dma_latency_held": info.dma_latency_held == 1,
            "granted": cx.granted,
        },
        "preflight": {
            "min_manipulability": cx.preflight.min_manipulability,
            // In degrees for revolute joints (null for a prismatic one); in rad or m all.
            "q_min_deg": degrees(&cx.kinds, cx.preflight.q_min.as_slice()),
            "q_max_deg": degrees(&cx.kinds, cx.preflight.q_max.as_slice()),
            "q_min": cx.preflight.q_min.as_slice(),
            "q_max": cx.preflight.q_max.as_slice(),
            "joint_kinds": cx.kinds.iter().map(|k| k.name()).collect::<Vec<_>>(),
        },
    })
}

/// Joint values (rad or m) in degrees, `None` (JSON null) for prismatic joints.
pub(crate) fn degrees(kinds: &[robot::JointKind], q: &[f64]) -> Vec<Option<f64>> {
    kinds.iter().zip(q).map(|(k, v)| k.degrees(*v)).collect()
}

/// Write `controller.json` into `dir`, atomically (whole or absent). A failure (a full disk)
/// is said once and does not change the process's result: the run's outcome notes the
/// missing file.
pub(crate) fn write(dir: &Path, doc: &serde_json::Value) {
    let path = dir.join("controller.json");
    let text = serde_json::to_string_pretty(doc).unwrap_or_default();
    let result = std::fs::create_dir_all(dir).and_then(|()| rtsys::files::write_atomic(&path, text.as_bytes(), true));
    if let Err(e) = result {
        eprintln!("controller: cannot write {}: {e}; the run's report says it is missing", path.display());
    }
}
