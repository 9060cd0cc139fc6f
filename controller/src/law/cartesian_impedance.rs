//! `cartesian_impedance`: a spring and damper on the tip pose, with the arm's own
//! dynamics compensated at the measured state,
//! `tau = J^T (K x_err + D v_err) + M(q) qdd_d + C(q, qd) qd + g(q) + J^T w + (I - J^T J^+T) tau_0`.
//!
//! `x_err = [p_ref - p(q); log(R_ref R(q)^T)]`, `v_err = [v_ref; w_ref] - J(q) qd`; the
//! rotational rows only for a full-pose task (6+ joints). `qdd_d` is the IK
//! reference's acceleration (the inertial feed-forward of the moving reference).
//! `tau_0 = Kp_null (q_rest - q) - Kd_null qd` acts in the null space of the task
//! (`J^+ = J^T (J J^T)^-1`), for a redundant chain with a posture; during a joint-space
//! move it is `Kp_null (q_d - q) + Kd_null (qd_d - qd)`, so that the elbow follows the
//! move too. Split for the command: `tau_ff`
//! the dynamics and wrench terms, `tau_fb` the spring, damper and posture.

use super::{ControlLaw, IkReference, ImpedanceGains, LawConfig, LawOutput, Reference, jt_times};
use crate::step::Measured;
use nalgebra::{SMatrix, SVector, Vector6};
use robot::dynamics::rnea::rnea_from_fk;
use robot::ik::dls::{DlsFactor, Task};
use robot::kinematics::{forward_kinematics, jacobian_from_fk};
use robot::spatial::rot_log;
use robot::{Data, JVec, Model};

/// The name in the scenario.
pub const NAME: &str = "cartesian_impedance";

/// See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct CartesianImpedance<const N: usize> {
    ik: IkReference<N>,
    gains: ImpedanceGains,
    posture_kp: f64,
    posture_kd: f64,
}

impl<const N: usize> CartesianImpedance<N> {
    /// Configured from `cfg` (CLIK, `impedance`, the posture and its gains).
    pub fn new(cfg: &LawConfig<N>) -> Self {
        CartesianImpedance {
            ik: IkReference::new(cfg),
            gains: cfg.impedance,
            posture_kp: cfg.posture_kp_nm_per_rad,
            posture_kd: cfg.posture_kd_nm_s_per_rad,
        }
    }

    /// The spring and damper wrench `K x_err + D v_err` at the FK and Jacobian in `data`.
    #[inline]
    fn spring(&self, data: &Data<N>, reference: &Reference, qd: &JVec<N>) -> Vector6<f64> {
        let (r, g) = (&reference.pose, &self.gains);
        let e_p = r.p - data.tool.pos;
        let e_o = rot_log(r.rot * data.tool.rot.transpose());
        let v = data.jacobian * qd;
        Vector6::from_fn(|i, _| match i {
            0..3 => g.stiffness_n_per_m * e_p[i] + g.damping_n_s_per_m * (r.v[i] - v[i]),
            _ => g.stiffness_nm_per_rad * e_o[i - 3] + g.damping_nm_s_per_rad * (r.w[i - 3] - v[i]),
        })
    }

    /// `(I - J^T J^+T) tau_0` with the task rows of the Jacobian in `data`, toward
    /// `target` (rad, rad/s): the rest posture, or the joint-space move's reference.
    #[inline]
    fn posture_torque(
        &self,
        data: &Data<N>,
        m: &Measured<N>,
        rows: usize,
        target: Option<(JVec<N>, JVec<N>)>,
    ) -> JVec<N> {
        let Some(p) = self.ik.posture else { return JVec::zeros() };
        if N <= rows || (self.posture_kp == 0.0 && self.posture_kd == 0.0) {
            return JVec::zeros();
        }
        let (q_t, qd_t) = target.unwrap_or((p.rest, JVec::zeros()));
        let tau0 = (q_t - m.q) * self.posture_kp + (qd_t - m.qd) * self.posture_kd;
        let damping = self.ik.clik.damping;
        // J^T (J J^T)^-1 J tau_0 = dls_solve(J, J tau_0).
        if rows == 3 {
            let j: SMatrix<f64, 3, N> = data.jacobian.fixed_rows::<3>(0).into_owned();
            let b: SVector<f64, 3> = j * tau0;
            tau0 - DlsFactor::new(&j, &damping).solve(&b)
        } else {
            let j = data.jacobian;
            let b: SVector<f64, 6> = j * tau0;
            tau0 - DlsFactor::new(&j, &damping).solve(&b)
        }
    }
}

impl<const N: usize> ControlLaw<N> for CartesianImpedance<N> {
    ik_reference_law!();
    #[inline]
    fn reference(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, dt_s: f64, out: &mut LawOutput<N>) {
        self.ik.step(model, data, reference, dt_s, out);
    }
    #[inline]
    fn feedback(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, m: &Measured<N>, out: &mut LawOutput<N>) {
        let tip = forward_kinematics(model, data, &m.q);
        out.measured_tip = Some((tip.pos, tip.rot));
        jacobian_from_fk(data);
        let rows = if self.ik.clik.task == Task::Pose { 6 } else { 3 };
        let f = self.spring(data, reference, &m.qd);
        let target = reference.joint.map(|_| (out.q_d, out.qd_d));
        out.tau_fb = jt_times(&data.jacobian, &f, rows) + self.posture_torque(data, m, rows, target);
        out.tau_ff = rnea_from_fk(model, data, &m.qd, &out.qdd_d, &reference.wrench, true);
    }
}
