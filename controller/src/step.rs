//! The pure controller step: no I/O, no allocation, no clock. The same code runs in
//! the real-time loop, in `rtbot plan`, in the benchmarks and in the tests.
//!
//! `Controller::step` is the [`Supervisor`] (the run's phases, the task's reference,
//! the force loop) and the [`Law`] the scenario names (`[controller] law`), which turns
//! the reference and the measured state into the joint command ([`crate::law`]).

use crate::joint_move::{JointMoveInterp, reference_at};
use crate::law::{ControlLaw, Law, LawOutput};
pub use crate::supervisor::HOLD_RAMP_S;
use crate::supervisor::{Supervisor, SupervisorConfig, SupervisorState, Tracking};
use contract::scenario::ControlMode;
use contract::wire::{CommandFlags, CommandSample, StateSample, Status, mode as wire_mode};
use glam::{DQuat, DVec3};
use robot::dynamics::Wrench;
use robot::kinematics::{forward_kinematics, jacobian_from_fk};
use robot::trajectory::Trajectory;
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

impl<const N: usize> Measured<N> {
    /// The measurement carried `age_s` (s) forward at its velocity, `q + qd age_s`, when
    /// it is older than `period_s` (a state from before a stall of the hardware side or
    /// of the machine); as it is otherwise. The law then answers where the arm is now,
    /// not where it was when the state was taken.
    #[inline]
    pub fn predicted(&self, age_s: f64, period_s: f64) -> Self {
        if age_s > period_s { Measured { q: self.q + self.qd * age_s, ..*self } } else { *self }
    }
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
    /// The law's feedback torque on the measured state (N m).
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
    /// The reference is a joint-space move.
    pub joint_move: bool,
    /// The measured tip (position in m, orientation): FK of the measured `q` where the
    /// law computed it anyway; `None` otherwise and in a hold (the caller then computes
    /// it, after the command is out: [`Controller::end_effector`]).
    pub ee: Option<(DVec3, DQuat)>,
}
impl<const N: usize> Output<N> {
    /// The wire `mode` of this output's command: `HOLD` in a hold, `POSITION` for
    /// position-controlled hardware, else the scenario's `[controller] mode`.
    #[inline]
    pub fn wire_mode(&self, mode: ControlMode, position_hw: bool) -> u32 {
        match (self.hold, position_hw, mode) {
            (true, ..) => wire_mode::HOLD,
            (false, true, _) => wire_mode::POSITION,
            (false, false, ControlMode::Torque) => wire_mode::TORQUE,
            (false, false, ControlMode::Impedance) => wire_mode::IMPEDANCE,
        }
    }

    /// Fill the command sample's body from this output (the header, the times and the
    /// answered state are the outbox's): the joint targets, the feed-forward and
    /// feedback torques (no feedback for position hardware), the gains `kp`, `kd` of
    /// an impedance command, the wrench, the mode and the resume flag.
    ///
    /// An `IMPEDANCE` command about the `measured` state the law answered carries as
    /// `tau_ff` [`impedance_feedforward`]: the law's torque there less the joint PD
    /// there, so that the hardware applies the law's own torque at that state and its
    /// joint stiffness acts on the motion since (for `clik_rnea_pd`, whose feedback is
    /// that PD, it is the feed-forward itself); and as `tau_fb` that joint PD, so that
    /// `tau_ff + tau_fb` is the law's torque, as in a torque command.
    #[inline]
    pub fn write_command(
        &self,
        c: &mut CommandSample,
        mode: u32,
        gains: (&[f64; N], &[f64; N]),
        position_hw: bool,
        measured: Option<&Measured<N>>,
    ) {
        c.mode = mode;
        c.flags = if self.resume { CommandFlags::RESUME } else { CommandFlags::empty() };
        let (tau_ff, tau_fb) = match measured {
            Some(m) if mode == wire_mode::IMPEDANCE => {
                let ff = impedance_feedforward(self, m, gains);
                (ff, self.tau_ff + self.tau_fb - ff)
            }
            _ => (self.tau_ff, self.tau_fb),
        };
        for i in 0..N {
            c.q_d[i] = self.q_d[i];
            c.qd_d[i] = self.qd_d[i];
            c.qdd_d[i] = self.qdd_d[i];
            c.tau_ff[i] = tau_ff[i];
            c.tau_fb[i] = if position_hw { 0.0 } else { tau_fb[i] };
            c.kp[i] = gains.0[i];
            c.kd[i] = gains.1[i];
        }
        c.wrench_ff = self.wrench.to_array();
    }
}

/// The feed-forward torque (N m) of an impedance command that applies the law's torque
/// `tau_ff + tau_fb` at the measured state `m` and the joint PD `kp`, `kd` about the
/// motion since: `tau_ff + tau_fb - kp (q_d - q_m) - kd (qd_d - qd_m)`. The hardware
/// adds `kp (q_d(a) - q) + kd (qd_d(a) - qd)` at its own rate, so the arm is held on
/// the command's extrapolated motion also when the next command is late.
#[inline]
pub fn impedance_feedforward<const N: usize>(
    out: &Output<N>,
    m: &Measured<N>,
    (kp, kd): (&[f64; N], &[f64; N]),
) -> JVec<N> {
    JVec::<N>::from_fn(|i, _| {
        out.tau_ff[i] + out.tau_fb[i] - kp[i] * (out.q_d[i] - m.q[i]) - kd[i] * (out.qd_d[i] - m.qd[i])
    })
}

