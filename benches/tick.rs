//! Tick benchmarks: the whole controller tick (`Controller::step`, `measure_ee` off as
//! in the real-time loop) for the arm (default scenario) and the 10-joint snake
//! (`config/scenarios/snake-bench.toml`), one CLIK step for each, the simulator step,
//! and the cost of one sample through iceoryx2 in one process: loan, zero and write a
//! `CommandSample` in place, send, and drain it on the subscriber (`publish_in_place`
//! + `drain`), with the processes' pool allocator.
//!
//! Run: `cargo bench --bench tick -- --warm-up-time 1 --measurement-time 3`
//!
//! The URDF arms (`ur5`: 6 joints, `panda`: 7 joints to `panda_hand_tcp`): `pose_tick`
//! is the tick's compute with a full-pose CLIK step ([`PoseTick`]), `rnea_with_fk` RNEA
//! including its FK, and the tick's parts. Medians on 2026-12-19, the machine otherwise
//! idle: pose tick 649 ns (6) and 669 ns (7), RNEA with FK 263 ns (6) and 300 ns (7);
//! parts (6 / 7 joints): FK + Jacobian 138 / 142 ns, 6 x 6 DLS factor + two solves
//! 191 / 209 ns, Jdot qd 49 / 55 ns. Runs beside other builds read up to x1.6
//! (`docs/robots.md`). Targets: 0.7 / 0.8 us and
//! 0.35 / 0.40 us; Pinocchio 4.1: J + 3x3 solve + RNEA 1.27-1.30 us, RNEA 0.80 us.
//!
//! `ur5/step/<law>`, `panda/step/<law>`: `Controller::step` with each registered law on
//! `ur5-pose-line` / `panda-pose-line` (the law objects of the real-time loop), RUNNING,
//! whole (as `rtbot plan` and the in-process closed loop step). `ur5/feedback/<law>`,
//! `panda/feedback/<law>`: the step as the loop runs it, after `Controller::prepare`
//! (not timed): the law's feedback half (two clock reads included).
//! Medians on 2026-12-22 (a slower hour: pose tick 912 / 978 ns, seed arm tick 543 ns):
//! ur5 clik_rnea_pd 1.78 us, computed_torque 1.58 us, cartesian_impedance 1.77 us; panda
//! 1.69, 2.05 and 2.51 us. In the loop the same day (`controller.json` `latency.step`,
//! `scripts/laws.sh`): 2.4-3.7 us. Medians on 2026-12-24 (a fast hour: pose tick 577 /
//! 568 ns), whole step / feedback after `prepare`: ur5 clik_rnea_pd 648 / 34 ns,
//! computed_torque 878 / 382 ns, cartesian_impedance 816 / 330 ns; panda 700 / 35,
//! 969 / 432 and 1070 / 521 ns. In the loop the same day (`scripts/laws.sh`): step
//! 0.04-0.67 us, tick compute 0.25-0.91 us.
//!
//! `rtbot bench` measures the same tick per call (median and tail over 1e6 ticks);
//! criterion gives the mean cost of a call in a tight loop.

use contract::names::Prefix;
use contract::ports::{Ipc, drain, publish_in_place};
use contract::scenario::Scenario;
use contract::wire::{Expect, Header, kind, mode};
use controller::step::{Controller, Measured};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::{DMat3, DVec3};
use hardware_sim::plant::{Plant, PlantConfig};
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea_from_fk;
use robot::ik::dls::{Clik, Damping, Task};
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::trajectory::{Line, Profile, Trajectory};
use robot::{Data, JVec, Model};
use std::hint::black_box;

/// The snake's scenario is a compute workload only: its torques are beyond its servos'
/// limits (the real processes refuse it), so that check is lifted here.
const COMPUTE_ONLY: controller::setup::Lifted = controller::setup::Lifted { joint_limits: false, effort_limits: true };
use std::path::Path;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/scenarios").join(name);
    Scenario::load(&p).expect("scenario")
}

