//! Bad publishers are named once per time they become ignored, not once per dropped sample.

use contract::names::Prefix;
use contract::ports::Ipc;
use contract::senders::IGNORE_AFTER;
use contract::wire::Reject;
use monitor::aggregate::StreamKind;
use monitor::peers::Peers;

#[test]
fn one_line_for_the_first_bad_sample_and_one_when_ignored() {
    let prefix = Prefix::new(&format!("peers{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "peers-test").unwrap();
    let mut peers = Peers::default();
    let bad = || Err(Reject::UnknownCode(9));
    let origin = 0x1234_u128;
    let mut t = 1_000_000_000u64;
    for _ in 0..IGNORE_AFTER {
        let _ = peers.judge(&ipc, StreamKind::State, origin, t, bad);
        t += 1_000_000;
    }
    // A hundred more while it is ignored (within its second): dropped, nothing said.
    for _ in 0..100 {
        assert!(matches!(peers.judge(&ipc, StreamKind::State, origin, t, bad), Err(Reject::IgnoredSender { .. })));
        t += 1_000;
    }
    let lines = peers.take_notices();
    assert_eq!(lines.len(), 2, "{lines:#?}");
    assert!(lines[0].contains("bad state sample from"), "{}", lines[0]);
    assert!(lines[1].contains(&format!("sent {IGNORE_AFTER} bad state samples in a row; ignoring it")), "{}", lines[1]);
    // Heard again a second later and still bad: ignored again, without a new line
    // (the same episode: it never sent a good one).
    let _ = peers.judge(&ipc, StreamKind::State, origin, t + 2_000_000_000, bad);
    assert!(peers.take_notices().is_empty());
    // A good one ends the episode; 16 new bad ones start a new one: one more line.
    let _ = peers.judge(&ipc, StreamKind::State, origin, t + 4_000_000_000, || Ok(()));
    for k in 0..IGNORE_AFTER as u64 {
        let _ = peers.judge(&ipc, StreamKind::State, origin, t + 4_100_000_000 + k, bad);
    }
    let lines = peers.take_notices();
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(lines[0].contains("ignoring it"));
}
