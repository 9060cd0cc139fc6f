//! Bad publishers are named once per time they become ignored, not once per dropped
//! sample, and that line is never dropped; a second publisher is named, with its owner,
//! at its first refused sample.

mod common;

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

#[test]
fn the_line_that_a_publisher_is_ignored_is_never_dropped_by_the_lookup_limit() {
    let prefix = Prefix::new(&format!("peerslim{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "peers-test").unwrap();
    let mut peers = Peers::default();
    let bad = || Err(Reject::UnknownCode(9));
    let t = 5_000_000_000u64;
    // More first bad samples within one second than lookups are allowed: some of those
    // lines are not printed.
    for origin in 0..2 * monitor::peers::LOOKUPS_PER_S as u128 {
        let _ = peers.judge(&ipc, StreamKind::Command, 0x100 + origin, t, bad);
    }
    let firsts = peers.take_notices();
    assert_eq!(firsts.len(), monitor::peers::LOOKUPS_PER_S as usize, "{firsts:#?}");
    // In the same second a publisher gets itself ignored: that line comes all the same,
    // once, naming it by the pid in its id.
    let origin = (4242u128 << 64) | 7;
    for k in 0..IGNORE_AFTER as u64 {
        let _ = peers.judge(&ipc, StreamKind::Command, origin, t + k, bad);
    }
    let lines = peers.take_notices();
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].contains(&format!("sent {IGNORE_AFTER} bad command samples in a row; ignoring it")),
        "{}",
        lines[0]
    );
    assert!(lines[0].contains("pid 4242"), "{}", lines[0]);
    // Its report has the pid from its id too.
    let r = peers.reports(&ipc).into_iter().find(|r| r.publisher_id == format!("{origin:032x}")).unwrap();
    assert_eq!(r.pid, Some(4242));
}

#[test]
fn a_second_publisher_refused_as_not_the_owner_is_named_at_once_with_its_owner() {
    use iceoryx2::prelude::*;
    let name = format!("peers2nd{}", std::process::id());
    let prefix = Prefix::new(&name).unwrap();
    // A state service another program made with room for two publishers, and two
    // hardware sides on it.
    let node = |role: &str| {
        let n = NodeName::new(&format!("rtbot-{name}-{role}")).unwrap();
        NodeBuilder::new().name(&n).create::<contract::ports::Svc>().unwrap()
    };
    let (first, second) = (node("hardware"), node("intruder"));
    let open = |n: &iceoryx2::node::Node<contract::ports::Svc>| {
        common::open_for_two::<contract::wire::StateSample>(n, &prefix.state())
    };
    let (sa, sb) = (open(&first), open(&second));
    let (pa, pb) = (sa.publisher_builder().create().unwrap(), sb.publisher_builder().create().unwrap());
    let (owner, intruder) = (pa.id().value(), pb.id().value());
    let ipc = Ipc::new(&prefix, "peers-test").unwrap();
    let mut peers = Peers::default();
    let t = 1_000_000_000u64;
    assert!(peers.judge(&ipc, StreamKind::State, owner, t, || Ok(())).is_ok());
    let not_owner = || Err(Reject::NotOwner { owner_for_ms: 1500 });
    for k in 0..50 {
        let _ = peers.judge(&ipc, StreamKind::State, intruder, t + k, not_owner);
    }
    let lines = peers.take_notices();
    assert_eq!(lines.len(), 1, "one line per second publisher: {lines:#?}");
    let pid = std::process::id();
    let l = &lines[0];
    assert!(l.contains("a second state publisher") && l.contains("a second hardware side"), "{l}");
    assert!(l.contains(&format!("rtbot-{name}-intruder` (pid {pid}")), "{l}");
    assert!(
        l.contains(&format!("rtbot-{name}-hardware` (pid {pid}")) && l.contains("owns the stream (for 1.5 s)"),
        "{l}"
    );
    let reports = peers.reports(&ipc);
    assert_eq!(reports.len(), 1, "{reports:#?}");
    let r = &reports[0];
    assert_eq!((r.node.clone(), r.pid, r.not_owner), (Some(format!("rtbot-{name}-intruder")), Some(pid as i32), 50));
    assert_eq!((r.rejected, r.ignored), (0, 0), "refused as not the owner is not a bad sample");
}
