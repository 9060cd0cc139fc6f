//! A joint-space move's reference: from the joint reference where the move begins (or
//! where it was restarted mid-move, after a loss or a safe stop) to its target, with
//! the move's timing profile `s` (0 to 1). With `q_c` the reference captured at
//! `s = s_c`, `q(s) = q_to + (q_c - q_to) (1 - s) / (1 - s_c)`: continuous at the capture,
//! exactly `q_to` at the end. Pure: no I/O, no allocation.

use crate::law::{JointRef, Reference};
use glam::DVec3;
use robot::kinematics::{forward_kinematics, jacobian_from_fk, jdot_qd_from_fk};
use robot::path::{JointMoveSample, MAX_MOVE_JOINTS};
use robot::trajectory::PoseSample;
use robot::{Data, JVec, Model};

/// Below this remaining fraction of a move, a capture holds where it is instead of
/// finishing the move in no time.
const MIN_REMAINING: f64 = 1e-6;

/// The joint reference of a joint-space move, at a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointSample<const N: usize> {
    /// Positions (rad or m).
    pub q: JVec<N>,
    /// Velocities (rad/s or m/s).
    pub qd: JVec<N>,
    /// Accelerations (rad/s^2 or m/s^2).
    pub qdd: JVec<N>,
}

/// See the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMoveInterp<const N: usize> {
    /// The move captured ([`JointMoveSample::key`]), `None` before one.
    key: Option<u64>,
    from: JVec<N>,
    s0: f64,
}

impl<const N: usize> Default for JointMoveInterp<N> {
    fn default() -> Self {
        JointMoveInterp { key: None, from: JVec::zeros(), s0: 0.0 }
    }
}

impl<const N: usize> JointMoveInterp<N> {
    /// Forget the captured move: the next sample captures `current` again (after the
    /// joint reference was reset to the measured state, or a move ended).
    pub fn forget(&mut self) {
        self.key = None;
    }

    /// The reference of `j` this tick; `current` is the joint reference now (rad),
    /// captured when a new move begins.
    #[inline]
    pub fn sample(&mut self, j: &JointMoveSample, current: &JVec<N>) -> JointSample<N> {
        if self.key != Some(j.key) {
            (self.key, self.from, self.s0) = (Some(j.key), *current, j.s.clamp(0.0, 1.0));
        }
        let remaining = 1.0 - self.s0;
        if remaining < MIN_REMAINING {
            return JointSample { q: self.from, qd: JVec::zeros(), qdd: JVec::zeros() };
        }
        let to = JVec::<N>::from_fn(|i, _| j.to[i]);
        let d = (self.from - to) / remaining;
        JointSample { q: to + d * (1.0 - j.s), qd: d * -j.ds, qdd: d * -j.dds }
    }
}

/// The law's reference for a joint-space move at `js`: the tip pose, velocity and
/// acceleration from FK, `J qd` and `J qdd + Jdot qd` at `js.q`, the joint reference
/// itself, and `wrench` as the supervisor ramped it. Leaves FK and the Jacobian at
/// `js.q` in `data`.
#[inline]
pub fn reference_at<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    js: &JointSample<N>,
    wrench: robot::dynamics::Wrench,
) -> Reference {
    const { assert!(N <= MAX_MOVE_JOINTS) };
    let tip = forward_kinematics(model, data, &js.q);
    jacobian_from_fk(data);
    let v = data.jacobian * js.qd;
    let a = data.jacobian * js.qdd + jdot_qd_from_fk(data, &js.qd);
    let three = |x: &nalgebra::Vector6<f64>, o: usize| DVec3::new(x[o], x[o + 1], x[o + 2]);
    let pose =
        PoseSample { p: tip.pos, v: three(&v, 0), a: three(&a, 0), rot: tip.rot, w: three(&v, 3), dw: three(&a, 3) };
    let mut joint = JointRef::default();
    for i in 0..N {
        (joint.q[i], joint.qd[i], joint.qdd[i]) = (js.q[i], js.qd[i], js.qdd[i]);
    }
    Reference { pose, wrench, joint: Some(joint) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(key: u64, s: f64, ds: f64, dds: f64) -> JointMoveSample {
        let mut to = [0.0; MAX_MOVE_JOINTS];
        (to[0], to[1]) = (1.0, -0.5);
        JointMoveSample { key, to, s, ds, dds }
    }

    #[test]
    fn a_move_goes_from_the_captured_reference_to_its_target() {
        let mut m = JointMoveInterp::<2>::default();
        let from = JVec::<2>::new(0.2, 0.3);
        let a = m.sample(&sample(7, 0.0, 2.0, 0.5), &from);
        assert!((a.q - from).norm() < 1e-15, "starts where the reference was");
        assert!((a.qd - JVec::<2>::new(0.8, -0.8) * 2.0).norm() < 1e-12, "qd = (to - from) ds");
        assert!((a.qdd - JVec::<2>::new(0.8, -0.8) * 0.5).norm() < 1e-12, "qdd = (to - from) dds");
        // Later ticks of the same move ignore `current`.
        let b = m.sample(&sample(7, 1.0, 0.0, 0.0), &JVec::<2>::new(9.0, 9.0));
        assert!((b.q - JVec::<2>::new(1.0, -0.5)).norm() < 1e-15, "ends on the target");
    }

    #[test]
    fn a_capture_mid_move_is_continuous_and_still_ends_on_the_target() {
        let mut m = JointMoveInterp::<2>::default();
        let here = JVec::<2>::new(0.7, 0.1);
        let a = m.sample(&sample(3, 0.6, 1.0, 0.0), &here);
        assert!((a.q - here).norm() < 1e-15, "no jump at the capture");
        let end = m.sample(&sample(3, 1.0, 0.0, 0.0), &here);
        assert!((end.q - JVec::<2>::new(1.0, -0.5)).norm() < 1e-15);
        // Velocity is the derivative of q in s times ds: check by a finite difference.
        let (h, s) = (1e-6, 0.8);
        let (p, q) = (m.sample(&sample(3, s + h, 1.0, 0.0), &here), m.sample(&sample(3, s - h, 1.0, 0.0), &here));
        let fd = (p.q - q.q) / (2.0 * h);
        assert!((fd - m.sample(&sample(3, s, 1.0, 0.0), &here).qd).norm() < 1e-8);
        // A new key (the next pass) captures again.
        m.forget();
        let again = m.sample(&sample(3 + 16, 0.0, 1.0, 0.0), &JVec::<2>::new(1.0, -0.5));
        assert!(again.qd.norm() < 1e-15, "already on the target: nothing to move");
    }

    #[test]
    fn a_capture_at_the_very_end_holds_instead_of_jumping() {
        let mut m = JointMoveInterp::<2>::default();
        let here = JVec::<2>::new(0.0, 0.0);
        let a = m.sample(&sample(1, 1.0, 0.0, 0.0), &here);
        assert_eq!(a.q, here);
        assert_eq!(a.qd, JVec::<2>::zeros());
    }
}
