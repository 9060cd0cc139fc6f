//! The contract tests every hardware side must pass (docs/drivers.md): run against the
//! built-in simulator, the position-controlled driver and the MuJoCo driver (skipped,
//! with a message, when its Python packages are not installed).

mod common;
use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::IGNORE_AFTER;
use contract::wire::{CommandSample, Expect, Header, StateSample, Status, kind, mode, phase};
use std::time::Duration;

fn expect() -> Expect {
    let sc = Scenario::load(std::path::Path::new(&scenario())).unwrap();
    Expect::for_model(&sc.robot.chain.into_model::<3>().unwrap())
}

fn available(k: Kind) -> bool {
    k.available()
}

/// The start configuration of scenario file `sc` (rad, m): `[start]`, solved as the
/// hardware runner does (`robot::ik::start::start_configuration`).
fn start_of(sc: &str) -> robot::JVec<3> {
    let sc = Scenario::load(std::path::Path::new(sc)).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    robot::ik::start::start_configuration(&model, &sc.start()).unwrap()
}

/// What a state carries before the first applied command (docs/drivers.md, Start):
/// `WAITING`, `header.tick` 0, no command echoed, no period counted as missed.
fn check_waiting_state(k: Kind, s: &StateSample) {
    assert!(s.status.contains(Status::WAITING), "{k:?}: status {:?} before the first command", s.status);
    assert_eq!(s.header.tick, 0, "{k:?}: header.tick before the first command");
    assert_eq!(s.command_sequence, 0, "{k:?}: command_sequence before the first command");
    assert_eq!(s.command_publish_ns, 0, "{k:?}: command_publish_ns before the first command");
    assert_eq!(s.command_receive_ns, 0, "{k:?}: command_receive_ns before the first command");
    assert_eq!(s.missed_commands, 0, "{k:?}: missed_commands counted before the first command");
}

/// docs/drivers.md, `tau_applied` on a position-controlled side: the inverse dynamics of
/// the measured motion with the contact force, clamped to the effort limit. At rest
/// (qd = 0, and qdd = 0 for a state after a period held still): the torque that holds
/// the arm against gravity and the wall.
fn check_position_tau_at_rest(sc: &str, s: &StateSample) {
    use robot::dynamics::{Wrench, rnea::rnea};
    let sc = Scenario::load(std::path::Path::new(sc)).unwrap();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let q = robot::JVec::<3>::from_fn(|i, _| s.q[i]);
    let zero = robot::JVec::<3>::zeros();
    assert!((0..3).all(|i| s.qd[i] == 0.0), "at rest: qd {:?}", &s.qd[..3]);
    let mut data = robot::Data::new(&model);
    let tau = rnea(&model, &mut data, &q, &zero, &zero, &Wrench::from_array(s.wrench));
    for i in 0..3 {
        let lim = model.joints[i].limit.effort_nm;
        let want = tau[i].clamp(-lim, lim);
        assert!(
            (s.tau_applied[i] - want).abs() <= 1e-9 * (1.0 + want.abs()),
            "position side at rest: tau_applied[{i}] {} N m, the inverse dynamics {want} N m",
            s.tau_applied[i]
        );
    }
    assert!(s.tau_applied[1].abs() > 1.0, "the shoulder holds the arm against gravity: {:?}", &s.tau_applied[..3]);
}

/// Files of this run's services in iceoryx2's folders (the service names are hashed,
/// so: files of nodes whose process is gone, and shared memory of live-node-less services).
fn leftover_files(p: &str) -> usize {
    // The node names carry the prefix; their details files live under /tmp/iceoryx2/nodes.
    let mut n = 0;
    if let Ok(rd) = std::fs::read_dir("/tmp/iceoryx2/nodes") {
        for e in rd.flatten() {
            if let Ok(files) = std::fs::read_dir(e.path()) {
                for f in files.flatten() {
                    if let Ok(t) = std::fs::read(f.path())
                        && String::from_utf8_lossy(&t).contains(&format!("rtbot-{p}-"))
                    {
                        n += 1;
                    }
                }
            }
        }
    }
    n
}

