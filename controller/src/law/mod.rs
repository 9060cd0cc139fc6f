//! Control laws as plug-ins, in the shape of ros2_control's controller plugins: the
//! loop and the [`crate::supervisor::Supervisor`] (the run's phases) do not know which
//! law runs. A law is configured once from the model and the scenario
//! ([`LawConfig`]), and then, every tick, turns the supervisor's [`Reference`] and the
//! [`Measured`] state into a joint command written into a preallocated
//! [`LawOutput`]: no allocation, no I/O, no clock.
//!
//! Every law keeps a joint-space reference (`q_d`, `qd_d`, `qdd_d`) by CLIK
//! ([`IkReference`]), so that position-controlled hardware, a hold and the reports
//! have one, whatever the torque law.
//!
//! To add a law: a file under `controller/src/law/` with a type implementing
//! [`ControlLaw`] (with `new(&LawConfig<N>)` and a `NAME`), and its line in the
//! `laws!` registry below (`docs/control.md`).

/// The [`ControlLaw`] methods of a law whose joint reference is its CLIK
/// [`IkReference`] (the field `ik`) and whose name is its module's `NAME`: `name`,
/// `reset` (the reference starts at the measured `q`) and `joint_reference`.
macro_rules! ik_reference_law {
    () => {
        fn name(&self) -> &'static str {
            NAME
        }
        fn reset(&mut self, q: &JVec<N>) {
            self.ik.q_d = *q;
        }
        fn joint_reference(&self) -> &JVec<N> {
            &self.ik.q_d
        }
    };
}

use crate::step::Measured;
use glam::DQuat;
use robot::dynamics::Wrench;
use robot::ik::dls::{Clik, ClikStep, Posture, position_manipulability};
use robot::kinematics::forward_kinematics;
use robot::path::JointTarget;
use robot::trajectory::PoseSample;
use robot::{Data, JVec, Model};

/// What the supervisor asks of the law this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// The tip pose to follow (the force loop's shift included); during a joint-space
    /// move, FK of `joint`.
    pub pose: PoseSample,
    /// The wrench the tip exerts on the environment (N, N m; ramped).
    pub wrench: Wrench,
    /// During a joint-space move, the joint reference itself: every law then takes it
    /// as its `q_d`, `qd_d`, `qdd_d` instead of integrating CLIK.
    pub joint: Option<JointRef>,
}

/// A joint reference given directly (the first `N` entries).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointRef {
    /// Positions (rad or m).
    pub q: JointTarget,
    /// Velocities (rad/s or m/s).
    pub qd: JointTarget,
    /// Accelerations (rad/s^2 or m/s^2).
    pub qdd: JointTarget,
}

/// What a law writes every tick (preallocated by the caller).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawOutput<const N: usize> {
    /// Desired positions (rad).
    pub q_d: JVec<N>,
    /// Desired velocities (rad/s).
    pub qd_d: JVec<N>,
    /// Desired accelerations (rad/s^2).
    pub qdd_d: JVec<N>,
    /// Feed-forward torque (N m): what the law commands when the arm is on its reference.
    pub tau_ff: JVec<N>,
    /// Feedback torque on the measured state (N m).
    pub tau_fb: JVec<N>,
    /// Orientation of the tip at `q_d`.
    pub ref_rot: DQuat,
    /// A joint reference was clamped to its limit.
    pub limit_clamped: bool,
    /// The measured tip (m, orientation), where the law computed FK of the measured
    /// `q`: the step then need not compute it again. The step clears it every tick.
    pub measured_tip: Option<(glam::DVec3, glam::DMat3)>,
}

impl<const N: usize> Default for LawOutput<N> {
    fn default() -> Self {
        LawOutput {
            q_d: JVec::zeros(),
            qd_d: JVec::zeros(),
            qdd_d: JVec::zeros(),
            tau_ff: JVec::zeros(),
            tau_fb: JVec::zeros(),
            ref_rot: DQuat::IDENTITY,
            limit_clamped: false,
            measured_tip: None,
        }
    }
}

/// Gains of [`CartesianImpedance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpedanceGains {
    /// Translational stiffness (N/m).
    pub stiffness_n_per_m: f64,
    /// Rotational stiffness (N m/rad).
    pub stiffness_nm_per_rad: f64,
    /// Translational damping (N s/m).
    pub damping_n_s_per_m: f64,
    /// Rotational damping (N m s/rad).
    pub damping_nm_s_per_rad: f64,
}

