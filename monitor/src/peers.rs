//! Who sends bad samples: a [`SenderLedger`] per stream, and each bad publisher named
//! (node, pid) at its first bad sample, while it is still connected; a second publisher
//! refused as not the owner ([`Reject::NotOwner`]) is named at its first refused sample,
//! with the owner, in one line.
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

/// Name lookups (and lines about a publisher's first bad sample) per second, at most.
/// The line that a publisher is ignored, and the line that names a second publisher,
/// are printed whatever this limit: only their lookup waits (the pid then comes from
/// the publisher's id).
pub const LOOKUPS_PER_S: u32 = 8;

/// Lines about bad publishers not yet taken, at most this many (older ones dropped,
/// except the lines that a publisher is ignored: one per episode, never dropped).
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
    /// Per stream: the publisher whose sample was last accepted (the owner).
    accepted_from: [Option<u128>; 3],
    window_start_ns: u64,
    lookups_in_window: u32,
    /// Lines not yet taken; `true`: never dropped.
    notices: Vec<(bool, String)>,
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
    /// which validates and refuses a second publisher). A publisher's first bad sample
    /// (within [`LOOKUPS_PER_S`]), the bad sample that gets it ignored (once per time it
    /// becomes ignored, always), and the first sample of a second publisher refused as
    /// not the owner (always) each give one line naming it ([`Peers::take_notices`]).
    pub fn judge(
        &mut self,
        ipc: &Ipc,
        stream: StreamKind,
        origin: u128,
        now_ns: u64,
        check: impl FnOnce() -> Result<(), Reject>,
    ) -> Result<(), Reject> {
        let i = index(stream);
        let ledger = &mut self.ledgers[i];
        let r = ledger.judge(origin, now_ns, check);
        let e = match r {
            Ok(()) => {
                self.accepted_from[i] = Some(origin);
                return r;
            }
            // A sample dropped unread because its publisher is ignored says nothing new.
            Err(Reject::IgnoredSender { .. }) => return r,
            Err(e) => e,
        };
        let rec = ledger.get(origin).copied().unwrap_or_default();
        let ignore_after = ledger.ignore_after();
        if let Reject::NotOwner { owner_for_ms } = e {
            if rec.not_owner == 1 {
                self.intruder(ipc, stream, origin, owner_for_ms, now_ns);
            }
        } else if rec.bad_in_a_row == ignore_after {
            let who = self.name_if_allowed(ipc, stream, origin, now_ns);
            self.notices.push((
                true,
                format!(
                    "monitor: {who} sent {} bad {} samples in a row; ignoring it (for 1 s at a time while it keeps sending bad ones)",
                    rec.bad_in_a_row,
                    stream.name()
                ),
            ));
        } else if rec.rejected == 1 && self.may_look_up(now_ns) {
            let who = self.name(ipc, stream, origin);
            self.notice(format!("monitor: bad {} sample from {who}: {e}", stream.name()));
        }
        r
    }

    /// The line naming a second publisher of `stream` at its first refused sample, with
    /// the owner it was refused for.
    fn intruder(&mut self, ipc: &Ipc, stream: StreamKind, origin: u128, owner_for_ms: u64, now_ns: u64) {
        let who = self.name_if_allowed(ipc, stream, origin, now_ns);
        let owner = match self.accepted_from[index(stream)].filter(|o| *o != origin) {
            Some(o) => self.name_if_allowed(ipc, stream, o, now_ns),
            None => "its owner".to_string(),
        };
        let role = if stream == StreamKind::State { "hardware side" } else { "controller" };
        self.notice(format!(
            "monitor: a second {} publisher, {who}, refused: {owner} owns the stream (for {:.1} s); a second {role} on this prefix",
            stream.name(),
            owner_for_ms as f64 * 1e-3
        ));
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

    /// A line that may be dropped (the oldest such one) when [`NOTICES_KEEP`] are waiting.
    fn notice(&mut self, line: String) {
        if self.notices.len() >= NOTICES_KEEP
            && let Some(i) = self.notices.iter().position(|(keep, _)| !keep)
        {
            self.notices.remove(i);
        }
        self.notices.push((false, line));
    }

    /// The lines about publishers (bad ones, ignored ones, second ones, gone owners)
    /// since the last call.
    pub fn take_notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices).into_iter().map(|(_, l)| l).collect()
    }

    /// `origin` named: from an earlier lookup, by a lookup within [`LOOKUPS_PER_S`], or
    /// else by the pid in its id.
    fn name_if_allowed(&mut self, ipc: &Ipc, stream: StreamKind, origin: u128, now_ns: u64) -> String {
        if let Some(n) = self.names.get(&origin).filter(|n| n.node_name.is_some()) {
            return n.to_string();
        }
        if self.may_look_up(now_ns) {
            return self.name(ipc, stream, origin).to_string();
        }
        format!(
            "publisher {origin:032x} (pid {}; not looked up: more than {LOOKUPS_PER_S} lookups this second)",
            contract::ports::pid_of_iceoryx2_id(origin)
        )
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
    /// owner, on all streams: its node as looked up, its pid from the lookup or else
    /// from its id ([`contract::ports::pid_of_iceoryx2_id`]).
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
                    Some(n.and_then(|n| n.pid).unwrap_or(contract::ports::pid_of_iceoryx2_id(r.origin) as i32)),
                ));
            }
        }
        out
    }
}
