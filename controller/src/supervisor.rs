//! The run's phases, outside any control law: waiting, approach (a straight
//! minimum-jerk line to the task's start, the orientation slerped along), running (the
//! task at the pace of its [`TimeScale`]), hold (an operator's, decelerating along the
//! path), hardware lost (the task's clock stops where it is), safe stop (hold, ask to
//! resume), resume, and the force loop's reference shift. Each tick it tells the
//! controller to hold or gives the law a [`Reference`]. Pure: no I/O, no allocation.

use crate::law::Reference;
use crate::timescale::TimeScale;
use contract::wire::phase;
use glam::{DMat3, DQuat, DVec3};
use robot::dynamics::Wrench;
use robot::path::JointMoveSample;
use robot::trajectory::{Line, PoseSample, Profile, Trajectory};

/// How long a hold takes to bring the reference to rest, and a resume to bring it back
/// to full speed (s).
pub const HOLD_RAMP_S: f64 = 0.5;

/// Fixed settings of the supervisor.
#[derive(Clone, Debug, PartialEq)]
pub struct SupervisorConfig {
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
    /// The tip orientation the task holds (that at the start configuration).
    pub orientation: DMat3,
    /// The tick period (s).
    pub period_s: f64,
}

/// A tick more than this many periods after the previous one follows a gap (the
/// process was not run: a stall): see [`Supervisor::law_dt`].
pub const GAP_PERIODS: f64 = 5.0;

/// An approach: the line, its start time (s) and the orientations at its ends.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Approach {
    line: Line,
    t0_s: f64,
    from: DQuat,
    to: DQuat,
}

/// What changes from tick to tick (plain data, so a step can be undone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorState {
    phase: u32,
    approach: Option<Approach>,
    /// The trajectory's clock: slowed to rest by a hold, brought back by a resume.
    scale: TimeScale,
    /// The trajectory stopped where the hardware was lost; it continues from there
    /// when the arm is back where it was, or from where it would be now when the arm
    /// went on meanwhile (the hardware side ran the command it had).
    lost: bool,
    /// When the hardware was lost (s).
    lost_at_s: f64,
    last_ref: DVec3,
    t_last: Option<f64>,
    force_shift_m: f64,
    /// The force the tip exerted in the last state a step answered (N, base frame):
    /// the force loop's input, so that a tick's reference does not wait for its state.
    last_force: DVec3,
    needs_approach: bool,
    resume_requested: bool,
    operator_hold: bool,
}

/// A reference for the law, with the phase and trajectory time it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracking {
    /// For the law (during a joint-space move its pose is only the straight line
    /// between the move's ends: the controller replaces it by FK of the joint
    /// reference it interpolates from `joint_move`).
    pub reference: Reference,
    /// Trajectory time (s); 0 during an approach.
    pub t_traj_s: f64,
    /// The joint-space move under way, its rates scaled to real time.
    pub joint_move: Option<JointMoveSample>,
}

/// See the module docs.
#[derive(Clone, Debug)]
pub struct Supervisor {
    cfg: SupervisorConfig,
    traj: Trajectory,
    /// The state (public for undoing a warm-up step).
    pub state: SupervisorState,
}

impl Supervisor {
    /// Waiting for the first state, the task `traj`.
    pub fn new(cfg: SupervisorConfig, traj: Trajectory) -> Self {
        let state = SupervisorState {
            phase: phase::WAITING,
            approach: None,
            scale: TimeScale::new(HOLD_RAMP_S),
            lost: false,
            lost_at_s: 0.0,
            last_ref: DVec3::ZERO,
            t_last: None,
            force_shift_m: 0.0,
            last_force: DVec3::ZERO,
            needs_approach: true,
            resume_requested: false,
            operator_hold: false,
        };
        Supervisor { cfg, traj, state }
    }

    /// Current phase (`contract::wire::phase`).
    pub fn phase(&self) -> u32 {
        self.state.phase
    }

    /// Trajectory time (s).
    pub fn t_traj_s(&self) -> f64 {
        self.state.scale.tau_s
    }

    /// See [`crate::step::Controller::request_resume`].
    pub fn request_resume(&mut self) {
        self.state.resume_requested = true;
        self.state.operator_hold = false;
    }

    /// See [`crate::step::Controller::request_hold`].
    pub fn request_hold(&mut self) {
        self.state.operator_hold = true;
    }