/// Everything a law may be configured from (built from the scenario in
/// [`crate::setup::law_config`]); each law reads the part it needs.
#[derive(Clone, Debug, PartialEq)]
pub struct LawConfig<const N: usize> {
    /// The CLIK of the joint reference (task: position, or the full pose for 6+ joints).
    pub clik: Clik,
    /// Null-space posture of the joint reference for a redundant chain.
    pub posture: Option<Posture<N>>,
    /// Joint stiffness of `clik_rnea_pd` (N m/rad).
    pub kp_nm_per_rad: JVec<N>,
    /// Joint damping of `clik_rnea_pd` (N m s/rad).
    pub kd_nm_s_per_rad: JVec<N>,
    /// Acceleration gain of `computed_torque` on the position error (1/s^2).
    pub ct_kp_per_s2: JVec<N>,
    /// Acceleration gain of `computed_torque` on the velocity error (1/s).
    pub ct_kd_per_s: JVec<N>,
    /// Gains of `cartesian_impedance`.
    pub impedance: ImpedanceGains,
    /// Null-space posture torque of `cartesian_impedance`: stiffness (N m/rad) and
    /// damping (N m s/rad) toward `posture.rest`.
    pub posture_kp_nm_per_rad: f64,
    /// See `posture_kp_nm_per_rad`.
    pub posture_kd_nm_s_per_rad: f64,
}

/// A control law, in two halves: [`ControlLaw::reference`] reads only the supervisor's
/// [`Reference`] (the joint reference by CLIK and any term of the reference alone), and
/// [`ControlLaw::feedback`] the [`Measured`] state. The loop may run the first before the
/// state arrives (in the spin before a release, [`crate::step::Controller::prepare`]),
/// so that only the second is between the state and the command. Both run in the
/// real-time tick: they must not allocate, lock, print or make system calls.
pub trait ControlLaw<const N: usize> {
    /// The name in `[controller] law = "..."`.
    fn name(&self) -> &'static str;
    /// Start the joint reference at the measured `q` (rad): on attach and in a safe stop.
    fn reset(&mut self, q: &JVec<N>);
    /// The joint reference a hold holds (rad).
    fn joint_reference(&self) -> &JVec<N>;
    /// The reference half of a tick: `reference` from the supervisor, `dt_s` since the
    /// last tick; writes `q_d`, `qd_d`, `qdd_d`, `ref_rot`, `limit_clamped` and any
    /// term it computes from them into `out`. `data` is scratch. It must not read the
    /// measured state (it has none).
    fn reference(
        &mut self,
        model: &Model<N>,
        data: &mut Data<N>,
        reference: &Reference,
        dt_s: f64,
        out: &mut LawOutput<N>,
    );
    /// The measured half, after [`ControlLaw::reference`] of the same tick: the command
    /// for `measured`, from `out`'s reference half; writes `tau_ff`, `tau_fb` and
    /// (where it computes FK of the measured `q`) `measured_tip`. `data` is scratch (it
    /// need not hold what the reference half left there).
    fn feedback(
        &mut self,
        model: &Model<N>,
        data: &mut Data<N>,
        reference: &Reference,
        measured: &Measured<N>,
        out: &mut LawOutput<N>,
    );
    /// One whole tick: [`ControlLaw::reference`], then [`ControlLaw::feedback`].
    #[inline]
    fn update(
        &mut self,
        model: &Model<N>,
        data: &mut Data<N>,
        reference: &Reference,
        measured: &Measured<N>,
        dt_s: f64,
        out: &mut LawOutput<N>,
    ) {
        self.reference(model, data, reference, dt_s, out);
        self.feedback(model, data, reference, measured, out);
    }
}

/// The joint-space reference every law keeps: CLIK integrated from the last reset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkReference<const N: usize> {
    /// The CLIK settings.
    pub clik: Clik,
    /// The null-space posture (redundant chains).
    pub posture: Option<Posture<N>>,
    /// The integrated joint reference (rad).
    pub q_d: JVec<N>,
}

impl<const N: usize> IkReference<N> {
    /// From the law's configuration, at `q = 0` until the first reset.
    pub fn new(cfg: &LawConfig<N>) -> Self {
        IkReference { clik: cfg.clik, posture: cfg.posture, q_d: JVec::zeros() }
    }

    /// One CLIK step toward `reference` (or, in a joint-space move, its joint
    /// reference as it is); leaves FK and the Jacobian at the step's `q` in `data` and
    /// writes `q_d`, `qd_d`, `qdd_d`, `ref_rot` and `limit_clamped`.
    #[inline]
    pub fn step(
        &mut self,
        model: &Model<N>,
        data: &mut Data<N>,
        reference: &Reference,
        dt_s: f64,
        out: &mut LawOutput<N>,
    ) -> ClikStep<N> {
        if let Some(j) = &reference.joint {
            return self.joint_step(model, data, j, out);
        }
        let s = self.clik.step_pose(model, data, &mut self.q_d, &reference.pose, self.posture.as_ref(), dt_s);
        out.q_d = s.q;
        out.qd_d = s.qd;
        out.qdd_d = s.qdd;
        out.ref_rot = DQuat::from_mat3(&data.tool.rot);
        out.limit_clamped = s.limit_violation.is_some();
        s
    }
}

