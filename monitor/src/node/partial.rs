//! `report.partial.json`: the report so far, written at start-up and then every second
//! (atomically), for a crash of the monitor or of the machine.

use crate::report::{self, Report};
use std::path::Path;

/// Why a partial report is incomplete, `elapsed_ns` after the monitor started.
pub(super) fn reason(elapsed_ns: u64) -> String {
    let t = elapsed_ns as f64 * 1e-9;
    format!(
        "partial report written by the running monitor {t:.1} s after it started (the verdict is of the ticks so far); report.json replaces it when the monitor finishes, so without a report.json the monitor (or the machine) stopped before the end; the recorded files hold the data up to about this point"
    )
}

/// The writer, with its buffer kept from one write to the next.
#[derive(Default)]
pub(super) struct PartialReport {
    buf: Vec<u8>,
    failed: bool,
}

impl PartialReport {
    /// Size the buffer for the worst case at start-up (see
    /// [`report::prewarm_partial_report`]).
    pub fn prewarm(&mut self, rep: &Report) {
        if let Err(e) = report::prewarm_partial_report(rep.clone(), &mut self.buf) {
            eprintln!("monitor: cannot size the partial report's buffer ({e}); recording goes on");
        }
    }

    /// Write it; the first failure is said once.
    pub fn write(&mut self, dir: &Path, rep: &Report) {
        if let Err(e) = report::write_partial_report(dir, rep, &mut self.buf)
            && !self.failed
        {
            self.failed = true;
            eprintln!("monitor: cannot write the partial report ({e}); recording goes on");
        }
    }
}
