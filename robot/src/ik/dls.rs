//! Damped least-squares resolved-rate IK with closed-loop error feedback (CLIK).
//!
//! `qd = J^T (J J^T + lambda^2 I)^-1 (v_ref + K e)`, with the damping growing near
//! singularities from the manipulability `w = sqrt(det(J J^T))` (Nakamura):
//! `lambda^2 = lambda_max^2 (1 - (w / w0)^2)` for `w < w0`, else 0. For the 3-DOF arm
//! the task is the end-effector position only (ERRATA 3: a 3-joint arm cannot also hold
//! a zero angular velocity); for longer chains it may be the full pose.

use super::LimitViolation;
use crate::JVec;
use crate::data::Data;
use crate::kinematics::{forward_kinematics, jacobian_from_fk, jdot_qd_from_fk};
use crate::model::Model;
use crate::spatial::rot_log;
use crate::trajectory::{CartesianSample, PoseSample};
use glam::{DMat3, DVec3};
use nalgebra::{SMatrix, SVector};

/// Damping schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    /// Largest damping, reached at a singularity (m/rad for position tasks).
    pub lambda_max: f64,
    /// Manipulability below which damping starts.
    pub w_threshold: f64,
}

impl Default for Damping {
    fn default() -> Self {
        Damping { lambda_max: 0.05, w_threshold: 0.02 }
    }
}

impl Damping {
    /// `lambda^2` for manipulability `w`.
    #[inline]
    pub fn lambda_sq(&self, w: f64) -> f64 {
        if w >= self.w_threshold {
            0.0
        } else {
            let r = w / self.w_threshold;
            self.lambda_max * self.lambda_max * (1.0 - r * r)
        }
    }
}

/// Solve `J x = b` in the damped least-squares sense; returns `x`, the manipulability
/// and the `lambda^2` used. Allocation-free for any fixed `M x N`.
#[inline]
pub fn dls_solve<const M: usize, const N: usize>(
    j: &SMatrix<f64, M, N>,
    b: &SVector<f64, M>,
    damping: &Damping,
) -> (SVector<f64, N>, f64, f64) {
    let f = DlsFactor::new(j, damping);
    (f.solve(b), f.manipulability, f.lambda_sq)
}

/// A damped least-squares factorisation of one Jacobian, reusable for several
/// right-hand sides (velocity, then acceleration).
pub struct DlsFactor<'j, const M: usize, const N: usize> {
    j: &'j SMatrix<f64, M, N>,
    /// `(J J^T + lambda^2 I)^-1`, closed form, for `M = 3`.
    inv: Option<SMatrix<f64, M, M>>,
    /// The Cholesky factor of `J J^T + lambda^2 I` for other `M` (two triangular solves
    /// per right-hand side instead of an explicit inverse).
    chol: Option<Chol<M>>,
    /// Manipulability `sqrt(det(J J^T))`.
    pub manipulability: f64,
    /// Damping used (`lambda^2`).
    pub lambda_sq: f64,
}

