//! The Aggregator and a publisher the monitor ignores (`contract::senders`: after 16
//! bad samples in a row its samples are dropped unread, `Aggregator::ignored`): those
//! samples arrived, so their sequence numbers are never counted as missed; only
//! samples that never arrived are (docs/contract.md, "missed means lost").

mod common;

use common::*;
use contract::senders::IGNORE_AFTER;
use monitor::aggregate::StreamKind;
use monitor::{Report, RunMeta};

/// The hardware side's iceoryx2 publisher (the origin the monitor's node passes).
const ORIGIN: u128 = 0x77;

#[test]
fn an_ignored_senders_samples_are_received_and_never_counted_as_missed() {
    let mut a = aggregator();
    let bad = IGNORE_AFTER as u64;
    // Good states 1..=3, then IGNORE_AFTER refused for their model hash.
    for seq in 1..=3 {
        a.on_state_from(ORIGIN, &state(seq)).unwrap();
    }
    for seq in 4..4 + bad {
        let mut s = state(seq);
        s.header.model_hash ^= 1;
        a.on_state_from(ORIGIN, &s).unwrap_err();
    }
    // Ignored from then on: 100 samples dropped unread, as the monitor's node does once
    // the peer ledger ignores the publisher; a few of them not even of the contract
    // (bad magic: nothing of them is read, each closes one sample of the next gap).
    let first_ignored = 4 + bad;
    for seq in first_ignored..first_ignored + 100 {
        let mut s = state(seq);
        s.header.model_hash ^= 1;
        if seq % 10 == 0 {
            s.header.magic = 0;
        }
        a.ignored(StreamKind::State, ORIGIN, &s.header, IGNORE_AFTER);
    }
    // Good again (the ignore time over): accepted, continuing the sequence.
    let next = first_ignored + 100;
    for seq in next..next + 3 {
        a.on_state_from(ORIGIN, &state(seq)).unwrap();
    }
    let s = a.stream(StreamKind::State);
    assert_eq!((s.received, s.accepted, s.rejected), (next + 2, 6, bad + 100));
    assert_eq!((s.missed, s.out_of_order, s.senders), (0, 0, 1), "{s:?}");
    assert_eq!(a.monitor_missed(), 0, "ignored samples arrived: none is missed");
    let r = Report::build(&a, &RunMeta::default());
    assert_eq!(r.safety.monitor_missed, 0);
    // A sample that never arrived still is missed.
    a.on_state_from(ORIGIN, &state(next + 4)).unwrap();
    assert_eq!(a.monitor_missed(), 1, "sequence {} never arrived", next + 3);
}
