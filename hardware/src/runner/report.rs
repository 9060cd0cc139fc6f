//! `hardware.json`: the hardware side's counters, written at the end of the run into
//! the run folder (only with `--run-dir`).

use super::counters::Counters;
use contract::senders::SenderReport;
use contract::wire::{ProcessInfo, Reject};
use std::path::Path;

/// The document.
pub(crate) fn document(
    name: &str,
    c: &Counters,
    safe_stop_events: u64,
    bad_senders: &[SenderReport],
    info: &ProcessInfo,
    granted: &str,
) -> serde_json::Value {
    let rejected: serde_json::Map<String, serde_json::Value> =
        Reject::by_reason(&c.rejected_by_code).map(|(n, v)| (n.to_string(), serde_json::json!(v))).collect();
    serde_json::json!({
        "periods": c.periods,
        "commands_applied": c.commands,
        "rejected_commands": c.rejected,
        "rejected_by_reason": rejected,
        "missed_periods": c.missed,
        "safe_stop_events": safe_stop_events,
        "bad_senders": bad_senders,
        "hardware": name,
        "process": {"pid": info.pid, "core": info.core, "policy": if info.sched_policy == 1 { "SCHED_FIFO" } else { "SCHED_OTHER" },
                    "priority": info.sched_priority, "memory_locked": info.memory_locked == 1, "granted": granted},
    })
}

/// Write `hardware.json` into `dir`, atomically (whole or absent). A failure (a full disk)
/// is said once and does not change the process's result: the run's outcome notes the
/// missing file.
pub(crate) fn write(dir: &Path, doc: &serde_json::Value) {
    let path = dir.join("hardware.json");
    let text = serde_json::to_string_pretty(doc).unwrap_or_default();
    let result = std::fs::create_dir_all(dir).and_then(|()| rtsys::files::write_atomic(&path, text.as_bytes(), true));
    if let Err(e) = result {
        eprintln!("hardware: cannot write {}: {e}; the run's report says it is missing", path.display());
    }
}
