//! The hot path allocates nothing: the pure tick at all, and the whole IPC tick
//! (receive state, step, loan-write-send command and telemetry, notify) never from the
//! system allocator. This test binary's global allocator is the counting pool.

use contract::names::Prefix;
use contract::ports::{Ipc, drain_from, publish_in_place};
use contract::scenario::Scenario;
use contract::senders::SenderLedger;
use contract::wire::{CommandSample, Expect, Header, Ranges, StateSample, TelemetrySample, kind, mode};
use controller::setup::prepare;
use controller::step::Measured;
use glam::{DMat3, DVec3};
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea_from_fk;
use robot::ik::dls::{Clik, Damping, Task};
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::trajectory::{Line, Profile, Trajectory};
use robot::{Data, JVec, Model};
use rtsys::pool::{self, PoolAllocator, ThreadCounts};
use std::path::Path;

#[global_allocator]
static ALLOC: PoolAllocator = PoolAllocator;

fn scenario() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/default.toml")).unwrap()
}

#[test]
fn pure_tick_allocates_nothing() {
    let sc = scenario();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let mut p = prepare(model, &sc, false).unwrap();
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    // Warm up (first calls may touch lazily initialised statics), then count.
    for k in 0..100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
    }
    let before = ThreadCounts::now();
    let mut sum = 0.0;
    for k in 100..20_100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        sum += o.tau_ff[1];
    }
    let c = ThreadCounts::since(&before);
    assert!(sum.is_finite() && sum.abs() > 0.0);
    assert_eq!(c, ThreadCounts::default(), "the pure tick allocated: {c:?}");
    // It really ran the trajectory (not stuck in a hold).
    assert_eq!(p.controller.phase(), contract::wire::phase::RUNNING);
}