    /// The time since the last tick (s, 0 to 0.1), and `t_s` kept as the last tick.
    #[inline]
    pub fn clock(&mut self, t_s: f64) -> f64 {
        let dt = match self.state.t_last {
            Some(t0) => (t_s - t0).clamp(0.0, 0.1),
            None => 0.0,
        };
        self.state.t_last = Some(t_s);
        dt
    }

    /// The time step for the law after a tick `dt` (s) after the previous one: `dt`, or
    /// after a gap the period, and `true`: the law's integrators are not to be stepped
    /// across the gap (one Euler step of 80 ms of a CLIK with a gain of 50/s overshoots);
    /// it restarts from the measured state while the reference has moved on with real
    /// time, as the hardware did.
    #[inline]
    pub fn law_dt(&self, dt: f64) -> (f64, bool) {
        let p = self.cfg.period_s;
        if dt > GAP_PERIODS * p { (p, true) } else { (dt, false) }
    }

    /// Hardware lost at `t_s`: hold, stop the trajectory's clock where it is; it
    /// continues when the arm comes back to it (see [`Supervisor::attach`]), else the
    /// arm approaches again.
    pub fn lost(&mut self, t_s: f64) {
        let s = &mut self.state;
        if s.phase == phase::RUNNING {
            (s.lost, s.lost_at_s) = (true, t_s);
            s.scale.freeze();
        }
        if s.phase != phase::WAITING {
            s.phase = phase::HOLDING;
        }
        s.needs_approach = true;
    }

    /// The hardware is in safe stop: hold, approach the start afterwards. Returns
    /// whether to ask it to resume (automatically, or on an operator's request).
    pub fn safe_stop(&mut self) -> bool {
        let s = &mut self.state;
        s.phase = phase::HOLDING;
        s.needs_approach = true;
        s.lost = false;
        self.cfg.auto_resume || std::mem::take(&mut s.resume_requested)
    }

    /// A fresh state after start-up, a loss or a safe stop asks for [`Supervisor::attach`].
    pub fn needs_attach(&self) -> bool {
        self.state.needs_approach
    }

    /// Attach with the tip at `(p_now, rot_now)` moving at `v_now` (m/s): after a loss, continue where the
    /// trajectory stopped, or where it would be now, if the arm is within 5 mm of it;
    /// start at once if it is at the start, else approach the
    /// start along a straight minimum-jerk line (the orientation slerped along).
    pub fn attach(&mut self, t_s: f64, p_now: DVec3, v_now: DVec3, rot_now: DMat3) {
        let s = &mut self.state;
        s.needs_approach = false;
        if std::mem::take(&mut s.lost) {
            // Where the task stopped, or where it would be now had it gone on: the arm
            // is near the first when it braked, near the second when the hardware side
            // ran its last command through its own stall.
            let tau_stop = s.scale.tau_s;
            let shift = s.last_ref - self.traj.sample(tau_stop).p;
            let tau_on = tau_stop + (t_s - s.lost_at_s).max(0.0);
            let (d_stop, d_on) = ((s.last_ref - p_now).length(), (self.traj.sample(tau_on).p + shift - p_now).length());
            let tau = if d_on < d_stop { tau_on } else { tau_stop };
            if d_on.min(d_stop) < 5e-3 {
                // On from there at the arm's own pace along the path (0 at rest), back
                // to full speed over the ramp.
                let v_ref = self.traj.sample(tau).v;
                let n2 = v_ref.length_squared();
                let speed = if n2 > 1e-12 { v_now.dot(v_ref) / n2 } else { 0.0 };
                s.scale.resume_at(tau, speed);
                s.phase = phase::RUNNING;
                return;
            }
        }
        s.force_shift_m = 0.0;
        let target = self.traj.start();
        let dist = (target - p_now).length();
        if dist < 1e-4 {
            s.scale.restart(0.0);
            s.phase = phase::RUNNING;
            return;
        }
        let duration = (dist / self.cfg.approach_speed_m_s * 1.875).max(0.5);
        let line = Line {
            start: p_now,
            direction: (target - p_now) / dist,
            length_m: dist,
            duration_s: duration,
            profile: Profile::Quintic,
        };
        let r_start = self.traj.sample_pose(0.0, &self.cfg.orientation).rot;
        let (from, to) = (DQuat::from_mat3(&rot_now), DQuat::from_mat3(&r_start));
        s.approach = Some(Approach { line, t0_s: t_s, from, to });
        s.phase = phase::APPROACH;
    }

