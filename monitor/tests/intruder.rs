//! A second controller on a command service another program made with room for two
//! publishers: the monitor refuses its commands, `report.json` names it (node, pid) in
//! `safety.bad_senders`, and the verdict fails naming the second publisher.

mod common;

use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, Svc, publish_in_place};
use contract::wire::{CommandSample, TelemetryFlags};
use iceoryx2::prelude::*;
use monitor::{MonitorArgs, ViewMode};
use std::time::Duration;

#[test]
fn a_second_command_publisher_is_refused_and_named_in_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let run_dir = dir.path().join("run");
    let name = format!("intruder-{}", std::process::id());
    let prefix = Prefix::new(&name).unwrap();
    let node = |role: &str| {
        let n = NodeName::new(&format!("rtbot-{name}-{role}")).unwrap();
        NodeBuilder::new().name(&n).create::<Svc>().unwrap()
    };
    let (first, second) = (node("controller"), node("intruder"));
    let open = |n: &iceoryx2::node::Node<Svc>| open_for_two::<CommandSample>(n, &prefix.command());
    let (sa, sb) = (open(&first), open(&second));
    let (owner, intruder) = (sa.publisher_builder().create().unwrap(), sb.publisher_builder().create().unwrap());
    let args = MonitorArgs {
        scenario: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/scenarios/default.toml").into(),
        prefix: name.clone(),
        run_dir: Some(run_dir.clone()),
        duration: Some(60.0),
        view: ViewMode::None,
        no_lock_memory: true,
        ..Default::default()
    };
    let monitor = std::thread::spawn(move || monitor::run(args));
    let ipc = Ipc::new(&prefix, "telemetry").unwrap();
    let tp = ipc.telemetry_publisher().unwrap();
    let t0 = std::time::Instant::now();
    while !run_dir.join("report.partial.json").exists() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let n = 200u64;
    for seq in 1..=n {
        let c = command(seq);
        publish_in_place(&owner, |p| *p = c).unwrap();
        let mut x = command(seq);
        x.header.sender_id = 0x9999;
        publish_in_place(&intruder, |p| *p = x).unwrap();
        publish_in_place(&tp, |p| *p = telemetry(seq)).unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    let mut fin = telemetry(n + 1);
    fin.flags = TelemetryFlags::FINAL;
    publish_in_place(&tp, |p| *p = fin).unwrap();
    monitor.join().unwrap().unwrap();
    let r = monitor::report::read(&run_dir).unwrap();
    assert_eq!(r.streams.command.second_publisher, n, "{:?}", r.streams.command);
    assert_eq!(r.streams.command.accepted, n, "the owner's commands are all used");
    let b = r.safety.bad_senders.iter().find(|b| b.publisher_id == format!("{:032x}", intruder.id().value()));
    let b = b.unwrap_or_else(|| panic!("the second publisher is not in bad_senders: {:?}", r.safety.bad_senders));
    assert_eq!(b.node, Some(format!("rtbot-{name}-intruder")), "{b:?}");
    assert_eq!((b.pid, b.not_owner, b.rejected), (Some(std::process::id() as i32), n, 0), "{b:?}");
    assert_eq!(r.verdict, monitor::Verdict::Fail);
    assert!(r.verdict_reasons.iter().any(|v| v.contains("a second controller")), "{:?}", r.verdict_reasons);
}
