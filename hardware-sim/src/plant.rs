//! The simulated arm: forward dynamics with actuator limits, a torque-rate limit,
//! a wall contact, brakes, and measurement noise and delay. Pure: no I/O, no clock.
//!
//! Integration: semi-implicit (symplectic) Euler with `substeps` per period,
//! `qd += qdd dt; q += qd dt`, where `qdd = M^-1 (tau - C qd - g - J^T w)` from the
//! robot crate's CRBA + RNEA, and `w` the contact force the end effector exerts on
//! the contact plane (`contract::scenario::Wall`: a point and a normal); with the tip
//! `d > 0` behind it, it pushes back with `F = max(0, k d - c v.n)` along the normal
//! (frictionless).
//! Brakes (hold and safe stop): the joints are held, any motion decays with a time
//! constant of 5 ms.

use contract::scenario::Scenario;
use contract::scenario::{HardwareSettings, Wall};
use contract::wire::{Reject, mode};
use glam::DVec3;
use hardware::{CommandMode, Hardware, HardwareError, HardwareFactory, Interface, JointCommand, Reading};
use robot::dynamics::Wrench;
use robot::dynamics::forward::forward_dynamics;
use robot::kinematics::{forward_kinematics, jacobian_from_fk};
use robot::rng::XorShift;
use robot::{Data, JVec, Model};

/// What the plant currently follows.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Target<const N: usize> {
    /// Brakes on.
    Hold,
    /// A fixed torque.
    Torque { tau: JVec<N> },
    /// Feed-forward plus a PD evaluated every substep, about the command's desired
    /// motion extrapolated from its receipt ([`extrapolate`]).
    Impedance { tau_ff: JVec<N>, kp: JVec<N>, kd: JVec<N>, q_d: JVec<N>, qd_d: JVec<N>, qdd_d: JVec<N> },
}

/// Settings of the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    /// Hardware settings of the scenario.
    pub hw: HardwareSettings,
    /// The wall.
    pub wall: Wall,
    /// Time constant of the brakes (s).
    pub brake_time_constant_s: f64,
}

/// The simulated hardware's state.
pub struct Plant<const N: usize> {
    model: Model<N>,
    data: Data<N>,
    cfg: PlantConfig,
    q: JVec<N>,
    qd: JVec<N>,
    tau_applied: JVec<N>,
    target: Target<N>,
    last_total: Option<JVec<N>>,
    periods_since_accept: u64,
    /// Time since the command in force was accepted (s).
    since_accept_s: f64,
    failed: bool,
    saturated: bool,
    contact_force_n: f64,
    time_s: f64,
    /// The period of the last step (s), for the age of a delayed measurement.
    last_period_s: f64,
    /// The measurement noise's source (fixed seed: the same run gives the same noise).
    rng: XorShift,
    delay: Vec<(JVec<N>, JVec<N>)>,
    delay_head: usize,
}

impl<const N: usize> Plant<N> {
    /// A plant at rest at `q0` (rad), waiting for its first command.
    pub fn new(model: Model<N>, cfg: PlantConfig, q0: JVec<N>) -> Self {
        let data = Data::new(&model);
        let delay_len = cfg.hw.transport_delay_periods as usize + 1;
        Plant {
            model,
            data,
            cfg,
            q: q0,
            qd: JVec::zeros(),
            tau_applied: JVec::zeros(),
            target: Target::Hold,
            last_total: None,
            periods_since_accept: 0,
            since_accept_s: 0.0,
            failed: false,
            saturated: false,
            contact_force_n: 0.0,
            time_s: 0.0,
            last_period_s: 0.0,
            rng: XorShift::from_state(0x853c_49e6_748f_ea9b),
            delay: vec![(q0, JVec::zeros()); delay_len],
            delay_head: 0,
        }
    }