impl<const N: usize> IkReference<N> {
    /// [`IkReference::step`] in a joint-space move: the reference is `j`, FK and the
    /// Jacobian at `j.q` are left in `data`.
    #[inline]
    fn joint_step(
        &mut self,
        model: &Model<N>,
        data: &mut Data<N>,
        j: &JointRef,
        out: &mut LawOutput<N>,
    ) -> ClikStep<N> {
        let v = |a: &JointTarget| JVec::<N>::from_fn(|i, _| a[i]);
        let (q, qd, qdd) = (v(&j.q), v(&j.qd), v(&j.qdd));
        self.q_d = q;
        let tip = forward_kinematics(model, data, &q);
        let manipulability = position_manipulability(data); // leaves the Jacobian in `data`
        (out.q_d, out.qd_d, out.qdd_d) = (q, qd, qdd);
        out.ref_rot = DQuat::from_mat3(&tip.rot);
        out.limit_clamped = false;
        ClikStep { q, qd, qdd, position: tip.pos, error_m: 0.0, manipulability, lambda_sq: 0.0, limit_violation: None }
    }
}

/// The registry of the shipped laws: one line per law, `Variant => module::Type`. It
/// makes the [`Law`] enum (static dispatch: no allocation, `Clone` so that a step can
/// be undone), [`Law::configure`] by each module's `NAME`, and [`LAWS`].
macro_rules! laws {
    ($($variant:ident => $module:ident :: $ty:ident),+ $(,)?) => {
        $(pub mod $module;)+
        $(pub use $module::$ty;)+

        /// The shipped laws (static dispatch: no allocation).
        #[derive(Clone, Debug, PartialEq)]
        pub enum Law<const N: usize> {
            $(#[doc = concat!("[`", stringify!($ty), "`].")] $variant($ty<N>),)+
        }

        /// The names `[controller] law` may take, in registry order (the first is the
        /// default).
        pub const LAWS: &[&str] = &[$($module::NAME),+];

        impl<const N: usize> Law<N> {
            /// The law called `name`, configured.
            pub fn configure(name: &str, cfg: &LawConfig<N>) -> Result<Self, UnknownLaw> {
                $(if name == $module::NAME { return Ok(Law::$variant($ty::new(cfg))); })+
                Err(UnknownLaw(name.to_string()))
            }

            #[inline]
            fn as_dyn(&mut self) -> &mut dyn ControlLaw<N> {
                match self { $(Law::$variant(l) => l,)+ }
            }

            #[inline]
            fn as_ref_dyn(&self) -> &dyn ControlLaw<N> {
                match self { $(Law::$variant(l) => l,)+ }
            }
        }

        impl<const N: usize> ControlLaw<N> for Law<N> {
            fn name(&self) -> &'static str {
                self.as_ref_dyn().name()
            }
            fn reset(&mut self, q: &JVec<N>) {
                self.as_dyn().reset(q)
            }
            fn joint_reference(&self) -> &JVec<N> {
                self.as_ref_dyn().joint_reference()
            }
            /// By static dispatch (inlined in the tick).
            #[inline]
            fn reference(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, dt_s: f64, out: &mut LawOutput<N>) {
                match self { $(Law::$variant(l) => l.reference(model, data, reference, dt_s, out),)+ }
            }
            /// By static dispatch (inlined in the tick).
            #[inline]
            fn feedback(&mut self, model: &Model<N>, data: &mut Data<N>, reference: &Reference, measured: &Measured<N>, out: &mut LawOutput<N>) {
                match self { $(Law::$variant(l) => l.feedback(model, data, reference, measured, out),)+ }
            }
        }
    };
}

laws! {
    ClikRneaPd => clik_rnea_pd::ClikRneaPd,
    ComputedTorque => computed_torque::ComputedTorque,
    CartesianImpedance => cartesian_impedance::CartesianImpedance,
}

/// A law name no law answers to.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown control law `{0}`; the laws are {names}", names = LAWS.join(", "))]
pub struct UnknownLaw(pub String);

/// The rows of `tau = J^T f` for a 6-vector `f` (force first), all six rows or the
/// linear three.
#[inline]
pub(crate) fn jt_times<const N: usize>(
    j: &nalgebra::SMatrix<f64, 6, N>,
    f: &nalgebra::Vector6<f64>,
    rows: usize,
) -> JVec<N> {
    JVec::<N>::from_fn(|c, _| (0..rows).map(|r| j[(r, c)] * f[r]).sum())
}
