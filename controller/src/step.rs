//! The pure controller step: no I/O, no allocation, no clock. The same code runs in
//! the real-time loop, in the benchmarks and in the tests.
//!
//! Per tick: sample the trajectory, one CLIK step (DLS on the position Jacobian with
//! error feedback), joint accelerations from `J qdd = a - Jdot qd`, feed-forward torque
//! `tau_ff = RNEA(q_d, qd_d, qdd_d) + J^T w`, and a PD term on the measured state
//! `tau_fb = Kp (q_d - q) + Kd (qd_d - qd)`.

use contract::wire::{StateSample, Status, phase};
use glam::{DMat3, DQuat, DVec3};
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea_from_fk;
use robot::ik::dls::Clik;
use robot::kinematics::forward_kinematics;
use robot::trajectory::{CartesianSample, Line, Profile, Trajectory};
use robot::{Data, JVec, Model};

/// The state of the hardware as the controller sees it (validated, fresh).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured<const N: usize> {
    /// Joint positions (rad).
    pub q: JVec<N>,
    /// Joint velocities (rad/s).
    pub qd: JVec<N>,
    /// Force the end effector exerts on the environment (N, base frame).
    pub force: DVec3,
    /// The hardware is in safe stop.
    pub safe_stop: bool,
}

impl<const N: usize> From<&StateSample> for Measured<N> {
    /// The measurement a (validated) state sample carries.
    fn from(s: &StateSample) -> Self {
        Measured {
            q: JVec::<N>::from_fn(|i, _| s.q[i]),
            qd: JVec::<N>::from_fn(|i, _| s.qd[i]),
            force: DVec3::new(s.wrench[0], s.wrench[1], s.wrench[2]),
            safe_stop: s.status.contains(Status::SAFE_STOP),
        }
    }
}

/// Fixed settings of the step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepConfig<const N: usize> {
    /// The CLIK settings.
    pub clik: Clik,
    /// Joint stiffness (N m/rad).
    pub kp: JVec<N>,
    /// Joint damping (N m s/rad).
    pub kd: JVec<N>,
    /// The wrench to exert on the environment.
    pub wrench: Wrench,
    /// Time over which the wrench feed-forward ramps in after the approach (s).
    pub wrench_ramp_s: f64,
    /// Force loop gain (m/(N s)); 0 = off.
    pub force_gain_m_per_n_s: f64,
    /// Largest reference shift of the force loop (m).
    pub force_shift_max_m: f64,
    /// Speed of the approach to the trajectory's start (m/s of the end effector).
    pub approach_speed_m_s: f64,
    /// Ask the hardware to leave a safe stop without an operator.
    pub auto_resume: bool,
}

/// What the step asks the hardware to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output<const N: usize> {
    /// Hold still (brakes) instead of following.
    pub hold: bool,
    /// Ask the hardware to leave its safe stop.
    pub resume: bool,
    /// Desired positions (rad).
    pub q_d: JVec<N>,
    /// Desired velocities (rad/s).
    pub qd_d: JVec<N>,
    /// Desired accelerations (rad/s^2).
    pub qdd_d: JVec<N>,
    /// Feed-forward torque (N m).
    pub tau_ff: JVec<N>,
    /// PD torque on the measured state (N m).
    pub tau_fb: JVec<N>,
    /// Wrench the feed-forward assumes (N, N m).
    pub wrench: Wrench,
    /// Reference end-effector position (m).
    pub ee_ref: DVec3,
    /// Reference end-effector orientation: that of FK(`q_d`).
    pub ee_ref_rot: DQuat,
    /// Trajectory time (s).
    pub t_traj_s: f64,
    /// One of `contract::wire::phase`.
    pub phase: u32,
    /// A joint reference was clamped to its limit.
    pub limit_clamped: bool,
}

/// What changes from tick to tick (plain data, so a step can be undone).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Dyn<const N: usize> {
    q_d: JVec<N>,
    phase: u32,
    approach: Option<(Line, f64)>,
    paused_at: Option<f64>,
    last_ref: DVec3,
    t_run0: f64,
    t_last: Option<f64>,
    force_shift_m: f64,
    needs_approach: bool,
    resume_requested: bool,
    operator_hold: bool,
}

/// The controller's algorithm state. Build once; `step` never allocates.
pub struct Controller<const N: usize> {
    model: Model<N>,
    data: Data<N>,
    cfg: StepConfig<N>,
    traj: Trajectory,
    d: Dyn<N>,
}