    /// The reference of this tick (after [`Supervisor::attach`] if it was needed). The
    /// force loop acts on the force of the last state answered ([`Supervisor::note_force`]):
    /// it reads no state of this tick, so that the reference can be computed before the
    /// state arrives.
    #[inline]
    pub fn track(&mut self, t_s: f64, dt: f64) -> Tracking {
        if let Some(a) = self.state.approach {
            let ta = t_s - a.t0_s;
            if ta < a.line.duration_s {
                return Tracking { reference: approach_reference(&a, ta), t_traj_s: 0.0, joint_move: None };
            }
            self.state.approach = None;
            self.state.scale.restart(0.0);
            self.state.phase = phase::RUNNING;
        }
        self.running(t_s, dt)
    }

    /// Running: the trajectory at the time scale's pace, the wrench ramp, the force loop.
    #[inline]
    fn running(&mut self, t_s: f64, dt: f64) -> Tracking {
        let (s, cfg) = (&mut self.state, &self.cfg);
        s.scale.ramp_to(if s.operator_hold { 0.0 } else { 1.0 }, t_s);
        let tau = s.scale.advance(t_s, dt);
        let mut target = s.scale.scale_pose(self.traj.sample_pose(tau, &cfg.orientation));
        let ramp = if cfg.wrench_ramp_s > 0.0 { (tau / cfg.wrench_ramp_s).clamp(0.0, 1.0) } else { 1.0 };
        let wrench = Wrench { force: cfg.wrench.force * ramp, moment: cfg.wrench.moment * ramp };
        // Force loop: shift the reference along the wrench direction until the measured
        // force equals the one to exert (an admittance on top of the law).
        let f_des = wrench.force.length();
        // A joint-space move carries no shift: the loop's integrator waits meanwhile.
        let joint_move = self.traj.joint_move(tau).map(|j| s.scale.scale_joint_move(j));
        if cfg.force_gain_m_per_n_s > 0.0 && f_des > 1e-9 && joint_move.is_none() {
            let dir = wrench.force / f_des;
            let err = f_des - s.last_force.dot(dir);
            s.force_shift_m = (s.force_shift_m + cfg.force_gain_m_per_n_s * err * dt)
                .clamp(-cfg.force_shift_max_m, cfg.force_shift_max_m);
            target.p += dir * s.force_shift_m;
        }
        s.last_ref = target.p;
        s.phase = if s.operator_hold && s.scale.at_rest() { phase::HOLDING } else { phase::RUNNING };
        Tracking { reference: Reference { pose: target, wrench, joint: None }, t_traj_s: tau, joint_move }
    }

    /// The force the tip exerts in the state this tick answered (N, base frame): the
    /// force loop's input from the next tick on.
    #[inline]
    pub fn note_force(&mut self, force: DVec3) {
        self.state.last_force = force;
    }

    /// The tip reference the controller resolved this tick (m): FK of the joint
    /// reference during a joint-space move, for finding the task again after a loss.
    #[inline]
    pub fn note_reference_tip(&mut self, p: DVec3) {
        self.state.last_ref = p;
    }
}

/// The approach's reference `ta` (s) into it: along its line, the orientation turned
/// about one fixed axis with the same timing (no wrench).
#[inline]
fn approach_reference(a: &Approach, ta: f64) -> Reference {
    let c = a.line.sample(ta);
    // The line's path parameter and its rates.
    let (dir, len) = (a.line.direction, a.line.length_m.max(1e-12));
    let (s, ds, dds) = ((c.p - a.line.start).dot(dir) / len, c.v.dot(dir) / len, c.a.dot(dir) / len);
    let mut rel = a.to * a.from.inverse();
    if rel.w < 0.0 {
        rel = -rel;
    }
    let (axis, angle) = rel.to_axis_angle();
    let axis = if angle.abs() > 1e-12 { axis } else { DVec3::X };
    let rot = DMat3::from_quat(DQuat::from_axis_angle(axis, angle * s.clamp(0.0, 1.0)) * a.from);
    let (w, dw) = (axis * (angle * ds), axis * (angle * dds));
    Reference { pose: PoseSample { p: c.p, v: c.v, a: c.a, rot, w, dw }, wrench: Wrench::ZERO, joint: None }
}
