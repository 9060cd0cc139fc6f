//! Per-publisher accounting of received samples: who sent what, and who is ignored.
//!
//! Every receiver validates every sample ([`crate::wire`]). On top of that, a
//! [`SenderLedger`] remembers, per iceoryx2 publisher (its `UniquePublisherId`, which a
//! peer cannot forge: iceoryx2 writes it, not the payload), how many samples were
//! accepted and rejected. A publisher that sends [`IGNORE_AFTER`] bad samples in a row
//! is ignored for [`IGNORE_FOR_NS`]: its samples are counted as
//! [`Reject::IgnoredSender`] and not even validated, so a broken or hostile peer can
//! neither be trusted by accident (one sample that happens to pass) nor cost validation
//! time. After that its next sample is validated again: a good one readmits it, a bad
//! one ignores it for another period. So a genuine peer that sent a burst of bad
//! samples (a torque beyond the limit for 16 ms, say; the hardware's watchdog has put
//! the arm in safe stop by then anyway) is heard again a second later, while a peer
//! that keeps sending bad samples stays ignored. A restarted peer is a new publisher
//! and starts with a clean record. A valid sample refused only because another
//! publisher owns the service ([`Reject::NotOwner`], [`crate::ownership`]) is not a bad
//! sample: it is counted on its own (`not_owner`) and never gets its publisher ignored,
//! so a restarted peer that speaks before its dead predecessor's take-over time is over
//! is heard as soon as it owns the service. Nor is a valid command refused only for
//! being late ([`Reject::is_late`]): a link that stalls for 40 ms delivers a burst of
//! them, and ignoring their sender for a second would keep the arm stopped after the
//! link is back; they are refused and counted, the sender stays heard. The ledger is a fixed array: no
//! allocation, fit for the control loop. Names (node, pid) are looked up off the loop
//! with [`crate::ports::Ipc::publisher_nodes`].

use crate::wire::Reject;

/// Bad samples in a row after which a publisher is ignored.
pub const IGNORE_AFTER: u32 = 16;

/// How long a publisher stays ignored before its samples are validated again (ns).
pub const IGNORE_FOR_NS: u64 = 1_000_000_000;

/// Publishers a ledger tracks at once; the least recently seen one makes room.
pub const SENDER_SLOTS: usize = 8;

/// What one publisher sent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SenderRecord {
    /// iceoryx2's `UniquePublisherId` value.
    pub origin: u128,
    /// Samples that passed validation.
    pub accepted: u64,
    /// Samples that failed validation (before the publisher was ignored).
    pub rejected: u64,
    /// Samples dropped unread because the publisher is ignored.
    pub ignored: u64,
    /// Valid samples refused because another publisher owns the service (not bad).
    pub not_owner: u64,
    /// The current run of bad samples.
    pub bad_in_a_row: u32,
    /// Why its first bad sample was rejected.
    pub first_reject: Option<Reject>,
    /// Times it became ignored after having been heard.
    pub times_ignored: u32,
    /// When its latest bad sample at or past the threshold came (ns, the caller's clock).
    ignored_at_ns: u64,
    last_seen: u64,
}

impl SenderRecord {
    /// Whether its latest samples were bad enough to ignore it (its samples are dropped
    /// unread until [`IGNORE_FOR_NS`] after the last bad one).
    pub fn is_ignored(&self, ignore_after: u32) -> bool {
        self.bad_in_a_row >= ignore_after
    }

    /// Whether it sent anything that was not used: a bad sample, an ignored one, or one
    /// refused because another publisher owns the service (its report names it).
    pub fn refused_any(&self) -> bool {
        self.rejected + self.ignored + self.not_owner > 0
    }
}

/// Fixed-size per-publisher accounting; see the module docs.
#[derive(Clone, Debug)]
pub struct SenderLedger {
    slots: [Option<SenderRecord>; SENDER_SLOTS],
    clock: u64,
    ignore_after: u32,
}