fn start_in_any_order_track_and_shut_down_cleanly(k: Kind) {
    if !available(k) {
        return;
    }
    // The subject is the start order and the tracking, not the watchdog (200 ms here).
    let (p, sc) = (prefix(&format!("order-{}", k.0)), tolerant_scenario());
    let mut w = Watch::new(&p);
    // Controller first (its first telemetry shows it is up), hardware second.
    let mut ctl = controller_in(&sc, &p, "4", &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::WAITING), "{k:?}: no controller");
    let mut hw = hardware_in(&sc, k, &p, &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::RUNNING), "{k:?}: never ran");
    let st = ctl.wait_timeout(Duration::from_secs(30));
    assert!(st.is_some_and(|s| s.success()));
    w.pump(Duration::from_millis(100));
    // Continuous sequences from the hardware side.
    let seqs: Vec<u64> = w.state_log.iter().map(|(_, s)| s.header.sequence).collect();
    assert!(seqs.len() > 100, "{k:?}: {} states", seqs.len());
    assert!(seqs.windows(2).all(|p| p[1] == p[0] + 1), "{k:?}: state sequence gap");
    // It announced its control mode and tracked the line while running.
    // It announced a control mode of the contract, the same in every state, and the
    // controller sent it commands of that mode (the tracking below shows they worked).
    let last = w.state_log.last().unwrap().1;
    assert!([mode::TORQUE, mode::POSITION].contains(&last.control_mode), "{k:?}: mode {}", last.control_mode);
    assert!(w.state_log.iter().all(|(_, s)| s.control_mode == last.control_mode), "{k:?}: the mode changed");
    let run: Vec<f64> =
        w.telemetry_log.iter().filter(|(_, t)| t.phase == phase::RUNNING).map(|(_, t)| t.tracking_error_m).collect();
    let rms = (run.iter().map(|e| e * e).sum::<f64>() / run.len() as f64).sqrt();
    assert!(rms < 2e-3, "{k:?}: tracking rms {rms} m");
    // Clean shutdown: SIGINT, exit 0, no files of this run's nodes left.
    hw.signal(libc::SIGINT);
    let st = hw.wait_timeout(Duration::from_secs(30));
    assert!(st.is_some_and(|s| s.success()), "{k:?}: hardware exit {st:?}");
    drop(w);
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(leftover_files(&p), 0, "{k:?}: iceoryx2 files of this run were left behind");
}

/// Started alone (no controller yet): its first state is at the scenario's start
/// configuration, and it waits there, its states saying so with nothing of a command in
/// them (docs/drivers.md, Start). (With a controller already up, the hardware side's
/// first state may answer the controller's newest command, which the command service's
/// history of 1 hands it at once.)
fn alone_it_waits_at_the_start_configuration(k: Kind) {
    if !available(k) {
        return;
    }
    let (p, sc) = (prefix(&format!("alone-{}", k.0)), scenario());
    let mut w = Watch::new(&p);
    let _hw = hardware_in(&sc, k, &p, &[]);
    assert!(w.until_state(Duration::from_secs(60), |_| true), "{k:?}: no state");
    w.pump(Duration::from_millis(500));
    let (first, q0) = (w.state_log[0].1, start_of(&sc));
    assert_eq!(first.header.sequence, 1, "{k:?}: the watcher, there first, saw the first state");
    for i in 0..3 {
        assert!((first.q[i] - q0[i]).abs() < 1e-6, "{k:?}: first q[{i}] {} rad, the start {} rad", first.q[i], q0[i]);
    }
    assert!(w.state_log.len() > 5, "{k:?}: {} states in 0.5 s", w.state_log.len());
    for (_, s) in &w.state_log {
        check_waiting_state(k, s);
        for i in 0..3 {
            assert!((s.q[i] - q0[i]).abs() < 1e-6, "{k:?}: moved while waiting: q[{i}] {} rad", s.q[i]);
        }
    }
    if k == Kind::Position {
        let stepped: Vec<&StateSample> =
            w.state_log.iter().map(|(_, s)| s).filter(|s| s.hardware_time_ns > 0).collect();
        assert!(stepped.len() > 10, "{k:?}: {} states after a period", stepped.len());
        stepped.iter().for_each(|s| check_position_tau_at_rest(&sc, s));
    }
}

