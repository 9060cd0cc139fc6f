//! The contract tests every hardware side must pass (docs/drivers.md): run against the
//! built-in simulator, the position-controlled driver and the MuJoCo driver (skipped,
//! with a message, when its Python packages are not installed).

mod common;
use common::*;
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::IGNORE_AFTER;
use contract::wire::{CommandSample, Expect, Header, Status, kind, mode, phase};
use std::time::Duration;

fn expect() -> Expect {
    let sc = Scenario::load(std::path::Path::new(&scenario())).unwrap();
    Expect::for_model(&sc.robot.chain.into_model::<3>().unwrap())
}

fn available(k: Kind) -> bool {
    k.available()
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

fn watchdog_safe_stop_and_recovery(k: Kind) {
    if !available(k) {
        return;
    }
    let p = prefix(&format!("wd-{}", k.0));
    let mut w = Watch::new(&p);
    let _hw = hardware_of(k, &p, &[]);
    let mut ctl = controller(&p, "60", &[]);
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == phase::RUNNING));
    ctl.signal(libc::SIGKILL);
    let _ = ctl.wait_timeout(Duration::from_secs(5));
    assert!(w.until_state(Duration::from_secs(5), |s| s.status.contains(Status::SAFE_STOP)), "{k:?}: no safe stop");
    let _ctl2 = controller(&p, "60", &[]);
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
    for k2 in 7..=IGNORE_AFTER as u64 + 2 {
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
    // refused; once it is gone, a new controller's valid command is applied.
    let other = Ipc::new(&Prefix::new(&p).unwrap(), "operator-console").unwrap();
    assert!(
        matches!(other.command_publisher(), Err(contract::ports::PortError::Owned { .. })),
        "{k:?}: a second command publisher was allowed"
    );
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
    let n = w.state_log.len();
    assert!(w.until_state(Duration::from_secs(10), |_| true), "{k:?}: the first stopped publishing");
    assert!(w.state_log[n - 1..].iter().all(|(_, s)| s.header.sender_id == first), "{k:?}: another sender's states");
}

macro_rules! suite {
    ($($name:ident: $kind:expr),*) => {$(
        mod $name {
            use super::*;
            #[test]
            fn start_in_any_order_track_and_shut_down_cleanly() { super::start_in_any_order_track_and_shut_down_cleanly($kind) }
            #[test]
            fn watchdog_safe_stop_and_recovery() { super::watchdog_safe_stop_and_recovery($kind) }
            #[test]
            fn refuses_bad_peers_and_bad_commands() { super::refuses_bad_peers_and_bad_commands($kind) }
            #[test]
            fn a_second_hardware_side_is_refused() { super::a_second_hardware_side_is_refused($kind) }
        }
    )*};
}

suite!(sim: Kind::Sim, position: Kind::Position, mujoco: Kind::Mujoco, external: Kind::External);
