//! Stage 3, compute: the controller tick alone (`Controller::step`, with
//! `measure_ee` off as in the real-time loop) for the arm and the 10-joint snake, and
//! the simulator step (`Plant::step`, all substeps of one period).
//!
//! The arm runs in closed loop with the simulator in this process at 1 kHz of
//! simulated time, so every tick sees a realistic measured state (approach, running,
//! contact with the wall); the tick and the plant step are timed separately. The snake
//! follows its trajectory with perfect tracking (the measured state is the previous
//! reference). Each value is one call timed with two CLOCK_MONOTONIC reads, so it
//! includes one clock read (`clock_read` in bench.json's `extra`).

use super::stats::{Progress, hist, record};
use anyhow::{Context, Result, anyhow};
use contract::scenario::Scenario;

use controller::step::{Controller, Measured};
use glam::DVec3;
use hardware_sim::plant::{Plant, PlantConfig};
use hdrhistogram::Histogram;
use rtsys::clock::now_ns;
use std::hint::black_box;

/// The snake's scenario is a compute workload only: its torques are beyond its servos'
/// limits (the real processes refuse it), so that check is lifted here.
const COMPUTE_ONLY: controller::setup::Lifted = controller::setup::Lifted { joint_limits: false, effort_limits: true };

/// The three compute histograms and the cost of a clock read.
pub struct Compute {
    /// Arm tick (ns).
    pub arm_tick: Histogram<u64>,
    /// Snake tick (ns).
    pub snake_tick: Histogram<u64>,
    /// Arm simulator step (ns).
    pub arm_sim_step: Histogram<u64>,
    /// Two back-to-back CLOCK_MONOTONIC reads (ns).
    pub clock_read: Histogram<u64>,
}

/// Build a controller from a scenario as the controller process does (preflight and
/// all), with `measure_ee` off.
fn controller_for<const N: usize>(scenario: &Scenario) -> Result<(Controller<N>, robot::JVec<N>)> {
    let model =
        scenario.robot.chain.clone().into_model::<N>().map_err(|e| anyhow!("{}: {e}", scenario.path.display()))?;
    let prepared = controller::setup::prepare_with(model, scenario, COMPUTE_ONLY)
        .with_context(|| format!("preparing {}", scenario.path.display()))?;
    Ok((prepared.controller, prepared.q_start))
}

/// Joints of the arm the compute stage times (`--scenario`).
pub const ARM_JOINTS: usize = 3;
/// Joints of the snake the compute stage times (`--snake-scenario`).
pub const SNAKE_JOINTS: usize = 10;

/// What the compute stage would refuse, checked before anything runs: `--scenario` of
/// a [`ARM_JOINTS`]-joint robot and `--snake-scenario` of a [`SNAKE_JOINTS`]-joint one,
/// each one a controller can be built for as the stage builds it (its preflight, with
/// the effort limits lifted as in [`COMPUTE_ONLY`]).
pub fn check(arm: &Scenario, snake: &Scenario) -> Result<(), String> {
    for (option, sc, joints) in [("--scenario", arm, ARM_JOINTS), ("--snake-scenario", snake, SNAKE_JOINTS)] {
        let found = sc.robot.chain.dof();
        if found != joints {
            return Err(format!(
                "{option} {}: the compute stage times a {joints}-joint robot, and `{}` has {found} joints (give a {joints}-joint scenario, or leave compute out of --stages)",
                sc.path.display(),
                sc.robot.chain.name
            ));
        }
    }
    controller_for::<ARM_JOINTS>(arm).map_err(|e| format!("--scenario: {e:#}"))?;
    controller_for::<SNAKE_JOINTS>(snake).map_err(|e| format!("--snake-scenario: {e:#}"))?;
    Ok(())
}

/// Run the compute stage on the calling thread (pin it first).
pub fn measure(arm: &Scenario, snake: &Scenario, ticks: u64) -> Result<Compute> {
    let mut clock_read = hist();
    for _ in 0..100_000 {
        let a = now_ns();
        let b = now_ns();
        record(&mut clock_read, b - a);
    }
    let (arm_tick, arm_sim_step) = arm_closed_loop(arm, ticks)?;
    let snake_tick = snake_ticks(snake, ticks)?;
    Ok(Compute { arm_tick, snake_tick, arm_sim_step, clock_read })
}

fn arm_closed_loop(scenario: &Scenario, ticks: u64) -> Result<(Histogram<u64>, Histogram<u64>)> {
    let (mut ctl, q0) = controller_for::<ARM_JOINTS>(scenario)?;
    let model = ctl.model().clone();
    let cfg = PlantConfig { hw: scenario.hardware.clone(), wall: scenario.wall, brake_time_constant_s: 0.005 };
    let mut plant = Plant::new(model, cfg, q0);
    let dt = 1e-3;
    let (mut tick_h, mut sim_h) = (hist(), hist());
    let mut bar = Progress::new(format!("compute: arm tick + sim step ({ticks} ticks)"));
    for k in 0..ticks {
        let (q, qd) = plant.measured();
        let m = Measured { q, qd, force: DVec3::new(plant.contact_force_n(), 0.0, 0.0), safe_stop: false };
        let t_s = k as f64 * dt;
        let t0 = now_ns();
        let out = ctl.step(black_box(t_s), Some(black_box(&m)));
        let t1 = now_ns();
        black_box(&out);
        record(&mut tick_h, t1 - t0);
        let cmd = rtbot::closed_loop::torque_command(&out);
        let _ = plant.accept(&cmd, dt);
        let t2 = now_ns();
        plant.step(black_box(dt));
        let t3 = now_ns();
        record(&mut sim_h, t3 - t2);
        if k % 4096 == 0 {
            bar.set(k as f64 / ticks as f64);
        }
    }
    bar.finish(&format!(
        "tick p50 {} ns, sim step p50 {:.2} us",
        tick_h.value_at_quantile(0.5),
        sim_h.value_at_quantile(0.5) as f64 / 1e3
    ));
    Ok((tick_h, sim_h))
}

fn snake_ticks(scenario: &Scenario, ticks: u64) -> Result<Histogram<u64>> {
    let (mut ctl, q0) = controller_for::<SNAKE_JOINTS>(scenario)?;
    let dt = 1e-3;
    let mut h = hist();
    let mut m = Measured { q: q0, qd: robot::JVec::<10>::zeros(), force: DVec3::ZERO, safe_stop: false };
    let mut bar = Progress::new(format!("compute: snake tick ({ticks} ticks)"));
    for k in 0..ticks {
        let t_s = k as f64 * dt;
        let t0 = now_ns();
        let out = ctl.step(black_box(t_s), Some(black_box(&m)));
        let t1 = now_ns();
        record(&mut h, t1 - t0);
        m.q = out.q_d;
        m.qd = out.qd_d;
        if k % 4096 == 0 {
            bar.set(k as f64 / ticks as f64);
        }
    }
    bar.finish(&format!("p50 {} ns", h.value_at_quantile(0.5)));
    Ok(h)
}
