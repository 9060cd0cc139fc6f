//! A second hardware side on a prefix is refused before its driver's `configure` runs:
//! a driver for a real arm must not connect to an arm another hardware side drives. At
//! its end a hardware side holds and says so: its last state is in the safe stop.

use contract::names::Prefix;
use contract::ports::{Ipc, PortError, drain};
use contract::scenario::{ClockMode, Scenario};
use contract::wire::{Expect, Ranges, Reject, StateSample, Status};
use hardware::{Hardware, HardwareArgs, HardwareError, HardwareNode, Interface, JointCommand, Reading};
use robot::JVec;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// A driver that only records whether `configure` ran and whether it was told to hold.
#[derive(Default)]
struct Probe {
    configured: Arc<AtomicBool>,
    held: Arc<AtomicBool>,
}

impl<const N: usize> Hardware<N> for Probe {
    fn name(&self) -> &'static str {
        "probe"
    }
    fn interface(&self) -> Interface {
        Interface::Torque
    }
    fn configure(&mut self) -> Result<(), HardwareError> {
        self.configured.store(true, Ordering::SeqCst);
        Ok(())
    }
    fn write(&mut self, _cmd: &JointCommand<N>, _period_s: f64) -> Result<(), Reject> {
        Ok(())
    }
    fn hold(&mut self) {
        self.held.store(true, Ordering::SeqCst);
    }
    fn step(&mut self, _period_s: f64) -> Result<(), HardwareError> {
        Ok(())
    }
    fn read(&mut self) -> Reading<N> {
        let z = JVec::<N>::zeros();
        Reading {
            q: z,
            qd: z,
            tau_applied: z,
            wrench: [0.0; 6],
            ee_position: Default::default(),
            contact: false,
            saturated: false,
            time_s: 0.0,
            age_s: 0.0,
        }
    }
}

fn args(prefix: &str, scenario: PathBuf) -> HardwareArgs {
    HardwareArgs {
        scenario,
        prefix: prefix.into(),
        rate: None,
        clock: ClockMode::Controller,
        duration: None,
        cpu: None,
        no_rt: true,
        poll_us: 100,
        run_dir: None,
        ignore_joint_limits: false,
        test_wrong_model_hash: false,
    }
}

#[test]
fn a_refused_hardware_side_never_configures_its_driver() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml");
    let sc = Scenario::load(&path).expect("the default scenario");
    let model = sc.robot.chain.clone().into_model::<3>().expect("the default arm has 3 joints");
    let (expect, ranges) = (Expect::for_model(&model), Ranges::from_model(&model, 0.2, 3.0));
    let name = format!("hwcfg{}", std::process::id());
    let prefix = Prefix::new(&name).unwrap();
    // Another hardware side owns the prefix's state service.
    let other = Ipc::new(&prefix, "hardware-other").unwrap();
    let owner = other.state_publisher().unwrap();
    let configured = Arc::new(AtomicBool::new(false));
    let probe = Probe { configured: configured.clone(), ..Default::default() };
    let r = HardwareNode::<3, _>::configure(args(&name, path.clone()), &sc, probe, expect, ranges);
    let e = r.err().expect("a second hardware side is refused");
    assert!(matches!(e.downcast_ref(), Some(PortError::Owned { .. })), "{e:#}");
    assert!(e.to_string().contains(&format!("rtbot-{name}-hardware-other")), "{e:#}");
    assert!(!configured.load(Ordering::SeqCst), "configure ran before the ownership check");
    // The owner gone, the same driver is configured.
    drop(owner);
    let probe = Probe { configured: configured.clone(), ..Default::default() };
    let node = HardwareNode::<3, _>::configure(args(&name, path), &sc, probe, expect, ranges);
    assert!(node.is_ok(), "{:#}", node.err().unwrap());
    assert!(configured.load(Ordering::SeqCst));
}

#[test]
fn a_hardware_side_that_ends_holds_and_its_last_state_is_in_the_safe_stop() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml");
    let sc = Scenario::load(&path).expect("the default scenario");
    let model = sc.robot.chain.clone().into_model::<3>().expect("the default arm has 3 joints");
    let (expect, ranges) = (Expect::for_model(&model), Ranges::from_model(&model, 0.2, 3.0));
    let name = format!("hwend{}", std::process::id());
    let prefix = Prefix::new(&name).unwrap();
    let watcher = Ipc::new(&prefix, "watcher").unwrap();
    let states = watcher.state_subscriber(1024).unwrap();
    let held = Arc::new(AtomicBool::new(false));
    let probe = Probe { held: held.clone(), ..Default::default() };
    let mut a = args(&name, path);
    a.duration = Some(0.05);
    let mut node = HardwareNode::<3, _>::configure(a, &sc, probe, expect, ranges).expect("configure");
    node.activate().expect("activate");
    // No controller: it keeps time moving and publishes states until its --duration ends
    // (read while it runs: a subscriber connects to a publisher when it first receives).
    let mut log = Vec::new();
    while node.tick() == hardware::runner::Tick::Continue {
        drain(&states, |s: &StateSample| log.push(*s));
    }
    assert!(!held.load(Ordering::SeqCst), "held before its end");
    node.deactivate().expect("deactivate");
    assert!(held.load(Ordering::SeqCst), "it ended without holding");
    drain(&states, |s: &StateSample| log.push(*s));
    let (before, last) = (log.len().checked_sub(2).map(|i| log[i]), log.last().copied().expect("no state at all"));
    assert!(before.is_some_and(|s| !s.status.contains(Status::SAFE_STOP)), "in a safe stop before its end");
    assert!(last.status.contains(Status::SAFE_STOP), "the last state is not in a safe stop: {:?}", last.status);
    assert_eq!(last.safe_stop_events, 0, "the closing stop is not a safe stop event");
}