impl<'j, const M: usize, const N: usize> DlsFactor<'j, M, N> {
    /// Factor `J J^T + lambda^2 I` with the damping of `damping`.
    #[inline]
    pub fn new(j: &'j SMatrix<f64, M, N>, damping: &Damping) -> Self {
        if M == 3 {
            let jjt = j * j.transpose();
            // Closed form for position tasks: the adjugate of a symmetric 3x3.
            let det = |a: &SMatrix<f64, M, M>| {
                a[(0, 0)] * (a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)])
                    - a[(0, 1)] * (a[(1, 0)] * a[(2, 2)] - a[(1, 2)] * a[(2, 0)])
                    + a[(0, 2)] * (a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)])
            };
            let w = det(&jjt).max(0.0).sqrt();
            let l2 = damping.lambda_sq(w);
            let mut a = jjt;
            let d = if l2 == 0.0 && w > 1e-9 { 0.0 } else { l2.max(1e-12) };
            for i in 0..M {
                a[(i, i)] += d;
            }
            let da = det(&a);
            let inv = if da.abs() > 1e-300 {
                let mut inv = SMatrix::<f64, M, M>::zeros();
                inv[(0, 0)] = a[(1, 1)] * a[(2, 2)] - a[(1, 2)] * a[(2, 1)];
                inv[(0, 1)] = a[(0, 2)] * a[(2, 1)] - a[(0, 1)] * a[(2, 2)];
                inv[(0, 2)] = a[(0, 1)] * a[(1, 2)] - a[(0, 2)] * a[(1, 1)];
                inv[(1, 0)] = a[(1, 2)] * a[(2, 0)] - a[(1, 0)] * a[(2, 2)];
                inv[(1, 1)] = a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)];
                inv[(1, 2)] = a[(0, 2)] * a[(1, 0)] - a[(0, 0)] * a[(1, 2)];
                inv[(2, 0)] = a[(1, 0)] * a[(2, 1)] - a[(1, 1)] * a[(2, 0)];
                inv[(2, 1)] = a[(0, 1)] * a[(2, 0)] - a[(0, 0)] * a[(2, 1)];
                inv[(2, 2)] = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
                Some(inv / da)
            } else {
                None
            };
            return DlsFactor { j, inv, chol: None, manipulability: w, lambda_sq: l2 };
        }
        let jjt = symmetric_product(j);
        let chol = Chol::factor(&jjt, 0.0);
        let w = chol.as_ref().map_or(0.0, |c| (0..M).map(|i| c.l[i][i]).product::<f64>().abs());
        let l2 = damping.lambda_sq(w);
        let chol = match chol {
            Some(c) if l2 == 0.0 => Some(c),
            _ => Chol::factor(&jjt, l2.max(1e-12)),
        };
        DlsFactor { j, inv: None, chol, manipulability: w, lambda_sq: l2 }
    }

    /// `x = J^T (J J^T + lambda^2 I)^-1 b`.
    #[inline]
    pub fn solve(&self, b: &SVector<f64, M>) -> SVector<f64, N> {
        match (&self.inv, &self.chol) {
            (Some(inv), _) => self.j.transpose() * (inv * b),
            (None, Some(c)) => self.j.tr_mul(&c.solve(b)),
            (None, None) => SVector::zeros(),
        }
    }
}

/// `J J^T` (`M x M`), column by column of `J` (contiguous in memory).
#[inline]
#[allow(clippy::needless_range_loop)] // matrix index loops read as the formulas
fn symmetric_product<const M: usize, const N: usize>(j: &SMatrix<f64, M, N>) -> [[f64; M]; M] {
    let js = j.as_slice();
    let mut a = [[0.0; M]; M];
    for k in 0..N {
        let col = &js[k * M..(k + 1) * M];
        for r in 0..M {
            for c in 0..=r {
                a[r][c] += col[r] * col[c];
            }
        }
    }
    for r in 0..M {
        for c in 0..r {
            a[c][r] = a[r][c];
        }
    }
    a
}

/// A fixed-size Cholesky factor `L L^T` (lower triangle, row-major) with the
/// reciprocals of its diagonal (one division per row, not one per use), unrolled by the
/// compiler for the task sizes.
#[derive(Clone, Copy, Debug)]
struct Chol<const M: usize> {
    l: [[f64; M]; M],
    inv_diag: [f64; M],
}

#[allow(clippy::needless_range_loop)] // matrix index loops read as the formulas
impl<const M: usize> Chol<M> {
    /// The factor of `a + d I`, or `None` when that is not positive definite.
    #[inline]
    fn factor(a: &[[f64; M]; M], d: f64) -> Option<Chol<M>> {
        let mut l = [[0.0; M]; M];
        let mut inv_diag = [0.0; M];
        for j in 0..M {
            let mut diag = a[j][j] + d;
            for k in 0..j {
                diag -= l[j][k] * l[j][k];
            }
            if !diag.is_finite() || diag <= 0.0 {
                return None;
            }
            let ljj = diag.sqrt();
            let inv = 1.0 / ljj;
            l[j][j] = ljj;
            inv_diag[j] = inv;
            for i in j + 1..M {
                let mut s = a[i][j];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s * inv;
            }
        }
        Some(Chol { l, inv_diag })
    }

    /// `x` with `L L^T x = b`.
    #[inline]
    fn solve(&self, b: &SVector<f64, M>) -> SVector<f64, M> {
        let l = &self.l;
        let mut y = *b;
        for i in 0..M {
            let mut s = y[i];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s * self.inv_diag[i];
        }
        for i in (0..M).rev() {
            let mut s = y[i];
            for k in i + 1..M {
                s -= l[k][i] * y[k];
            }
            y[i] = s * self.inv_diag[i];
        }
        y
    }
}

/// What the IK tracks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Task {
    /// End-effector position (3 rows).
    Position,
    /// Position and orientation (6 rows); the orientation target is held fixed.
    Pose,
}

/// Settings of the CLIK integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clik {
    /// Error feedback gain (1/s); `0` gives open-loop resolved rate.
    pub gain_per_s: f64,
    /// Damping schedule.
    pub damping: Damping,
    /// What is tracked.
    pub task: Task,
    /// Clamp the integrated joints to their limits (and report it).
    pub enforce_limits: bool,
}

