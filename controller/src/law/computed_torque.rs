//! `computed_torque`: inverse dynamics at the measured state on the IK reference,
//! `tau = M(q) (qdd_d + Kd (qd_d - qd) + Kp (q_d - q)) + C(q, qd) qd + g(q) + J(q)^T w`.
//!
//! Split for the command: `tau_ff = M(q) qdd_d + C(q, qd) qd + g(q) + J(q)^T w` (RNEA at
//! the measured state with the reference's acceleration) and
//! `tau_fb = M(q) (Kd e_dot + Kp e)` (RNEA with only that acceleration: no velocity, no
//! gravity, no wrench). `Kp` (1/s^2) and `Kd` (1/s) shape the error dynamics
//! `e_ddot + Kd e_dot + Kp e = 0` of every joint alike, whatever its inertia.

use super::{ControlLaw, IkReference, LawConfig, LawOutput, Reference};
use crate::step::Measured;
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea_from_fk;
use robot::kinematics::forward_kinematics;
use robot::{Data, JVec, Model};

/// The name in the scenario.
pub const NAME: &str = "computed_torque";

/// See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct ComputedTorque<const N: usize> {
    ik: IkReference<N>,
    kp: JVec<N>,
    kd: JVec<N>,
}

impl<const N: usize> ComputedTorque<N> {
    /// Configured from `cfg` (CLIK, `ct_kp_per_s2`, `ct_kd_per_s`).
    pub fn new(cfg: &LawConfig<N>) -> Self {
        ComputedTorque { ik: IkReference::new(cfg), kp: cfg.ct_kp_per_s2, kd: cfg.ct_kd_per_s }
    }
}

impl<const N: usize> ControlLaw<N> for ComputedTorque<N> {
    ik_reference_law!();
    #[inline]
    fn reference(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, dt_s: f64, out: &mut LawOutput<N>) {
        self.ik.step(model, data, reference, dt_s, out);
    }
    #[inline]
    fn feedback(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, m: &Measured<N>, out: &mut LawOutput<N>) {
        let a_fb = (out.q_d - m.q).component_mul(&self.kp) + (out.qd_d - m.qd).component_mul(&self.kd);
        let tip = forward_kinematics(model, data, &m.q);
        out.measured_tip = Some((tip.pos, tip.rot));
        out.tau_ff = rnea_from_fk(model, data, &m.qd, &out.qdd_d, &reference.wrench, true);
        out.tau_fb = rnea_from_fk(model, data, &JVec::zeros(), &a_fb, &Wrench::ZERO, false);
    }
}