impl Default for SenderLedger {
    fn default() -> Self {
        SenderLedger::new(IGNORE_AFTER)
    }
}

impl SenderLedger {
    /// A ledger that ignores a publisher after `ignore_after` bad samples in a row
    /// (at least 1).
    pub fn new(ignore_after: u32) -> Self {
        SenderLedger { slots: [None; SENDER_SLOTS], clock: 0, ignore_after: ignore_after.max(1) }
    }

    /// Judge one sample of `origin` received at `now_ns`: run `check` (the validation)
    /// unless the publisher is ignored, and record the outcome. Returns what the
    /// receiver must do: use the sample on `Ok`, drop it and count the reason on `Err`.
    pub fn judge(
        &mut self,
        origin: u128,
        now_ns: u64,
        check: impl FnOnce() -> Result<(), Reject>,
    ) -> Result<(), Reject> {
        let ignore_after = self.ignore_after;
        let r = self.slot(origin);
        if r.is_ignored(ignore_after) && now_ns < r.ignored_at_ns.saturating_add(IGNORE_FOR_NS) {
            r.ignored += 1;
            return Err(Reject::IgnoredSender { bad_in_a_row: r.bad_in_a_row });
        }
        match check() {
            Ok(()) => {
                r.accepted += 1;
                r.bad_in_a_row = 0;
                Ok(())
            }
            // Valid, but another publisher owns the service: not a bad sample.
            Err(e @ Reject::NotOwner { .. }) => {
                r.not_owner += 1;
                Err(e)
            }
            Err(e) => {
                r.rejected += 1;
                r.first_reject.get_or_insert(e);
                // Valid, but late (a link that held it back): the run of bad samples
                // neither grows nor ends.
                if e.is_late() {
                    return Err(e);
                }
                r.bad_in_a_row = r.bad_in_a_row.saturating_add(1);
                if r.bad_in_a_row == ignore_after {
                    r.times_ignored += 1;
                }
                if r.bad_in_a_row >= ignore_after {
                    r.ignored_at_ns = now_ns;
                }
                Err(e)
            }
        }
    }

    /// Whether `origin` is ignored now.
    pub fn is_ignored(&self, origin: u128) -> bool {
        self.get(origin).is_some_and(|r| r.is_ignored(self.ignore_after))
    }

    /// The record of `origin`, if tracked.
    pub fn get(&self, origin: u128) -> Option<&SenderRecord> {
        self.slots.iter().flatten().find(|r| r.origin == origin)
    }

    /// The tracked publishers, in no particular order.
    pub fn records(&self) -> impl Iterator<Item = &SenderRecord> {
        self.slots.iter().flatten()
    }

    /// The threshold of bad samples in a row.
    pub fn ignore_after(&self) -> u32 {
        self.ignore_after
    }

    fn slot(&mut self, origin: u128) -> &mut SenderRecord {
        self.clock += 1;
        let now = self.clock;
        let i = match self.slots.iter().position(|s| s.is_some_and(|r| r.origin == origin)) {
            Some(i) => i,
            None => {
                // A free slot, or the least recently seen publisher's.
                let i = self.slots.iter().position(Option::is_none).unwrap_or_else(|| {
                    let last_seen = |i: &usize| self.slots[*i].map_or(0, |r| r.last_seen);
                    (0..SENDER_SLOTS).min_by_key(last_seen).unwrap_or(0)
                });
                self.slots[i] = Some(SenderRecord { origin, ..Default::default() });
                i
            }
        };
        let r = self.slots[i].get_or_insert_with(Default::default);
        r.last_seen = now;
        r
    }
}

