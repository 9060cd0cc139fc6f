//! A control law replayed offline along a trajectory with the arm on its reference
//! (the measured state is the law's own joint reference): what `rtbot plan` computes,
//! with the same law objects and joint-space moves as the real-time loop.

use crate::joint_move::{JointMoveInterp, reference_at};
use crate::law::{ControlLaw, Law, LawOutput, Reference};
use crate::step::Measured;
use glam::{DMat3, DVec3};
use robot::dynamics::Wrench;
use robot::kinematics::forward_kinematics;
use robot::trajectory::Trajectory;
use robot::{Data, JVec, Model};

/// One tick of a replay.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReplayTick<const N: usize> {
    /// Trajectory time (s).
    pub t_s: f64,
    /// What the law was asked.
    pub reference: Reference,
    /// What it commanded.
    pub out: LawOutput<N>,
    /// The tip position at the joint reference `out.q_d` (m).
    pub tip: DVec3,
}

/// What a replay runs.
pub struct Replay<'a, const N: usize> {
    /// The model.
    pub model: &'a Model<N>,
    /// The trajectory.
    pub traj: &'a Trajectory,
    /// The tip orientation at the start (held, or turned by a path).
    pub orientation: DMat3,
    /// The wrench the tip exerts (N, N m).
    pub wrench: Wrench,
    /// Step (s).
    pub dt_s: f64,
    /// How long (s).
    pub horizon_s: f64,
}

impl<const N: usize> Replay<'_, N> {
    /// Run `law` from `q_start` (rad) at `0, dt, ..., horizon`, calling `visit` every tick.
    pub fn run(&self, law: &mut Law<N>, q_start: &JVec<N>, mut visit: impl FnMut(&ReplayTick<N>)) {
        let mut data = Data::new(self.model);
        law.reset(q_start);
        let mut m = Measured { q: *q_start, qd: JVec::zeros(), force: self.wrench.force, safe_stop: false };
        let mut out = LawOutput::default();
        let mut joint_move = JointMoveInterp::default();
        let steps = (self.horizon_s / self.dt_s).round() as usize;
        for k in 0..=steps {
            let t_s = (k as f64 * self.dt_s).min(self.horizon_s);
            let reference = match self.traj.joint_move(t_s) {
                Some(j) => {
                    let js = joint_move.sample(&j, law.joint_reference(), t_s);
                    reference_at(self.model, &mut data, &js, self.wrench)
                }
                None => {
                    joint_move.forget();
                    Reference { pose: self.traj.sample_pose(t_s, &self.orientation), wrench: self.wrench, joint: None }
                }
            };
            m.q = *law.joint_reference();
            law.update(self.model, &mut data, &reference, &m, self.dt_s, &mut out);
            m.qd = out.qd_d;
            let tip = forward_kinematics(self.model, &mut data, &out.q_d).pos;
            visit(&ReplayTick { t_s, reference, out, tip });
        }
    }
}