impl<const N: usize> Controller<N> {
    /// A controller for `model` following `traj`, which starts at the configuration
    /// `q_start` (FK of `q_start` is the trajectory's start).
    pub fn new(model: Model<N>, cfg: StepConfig<N>, traj: Trajectory, q_start: JVec<N>) -> Self {
        let data = Data::new(&model);
        Controller {
            model,
            data,
            cfg,
            traj,
            d: Dyn {
                q_d: q_start,
                phase: phase::WAITING,
                approach: None,
                paused_at: None,
                last_ref: DVec3::ZERO,
                t_run0: 0.0,
                t_last: None,
                force_shift_m: 0.0,
                needs_approach: true,
                resume_requested: false,
                operator_hold: false,
            },
        }
    }

    /// Run a step and undo it: touches the same code and memory as the next real step,
    /// so that it finds them in the caches (a VM flushes L1 on every exit). The loop calls
    /// it in the spin before a release.
    pub fn warm_up(&mut self, t_s: f64, measured: Option<&Measured<N>>) {
        let saved = self.d;
        let _ = std::hint::black_box(self.step(t_s, measured));
        self.d = saved;
    }

    /// End-effector pose at `q`: position (m) and orientation, with the step's buffers.
    pub fn end_effector(&mut self, q: &JVec<N>) -> (DVec3, DQuat) {
        let p = forward_kinematics(&self.model, &mut self.data, q);
        (p.pos, DQuat::from_mat3(&p.rot))
    }

    /// The model.
    pub fn model(&self) -> &Model<N> {
        &self.model
    }

    /// An operator asks to go on: leave an operator hold, and ask the hardware to leave
    /// its safe stop (needed when `auto_resume` is off).
    pub fn request_resume(&mut self) {
        self.d.resume_requested = true;
        self.d.operator_hold = false;
    }

    /// An operator asks to hold: the trajectory pauses and the hardware holds until
    /// [`Controller::request_resume`].
    pub fn request_hold(&mut self) {
        self.d.operator_hold = true;
    }

    /// Current phase (`contract::wire::phase`).
    pub fn phase(&self) -> u32 {
        self.d.phase
    }

