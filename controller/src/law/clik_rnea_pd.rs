//! `clik_rnea_pd`: the joint reference by CLIK (`J qdd = a - Jdot qd`), feed-forward
//! `tau_ff = RNEA(q_d, qd_d, qdd_d) + J(q_d)^T w`, and PD on the joint error
//! `tau_fb = Kp (q_d - q) + Kd (qd_d - qd)`.

use super::{ControlLaw, IkReference, LawConfig, LawOutput, Reference};
use crate::step::Measured;
use robot::dynamics::rnea::rnea_from_fk;
use robot::{Data, JVec, Model};

/// The name in the scenario.
pub const NAME: &str = "clik_rnea_pd";

/// See the module docs.
#[derive(Clone, Debug, PartialEq)]
pub struct ClikRneaPd<const N: usize> {
    ik: IkReference<N>,
    kp: JVec<N>,
    kd: JVec<N>,
}

impl<const N: usize> ClikRneaPd<N> {
    /// Configured from `cfg` (CLIK, `kp_nm_per_rad`, `kd_nm_s_per_rad`).
    pub fn new(cfg: &LawConfig<N>) -> Self {
        ClikRneaPd { ik: IkReference::new(cfg), kp: cfg.kp_nm_per_rad, kd: cfg.kd_nm_s_per_rad }
    }
}

impl<const N: usize> ControlLaw<N> for ClikRneaPd<N> {
    ik_reference_law!();
    #[inline]
    fn reference(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, dt_s: f64, out: &mut LawOutput<N>) {
        let s = self.ik.step(model, data, reference, dt_s, out);
        // `data` holds FK at the step's q: reuse it for RNEA. All of `tau_ff` is the
        // reference's.
        out.tau_ff = rnea_from_fk(model, data, &s.qd, &s.qdd, &reference.wrench, true);
    }
    #[inline]
    fn feedback(&mut self, _: &Model<N>, _: &mut Data<N>, _: &Reference, m: &Measured<N>, out: &mut LawOutput<N>) {
        out.tau_fb = (out.q_d - m.q).component_mul(&self.kp) + (out.qd_d - m.qd).component_mul(&self.kd);
    }
}