/// The controller as the process builds it, `measure_ee` off, and its start.
fn controller<const N: usize>(sc: &Scenario) -> (Controller<N>, JVec<N>) {
    let model = sc.robot.chain.clone().into_model::<N>().expect("joint count");
    let prepared = controller::setup::prepare_with(model, sc, COMPUTE_ONLY).expect("preflight");
    (prepared.controller, prepared.q_start)
}

/// The controller of `sc` in the RUNNING phase with perfect tracking (measured = last
/// reference): it, the measurement and the next tick.
fn into_running<const N: usize>(sc: &Scenario) -> (Controller<N>, Measured<N>, u64, JVec<N>) {
    let (mut ctl, q0) = controller::<N>(sc);
    let dt = 1e-3;
    let mut m = Measured { q: q0, qd: JVec::<N>::zeros(), force: DVec3::new(10.0, 0.0, 0.0), safe_stop: false };
    // Through the approach (at least 0.5 s) into RUNNING.
    let mut k = 0u64;
    for _ in 0..1000 {
        let out = ctl.step(k as f64 * dt, Some(&m));
        m.q = out.q_d;
        m.qd = out.qd_d;
        k += 1;
    }
    assert_eq!(ctl.phase(), contract::wire::phase::RUNNING);
    (ctl, m, k, q0)
}

/// [`into_running`] on the scenario `name` with the law `law`.
fn running_with<const N: usize>(name: &str, law: &str) -> (Controller<N>, Measured<N>, u64, JVec<N>) {
    let mut sc = scenario(name);
    sc.controller.law = law.to_string();
    into_running::<N>(&sc)
}

/// `Controller::step` of every registered law on the scenario `name` (the law objects
/// the real-time loop runs), in the RUNNING phase.
fn bench_law_steps<const N: usize>(c: &mut Criterion, arm: &str, name: &str) {
    let mut g = c.benchmark_group(format!("{arm}/step"));
    for law in controller::law::LAWS {
        let (mut ctl, mut m, mut k, _) = running_with::<N>(name, law);
        g.bench_function(*law, |b| {
            b.iter(|| {
                let out = ctl.step(black_box(k as f64 * 1e-3), Some(black_box(&m)));
                m.q = out.q_d;
                m.qd = out.qd_d;
                k += 1;
                out.tau_ff
            })
        });
    }
    g.finish();
    // The step as the loop runs it: its reference half prepared before (not timed),
    // only the law's feedback between the state and the command.
    let mut g = c.benchmark_group(format!("{arm}/feedback"));
    for law in controller::law::LAWS {
        let (mut ctl, mut m, mut k, _) = running_with::<N>(name, law);
        g.bench_function(*law, |b| {
            b.iter_custom(|iters| {
                let mut spent = std::time::Duration::ZERO;
                for _ in 0..iters {
                    let t = k as f64 * 1e-3;
                    ctl.prepare(t, Some(&m));
                    let start = std::time::Instant::now();
                    let out = ctl.step(black_box(t), Some(black_box(&m)));
                    spent += start.elapsed();
                    (m.q, m.qd) = (out.q_d, out.qd_d);
                    k += 1;
                }
                spent
            })
        });
        assert!(ctl.prepared_steps() > 0, "{arm} {law}: the prepared half was used");
    }
    g.finish();
}

/// Whole tick in the RUNNING phase with perfect tracking (measured = last reference).
fn bench_tick<const N: usize>(c: &mut Criterion, group: &str, sc: &Scenario) {
    let (mut ctl, mut m, mut k, q0) = into_running::<N>(sc);
    let dt = 1e-3;
    let mut g = c.benchmark_group(group);
    g.bench_function("tick", |b| {
        b.iter(|| {
            let out = ctl.step(black_box(k as f64 * dt), Some(black_box(&m)));
            m.q = out.q_d;
            m.qd = out.qd_d;
            k += 1;
            out.tau_ff
        })
    });
    // One CLIK step on the trajectory.
    let model = ctl.model().clone();
    let clik = controller::setup::law_config::<N>(sc, &q0, true).clik;
    let mut data = Box::new(Data::new(&model));
    let mut q = q0;
    let mut t = 0.0;
    g.bench_function("clik_step", |b| {
        b.iter(|| {
            t += dt;
            let target = sc.trajectory.sample(t);
            clik.step(&model, &mut data, &mut q, black_box(&target), &DMat3::IDENTITY, dt).qdd
        })
    });
    g.finish();
}