/// Fixed settings of the step: the supervisor's and the configured law.
#[derive(Clone, Debug, PartialEq)]
pub struct StepConfig<const N: usize> {
    /// The run's phases, the wrench and the force loop.
    pub supervisor: SupervisorConfig,
    /// The control law, configured.
    pub law: Law<N>,
}

/// The controller's algorithm state. Build once; `step` never allocates.
#[derive(Clone)]
pub struct Controller<const N: usize> {
    model: Model<N>,
    data: Data<N>,
    sup: Supervisor,
    law: Law<N>,
    out: LawOutput<N>,
    joint_move: JointMoveInterp<N>,
    /// The reference half of the next step, computed ahead by [`Controller::prepare`].
    prepared: Option<Prepared<N>>,
    /// Steps that used a prepared reference half.
    prepared_steps: u64,
}

/// What a step changes before it reads the measured state: kept to undo a prepared
/// reference the step cannot use.
#[derive(Clone, Debug)]
struct Undo<const N: usize> {
    sup: SupervisorState,
    law: Law<N>,
    joint_move: JointMoveInterp<N>,
}

/// The reference half of the step at `t_s` (s), done ahead, and how to undo it.
#[derive(Clone, Debug)]
struct Prepared<const N: usize> {
    t_s: f64,
    tracking: Tracking,
    undo: Undo<N>,
}

impl<const N: usize> Controller<N> {
    /// A controller for `model` following `traj`, which starts at the configuration
    /// `q_start` (FK of `q_start` is the trajectory's start).
    pub fn new(model: Model<N>, cfg: StepConfig<N>, traj: Trajectory, q_start: JVec<N>) -> Self {
        let data = Data::new(&model);
        let mut law = cfg.law;
        law.reset(&q_start);
        let sup = Supervisor::new(cfg.supervisor, traj);
        Controller {
            model,
            data,
            sup,
            law,
            out: LawOutput::default(),
            joint_move: JointMoveInterp::default(),
            prepared: None,
            prepared_steps: 0,
        }
    }

    /// Compute ahead the half of the step at `t_s` (s) that does not read the measured
    /// state: the supervisor's reference (its force loop acts on the last state's force)
    /// and the law's [`ControlLaw::reference`]. The loop calls it in the spin before a
    /// release, so that the step at that release does only the law's
    /// [`ControlLaw::feedback`] between the state and the command. A step at another
    /// time, without a state, in a safe stop, or an operator's request meanwhile, undoes
    /// it first and steps as it would have without it: `prepare` never changes what a
    /// step answers (`controller/tests/prepare.rs`). Nothing is prepared where the next
    /// step needs the state to start from (an attach, a gap). `warm`, the last state:
    /// the feedback is run on it once (and forgotten), to bring its code and data into
    /// the caches (this VM flushes L1 on every exit).
    pub fn prepare(&mut self, t_s: f64, warm: Option<&Measured<N>>) {
        self.discard_prepared();
        let undo = self.snapshot();
        let dt = self.sup.clock(t_s);
        let (law_dt, after_gap) = self.sup.law_dt(dt);
        if self.sup.needs_attach() || after_gap {
            self.restore(undo);
            return;
        }
        let tracking = self.reference_half(t_s, dt, law_dt);
        if let Some(m) = warm {
            let (mut law, mut out) = (self.law.clone(), self.out);
            law.feedback(&self.model, &mut self.data, &tracking.reference, m, &mut out);
            std::hint::black_box(&out);
        }
        self.prepared = Some(Prepared { t_s, tracking, undo });
    }

    /// How many steps used the reference half [`Controller::prepare`] had computed.
    pub fn prepared_steps(&self) -> u64 {
        self.prepared_steps
    }

    /// Undo a prepared reference half, if there is one.
    fn discard_prepared(&mut self) {
        if let Some(p) = self.prepared.take() {
            self.restore(p.undo);
        }
    }

    /// What [`Controller::restore`] puts back.
    fn snapshot(&self) -> Undo<N> {
        Undo { sup: self.sup.state, law: self.law.clone(), joint_move: self.joint_move }
    }

    fn restore(&mut self, u: Undo<N>) {
        (self.sup.state, self.law, self.joint_move) = (u.sup, u.law, u.joint_move);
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

    /// The name of the control law.
    pub fn law_name(&self) -> &'static str {
        self.law.name()
    }

    /// An operator asks to go on: leave an operator hold (the reference accelerates
    /// back along its path), and ask the hardware to leave its safe stop (needed when
    /// `auto_resume` is off).
    pub fn request_resume(&mut self) {
        self.discard_prepared();
        self.sup.request_resume();
    }