#[test]
fn ipc_tick_never_calls_the_system_allocator() {
    let sc = scenario();
    let model = sc.robot.chain.clone().into_model::<3>().unwrap();
    let expect = Expect::for_model(&model);
    let ranges = Ranges::from_model(&model, 0.2, 3.0);
    let mut p = prepare(model, &sc, false).unwrap();
    let prefix = Prefix::new(&format!("noalloc{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "noalloc").unwrap();
    let state_pub = ipc.state_publisher().unwrap();
    let state_sub = ipc.state_subscriber(8).unwrap();
    let cmd_pub = ipc.command_publisher().unwrap();
    let cmd_sub = ipc.command_subscriber(8).unwrap();
    let tel_pub = ipc.telemetry_publisher().unwrap();
    let notifier = ipc.notifier(&prefix.command_event()).unwrap();
    let listener = ipc.listener(&prefix.command_event()).unwrap();
    pool::arm();
    let mut state_senders = SenderLedger::default();
    let mut command_senders = SenderLedger::default();
    let q0 = p.q_start;
    let mut q = [q0[0], q0[1], q0[2]];
    let mut one_tick = |k: u64| {
        // The hardware's side: publish a state.
        publish_in_place(&state_pub, |s| {
            s.header = Header::new(kind::STATE, &expect, 1);
            s.header.sequence = k + 1;
            s.control_mode = mode::TORQUE;
            s.q[..3].copy_from_slice(&q);
            s.header.publish_time_ns = rtsys::clock::now_ns();
        })
        .unwrap();
        // The controller's tick.
        let mut newest: Option<StateSample> = None;
        drain_from(&state_sub, |origin, s| {
            if state_senders.judge(origin, k, || s.validate(&expect, &ranges)).is_ok() {
                newest = Some(*s);
            }
        });
        let s = newest.expect("a state");
        let m = Measured {
            q: JVec::<3>::from_fn(|i, _| s.q[i]),
            qd: JVec::zeros(),
            force: DVec3::new(10.0, 0.0, 0.0),
            safe_stop: false,
        };
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        publish_in_place(&cmd_pub, |c| {
            c.header = Header::new(kind::COMMAND, &expect, 2);
            c.header.sequence = k + 1;
            c.mode = mode::TORQUE;
            for i in 0..3 {
                c.q_d[i] = o.q_d[i];
                c.tau_ff[i] = o.tau_ff[i];
            }
        })
        .unwrap();
        notifier.notify().unwrap();
        publish_in_place(&tel_pub, |t: &mut TelemetrySample| {
            t.header = Header::new(kind::TELEMETRY, &expect, 2);
            t.header.sequence = k + 1;
        })
        .unwrap();
        // The hardware's side again: take the command and the event.
        let mut got: Option<CommandSample> = None;
        drain_from(&cmd_sub, |origin, c| {
            if command_senders.judge(origin, k, || Ok(())).is_ok() {
                got = Some(*c);
            }
        });
        let _ = listener.try_wait(|_| {});
        let c = got.expect("a command");
        q = [c.q_d[0], c.q_d[1], c.q_d[2]];
    };
    for k in 0..200 {
        one_tick(k);
    }
    let before = ThreadCounts::now();
    for k in 200..5200 {
        one_tick(k);
    }
    let c = ThreadCounts::since(&before);
    assert_eq!(c.system, 0, "the IPC tick reached the system allocator: {c:?}");
    // iceoryx2 0.10 allocates one small block per loan (three loans per tick); the pool
    // serves them and gets them back within the tick.
    assert!(c.pool <= 3 * 5000, "{c:?}");
    assert_eq!(c.pool, c.deallocs, "every pool block came back: {c:?}");
    assert_eq!(state_senders.records().map(|r| r.accepted).sum::<u64>(), 5200, "every state judged and accepted");
}

/// A scenario for a URDF arm: a 5 cm line down from the tip's position at `q_hint`,
/// soft gains, no wall, no wrench.
fn urdf_scenario<const N: usize>(file: &str, tip: Option<&str>, q_hint: [f64; N]) -> (Scenario, Model<N>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let robot_path = root.join("config/robots").join(file);
    let text = std::fs::read_to_string(&robot_path).unwrap();
    let spec = RobotSpec::parse_with_tip(&text, &robot_path.display().to_string(), tip).unwrap();
    let model: Model<N> = spec.chain.clone().into_model().unwrap();
    let mut data = Data::new(&model);
    let p = forward_kinematics(&model, &mut data, &JVec::<N>::from_column_slice(&q_hint)).pos;
    let list = |v: f64| vec![format!("{v:?}"); N].join(", ");
    let hint: Vec<String> = q_hint.iter().map(|q| format!("{q:?}")).collect();
    let sc = format!(
        "name = \"urdf-noalloc\"\nrobot = \"{file}\"\nrate_hz = 1000.0\nduration_s = 30.0\n\
         [start]\npoint_m = [{:?}, {:?}, {:?}]\nq_hint = [{}]\n\
         [trajectory]\nkind = \"back_and_forth\"\ndirection = [0.0, 0.0, -1.0]\nlength_m = 0.05\nleg_duration_s = 2.0\nprofile = \"quintic\"\n\
         [wrench]\nforce_n = [0.0, 0.0, 0.0]\nmoment_nm = [0.0, 0.0, 0.0]\n\
         [controller]\nmode = \"torque\"\nclik_gain_per_s = 50.0\nkp_nm_per_rad = [{}]\nkd_nm_s_per_rad = [{}]\n\
         spin_us = 100\ndeadline_periods = 1.0\nstate_timeout_periods = 20\napproach_speed_m_s = 0.05\n\
         force_gain_m_per_n_s = 0.0\nauto_resume = true\nfifo_priority = 80\n\
         [hardware]\nsubsteps = 10\nwatchdog_periods = 20\ntorque_rate_limit_nm_per_s = 200000.0\nnoise_q_rad = 0.0\n\
         noise_qd_rad_s = 0.0\ntransport_delay_periods = 0\nfifo_priority = 70\n\
         [wall]\nenabled = false\nx_m = 5.0\nstiffness_n_per_m = 100000.0\ndamping_n_s_per_m = 300.0\n",
        p.x,
        p.y,
        p.z,
        hint.join(", "),
        list(400.0),
        list(40.0)
    );
    let sc_path = root.join("config/robots/urdf-noalloc.toml");
    (Scenario::parse(&sc, "urdf-noalloc.toml", &sc_path, robot_path, spec).unwrap(), model)
}

/// The controller's tick on a URDF arm, and the full-pose tick compute (trajectory
/// sample, pose CLIK, RNEA feed-forward, PD), allocate nothing.
fn urdf_tick_allocates_nothing<const N: usize>(file: &str, tip: Option<&str>, q_hint: [f64; N]) {
    let (sc, model) = urdf_scenario::<N>(file, tip, q_hint);
    let mut p = prepare(model.clone(), &sc, false).unwrap();
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: DVec3::ZERO, safe_stop: false };
    for k in 0..100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
    }
    let mut data = Box::new(Data::new(&model));
    let start = forward_kinematics(&model, &mut data, &p.q_start);
    let clik = Clik { gain_per_s: 50.0, damping: Damping::default(), task: Task::Pose, enforce_limits: true };
    let line =
        Line { start: start.pos, direction: -DVec3::Z, length_m: 0.05, duration_s: 2.0, profile: Profile::Quintic };
    let traj = Trajectory::BackAndForth(line);
    let orientation: DMat3 = start.rot;
    let mut q_d = p.q_start;
    let before = ThreadCounts::now();
    let mut sum = 0.0;
    for k in 100..20_100 {
        let o = p.controller.step(k as f64 * 1e-3, Some(&m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        // Every joint's torque: the SCARA's revolute joints carry none on its vertical line.
        sum += o.tau_ff.sum();
        let step = clik.step(&model, &mut data, &mut q_d, &traj.sample(k as f64 * 1e-3), &orientation, 1e-3);
        let tau = rnea_from_fk(&model, &mut data, &step.qd, &step.qdd, &Wrench::ZERO, true) + (step.q - m.q) * 400.0;
        sum += tau.sum();
    }
    let c = ThreadCounts::since(&before);
    assert!(sum.is_finite() && sum.abs() > 0.0, "{file}: {sum}");
    assert_eq!(c, ThreadCounts::default(), "{file}: the tick allocated: {c:?}");
    assert_eq!(p.controller.phase(), contract::wire::phase::RUNNING, "{file}: it ran the trajectory");
}

#[test]
fn urdf_arm_ticks_allocate_nothing() {
    urdf_tick_allocates_nothing::<6>("ur5-like.urdf", None, [0.0, -1.0, 1.6, -2.2, -1.57, 0.3]);
    urdf_tick_allocates_nothing::<7>("panda-like.urdf", Some("panda_hand_tcp"), [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]);
    urdf_tick_allocates_nothing::<3>("scara-like.urdf", None, [0.3, 0.8, 0.1]);
}

/// `steps` pure ticks of the controller `sc` builds with the law `law`, following its
/// own reference, every other one prepared ahead as the loop does
/// (`Controller::prepare` with the last state); the allocations counted after 100
/// warm-up ticks.
fn law_ticks<const N: usize>(mut sc: Scenario, model: Model<N>, law: &str) -> (ThreadCounts, u32) {
    sc.controller.law = law.to_string();
    let mut p = prepare(model, &sc, false).unwrap();
    assert_eq!(p.controller.law_name(), law);
    let f = DVec3::new(sc.wrench[0], sc.wrench[1], sc.wrench[2]);
    let mut m = Measured { q: p.q_start, qd: JVec::zeros(), force: f, safe_stop: false };
    let mut sum = 0.0;
    let mut tick = |k: usize, m: &mut Measured<N>| {
        if k.is_multiple_of(2) {
            p.controller.prepare(k as f64 * 1e-3, Some(m));
        }
        let o = p.controller.step(k as f64 * 1e-3, Some(m));
        m.q = o.q_d;
        m.qd = o.qd_d;
        sum += o.tau_ff[1] + o.tau_fb[0];
    };
    for k in 0..100 {
        tick(k, &mut m);
    }
    let before = ThreadCounts::now();
    for k in 100..10_100 {
        tick(k, &mut m);
    }
    let c = ThreadCounts::since(&before);
    assert!(sum.is_finite() && sum.abs() > 0.0);
    assert!(p.controller.prepared_steps() >= 5_000, "{law}: prepared {}", p.controller.prepared_steps());
    (c, p.controller.phase())
}

#[test]
fn every_law_ticks_without_allocating() {
    for law in controller::law::LAWS {
        let sc = scenario();
        let model = sc.robot.chain.clone().into_model::<3>().unwrap();
        let (c, ph) = law_ticks(sc, model, law);
        assert_eq!(c, ThreadCounts::default(), "arm, {law}: the tick allocated: {c:?}");
        assert_eq!(ph, contract::wire::phase::RUNNING, "arm, {law}");
        let (sc, model) = urdf_scenario::<6>("ur5-like.urdf", None, [0.0, -1.0, 1.6, -2.2, -1.57, 0.3]);
        let (c, ph) = law_ticks(sc, model, law);
        assert_eq!(c, ThreadCounts::default(), "ur5, {law}: the tick allocated: {c:?}");
        assert_eq!(ph, contract::wire::phase::RUNNING, "ur5, {law}");
        let q7 = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];
        let (sc, model) = urdf_scenario::<7>("panda-like.urdf", Some("panda_hand_tcp"), q7);
        let (c, ph) = law_ticks(sc, model, law);
        assert_eq!(c, ThreadCounts::default(), "panda, {law}: the tick allocated: {c:?}");
        assert_eq!(ph, contract::wire::phase::RUNNING, "panda, {law}");
        // Joint-space moves: the 10 000 counted ticks cross moves, holds and a Cartesian move.
        let sc =
            Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios/ur5-joint-moves.toml"))
                .unwrap();
        assert!(sc.trajectory.joint_move(0.5).is_some() && sc.trajectory.joint_move(3.0).is_none());
        let model = sc.robot.chain.clone().into_model::<6>().unwrap();
        let (c, ph) = law_ticks(sc, model, law);
        assert_eq!(c, ThreadCounts::default(), "ur5 joint-space moves, {law}: the tick allocated: {c:?}");
        assert_eq!(ph, contract::wire::phase::RUNNING, "ur5 joint-space moves, {law}");
    }
}
