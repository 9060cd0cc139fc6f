//! `hardware.json`: the hardware side's counters, written at the end of the run into
//! the run folder (only with `--run-dir`).

use super::counters::Counters;
use anyhow::Context;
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

/// Write `hardware.json` into `dir`.
pub(crate) fn write(dir: &Path, doc: &serde_json::Value) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).ok();
    let path = dir.join("hardware.json");
    std::fs::write(&path, serde_json::to_string_pretty(doc)?).with_context(|| format!("writing {}", path.display()))
}
