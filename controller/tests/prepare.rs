//! `Controller::prepare` (the reference half of a step computed before its state
//! arrives) never changes what a step answers: two controllers, one stepping alone and
//! one preparing each step ahead as the real-time loop does, give bit-identical outputs
//! through running, the force loop, an operator's hold and resume (requested between
//! the prepare and the step), a lost hardware, a safe stop, a gap and a step at another
//! time than prepared, for every law on the 3-, 6- and 7-joint arms.

use contract::scenario::Scenario;
use controller::law::LAWS;
use controller::setup::prepare;
use controller::step::{Controller, Measured, Output};
use glam::DVec3;
use std::path::Path;

fn scenario(name: &str, law: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios").join(name);
    let mut sc = Scenario::load(&path).unwrap();
    sc.controller.law = law.to_string();
    sc
}

/// What happens at tick `k` of the script.
#[derive(Clone, Copy, PartialEq)]
enum Event {
    Normal,
    /// The operator asks to hold (between the prepare and the step).
    Hold,
    /// The operator asks to resume.
    Resume,
    /// No fresh state.
    Lost,
    /// The hardware reports a safe stop.
    SafeStop,
    /// The step comes 0.3 ms later than the prepared instant.
    Late,
}

fn event(k: u64) -> Event {
    match k {
        1500 => Event::Hold,
        2500 => Event::Resume,
        3000..3040 => Event::Lost,
        3500..3503 => Event::SafeStop,
        4000 | 4300 => Event::Late,
        _ => Event::Normal,
    }
}

/// Step `c` through the script (`ahead`: prepare each step first); the outputs, and
/// how many steps used a prepared half.
fn run<const N: usize>(mut c: Controller<N>, q0: robot::JVec<N>, ahead: bool) -> (Vec<Output<N>>, u64) {
    let mut m = Measured { q: q0, qd: robot::JVec::zeros(), force: DVec3::ZERO, safe_stop: false };
    // The loop warms the feedback with the state of the tick before (its newest then),
    // not the one the step answers: `older` lags the plant by one tick.
    let mut last: Option<Measured<N>> = None;
    let mut older: Option<Measured<N>> = None;
    let mut outs = Vec::new();
    for k in 0..5000u64 {
        // A 40 ms gap in the clock from tick 4600 on.
        let t = k as f64 * 1e-3 + if k >= 4600 { 0.04 } else { 0.0 };
        if ahead {
            c.prepare(t, older.as_ref());
        }
        let e = event(k);
        match e {
            Event::Hold => c.request_hold(),
            Event::Resume => c.request_resume(),
            _ => {}
        }
        m.safe_stop = e == Event::SafeStop;
        let t_step = if e == Event::Late { t + 3e-4 } else { t };
        let o = c.step(t_step, (e != Event::Lost).then_some(&m));
        // A plant that lags its command, pressing with a force that varies.
        m.q = m.q * 0.7 + o.q_d * 0.3;
        m.qd = o.qd_d * 0.9;
        m.force = DVec3::new(9.0 + (k as f64 * 0.01).sin(), 0.2, -0.1);
        older = last;
        last = (e != Event::Lost).then_some(m);
        outs.push(o);
    }
    (outs, c.prepared_steps())
}

fn check<const N: usize>(name: &str) {
    for law in LAWS {
        let sc = scenario(name, law);
        let model = sc.robot.chain.clone().into_model::<N>().unwrap();
        let p = prepare(model, &sc, false).unwrap();
        let (alone, none) = run(p.controller.clone(), p.q_start, false);
        let (ahead, used) = run(p.controller, p.q_start, true);
        assert_eq!(none, 0, "{name} {law}");
        // It was used on most ticks (not on the lost, safe-stop, late ones and the
        // attaches after them), so the comparison compares the two paths.
        assert!(used > 4800, "{name} {law}: {used} of 5000 steps prepared");
        for (k, (a, b)) in alone.iter().zip(&ahead).enumerate() {
            // Bit for bit: the shortest round-trip text of every float (so -0.0 is not 0.0).
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{name} {law}: tick {k} differs");
        }
        let phases: std::collections::BTreeSet<u32> = alone.iter().map(|o| o.phase).collect();
        assert!(phases.len() >= 2, "{name} {law}: the script leaves running ({phases:?})");
    }
}

#[test]
fn the_seed_arm_answers_the_same_with_and_without_prepare() {
    check::<3>("default.toml");
}

#[test]
fn a_six_joint_arm_pressing_answers_the_same_with_and_without_prepare() {
    check::<6>("ur5-square-press.toml");
}

#[test]
fn a_seven_joint_arm_with_joint_moves_answers_the_same_with_and_without_prepare() {
    check::<7>("panda-joint-moves.toml");
}