    /// Take a validated command. Rejects a torque jump beyond the rate limit (not
    /// checked for the first command after a hold) and position commands (they are for
    /// position-controlled hardware).
    pub fn accept(&mut self, cmd: &JointCommand<N>, period_s: f64) -> Result<(), Reject> {
        let target = match cmd.mode {
            CommandMode::Hold => Target::Hold,
            CommandMode::Torque => Target::Torque { tau: cmd.total_torque() },
            CommandMode::Impedance => Target::Impedance {
                tau_ff: cmd.tau_ff,
                kp: cmd.kp,
                kd: cmd.kd,
                q_d: cmd.q_d,
                qd_d: cmd.qd_d,
                qdd_d: cmd.qdd_d,
            },
            CommandMode::Position => return Err(Reject::UnknownCode(mode::POSITION)),
        };
        if let Target::Torque { tau } = target
            && let Some(prev) = self.last_total
        {
            let allowed = self.cfg.hw.torque_rate_limit_nm_per_s * period_s * (self.periods_since_accept.max(1) as f64);
            for i in 0..N {
                let jump = (tau[i] - prev[i]).abs();
                if jump > allowed {
                    return Err(Reject::TorqueRate { joint: i, jump_nm: jump, limit_nm: allowed });
                }
            }
        }
        self.last_total = match target {
            Target::Torque { tau } => Some(tau),
            _ => None,
        };
        self.periods_since_accept = 0;
        self.since_accept_s = 0.0;
        self.target = target;
        Ok(())
    }

    /// Brakes on until the next accepted command.
    pub fn brake(&mut self) {
        self.target = Target::Hold;
        self.last_total = None;
    }

    /// Advance by one period (s).
    pub fn step(&mut self, period_s: f64) {
        let n = self.cfg.hw.substeps.max(1);
        let dt = period_s / n as f64;
        self.saturated = false;
        self.periods_since_accept += 1;
        for _ in 0..n {
            self.substep(dt);
        }
        self.time_s += period_s;
        self.last_period_s = period_s;
        let len = self.delay.len();
        self.delay_head = (self.delay_head + 1) % len;
        let (q, qd) = (self.q, self.qd);
        self.delay[self.delay_head] = (q, qd);
    }

    fn contact(&mut self) -> (f64, Wrench) {
        let wall = self.cfg.wall;
        if !wall.enabled {
            return (0.0, Wrench::ZERO);
        }
        let ee = forward_kinematics(&self.model, &mut self.data, &self.q).pos;
        if wall.depth_m(ee) <= 0.0 {
            return (0.0, Wrench::ZERO);
        }
        jacobian_from_fk(&mut self.data);
        let row = |r: usize| (0..N).map(|i| self.data.jacobian[(r, i)] * self.qd[i]).sum::<f64>();
        let v = DVec3::new(row(0), row(1), row(2));
        let f = wall.force_n(ee, v);
        (f, Wrench { force: -wall.normal * f, moment: DVec3::ZERO })
    }

    fn substep(&mut self, dt: f64) {
        let (f, w) = self.contact();
        self.contact_force_n = f;
        let tau_target = match self.target {
            Target::Hold => None,
            Target::Torque { tau } => Some(tau),
            Target::Impedance { tau_ff, kp, kd, q_d, qd_d, qdd_d } => {
                let (q_d, qd_d) = extrapolate(q_d, qd_d, qdd_d, self.since_accept_s);
                Some(tau_ff + (q_d - self.q).component_mul(&kp) + (qd_d - self.qd).component_mul(&kd))
            }
        };
        match tau_target {
            None => {
                // Brakes: hold the joints, motion decays.
                let k = (-dt / self.cfg.brake_time_constant_s).exp();
                self.qd *= k;
                self.q += self.qd * dt;
                self.tau_applied = JVec::zeros();
            }
            Some(target) => {
                let max_step = self.cfg.hw.torque_rate_limit_nm_per_s * dt;
                for i in 0..N {
                    let lim = self.model.joints[i].limit.effort_nm;
                    let wanted = target[i].clamp(-lim, lim);
                    let step = (wanted - self.tau_applied[i]).clamp(-max_step, max_step);
                    if wanted != target[i] || step != wanted - self.tau_applied[i] {
                        self.saturated = true;
                    }
                    self.tau_applied[i] += step;
                }
                match forward_dynamics(&self.model, &mut self.data, &self.q, &self.qd, &self.tau_applied, &w) {
                    Ok(qdd) => {
                        self.qd += qdd * dt;
                        self.q += self.qd * dt;
                    }
                    Err(_) => {
                        self.failed = true;
                        self.brake();
                    }
                }
            }
        }
        self.since_accept_s += dt;
    }