fn watchdog_safe_stop_and_recovery(k: Kind) {
    if !available(k) {
        return;
    }
    // The watchdog of 200 periods (tolerant_scenario): a stall of the loaded test
    // machine longer than the watchdog would trip it at the first period after the
    // stall, before that period could count as missed (both runners check the watchdog
    // first), and missed_commands could not be seen to grow.
    let (p, sc) = (prefix(&format!("wd-{}", k.0)), tolerant_scenario());
    let mut w = Watch::new(&p);
    let _hw = hardware_in(&sc, k, &p, &[]);
    let mut ctl = controller_in(&sc, &p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::RUNNING));
    w.pump(Duration::from_millis(20));
    ctl.signal(libc::SIGKILL);
    let at_kill = w.state_log.last().unwrap().1.missed_commands;
    let _ = ctl.wait_timeout(Duration::from_secs(5));
    assert!(w.until_state(Duration::from_secs(5), |s| s.status.contains(Status::SAFE_STOP)), "{k:?}: no safe stop");
    // missed_commands (docs/drivers.md) counts the periods without a fresh command while
    // active: it grew from the kill to the safe stop, and stops there.
    // It holds the position meanwhile (brakes: the motion at the stop decays).
    w.pump(Duration::from_millis(300));
    let stopped: Vec<&StateSample> =
        w.state_log.iter().map(|(_, s)| s).skip_while(|s| !s.status.contains(Status::SAFE_STOP)).collect();
    assert!(stopped.len() > 5, "{k:?}: {} states in the safe stop", stopped.len());
    let missed: Vec<u64> = stopped.iter().map(|s| s.missed_commands).collect();
    assert!(missed[0] > at_kill, "{k:?}: missed_commands {at_kill} at the kill, {} at the safe stop", missed[0]);
    assert!(missed.iter().all(|m| *m == missed[0]), "{k:?}: missed_commands grew in the safe stop: {missed:?}");
    let drift = stopped.iter().flat_map(|s| (0..3).map(|i| (s.q[i] - stopped[0].q[i]).abs())).fold(0.0, f64::max);
    assert!(drift < 2e-3, "{k:?}: moved {drift} rad in the safe stop");
    let _ctl2 = controller_in(&sc, &p, "60", &[]);
    assert!(w.until_state(Duration::from_secs(30), |s| !s.status.contains(Status::SAFE_STOP)), "{k:?}: no recovery");
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::RUNNING), "{k:?}: not running again");
}

