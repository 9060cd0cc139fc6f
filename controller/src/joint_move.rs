//! A joint-space move's reference: from the joint reference where the move begins,
//! `q_from`, to its target with the move's timing profile `s` (0 to 1), the nominal path
//! `q_from + (q_to - q_from) s`. When the joint reference is restarted mid-move (the law
//! reset to the measured state after a loss of the hardware with the arm near its
//! reference, or after a gap in the loop), its offset from the nominal path fades out
//! over [`FADE_S`] with a minimum-jerk weight (1 to 0, zero rate at both ends): the
//! reference never jumps, and a restart near the move's end asks for no sudden speed.
//! Pure: no I/O, no allocation.

use crate::law::{JointRef, Reference};
use glam::DVec3;
use robot::kinematics::{forward_kinematics, jacobian_from_fk, jdot_qd_from_fk};
use robot::path::{JointMoveSample, MAX_MOVE_JOINTS};
use robot::trajectory::{PoseSample, Profile};
use robot::{Data, JVec, Model};

/// How long the offset of a restarted joint reference from the move's nominal path
/// takes to fade out (s).
pub const FADE_S: f64 = 0.25;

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
    /// The move under way ([`JointMoveSample::key`]), `None` before one.
    key: Option<u64>,
    /// Where it began.
    from: JVec<N>,
    /// The restarted reference's offset from the nominal path, fading from `fade_t0_s`.
    offset: JVec<N>,
    fade_t0_s: f64,
    /// The joint reference was restarted: the next sample takes its offset.
    restarted: bool,
}

impl<const N: usize> Default for JointMoveInterp<N> {
    fn default() -> Self {
        JointMoveInterp { key: None, from: JVec::zeros(), offset: JVec::zeros(), fade_t0_s: 0.0, restarted: false }
    }
}

impl<const N: usize> JointMoveInterp<N> {
    /// No joint-space move under way (a Cartesian segment): the next move begins anew.
    pub fn forget(&mut self) {
        (self.key, self.restarted, self.offset) = (None, false, JVec::zeros());
    }

    /// The joint reference was reset to the measured state: a move under way keeps
    /// its nominal path and fades the offset out from the next sample.
    pub fn restart(&mut self) {
        self.restarted = true;
    }

    /// The reference of `j` at controller time `t_s` (s); `current` is the joint
    /// reference now (rad or m): a new move begins there, a restarted one measures its
    /// offset from it.
    #[inline]
    pub fn sample(&mut self, j: &JointMoveSample, current: &JVec<N>, t_s: f64) -> JointSample<N> {
        if self.key != Some(j.key) {
            (self.key, self.from, self.offset, self.restarted) = (Some(j.key), *current, JVec::zeros(), false);
        }
        let (q, qd, qdd) = j.nominal(&self.from);
        if std::mem::take(&mut self.restarted) {
            (self.offset, self.fade_t0_s) = (current - q, t_s);
        }
        let (f, df, ddf) = Profile::Quintic.eval(((t_s - self.fade_t0_s) / FADE_S).clamp(0.0, 1.0));
        let (w, dw, ddw) = (1.0 - f, -df / FADE_S, -ddf / (FADE_S * FADE_S));
        JointSample { q: q + self.offset * w, qd: qd + self.offset * dw, qdd: qdd + self.offset * ddw }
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
    fn a_move_goes_from_the_reference_where_it_begins_to_its_target() {
        let mut m = JointMoveInterp::<2>::default();
        let from = JVec::<2>::new(0.2, 0.3);
        let a = m.sample(&sample(7, 0.0, 2.0, 0.5), &from, 0.0);
        assert!((a.q - from).norm() < 1e-15, "starts where the reference was");
        assert!((a.qd - JVec::<2>::new(0.8, -0.8) * 2.0).norm() < 1e-12, "qd = (to - from) ds");
        assert!((a.qdd - JVec::<2>::new(0.8, -0.8) * 0.5).norm() < 1e-12, "qdd = (to - from) dds");
        // Later ticks of the same move ignore `current`.
        let b = m.sample(&sample(7, 1.0, 0.0, 0.0), &JVec::<2>::new(9.0, 9.0), 1.0);
        assert!((b.q - JVec::<2>::new(1.0, -0.5)).norm() < 1e-15, "ends on the target");
        // A new key (the next pass) begins again where the reference is.
        m.forget();
        let again = m.sample(&sample(7 + 16, 0.0, 1.0, 0.0), &JVec::<2>::new(1.0, -0.5), 2.0);
        assert!(again.qd.norm() < 1e-15, "already on the target: nothing to move");
    }

    #[test]
    fn a_restart_mid_move_is_continuous_and_fades_back_to_the_nominal_path() {
        let mut m = JointMoveInterp::<2>::default();
        let from = JVec::<2>::new(0.0, 0.0);
        m.sample(&sample(3, 0.0, 0.2, 0.0), &from, 0.0);
        // s(t) = 0.2 t: restarted at t = 3 s (s = 0.6) 4 mrad off the nominal path.
        let s_at = |t: f64| sample(3, 0.2 * t, 0.2, 0.0);
        let nominal = |s: f64| JVec::<2>::new(1.0, -0.5) * s;
        let here = nominal(0.6) + JVec::<2>::new(0.004, -0.002);
        m.restart();
        let a = m.sample(&s_at(3.0), &here, 3.0);
        assert!((a.q - here).norm() < 1e-15, "no jump at the restart");
        assert!((a.qd - JVec::<2>::new(0.2, -0.1)).norm() < 1e-12, "nor in speed (the fade starts at rate 0)");
        // Velocity and acceleration are the time derivatives: finite differences.
        let (h, t) = (1e-5, 3.1);
        let frozen = m;
        let q = |t: f64| {
            let mut c = frozen;
            c.sample(&s_at(t), &here, t).q
        };
        let at = m.sample(&s_at(t), &here, t);
        assert!(((q(t + h) - q(t - h)) / (2.0 * h) - at.qd).norm() < 1e-7);
        assert!(((q(t + h) - 2.0 * q(t) + q(t - h)) / (h * h) - at.qdd).norm() < 1e-3);
        // After the fade the reference is on the nominal path, and it ends on the target.
        let later = m.sample(&s_at(3.0 + FADE_S), &here, 3.0 + FADE_S);
        assert!((later.q - nominal(0.2 * (3.0 + FADE_S))).norm() < 1e-15);
        let end = m.sample(&sample(3, 1.0, 0.0, 0.0), &here, 5.0);
        assert!((end.q - JVec::<2>::new(1.0, -0.5)).norm() < 1e-15);
    }

    #[test]
    fn a_restart_at_the_very_end_asks_for_no_sudden_speed() {
        let mut m = JointMoveInterp::<2>::default();
        m.sample(&sample(1, 0.0, 0.5, 0.0), &JVec::zeros(), 0.0);
        m.restart();
        let off = JVec::<2>::new(1.0, -0.5) * 0.9999999 + JVec::<2>::new(0.005, 0.0);
        let a = m.sample(&sample(1, 0.9999999, 0.0, 0.0), &off, 2.0);
        assert!((a.q - off).norm() < 1e-15 && a.qd.norm() < 1e-12, "{a:?}");
        let b = m.sample(&sample(1, 1.0, 0.0, 0.0), &off, 2.0 + FADE_S);
        assert!((b.q - JVec::<2>::new(1.0, -0.5)).norm() < 1e-15, "on the target once the offset faded");
    }
}