    /// An operator asks to hold: the reference decelerates to rest along its path
    /// ([`HOLD_RAMP_S`]) and the arm is held there, under control, until
    /// [`Controller::request_resume`].
    pub fn request_hold(&mut self) {
        self.discard_prepared();
        self.sup.request_hold();
    }

    /// Current phase (`contract::wire::phase`).
    pub fn phase(&self) -> u32 {
        self.sup.phase()
    }

    /// One tick at controller time `t_s` (s, monotonic) with the newest valid, fresh
    /// state (`None`: no fresh state, the hardware is lost). With the reference half
    /// prepared for `t_s` ([`Controller::prepare`]) only the law's feedback runs.
    pub fn step(&mut self, t_s: f64, measured: Option<&Measured<N>>) -> Output<N> {
        if let (Some(p), Some(m)) = (&self.prepared, measured)
            && p.t_s == t_s
            && !m.safe_stop
        {
            let tracking = p.tracking;
            self.prepared = None;
            self.prepared_steps += 1;
            return self.finish(&tracking, m);
        }
        self.discard_prepared();
        let dt = self.sup.clock(t_s);
        let Some(m) = measured else {
            self.sup.lost(t_s);
            return self.hold_output(false);
        };
        if m.safe_stop {
            let resume = self.sup.safe_stop();
            self.reset_law(&m.q);
            return self.hold_output(resume);
        }
        // The attach sets the task's time for now: it does not advance again this tick.
        let mut dt_task = dt;
        if self.sup.needs_attach() {
            dt_task = 0.0;
            self.reset_law(&m.q);
            let tip = forward_kinematics(&self.model, &mut self.data, &m.q);
            jacobian_from_fk(&mut self.data);
            let v = self.data.jacobian.fixed_rows::<3>(0) * m.qd;
            self.sup.attach(t_s, tip.pos, DVec3::new(v[0], v[1], v[2]), tip.rot);
        }
        let (law_dt, after_gap) = self.sup.law_dt(dt);
        if after_gap {
            self.reset_law(&m.q);
        }
        let tracking = self.reference_half(t_s, dt_task, law_dt);
        self.finish(&tracking, m)
    }

    /// The half of a step that reads no measured state: the supervisor's reference (a
    /// joint-space move's resolved by FK of its joint reference) and the law's
    /// [`ControlLaw::reference`], `dt_task` (s) for the task's clock, `law_dt` (s) for
    /// the law's integration.
    #[inline]
    fn reference_half(&mut self, t_s: f64, dt_task: f64, law_dt: f64) -> Tracking {
        let mut tr = self.sup.track(t_s, dt_task);
        match tr.joint_move {
            Some(j) => {
                let js = self.joint_move.sample(&j, self.law.joint_reference(), t_s);
                tr.reference = reference_at(&self.model, &mut self.data, &js, tr.reference.wrench);
                self.sup.note_reference_tip(tr.reference.pose.p);
            }
            None => self.joint_move.forget(),
        }
        self.law.reference(&self.model, &mut self.data, &tr.reference, law_dt, &mut self.out);
        tr
    }

    /// The half that reads the measured state `m`: the law's feedback, the force for
    /// the next tick's force loop, and the output.
    #[inline]
    fn finish(&mut self, tr: &Tracking, m: &Measured<N>) -> Output<N> {
        self.out.measured_tip = None;
        self.law.feedback(&self.model, &mut self.data, &tr.reference, m, &mut self.out);
        self.sup.note_force(m.force);
        let o = &self.out;
        Output {
            hold: false,
            resume: false,
            q_d: o.q_d,
            qd_d: o.qd_d,
            qdd_d: o.qdd_d,
            tau_ff: o.tau_ff,
            tau_fb: o.tau_fb,
            wrench: tr.reference.wrench,
            ee_ref: tr.reference.pose.p,
            ee_ref_rot: o.ref_rot,
            t_traj_s: tr.t_traj_s,
            phase: self.sup.phase(),
            limit_clamped: o.limit_clamped,
            joint_move: tr.joint_move.is_some(),
            ee: o.measured_tip.map(|(p, r)| (p, DQuat::from_mat3(&r))),
        }
    }

    /// Start the law's joint reference at `q` (rad); a joint-space move under way
    /// fades from there back to its nominal path.
    fn reset_law(&mut self, q: &JVec<N>) {
        self.law.reset(q);
        self.joint_move.restart();
    }

    fn hold_output(&mut self, resume: bool) -> Output<N> {
        let q_d = *self.law.joint_reference();
        let (ee_ref, ee_ref_rot) = self.end_effector(&q_d);
        Output {
            hold: true,
            resume,
            q_d,
            qd_d: JVec::zeros(),
            qdd_d: JVec::zeros(),
            tau_ff: JVec::zeros(),
            tau_fb: JVec::zeros(),
            wrench: Wrench::ZERO,
            ee_ref,
            ee_ref_rot,
            t_traj_s: self.sup.t_traj_s(),
            phase: self.sup.phase(),
            limit_clamped: false,
            joint_move: false,
            ee: None,
        }
    }
}