/// One simulator period (all substeps) of the arm in contact with the wall.
fn bench_sim(c: &mut Criterion, sc: &Scenario) {
    let (mut ctl, q0) = controller::<3>(sc);
    let cfg = PlantConfig { hw: sc.hardware.clone(), wall: sc.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(ctl.model().clone(), cfg, q0);
    let dt = 1e-3;
    let mut closed_loop = |plant: &mut Plant<3>, k: u64| {
        let (q, qd) = plant.measured();
        let m = Measured { q, qd, force: DVec3::new(plant.contact_force_n(), 0.0, 0.0), safe_stop: false };
        let out = ctl.step(k as f64 * dt, Some(&m));
        let cmd = rtbot::closed_loop::torque_command(&out);
        let _ = plant.accept(&cmd, dt);
    };
    for k in 0..2000 {
        closed_loop(&mut plant, k);
        plant.step(dt);
    }
    c.bench_function("arm/sim_step", |b| b.iter(|| plant.step(black_box(dt))));
}

/// Loan, write, send one CommandSample and drain it (one process, publisher and
/// subscriber of the contract's command service).
fn bench_sample(c: &mut Criterion) {
    let prefix = Prefix::new(&format!("crit{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "bench").expect("iceoryx2 node");
    let publisher = ipc.command_publisher().expect("publisher");
    let subscriber = ipc.command_subscriber(16).expect("subscriber");
    rtsys::pool::arm();
    let expect = Expect { model_hash: 1, n_joints: 3 };
    let mut seq = 0u64;
    c.bench_function("sample/loan_write_send_drain", |b| {
        b.iter(|| {
            seq += 1;
            let _ = publish_in_place(&publisher, |s| {
                s.header = Header::new(kind::COMMAND, &expect, 7);
                s.header.sequence = seq;
                s.mode = mode::TORQUE;
                for i in 0..3 {
                    s.q_d[i] = i as f64;
                    s.tau_ff[i] = 1.0;
                }
                s.header.publish_time_ns = rtsys::clock::now_ns();
            });
            let mut last = 0;
            drain(&subscriber, |s| last = s.header.sequence);
            assert_eq!(last, seq);
            last
        })
    });
}

/// The tick's compute for a URDF arm, composed from the calls the controller's tick
/// makes (the controller tracks this full pose on 6 or more joints, on 7 with a
/// null-space posture task that is left out here): sample the trajectory, one
/// full-pose CLIK step (qd and qdd = J^+ (a - Jdot qd)), RNEA feed-forward with that
/// qdd, and PD on the measured state.
struct PoseTick<const N: usize> {
    model: Model<N>,
    data: Box<Data<N>>,
    clik: Clik,
    traj: Trajectory,
    orientation: DMat3,
    q_d: JVec<N>,
    kp: JVec<N>,
    kd: JVec<N>,
}

impl<const N: usize> PoseTick<N> {
    /// Start at `q0`, tracking a 0.1 m line along -z from the tip's start point and holding
    /// the start orientation.
    fn new(model: Model<N>, q0: JVec<N>) -> Self {
        let mut data = Box::new(Data::new(&model));
        let start = forward_kinematics(&model, &mut data, &q0);
        let line = Line {
            start: start.pos,
            direction: DVec3::new(0.0, 0.0, -1.0),
            length_m: 0.1,
            duration_s: 2.0,
            profile: Profile::Quintic,
        };
        let clik = Clik { gain_per_s: 50.0, damping: Damping::default(), task: Task::Pose, enforce_limits: true };
        let (kp, kd) = (JVec::<N>::from_element(400.0), JVec::<N>::from_element(40.0));
        let traj = Trajectory::BackAndForth(line);
        PoseTick { model, data, clik, traj, orientation: start.rot, q_d: q0, kp, kd }
    }

    /// One tick at `t_s` from the measured `q`, `qd`: the torque command (N m).
    #[inline]
    fn tick(&mut self, t_s: f64, dt_s: f64, q: &JVec<N>, qd: &JVec<N>) -> (JVec<N>, JVec<N>, JVec<N>) {
        let target = self.traj.sample(t_s);
        let step = self.clik.step(&self.model, &mut self.data, &mut self.q_d, &target, &self.orientation, dt_s);
        let tau_ff = rnea_from_fk(&self.model, &mut self.data, &step.qd, &step.qdd, &Wrench::ZERO, true);
        let tau = tau_ff + self.kp.component_mul(&(step.q - q)) + self.kd.component_mul(&(step.qd - qd));
        (tau, step.q, step.qd)
    }
}

fn urdf<const N: usize>(name: &str, tip: Option<&str>) -> Model<N> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/robots").join(name);
    let text = std::fs::read_to_string(&p).expect("robot file");
    let spec = RobotSpec::parse_with_tip(&text, &p.display().to_string(), tip).expect("robot");
    spec.chain.into_model::<N>().expect("joint count")
}

/// The whole tick compute and RNEA alone for a URDF arm, tracking perfectly.
fn bench_pose_tick<const N: usize>(c: &mut Criterion, group: &str, model: Model<N>, q0: JVec<N>) {
    let dt = 1e-3;
    let mut t = PoseTick::new(model.clone(), q0);
    let (mut q, mut qd) = (q0, JVec::<N>::zeros());
    let mut k = 0u64;
    let mut g = c.benchmark_group(group);
    g.bench_function("pose_tick", |b| {
        b.iter(|| {
            let (tau, q_d, qd_d) = t.tick(black_box(k as f64 * dt), dt, &q, &qd);
            (q, qd) = (q_d, qd_d);
            k += 1;
            tau
        })
    });
    let mut data = Box::new(Data::new(&model));
    let (qd1, qdd1) = (JVec::<N>::from_element(0.3), JVec::<N>::from_element(-0.2));
    // The parts of the tick: FK + Jacobian, the 6 x 6 DLS factor and two solves, Jdot qd.
    g.bench_function("part_fk_jacobian", |b| {
        b.iter(|| *robot::kinematics::jacobian(&model, &mut data, black_box(&q0)))
    });
    let jac = *robot::kinematics::jacobian(&model, &mut data, &q0);
    let rhs = nalgebra::Vector6::new(0.1, 0.2, -0.1, 0.01, 0.02, 0.0);
    g.bench_function("part_dls6_two_solves", |b| {
        b.iter(|| {
            let f = robot::ik::dls::DlsFactor::new(black_box(&jac), &Damping::default());
            f.solve(&rhs) + f.solve(&(rhs * 2.0))
        })
    });
    g.bench_function("part_jdot_qd", |b| b.iter(|| robot::kinematics::jdot_qd_from_fk(&data, black_box(&qd1))));
    g.bench_function("rnea_with_fk", |b| {
        b.iter(|| {
            robot::dynamics::rnea::rnea(
                &model,
                &mut data,
                black_box(&q0),
                black_box(&qd1),
                black_box(&qdd1),
                &Wrench::ZERO,
            )
        })
    });
    g.finish();
}

fn ticks(c: &mut Criterion) {
    let ur5 = urdf::<6>("ur5-like.urdf", None);
    let q_ur5 = JVec::<6>::from_column_slice(&[0.0, -1.0, 1.6, -2.2, -1.57, 0.3]);
    bench_pose_tick(c, "ur5", ur5, q_ur5);
    let panda = urdf::<7>("panda-like.urdf", Some("panda_hand_tcp"));
    let q_panda = JVec::<7>::from_column_slice(&[0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]);
    bench_pose_tick(c, "panda", panda, q_panda);
    bench_law_steps::<6>(c, "ur5", "ur5-pose-line.toml");
    bench_law_steps::<7>(c, "panda", "panda-pose-line.toml");
    let arm = scenario("default.toml");
    let snake = scenario("snake-bench.toml");
    bench_tick::<3>(c, "arm", &arm);
    bench_tick::<10>(c, "snake", &snake);
    bench_sim(c, &arm);
    bench_sample(c);
}

criterion_group!(benches, ticks);
criterion_main!(benches);