impl Default for Clik {
    fn default() -> Self {
        Clik { gain_per_s: 50.0, damping: Damping::default(), task: Task::Position, enforce_limits: true }
    }
}

/// The outcome of one CLIK step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClikStep<const N: usize> {
    /// Joint position this step's command is for (rad): the input `q`.
    pub q: JVec<N>,
    /// Joint velocity (rad/s).
    pub qd: JVec<N>,
    /// Joint acceleration from `J qdd = a - Jdot qd` (rad/s^2), ERRATA 6.
    pub qdd: JVec<N>,
    /// End-effector position at `q` (m).
    pub position: DVec3,
    /// Position error `|p_ref - p(q)|` (m).
    pub error_m: f64,
    /// Manipulability of the task Jacobian.
    pub manipulability: f64,
    /// Damping used (`lambda^2`).
    pub lambda_sq: f64,
    /// Set when the next `q` had to be clamped to a limit.
    pub limit_violation: Option<LimitViolation>,
}

impl Clik {
    /// One step at `q` toward `target`: computes `qd` and `qdd`, leaves FK and the
    /// Jacobian at `q` in `data` (for RNEA), and advances `q` by `qd dt` (clamped to
    /// the limits when `enforce_limits`). `orientation` is the held orientation for
    /// [`Task::Pose`].
    pub fn step<const N: usize>(
        &self,
        model: &Model<N>,
        data: &mut Data<N>,
        q: &mut JVec<N>,
        target: &CartesianSample,
        orientation: &DMat3,
        dt_s: f64,
    ) -> ClikStep<N> {
        self.step_pose(model, data, q, &PoseSample::from_point(*target, *orientation), None, dt_s)
    }

    /// [`Clik::step`] toward a moving pose: for [`Task::Pose`] the angular velocity and
    /// acceleration of `target` are fed forward (`w_ref + K e_o`, `dw_ref - (Jdot qd)_w`).
    /// With `posture`, a redundant chain also moves toward the rest posture in the
    /// null space of the task: `qd += (I - J^+ J) k (q_rest - q)`.
    pub fn step_pose<const N: usize>(
        &self,
        model: &Model<N>,
        data: &mut Data<N>,
        q: &mut JVec<N>,
        target: &PoseSample,
        posture: Option<&Posture<N>>,
        dt_s: f64,
    ) -> ClikStep<N> {
        let q_now = *q;
        forward_kinematics(model, data, &q_now);
        jacobian_from_fk(data);
        let p = data.tool.pos;
        let e = target.p - p;
        let v = target.v + e * self.gain_per_s;
        let null = |f: &dyn Fn(&JVec<N>) -> JVec<N>| posture.map(|ps| ps.null_space_velocity(&q_now, f));
        let (qd, qdd, w, l2) = match self.task {
            Task::Position => {
                let jv: SMatrix<f64, 3, N> = data.jacobian.fixed_rows::<3>(0).into_owned();
                let f = DlsFactor::new(&jv, &self.damping);
                let mut qd = f.solve(&SVector::<f64, 3>::new(v.x, v.y, v.z));
                if let Some(z) = null(&|z| f.solve(&(jv * z))) {
                    qd += z;
                }
                let jdqd = jdot_qd_from_fk(data, &qd);
                let acc = SVector::<f64, 3>::new(target.a.x - jdqd[0], target.a.y - jdqd[1], target.a.z - jdqd[2]);
                (qd, f.solve(&acc), f.manipulability, f.lambda_sq)
            }
            Task::Pose => {
                let wo = target.w + rot_log(target.rot * data.tool.rot.transpose()) * self.gain_per_s;
                let b = SVector::<f64, 6>::new(v.x, v.y, v.z, wo.x, wo.y, wo.z);
                let jac = data.jacobian;
                let f = DlsFactor::new(&jac, &self.damping);
                let mut qd = f.solve(&b);
                if let Some(z) = null(&|z| f.solve(&(jac * z))) {
                    qd += z;
                }
                let jdqd = jdot_qd_from_fk(data, &qd);
                let (a, dw) = (target.a, target.dw);
                let acc = SVector::<f64, 6>::new(
                    a.x - jdqd[0],
                    a.y - jdqd[1],
                    a.z - jdqd[2],
                    dw.x - jdqd[3],
                    dw.y - jdqd[4],
                    dw.z - jdqd[5],
                );
                (qd, f.solve(&acc), f.manipulability, f.lambda_sq)
            }
        };
        let (next, violation) = self.advance(model, &q_now, &qd, dt_s);
        *q = next;
        ClikStep {
            q: q_now,
            qd,
            qdd,
            position: p,
            error_m: e.length(),
            manipulability: w,
            lambda_sq: l2,
            limit_violation: violation,
        }
    }

