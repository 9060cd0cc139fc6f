//! Who sends bad samples: a [`SenderLedger`] per stream, and each bad publisher named
//! (node, pid) at its first bad sample, while it is still connected.
//!
//! The monitor is not real-time, so it can afford the lookup (it reads iceoryx2's node
//! files) at once; the controller and the hardware side only count in their loops and
//! name at exit. A publisher that sends [`contract::senders::IGNORE_AFTER`] bad samples
//! in a row is ignored here too: its samples no longer reach the statistics.
//!
//! It also tells whether a stream's owner ([`contract::ownership`]) is still there when
//! another publisher's sample comes ([`Peers::owner_gone`]): a controller or hardware
//! side restarted at once after a SIGKILL is a take-over, not a second publisher.

use crate::aggregate::StreamKind;
use contract::ports::{Ipc, PublisherNode};
use contract::senders::{SenderLedger, SenderReport};
use contract::wire::{CommandSample, Reject, StateSample, TelemetrySample};
use std::collections::HashMap;

/// Publishers named so far, at most this many (bounded memory).
const NAMES_KEEP: usize = 256;

/// Name lookups (and lines about bad publishers) per second, at most.
const LOOKUPS_PER_S: u32 = 8;

/// Lines about bad publishers not yet taken, at most this many (older ones dropped).
const NOTICES_KEEP: usize = 64;

/// A stream's owner found alive is not looked up again for this long (ns): a live
/// second publisher (only possible on a service created without the contract's
/// `max_publishers(1)`) costs at most 20 lookups a second.
const OWNER_RECHECK_NS: u64 = 50_000_000;

/// Per-stream ledgers and the names of bad publishers.
#[derive(Default)]
pub struct Peers {
    ledgers: [SenderLedger; 3],
    /// Per stream: the owner last found alive (or not known dead) and until when that
    /// answer stands (ns).
    owner_checked: [(u128, u64); 3],
    names: HashMap<u128, PublisherNode>,
    window_start_ns: u64,
    lookups_in_window: u32,
    notices: Vec<String>,
}

fn index(s: StreamKind) -> usize {
    match s {
        StreamKind::Telemetry => 0,
        StreamKind::State => 1,
        StreamKind::Command => 2,
    }
}

fn service(ipc: &Ipc, s: StreamKind) -> String {
    match s {
        StreamKind::Telemetry => ipc.prefix.telemetry(),
        StreamKind::State => ipc.prefix.state(),
        StreamKind::Command => ipc.prefix.command(),
    }
}

impl Peers {
    /// Judge one sample of `origin` on `stream` with `check` (the aggregator's fold,
    /// which validates). A publisher's first bad sample, and the bad sample that gets it
    /// ignored (once per time it becomes ignored), each give one line naming it
    /// ([`Peers::take_notices`]).
    pub fn judge(
        &mut self,
        ipc: &Ipc,
        stream: StreamKind,
        origin: u128,
        now_ns: u64,
        check: impl FnOnce() -> Result<(), Reject>,
    ) -> Result<(), Reject> {
        let ledger = &mut self.ledgers[index(stream)];
        let r = ledger.judge(origin, now_ns, check);
        // A sample dropped unread because its publisher is ignored says nothing new.
        let Err(e) = r else { return r };
        if matches!(e, Reject::IgnoredSender { .. }) {
            return r;
        }
        let rec = ledger.get(origin).copied().unwrap_or_default();
        let first = rec.rejected == 1;
        let now_ignored = rec.bad_in_a_row == ledger.ignore_after();
        if (first || now_ignored) && self.may_look_up(now_ns) {
            let who = self.name(ipc, stream, origin);
            let line = if now_ignored {
                format!(
                    "monitor: {who} sent {} bad {} samples in a row; ignoring it (for 1 s at a time while it keeps sending bad ones)",
                    rec.bad_in_a_row,
                    stream.name()
                )
            } else {
                format!("monitor: bad {} sample from {who}: {e}", stream.name())
            };
            self.notice(line);
        }
        r
    }

    /// Whether `owner`, the publisher that owns `stream`, is gone: no longer connected to
    /// the service (iceoryx2 removed it with its dead node, as a restarted peer's node
    /// does when it is created) or its node dead. Asked when a sample of another
    /// publisher comes; a live owner is not asked about again for [`OWNER_RECHECK_NS`].
    /// When it cannot be told, `false` (the aggregator's silence rule decides). A gone
    /// owner gives one line.
    pub fn owner_gone(&mut self, ipc: &Ipc, stream: StreamKind, owner: u128, now_ns: u64) -> bool {
        let checked = &mut self.owner_checked[index(stream)];
        if checked.0 == owner && now_ns < checked.1 {
            return false;
        }
        let svc = service(ipc, stream);
        let alive = match stream {
            StreamKind::Telemetry => ipc.publisher_alive::<TelemetrySample>(&svc, owner),
            StreamKind::State => ipc.publisher_alive::<StateSample>(&svc, owner),
            StreamKind::Command => ipc.publisher_alive::<CommandSample>(&svc, owner),
        };
        if alive != Some(false) {
            *checked = (owner, now_ns.saturating_add(OWNER_RECHECK_NS));
            return false;
        }
        let pid = contract::ports::pid_of_iceoryx2_id(owner);
        self.notice(format!(
            "monitor: the {} publisher of pid {pid} is gone; the next one takes the stream over",
            stream.name()
        ));
        true
    }

    fn notice(&mut self, line: String) {
        if self.notices.len() >= NOTICES_KEEP {
            self.notices.remove(0);
        }
        self.notices.push(line);
    }

    /// The lines about publishers (bad ones, gone owners) since the last call.
    pub fn take_notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }

    /// At most [`LOOKUPS_PER_S`] name lookups (and lines) per second, so that a peer
    /// that keeps making new publishers can neither flood the output nor slow the drain.
    fn may_look_up(&mut self, now_ns: u64) -> bool {
        if now_ns >= self.window_start_ns.saturating_add(1_000_000_000) {
            self.window_start_ns = now_ns;
            self.lookups_in_window = 0;
        }
        self.lookups_in_window += 1;
        self.lookups_in_window <= LOOKUPS_PER_S
    }

    /// The node behind `origin`, looked up once (while it is connected).
    fn name(&mut self, ipc: &Ipc, stream: StreamKind, origin: u128) -> PublisherNode {
        if let Some(n) = self.names.get(&origin).filter(|n| n.node_name.is_some()) {
            return n.clone();
        }
        let svc = service(ipc, stream);
        let n = match stream {
            StreamKind::Telemetry => ipc.describe_publisher::<TelemetrySample>(&svc, origin),
            StreamKind::State => ipc.describe_publisher::<StateSample>(&svc, origin),
            StreamKind::Command => ipc.describe_publisher::<CommandSample>(&svc, origin),
        };
        if self.names.len() < NAMES_KEEP {
            self.names.insert(origin, n.clone());
        }
        n
    }

    /// Reports of every publisher that sent a bad sample or was refused as not the
    /// owner, on all streams.
    pub fn reports(&self, ipc: &Ipc) -> Vec<SenderReport> {
        let mut out = Vec::new();
        for s in [StreamKind::Telemetry, StreamKind::State, StreamKind::Command] {
            let ledger = &self.ledgers[index(s)];
            for r in ledger.records().filter(|r| r.refused_any()) {
                let n = self.names.get(&r.origin);
                out.push(SenderReport::new(
                    &service(ipc, s),
                    r,
                    ledger.ignore_after(),
                    n.and_then(|n| n.node_name.clone()),
                    n.and_then(|n| n.pid),
                ));
            }
        }
        out
    }
}