fn refuses_bad_peers_and_bad_commands(k: Kind) {
    if !available(k) {
        return;
    }
    // A controller computing with another model: every command refused.
    let p = prefix(&format!("peer-{}", k.0));
    let mut w = Watch::new(&p);
    let _hw = hardware_of(k, &p, &[]);
    let _ctl = controller(&p, "60", &["--test-wrong-model-hash"]);
    assert!(w.until_state(Duration::from_secs(20), |s| s.rejected_commands > 20), "{k:?}: wrong model accepted");
    assert!(w.state_log.iter().all(|(_, s)| s.command_sequence == 0));
    drop(_ctl);
    // NaN and out-of-limit commands: refused and counted, never applied.
    let ex = expect();
    let ipc = Ipc::new(&Prefix::new(&p).unwrap(), "rogue").unwrap();
    let publisher = ipc.command_publisher().unwrap();
    let before = w.state_log.last().unwrap().1.rejected_commands;
    // The kind of command the hardware says it takes.
    let cmd_mode = w.state_log.last().unwrap().1.control_mode;
    for k2 in 1..=6u64 {
        publish_in_place(&publisher, |c: &mut CommandSample| {
            c.header = Header::new(kind::COMMAND, &ex, 7);
            c.header.sequence = k2;
            c.mode = cmd_mode;
            if k2 % 2 == 0 {
                c.q_d[1] = f64::NAN;
            } else {
                c.q_d[2] = -3.0; // far beyond joint 3's -60 deg
                c.tau_ff[1] = 1e6;
            }
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(30));
    }
    assert!(
        w.until_state(Duration::from_secs(30), |s| s.rejected_commands >= before + 6),
        "{k:?}: bad commands not counted"
    );
    assert!(
        w.state_log.iter().rev().take(5).all(|(_, s)| s.command_sequence == 0 && s.status.contains(Status::WAITING))
    );

    // Otherwise valid commands released 2 s ago (late: more than the 1 s a command lives
    // in the controller clock) and 1 s ahead (more than two periods): each refused and
    // counted, never applied (docs/contract.md, the release-time rule).
    for (k2, offset_ns) in [(7u64, -2_000_000_000i64), (8, 1_000_000_000)] {
        let before = w.state_log.last().unwrap().1.rejected_commands;
        publish_in_place(&publisher, |c: &mut CommandSample| {
            c.header = Header::new(kind::COMMAND, &ex, 7);
            c.header.sequence = k2;
            c.mode = cmd_mode;
            let now = rtsys::clock::now_ns();
            c.release_time_ns = now.checked_add_signed(offset_ns).unwrap();
            c.deadline_ns = c.release_time_ns + 1_000_000;
            c.header.publish_time_ns = now;
        })
        .unwrap();
        assert!(
            w.until_state(Duration::from_secs(30), |s| s.rejected_commands > before),
            "{k:?}: a command released {offset_ns} ns from now was not refused"
        );
    }
    w.pump(Duration::from_millis(50));
    assert!(
        w.state_log.iter().all(|(_, s)| s.command_sequence == 0),
        "{k:?}: a command released 2 s ago or 1 s ahead was applied"
    );
    // Refused commands are not missed ones, and a waiting side misses none.
    assert!(w.state_log.iter().all(|(_, s)| s.missed_commands == 0), "{k:?}: missed_commands while waiting");

    // A publisher that keeps sending bad commands is ignored: after IGNORE_AFTER bad ones
    // in a row, even a valid command of it is dropped (counted); once it is gone, another
    // publisher's valid command is applied.
    let valid = |c: &mut CommandSample, sender: u64, seq: u64| {
        c.header = Header::new(kind::COMMAND, &ex, sender);
        c.header.sequence = seq;
        c.mode = cmd_mode;
        c.release_time_ns = rtsys::clock::now_ns();
        c.deadline_ns = c.release_time_ns + 1_000_000;
        c.header.publish_time_ns = c.release_time_ns;
    };
    for k2 in 9..=IGNORE_AFTER as u64 + 2 {
        publish_in_place(&publisher, |c: &mut CommandSample| {
            valid(c, 7, k2);
            c.q_d[0] = f64::NAN;
        })
        .unwrap();
        w.pump(Duration::from_millis(10));
    }
    let before = w.state_log.last().unwrap().1.rejected_commands;
    publish_in_place(&publisher, |c: &mut CommandSample| valid(c, 7, 100)).unwrap();
    assert!(
        w.until_state(Duration::from_secs(30), |s| s.rejected_commands > before),
        "{k:?}: the ignored publisher's valid command was not counted"
    );
    w.pump(Duration::from_millis(100));
    assert!(
        w.state_log.iter().all(|(_, s)| s.command_sequence == 0),
        "{k:?}: a command of a publisher that kept sending bad ones was applied"
    );
    // One commander at a time: while the rogue's publisher exists a second one is
    // refused, by the stack (naming the owner) and by iceoryx2 itself (the service takes
    // one publisher: a_hardware_side_opens_its_services_with_the_contract_settings checks
    // the driver makes it so); once it is gone, a new controller's valid command is applied.
    let other = Ipc::new(&Prefix::new(&p).unwrap(), "operator-console").unwrap();
    assert!(
        matches!(other.command_publisher(), Err(contract::ports::PortError::Owned { .. })),
        "{k:?}: a second command publisher was allowed"
    );
    let raw = open_bare::<CommandSample>(&other, &other.prefix.command()).expect("the command service");
    assert!(raw.publisher_builder().create().is_err(), "{k:?}: iceoryx2 took a second command publisher");
    drop(raw);
    drop(publisher);
    drop(ipc);
    let other_pub = other.command_publisher().unwrap();
    let mut applied = false;
    for seq in 1..=20u64 {
        publish_in_place(&other_pub, |c: &mut CommandSample| valid(c, 8, seq)).unwrap();
        if w.until_state(Duration::from_millis(100), |s| s.command_sequence != 0) {
            applied = true;
            break;
        }
    }
    assert!(applied, "{k:?}: another publisher's valid command was not applied");
}

/// One hardware side per prefix: a second one started on a running prefix exits 2,
/// saying that the state service has its hardware side, and the first goes on
/// publishing.
fn a_second_hardware_side_is_refused(k: Kind) {
    if !available(k) {
        return;
    }
    let (p, sc) = (prefix(&format!("second-{}", k.0)), scenario());
    let mut w = Watch::new(&p);
    let _hw = hardware_in(&sc, k, &p, &[]);
    assert!(w.until_state(Duration::from_secs(30), |_| true), "{k:?}: no state");
    let first = w.state_log[0].1.header.sender_id;
    let mut second = Proc::spawn("second", hardware_command(&sc, k, &p, &[]), &Output::Piped).unwrap();
    let code = second.wait_timeout(Duration::from_secs(60)).and_then(|s| s.code());
    let mut err = String::new();
    if let Some(mut e) = second.take_stderr() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert_eq!(code, Some(2), "{k:?}: a second hardware side must exit 2: {err}");
    assert!(err.contains("state") && err.contains("already has its hardware side"), "{k:?}: {err}");
    if k != Kind::External {
        // This repository's drivers name the running one (its node and pid).
        let named = format!("node `rtbot-{p}-hardware` (pid {}", _hw.pid());
        assert!(err.contains(&named), "{k:?}: the running hardware side is not named ({named}): {err}");
    }
    let n = w.state_log.len();
    assert!(w.until_state(Duration::from_secs(10), |_| true), "{k:?}: the first stopped publishing");
    assert!(w.state_log[n - 1..].iter().all(|(_, s)| s.header.sender_id == first), "{k:?}: another sender's states");
}

/// `service` opened as it is, asking for no setting (iceoryx2 checks only the settings
/// asked for), so that its own settings can be read back.
fn open_bare<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend + Copy + 'static>(
    ipc: &Ipc,
    service: &str,
) -> Option<iceoryx2::service::port_factory::publish_subscribe::PortFactory<contract::ports::Svc, T, ()>> {
    let sn = iceoryx2::prelude::ServiceName::new(service).unwrap();
    ipc.node.service_builder(&sn).publish_subscribe::<T>().open().ok()
}

