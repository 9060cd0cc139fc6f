//! A position-controlled arm (the kind most hobby servos and many industrial arms are):
//! it takes joint position commands (`q_d`, `qd_d`) and tracks them with a first-order
//! servo under velocity and acceleration limits. Torque feed-forward in the commands is
//! ignored (reported, not applied).
//!
//! Servo: `qd_wanted = qd_d + (q_d + qd_d t - q) / T` (T = 20 ms, `t` the time since
//! the command), clamped to the joint's velocity limit, reached at no more than
//! `accel_limit` rad/s^2; `q += qd dt` with 10 substeps. The joint torque reported is
//! what the drive needs for that motion (`RNEA(q, qd, qdd) + J^T w`). The wall: the
//! kinematic arm may press into it; the contact force is `k d` with `d` the penetration.

use contract::scenario::Scenario;
use contract::scenario::Wall;
use contract::wire::Reject;
use glam::DVec3;
use hardware::{CommandMode, Hardware, HardwareError, HardwareFactory, Interface, JointCommand, Reading};
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea;
use robot::kinematics::forward_kinematics;
use robot::{Data, JVec, Model};

/// Settings of the servo.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoConfig {
    /// Position-error time constant (s).
    pub time_constant_s: f64,
    /// Largest acceleration (rad/s^2).
    pub accel_limit_rad_s2: f64,
    /// Substeps per period.
    pub substeps: u32,
    /// The wall.
    pub wall: Wall,
}

/// The position-controlled arm.
pub struct PositionServo<const N: usize> {
    model: Model<N>,
    data: Data<N>,
    cfg: ServoConfig,
    q: JVec<N>,
    qd: JVec<N>,
    qdd: JVec<N>,
    q_d: JVec<N>,
    qd_d: JVec<N>,
    since_cmd_s: f64,
    holding: bool,
    saturated: bool,
    tau: JVec<N>,
    force_n: f64,
    time_s: f64,
}

impl<const N: usize> PositionServo<N> {
    /// At rest at `q0` (rad), holding.
    pub fn new(model: Model<N>, cfg: ServoConfig, q0: JVec<N>) -> Self {
        let data = Data::new(&model);
        PositionServo {
            model,
            data,
            cfg,
            q: q0,
            qd: JVec::zeros(),
            qdd: JVec::zeros(),
            q_d: q0,
            qd_d: JVec::zeros(),
            since_cmd_s: 0.0,
            holding: true,
            saturated: false,
            tau: JVec::zeros(),
            force_n: 0.0,
            time_s: 0.0,
        }
    }

    fn contact(&mut self) -> f64 {
        let ee = forward_kinematics(&self.model, &mut self.data, &self.q).pos;
        let w = self.cfg.wall;
        if w.enabled && w.depth_m(ee) > 0.0 { w.stiffness_n_per_m * w.depth_m(ee) } else { 0.0 }
    }
}

impl<const N: usize> Hardware<N> for PositionServo<N> {
    fn name(&self) -> &'static str {
        "position-driver"
    }
    fn interface(&self) -> Interface {
        Interface::Position
    }
    fn write(&mut self, cmd: &JointCommand<N>, _period_s: f64) -> Result<(), Reject> {
        match cmd.mode {
            CommandMode::Hold => {
                self.hold();
                Ok(())
            }
            CommandMode::Position => {
                self.q_d = cmd.q_d;
                self.qd_d = cmd.qd_d;
                self.since_cmd_s = 0.0;
                self.holding = false;
                Ok(())
            }
            other => Err(Reject::UnknownCode(other.wire())),
        }
    }
    fn hold(&mut self) {
        self.holding = true;
        self.q_d = self.q;
        self.qd_d = JVec::zeros();
    }
    fn step(&mut self, period_s: f64) -> Result<(), HardwareError> {
        let n = self.cfg.substeps.max(1);
        let dt = period_s / n as f64;
        self.saturated = false;
        let qd_before = self.qd;
        for _ in 0..n {
            self.since_cmd_s += dt;
            for i in 0..N {
                let target = if self.holding {
                    0.0
                } else {
                    let qd_ref = self.qd_d[i];
                    qd_ref + (self.q_d[i] + qd_ref * self.since_cmd_s - self.q[i]) / self.cfg.time_constant_s
                };
                let vmax = self.model.joints[i].limit.velocity_rad_s;
                let wanted = target.clamp(-vmax, vmax);
                let dv_max = self.cfg.accel_limit_rad_s2 * dt;
                let dv = (wanted - self.qd[i]).clamp(-dv_max, dv_max);
                if wanted != target || dv != wanted - self.qd[i] {
                    self.saturated = true;
                }
                self.qd[i] += dv;
                self.q[i] += self.qd[i] * dt;
            }
        }
        self.qdd = (self.qd - qd_before) / period_s;
        self.force_n = self.contact();
        let w = Wrench { force: -self.cfg.wall.normal * self.force_n, moment: DVec3::ZERO };
        self.tau = rnea(&self.model, &mut self.data, &self.q, &self.qd, &self.qdd, &w);
        for i in 0..N {
            let lim = self.model.joints[i].limit.effort_nm;
            if self.tau[i].abs() > lim {
                self.tau[i] = self.tau[i].clamp(-lim, lim);
                self.saturated = true;
            }
        }
        self.time_s += period_s;
        if self.q.iter().chain(self.qd.iter()).any(|x| !x.is_finite()) {
            return Err(HardwareError { hardware: "position-driver", message: "the servo state is not finite".into() });
        }
        Ok(())
    }
    fn read(&mut self) -> Reading<N> {
        let ee = forward_kinematics(&self.model, &mut self.data, &self.q).pos;
        Reading {
            q: self.q,
            qd: self.qd,
            tau_applied: self.tau,
            wrench: {
                let f = -self.cfg.wall.normal * self.force_n;
                [f.x, f.y, f.z, 0.0, 0.0, 0.0]
            },
            ee_position: ee,
            contact: self.force_n > 0.0,
            saturated: self.saturated,
            time_s: self.time_s,
            age_s: 0.0,
        }
    }
}

/// Builds the position-controlled arm (`--hardware position`).
pub struct PositionFactory;

impl HardwareFactory for PositionFactory {
    fn build<const N: usize>(&self, model: Model<N>, scenario: &Scenario, q0: JVec<N>) -> impl Hardware<N> {
        let cfg = ServoConfig {
            time_constant_s: 0.02,
            accel_limit_rad_s2: 20.0,
            substeps: scenario.hardware.substeps,
            wall: scenario.wall,
        };
        PositionServo::new(model, cfg, q0)
    }
}