/// One publisher's record with its node, for `controller.json`, `hardware.json` and
/// the monitor's report.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SenderReport {
    /// The service its samples came on.
    pub service: String,
    /// The iceoryx2 publisher id, 32 hex digits.
    pub publisher_id: String,
    /// The node's name, when the publisher could still be looked up.
    pub node: Option<String>,
    /// The node's process id (from the publisher's id when the node is gone).
    pub pid: Option<i32>,
    /// Samples that passed validation.
    pub accepted: u64,
    /// Samples that failed validation.
    pub rejected: u64,
    /// Samples dropped unread while it was ignored.
    pub ignored: u64,
    /// Valid samples refused because another publisher owned the service.
    #[serde(default)]
    pub not_owner: u64,
    /// Whether it is ignored (its latest [`IGNORE_AFTER`] or more samples were bad).
    pub is_ignored: bool,
    /// Times it became ignored after having been heard.
    pub times_ignored: u32,
    /// Why its first bad sample was rejected.
    pub first_reject: Option<String>,
}

impl SenderReport {
    /// From a record, the service name and the looked-up node.
    pub fn new(service: &str, r: &SenderRecord, ignore_after: u32, node: Option<String>, pid: Option<i32>) -> Self {
        SenderReport {
            service: service.to_string(),
            publisher_id: format!("{:032x}", r.origin),
            node,
            pid,
            accepted: r.accepted,
            rejected: r.rejected,
            ignored: r.ignored,
            not_owner: r.not_owner,
            is_ignored: r.is_ignored(ignore_after),
            times_ignored: r.times_ignored,
            first_reject: r.first_reject.map(|e| e.to_string()),
        }
    }