/// The services a hardware side makes on a prefix nobody else uses have the contract's
/// settings (docs/contract.md, Services; docs/drivers.md, Node and services), read back
/// from iceoryx2: above all one publisher on `command` and on `state`, which is what
/// keeps a second controller and a second hardware side out (iceoryx2 opens a service
/// with more room than asked for, so a driver's own setting is the only guard).
fn a_hardware_side_opens_its_services_with_the_contract_settings(k: Kind) {
    use iceoryx2::service::port_factory::PortFactory as _;
    if !available(k) {
        return;
    }
    let p = prefix(&format!("settings-{}", k.0));
    let ipc = Ipc::new(&Prefix::new(&p).unwrap(), "settings-check").unwrap();
    let _hw = hardware_of(k, &p, &[]);
    let event = |svc: &str| {
        let sn = iceoryx2::prelude::ServiceName::new(svc).unwrap();
        ipc.node.service_builder(&sn).event().open().ok()
    };
    let t0 = std::time::Instant::now();
    let (state, command, events) = loop {
        // Opened once the hardware side made all four (it subscribes after it publishes).
        if let (Some(s), Some(c), Some(cr), Some(sr)) = (
            open_bare::<StateSample>(&ipc, &ipc.prefix.state()),
            open_bare::<CommandSample>(&ipc, &ipc.prefix.command()),
            event(&ipc.prefix.command_event()),
            event(&ipc.prefix.state_event()),
        ) {
            break (s, c, [cr, sr]);
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "{k:?}: did not make its four services");
        std::thread::sleep(Duration::from_millis(20));
    };
    for (name, c) in [("state", state.static_config()), ("command", command.static_config())] {
        let got = (
            c.max_publishers(),
            c.max_subscribers(),
            c.history_size(),
            c.subscriber_max_buffer_size(),
            c.subscriber_max_borrowed_samples(),
            c.max_nodes(),
            c.has_safe_overflow(),
        );
        assert_eq!(
            got,
            (1, 8, 1, 8192, 4, 16, true),
            "{k:?}: {name}: (max_publishers, max_subscribers, history, buffer, borrowed, max_nodes, safe overflow)"
        );
    }
    // iceoryx2 itself refuses a second state publisher while the hardware side publishes.
    assert!(state.publisher_builder().create().is_err(), "{k:?}: iceoryx2 took a second state publisher");
    for (name, ev) in ["command-ready", "state-ready"].iter().zip(&events) {
        let c = ev.static_config();
        assert_eq!((c.max_notifiers(), c.max_listeners(), c.max_nodes()), (8, 8, 16), "{k:?}: {name}");
    }
}

/// Every kind of the hardware registry: a kind added there is checked here with no
/// edit. A kind that cannot run on this machine says so and is skipped by each check.
fn registry_kinds() -> Vec<Kind> {
    hardware_sim::registry::KINDS.iter().map(|k| Kind(k.name)).collect()
}

/// In module `$m`, one test per check, run on each of `$kinds` in turn (a failure names
/// the kind).
macro_rules! suite {
    ($m:ident: $kinds:expr) => {
        mod $m {
            use super::*;
            suite!(@checks $kinds;
                start_in_any_order_track_and_shut_down_cleanly,
                alone_it_waits_at_the_start_configuration,
                watchdog_safe_stop_and_recovery,
                refuses_bad_peers_and_bad_commands,
                a_second_hardware_side_is_refused,
                a_hardware_side_opens_its_services_with_the_contract_settings
            );
        }
    };
    (@checks $kinds:expr; $($check:ident),*) => {$(
        #[test]
        fn $check() {
            for k in $kinds {
                println!("{}: {k:?}", stringify!($check));
                super::$check(k);
            }
        }
    )*};
}

suite!(registry: registry_kinds());
// A driver from outside the repository, `$RTBOT_DRIVER_CMD` (docs/drivers.md):
// `cargo test --test contract_suite external`.
suite!(external: [Kind::External]);