    /// `q + qd dt`, clamped to the limits when `enforce_limits`, and the first violation.
    #[inline]
    fn advance<const N: usize>(
        &self,
        model: &Model<N>,
        q: &JVec<N>,
        qd: &JVec<N>,
        dt_s: f64,
    ) -> (JVec<N>, Option<LimitViolation>) {
        let mut next = q + qd * dt_s;
        let mut violation = None;
        for i in 0..N {
            if let Some(limit) = model.joints[i].limit.violated_bound(next[i]) {
                if violation.is_none() {
                    violation = Some(LimitViolation { joint: i, kind: model.joints[i].kind, value: next[i], limit });
                }
                if self.enforce_limits {
                    next[i] = limit;
                }
            }
        }
        (next, violation)
    }
}

/// A rest posture a redundant chain is drawn to in the null space of its task.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Posture<const N: usize> {
    /// The rest posture (rad).
    pub rest: JVec<N>,
    /// Gain (1/s): the null-space velocity is `gain (rest - q)` before projection.
    pub gain_per_s: f64,
}

impl<const N: usize> Posture<N> {
    /// `(I - J^+ J) z` with `z = gain (rest - q)`, where `pinv_j(z) = J^+ J z`.
    #[inline]
    pub fn null_space_velocity(&self, q: &JVec<N>, pinv_j: &dyn Fn(&JVec<N>) -> JVec<N>) -> JVec<N> {
        let z = (self.rest - q) * self.gain_per_s;
        z - pinv_j(&z)
    }
}

/// The light damping of the Newton solvers ([`solve_position`], [`solve_pose`]).
const NEWTON_DAMPING: Damping = Damping { lambda_max: 1e-3, w_threshold: 1e-3 };

/// Position IK by damped Newton iterations from `q` (rad), to `tol_m`; returns the
/// final error (m). Used by the preflight check; joint limits are not applied, so
/// that a violation can be found and reported.
pub fn solve_position<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &mut JVec<N>,
    target: DVec3,
    tol_m: f64,
    max_iter: usize,
) -> f64 {
    let damping = NEWTON_DAMPING;
    let mut err = f64::INFINITY;
    for _ in 0..max_iter {
        forward_kinematics(model, data, q);
        let e = target - data.tool.pos;
        err = e.length();
        if err <= tol_m {
            break;
        }
        jacobian_from_fk(data);
        let jv: SMatrix<f64, 3, N> = data.jacobian.fixed_rows::<3>(0).into_owned();
        let (dq, _, _) = dls_solve(&jv, &SVector::<f64, 3>::new(e.x, e.y, e.z), &damping);
        *q += dq;
    }
    err
}

/// Full pose IK by damped Newton iterations from `q` (rad): the tip to `target` (m) with
/// orientation `rot`, until both errors are below `tol` (m and rad); returns the final
/// position (m) and orientation (rad) errors. Joint limits are not applied.
pub fn solve_pose<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    q: &mut JVec<N>,
    target: DVec3,
    rot: DMat3,
    tol: f64,
    max_iter: usize,
) -> (f64, f64) {
    let damping = NEWTON_DAMPING;
    let mut err = (f64::INFINITY, f64::INFINITY);
    for _ in 0..max_iter {
        forward_kinematics(model, data, q);
        let (e, eo) = (target - data.tool.pos, rot_log(rot * data.tool.rot.transpose()));
        err = (e.length(), eo.length());
        if err.0 <= tol && err.1 <= tol {
            break;
        }
        jacobian_from_fk(data);
        let b = SVector::<f64, 6>::new(e.x, e.y, e.z, eo.x, eo.y, eo.z);
        let (dq, _, _) = dls_solve(&data.jacobian, &b, &damping);
        *q += dq;
    }
    err
}

/// Manipulability of the position Jacobian at the last FK.
pub fn position_manipulability<const N: usize>(data: &mut Data<N>) -> f64 {
    jacobian_from_fk(data);
    let jv: SMatrix<f64, 3, N> = data.jacobian.fixed_rows::<3>(0).into_owned();
    (jv * jv.transpose()).cholesky().map_or(0.0, |c| {
        let l = c.l_dirty();
        (l[(0, 0)] * l[(1, 1)] * l[(2, 2)]).abs()
    })
}