    /// Measured positions and velocities (rad, rad/s): delayed and noisy as configured.
    pub fn measured(&mut self) -> (JVec<N>, JVec<N>) {
        let len = self.delay.len();
        let (mut q, mut qd) = self.delay[(self.delay_head + 1) % len];
        if len == 1 {
            (q, qd) = (self.q, self.qd);
        }
        if self.cfg.hw.noise_q_rad > 0.0 || self.cfg.hw.noise_qd_rad_s > 0.0 {
            for i in 0..N {
                q[i] += self.cfg.hw.noise_q_rad * self.rng.gauss();
                qd[i] += self.cfg.hw.noise_qd_rad_s * self.rng.gauss();
            }
        }
        (q, qd)
    }

    /// True joint positions (rad).
    pub fn q(&self) -> &JVec<N> {
        &self.q
    }
    /// True joint velocities (rad/s).
    pub fn qd(&self) -> &JVec<N> {
        &self.qd
    }
    /// Torque applied in the last substep (N m).
    pub fn tau_applied(&self) -> &JVec<N> {
        &self.tau_applied
    }
    /// Contact force the end effector exerts on the plane (N, along its `-normal`).
    pub fn contact_force_n(&self) -> f64 {
        self.contact_force_n
    }
    /// End-effector position (m).
    pub fn ee_position(&mut self) -> DVec3 {
        forward_kinematics(&self.model, &mut self.data, &self.q).pos
    }
    /// A torque was limited in the last period.
    pub fn saturated(&self) -> bool {
        self.saturated
    }
    /// The dynamics failed (singular mass matrix) since the last check.
    pub fn take_failure(&mut self) -> bool {
        std::mem::take(&mut self.failed)
    }
    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// The model.
    pub fn model(&self) -> &Model<N> {
        &self.model
    }
}

impl<const N: usize> Hardware<N> for Plant<N> {
    fn name(&self) -> &'static str {
        "hardware-sim"
    }
    fn interface(&self) -> Interface {
        Interface::Torque
    }
    fn write(&mut self, cmd: &JointCommand<N>, period_s: f64) -> Result<(), Reject> {
        self.accept(cmd, period_s)
    }
    fn hold(&mut self) {
        self.brake();
    }
    fn step(&mut self, period_s: f64) -> Result<(), HardwareError> {
        Plant::step(self, period_s);
        if self.take_failure() {
            return Err(HardwareError { hardware: "hardware-sim", message: "the mass matrix became singular".into() });
        }
        Ok(())
    }
    fn read(&mut self) -> Reading<N> {
        let (q, qd) = self.measured();
        let f = self.contact_force_n;
        let fv = -self.cfg.wall.normal * f;
        Reading {
            q,
            qd,
            tau_applied: self.tau_applied,
            wrench: [fv.x, fv.y, fv.z, 0.0, 0.0, 0.0],
            ee_position: self.ee_position(),
            contact: f > 0.0,
            saturated: self.saturated,
            time_s: self.time_s,
            age_s: self.cfg.hw.transport_delay_periods as f64 * self.last_period_s,
        }
    }
}

/// Builds the simulator (`--hardware sim`).
pub struct SimFactory;

impl HardwareFactory for SimFactory {
    fn build<const N: usize>(&self, model: Model<N>, scenario: &Scenario, q0: JVec<N>) -> impl Hardware<N> {
        let cfg = PlantConfig { hw: scenario.hardware.clone(), wall: scenario.wall, brake_time_constant_s: 0.005 };
        Plant::new(model, cfg, q0)
    }
}

/// How long an impedance command's desired motion is extrapolated (s): beyond, the
/// hardware holds where it got to (the watchdog ends a longer silence anyway).
pub const EXTRAPOLATE_MAX_S: f64 = 0.1;

/// An impedance command's desired position and velocity `age_s` after its receipt:
/// `q_d + qd_d a + qdd_d a^2 / 2` and `qd_d + qdd_d a`, with `a` at most
/// [`EXTRAPOLATE_MAX_S`] (and the velocity 0 from there), so a late or missing command
/// does not pull the arm back to where the reference was.
#[inline]
pub fn extrapolate<const N: usize>(q_d: JVec<N>, qd_d: JVec<N>, qdd_d: JVec<N>, age_s: f64) -> (JVec<N>, JVec<N>) {
    let a = age_s.clamp(0.0, EXTRAPOLATE_MAX_S);
    let q = q_d + qd_d * a + qdd_d * (0.5 * a * a);
    let qd = if age_s > EXTRAPOLATE_MAX_S { JVec::zeros() } else { qd_d + qdd_d * a };
    (q, qd)
}