    /// One tick at controller time `t_s` (s, monotonic) with the newest valid, fresh
    /// state (`None`: no fresh state, the hardware is lost).
    pub fn step(&mut self, t_s: f64, measured: Option<&Measured<N>>) -> Output<N> {
        let dt = match self.d.t_last {
            Some(t0) => (t_s - t0).clamp(0.0, 0.1),
            None => 0.0,
        };
        self.d.t_last = Some(t_s);
        let Some(m) = measured else {
            // Hardware lost: hold the last reference and pause the trajectory; continue
            // from there when it comes back where it was, else approach again.
            if self.d.phase == phase::RUNNING && self.d.paused_at.is_none() {
                self.d.paused_at = Some(t_s - self.d.t_run0);
            }
            if self.d.phase != phase::WAITING {
                self.d.phase = phase::HOLDING;
            }
            self.d.needs_approach = true;
            return self.hold_output(false);
        };
        if m.safe_stop {
            self.d.phase = phase::HOLDING;
            self.d.needs_approach = true;
            self.d.paused_at = None;
            self.d.q_d = m.q;
            let resume = self.cfg.auto_resume || std::mem::take(&mut self.d.resume_requested);
            return self.hold_output(resume);
        }
        if self.d.operator_hold {
            if self.d.phase == phase::RUNNING && self.d.paused_at.is_none() {
                self.d.paused_at = Some(t_s - self.d.t_run0);
            }
            self.d.phase = phase::HOLDING;
            self.d.needs_approach = true;
            self.d.q_d = m.q;
            return self.hold_output(false);
        }
        if self.d.needs_approach {
            self.d.needs_approach = false;
            self.d.q_d = m.q;
            let p_now = forward_kinematics(&self.model, &mut self.data, &m.q).pos;
            let resume_at = self.d.paused_at.take();
            let back_where_paused = (self.d.last_ref - p_now).length() < 5e-3;
            self.d.force_shift_m = if resume_at.is_some() && back_where_paused { self.d.force_shift_m } else { 0.0 };
            let target = self.traj.sample(0.0).p;
            let dist = (target - p_now).length();
            if let Some(tp) = resume_at.filter(|_| back_where_paused) {
                // Back where it paused: continue the trajectory from there.
                self.d.t_run0 = t_s - tp;
                self.d.phase = phase::RUNNING;
            } else if dist < 1e-4 {
                self.d.t_run0 = t_s;
                self.d.phase = phase::RUNNING;
            } else {
                // A straight, minimum-jerk move of the end effector to the start.
                let duration = (dist / self.cfg.approach_speed_m_s * 1.875).max(0.5);
                let line = Line {
                    start: p_now,
                    direction: (target - p_now) / dist,
                    length_m: dist,
                    duration_s: duration,
                    profile: Profile::Quintic,
                };
                self.d.approach = Some((line, t_s));
                self.d.phase = phase::APPROACH;
            }
        }
        if let Some((line, t0)) = self.d.approach {
            let ta = t_s - t0;
            if ta >= line.duration_s {
                self.d.approach = None;
                self.d.t_run0 = t_s;
                self.d.phase = phase::RUNNING;
            } else {
                let target = line.sample(ta);
                let step =
                    self.cfg.clik.step(&self.model, &mut self.data, &mut self.d.q_d, &target, &DMat3::IDENTITY, dt);
                let tau_ff = rnea_from_fk(&self.model, &mut self.data, &step.qd, &step.qdd, &Wrench::ZERO, true);
                return self.finish(
                    m,
                    step.q,
                    step.qd,
                    step.qdd,
                    tau_ff,
                    Wrench::ZERO,
                    target.p,
                    0.0,
                    step.limit_violation.is_some(),
                );
            }
        }
        // Running: the trajectory through CLIK.
        let t_traj = t_s - self.d.t_run0;
        let mut target: CartesianSample = self.traj.sample(t_traj);
        let ramp = if self.cfg.wrench_ramp_s > 0.0 { (t_traj / self.cfg.wrench_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
        let wrench = Wrench { force: self.cfg.wrench.force * ramp, moment: self.cfg.wrench.moment * ramp };
        // Force loop: shift the reference along the wrench direction until the measured
        // force equals the one to exert (an admittance on top of position control).
        let f_des = wrench.force.length();
        if self.cfg.force_gain_m_per_n_s > 0.0 && f_des > 1e-9 {
            let dir = wrench.force / f_des;
            let err = f_des - m.force.dot(dir);
            self.d.force_shift_m = (self.d.force_shift_m + self.cfg.force_gain_m_per_n_s * err * dt)
                .clamp(-self.cfg.force_shift_max_m, self.cfg.force_shift_max_m);
            target.p += dir * self.d.force_shift_m;
        }
        self.d.last_ref = target.p;
        let step = self.cfg.clik.step(&self.model, &mut self.data, &mut self.d.q_d, &target, &DMat3::IDENTITY, dt);
        // `data` holds FK at step.q: reuse it for RNEA.
        let tau_ff = rnea_from_fk(&self.model, &mut self.data, &step.qd, &step.qdd, &wrench, true);
        self.finish(m, step.q, step.qd, step.qdd, tau_ff, wrench, target.p, t_traj, step.limit_violation.is_some())
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn finish(
        &mut self,
        m: &Measured<N>,
        q_d: JVec<N>,
        qd_d: JVec<N>,
        qdd_d: JVec<N>,
        tau_ff: JVec<N>,
        wrench: Wrench,
        ee_ref: DVec3,
        t_traj: f64,
        limit_clamped: bool,
    ) -> Output<N> {
        let tau_fb = (q_d - m.q).component_mul(&self.cfg.kp) + (qd_d - m.qd).component_mul(&self.cfg.kd);
        // The buffers hold FK at q_d (the CLIK step's input): its orientation.
        let ee_ref_rot = DQuat::from_mat3(&self.data.tool.rot);
        Output {
            hold: false,
            resume: false,
            q_d,
            qd_d,
            qdd_d,
            tau_ff,
            tau_fb,
            wrench,
            ee_ref,
            ee_ref_rot,
            t_traj_s: t_traj,
            phase: self.d.phase,
            limit_clamped,
        }
    }

    fn hold_output(&mut self, resume: bool) -> Output<N> {
        let (ee_ref, ee_ref_rot) = self.end_effector(&self.d.q_d.clone());
        Output {
            hold: true,
            resume,
            q_d: self.d.q_d,
            qd_d: JVec::zeros(),
            qdd_d: JVec::zeros(),
            tau_ff: JVec::zeros(),
            tau_fb: JVec::zeros(),
            wrench: Wrench::ZERO,
            ee_ref,
            ee_ref_rot,
            t_traj_s: self.d.paused_at.unwrap_or(0.0),
            phase: self.d.phase,
            limit_clamped: false,
        }
    }
}