    /// One line for a terminal: who, what, and the first reason.
    pub fn line(&self) -> String {
        let who = match (&self.node, self.pid) {
            (Some(n), Some(p)) => format!("node `{n}` (pid {p})"),
            (Some(n), None) => format!("node `{n}`"),
            (None, Some(p)) => format!("a publisher that is gone (pid {p})"),
            (None, None) => "a publisher that is gone".to_string(),
        };
        format!(
            "{who} on `{}`: {} accepted, {} rejected, {} ignored, {} refused (not the owner){}{}",
            self.service,
            self.accepted,
            self.rejected,
            self.ignored,
            self.not_owner,
            if self.is_ignored { " - IGNORED" } else { "" },
            self.first_reject.as_ref().map(|r| format!(" (first: {r})")).unwrap_or_default()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BAD: Reject = Reject::NonFinite { field: "q_d", index: 1 };

    #[test]
    fn a_publisher_is_ignored_after_a_run_of_bad_samples_and_others_are_not() {
        let mut l = SenderLedger::new(3);
        for _ in 0..2 {
            assert_eq!(l.judge(7, 0, || Err(BAD)), Err(BAD));
        }
        // A good sample ends the run.
        assert_eq!(l.judge(7, 0, || Ok(())), Ok(()));
        for _ in 0..3 {
            assert_eq!(l.judge(7, 10, || Err(BAD)), Err(BAD));
        }
        assert!(l.is_ignored(7));
        // Ignored: not validated any more, even a sample that would pass.
        let mut validated = false;
        let r = l.judge(7, 20, || {
            validated = true;
            Ok(())
        });
        assert_eq!(r, Err(Reject::IgnoredSender { bad_in_a_row: 3 }));
        assert!(!validated);
        // Another publisher is judged on its own.
        assert_eq!(l.judge(8, 20, || Ok(())), Ok(()));
        let rec = *l.get(7).unwrap();
        assert_eq!((rec.accepted, rec.rejected, rec.ignored, rec.first_reject), (1, 5, 1, Some(BAD)));
        assert_eq!((rec.times_ignored, l.get(8).unwrap().accepted), (1, 1));
    }

    #[test]
    fn a_valid_sample_of_a_publisher_that_is_not_the_owner_is_not_a_bad_sample() {
        let mut l = SenderLedger::new(2);
        let not_owner = Reject::NotOwner { owner_for_ms: 5 };
        for _ in 0..10 {
            assert_eq!(l.judge(3, 0, || Err(not_owner)), Err(not_owner));
        }
        assert!(!l.is_ignored(3), "refused for ownership only: never ignored");
        // Once it owns the service its samples are used at once.
        assert_eq!(l.judge(3, 1, || Ok(())), Ok(()));
        let r = *l.get(3).unwrap();
        assert_eq!((r.accepted, r.rejected, r.ignored, r.not_owner, r.first_reject), (1, 0, 0, 10, None));
        assert!(r.refused_any());
    }

    #[test]
    fn late_commands_are_refused_but_never_get_their_sender_ignored() {
        let mut l = SenderLedger::new(2);
        let late = Reject::OutOfRange { field: "release_time_ns", index: 0, value: 100.0, limit: 200.0 };
        let early = Reject::OutOfRange { field: "release_time_ns", index: 0, value: 300.0, limit: 200.0 };
        let ancient = Reject::OutOfRange { field: "release_time_ns", index: 0, value: 0.0, limit: 6e9 };
        assert!(!ancient.is_late(), "older than LATE_BOUND_NS: another clock, a bad sample");
        let torque = Reject::OutOfRange { field: "tau_ff_nm", index: 1, value: 300.0, limit: 200.0 };
        assert!(late.is_late() && !early.is_late() && !torque.is_late());
        for _ in 0..10 {
            assert_eq!(l.judge(4, 0, || Err(late)), Err(late));
        }
        assert!(!l.is_ignored(4), "refused for lateness only: never ignored");
        assert_eq!(l.judge(4, 1, || Ok(())), Ok(()));
        let r = *l.get(4).unwrap();
        assert_eq!((r.accepted, r.rejected, r.ignored, r.first_reject), (1, 10, 0, Some(late)));
        // Released too far ahead is a clock or a sender gone wrong: a bad sample.
        for _ in 0..2 {
            assert_eq!(l.judge(4, 2, || Err(early)), Err(early));
        }
        assert!(l.is_ignored(4));
    }

    #[test]
    fn an_ignored_publisher_is_validated_again_after_the_ignore_period() {
        let mut l = SenderLedger::new(2);
        let t0 = 5_000;
        for _ in 0..2 {
            assert!(l.judge(1, t0, || Err(BAD)).is_err());
        }
        let end = t0 + IGNORE_FOR_NS;
        assert!(matches!(l.judge(1, end - 1, || Ok(())), Err(Reject::IgnoredSender { .. })));
        // Still bad when heard again: ignored for another period from now.
        assert_eq!(l.judge(1, end, || Err(BAD)), Err(BAD));
        assert!(matches!(l.judge(1, end + IGNORE_FOR_NS - 1, || Ok(())), Err(Reject::IgnoredSender { .. })));
        // Good when heard again: readmitted.
        assert_eq!(l.judge(1, end + IGNORE_FOR_NS, || Ok(())), Ok(()));
        assert!(!l.is_ignored(1));
        let r = *l.get(1).unwrap();
        assert_eq!((r.accepted, r.rejected, r.ignored, r.times_ignored), (1, 3, 2, 1));
    }

    #[test]
    fn the_least_recently_seen_publisher_makes_room_and_an_active_ignored_one_stays() {
        let mut l = SenderLedger::new(1);
        assert!(l.judge(1, 0, || Err(BAD)).is_err());
        for origin in 2..=SENDER_SLOTS as u128 {
            l.judge(origin, 0, || Ok(())).unwrap();
        }
        // The rogue keeps sending, so it is the most recently seen.
        assert!(l.judge(1, 0, || Ok(())).is_err());
        l.judge(100, 0, || Ok(())).unwrap();
        assert!(l.is_ignored(1), "an active ignored publisher must not be evicted");
        assert!(l.get(2).is_none(), "the least recently seen one makes room");
        assert_eq!(l.records().count(), SENDER_SLOTS);
    }
}
