//! Feasibility of a trajectory before anything moves: walk it through position IK
//! (a joint-space move: its joint interpolation, as the controller runs it) and return
//! the first violation, located in time by bisection.

use crate::JVec;
use crate::data::Data;
use crate::ik::dls::{position_manipulability, solve_position};
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use crate::trajectory::Trajectory;
use glam::DVec3;

/// The first thing that makes a trajectory infeasible.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PreflightError {
    /// The start configuration does not put the end effector on the trajectory's start.
    #[error("the start configuration puts the end effector {distance_m:.6} m from the trajectory's start")]
    StartMismatch {
        /// Distance (m).
        distance_m: f64,
    },
    /// A joint passes a position limit.
    #[error("joint {joint_number} ({name}) passes its limit {} at t = {t_s:.3} s (it would reach {} by the end; --ignore-joint-limits runs it anyway)", kind.show(*limit), kind.show(*worst), joint_number = joint + 1)]
    JointLimit {
        /// When it crosses (s).
        t_s: f64,
        /// Joint index (0-based).
        joint: usize,
        /// Joint name.
        name: String,
        /// Revolute (values in rad) or prismatic (values in m).
        kind: JointKind,
        /// The limit (rad or m, by `kind`).
        limit: f64,
        /// The most extreme value the joint reaches along the trajectory (rad or m).
        worst: f64,
    },
    /// A joint would need more speed than its limit.
    #[error("joint {joint_number} ({name}) needs {} at t = {t_s:.3} s, above its limit {}", kind.show_speed(*speed), kind.show_speed(*limit_speed), joint_number = joint + 1)]
    VelocityLimit {
        /// When (s).
        t_s: f64,
        /// Joint index (0-based).
        joint: usize,
        /// Joint name.
        name: String,
        /// Revolute (speeds in rad/s) or prismatic (m/s).
        kind: JointKind,
        /// Needed speed (rad/s or m/s, by `kind`).
        speed: f64,
        /// Limit (rad/s or m/s).
        limit_speed: f64,
    },
    /// A point of the trajectory cannot be reached.
    #[error("the point ({:.5}, {:.5}, {:.5}) m at t = {t_s:.3} s is unreachable ({distance_m:.6} m from the workspace)", point.x, point.y, point.z)]
    Unreachable {
        /// When (s).
        t_s: f64,
        /// The point (m).
        point: DVec3,
        /// Distance to the workspace (m); the IK residual when no exact distance is known.
        distance_m: f64,
    },
    /// A joint needs more torque than its effort limit.
    #[error("joint {joint_number} ({name}) needs {tau_nm:.3} N m at t = {t_s:.3} s, beyond its effort limit {limit_nm} N m (the feed-forward RNEA + J^T w the controller will command; --ignore-effort-limits runs it anyway)", joint_number = joint + 1)]
    EffortLimit {
        /// When (s).
        t_s: f64,
        /// Joint index (0-based).
        joint: usize,
        /// Joint name.
        name: String,
        /// The torque needed (N m).
        tau_nm: f64,
        /// The limit (N m).
        limit_nm: f64,
    },
    /// A joint's torque changes faster than the hardware takes.
    #[error("joint {joint_number} ({name})'s torque changes by {jump_nm:.3} N m in one period at t = {t_s:.3} s, beyond the hardware's rate limit {limit_nm:.3} N m per period (--ignore-effort-limits runs it anyway)", joint_number = joint + 1)]
    TorqueRate {
        /// When (s).
        t_s: f64,
        /// Joint index (0-based).
        joint: usize,
        /// Joint name.
        name: String,
        /// The change in one period (N m).
        jump_nm: f64,
        /// The allowed change in one period (N m).
        limit_nm: f64,
    },
    /// The trajectory passes too close to a singularity.
    #[error(
        "the trajectory passes a singularity at t = {t_s:.3} s (manipulability {manipulability:.2e} below {threshold:.2e})"
    )]
    Singular {
        /// When (s).
        t_s: f64,
        /// Manipulability there.
        manipulability: f64,
        /// The threshold.
        threshold: f64,
    },
}

/// Settings of the check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PreflightOptions {
    /// Step between checked instants (s).
    pub dt_s: f64,
    /// How long to check a periodic trajectory (s); ignored for one-shot ones.
    pub horizon_s: f64,
    /// IK tolerance (m).
    pub tol_m: f64,
    /// Manipulability below which the path counts as singular.
    pub min_manipulability: f64,
    /// Check position limits.
    pub check_limits: bool,
}

impl Default for PreflightOptions {
    fn default() -> Self {
        PreflightOptions { dt_s: 1e-3, horizon_s: 60.0, tol_m: 1e-10, min_manipulability: 1e-3, check_limits: true }
    }
}

/// What a feasible trajectory needs.
#[derive(Clone, Debug, PartialEq)]
pub struct PreflightReport<const N: usize> {
    /// Instants checked.
    pub samples: usize,
    /// Joint angles at the last checked instant (rad).
    pub q_end: JVec<N>,
    /// Smallest and largest angle each joint reaches (rad).
    pub q_min: JVec<N>,
    /// Largest angle each joint reaches (rad).
    pub q_max: JVec<N>,
    /// Largest speed of each joint (rad/s).
    pub qd_max: JVec<N>,
    /// Smallest position manipulability along the path.
    pub min_manipulability: f64,
}

/// Walk `traj` from `q0` through IK. `distance` gives the distance of an unreachable
/// point to the workspace (m), where the caller knows it.
pub fn preflight<const N: usize>(
    model: &Model<N>,
    traj: &Trajectory,
    q0: &JVec<N>,
    opts: &PreflightOptions,
    distance: &dyn Fn(DVec3) -> Option<f64>,
) -> Result<PreflightReport<N>, PreflightError> {
    let mut data = Data::new(model);
    check_start(model, &mut data, traj, q0)?;
    let horizon = traj.duration_s().unwrap_or(opts.horizon_s);
    let steps = (horizon / opts.dt_s).ceil() as usize;
    let mut q = *q0;
    let mut report = PreflightReport {
        samples: 0,
        q_end: q,
        q_min: q,
        q_max: q,
        qd_max: JVec::zeros(),
        min_manipulability: f64::INFINITY,
    };
    let mut first_limit: Option<LimitCrossing> = None;
    let mut q_prev = q;
    // The joint-space move under way: its key and where it started.
    let mut joint_move: Option<(u64, JVec<N>)> = None;
    for k in 0..=steps {
        let t = (k as f64 * opts.dt_s).min(horizon);
        if let Some(j) = traj.joint_move(t) {
            // As the controller: from the joint values where the move began to its target.
            let from = match joint_move {
                Some((key, from)) if key == j.key => from,
                _ => joint_move.insert((j.key, q)).1,
            };
            q = j.nominal(&from).0;
        } else {
            joint_move = None;
            solve_instant(model, &mut data, traj, &mut q, t, opts, distance, &mut report)?;
        }
        if k > 0 {
            check_speeds(model, &mut report, &q, &q_prev, t, opts.dt_s)?;
        }
        for i in 0..N {
            report.q_min[i] = report.q_min[i].min(q[i]);
            report.q_max[i] = report.q_max[i].max(q[i]);
            if opts.check_limits
                && first_limit.is_none()
                && let Some(limit) = model.joints[i].limit.violated_bound(q[i])
            {
                let t_s = bisect_limit_crossing(model, &mut data, traj, opts, i, &q_prev, t);
                first_limit = Some(LimitCrossing { t_s, joint: i, limit });
            }
        }
        report.samples += 1;
        q_prev = q;
    }
    report.q_end = q;
    if let Some(crossing) = first_limit {
        return Err(limit_error(model, &report, crossing));
    }
    Ok(report)
}

/// The joint values at the Cartesian instant `t` (s) by position IK from `q`, with the
/// reachability and singularity checks.
#[allow(clippy::too_many_arguments)]
fn solve_instant<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    traj: &Trajectory,
    q: &mut JVec<N>,
    t: f64,
    opts: &PreflightOptions,
    distance: &dyn Fn(DVec3) -> Option<f64>,
    report: &mut PreflightReport<N>,
) -> Result<(), PreflightError> {
    let target = traj.sample(t).p;
    let err = solve_position(model, data, q, target, opts.tol_m, 60);
    if err > 1e-6 {
        let d = distance(target).unwrap_or(err);
        return Err(PreflightError::Unreachable { t_s: t, point: target, distance_m: d });
    }
    let w = position_manipulability(data);
    report.min_manipulability = report.min_manipulability.min(w);
    if w < opts.min_manipulability {
        return Err(PreflightError::Singular { t_s: t, manipulability: w, threshold: opts.min_manipulability });
    }
    Ok(())
}

/// The first position-limit crossing found: when (s), which joint, which bound (rad or m).
#[derive(Clone, Copy)]
struct LimitCrossing {
    t_s: f64,
    joint: usize,
    limit: f64,
}

/// The start configuration `q0` must put the end effector within 1e-6 m of the
/// trajectory's start.
fn check_start<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    traj: &Trajectory,
    q0: &JVec<N>,
) -> Result<(), PreflightError> {
    let start = traj.sample(0.0).p;
    let p0 = forward_kinematics(model, data, q0).pos;
    if (p0 - start).length() > 1e-6 {
        return Err(PreflightError::StartMismatch { distance_m: (p0 - start).length() });
    }
    Ok(())
}

/// Joint speeds (rad/s) between `q_prev` and `q`, `dt_s` (s) apart: recorded in
/// `report.qd_max` and checked against each joint's velocity limit at time `t_s` (s).
fn check_speeds<const N: usize>(
    model: &Model<N>,
    report: &mut PreflightReport<N>,
    q: &JVec<N>,
    q_prev: &JVec<N>,
    t_s: f64,
    dt_s: f64,
) -> Result<(), PreflightError> {
    let qd = (q - q_prev) / dt_s;
    for i in 0..N {
        report.qd_max[i] = report.qd_max[i].max(qd[i].abs());
        let lim = model.joints[i].limit.velocity_rad_s;
        if qd[i].abs() > lim {
            return Err(PreflightError::VelocityLimit {
                t_s,
                joint: i,
                name: model.joints[i].name.clone(),
                kind: model.joints[i].kind,
                speed: qd[i].abs(),
                limit_speed: lim,
            });
        }
    }
    Ok(())
}

/// When joint `joint` first passes a limit between the previous instant `t_s - dt_s`
/// (at `q_prev`) and `t_s` (s): 50 bisection steps of IK from the last feasible point;
/// returns the first instant known to violate (s).
fn bisect_limit_crossing<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    traj: &Trajectory,
    opts: &PreflightOptions,
    joint: usize,
    q_prev: &JVec<N>,
    t_s: f64,
) -> f64 {
    let (mut lo, mut hi) = (t_s - opts.dt_s, t_s);
    let mut q_lo = *q_prev;
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        let mut qm = q_lo;
        solve_position(model, data, &mut qm, traj.sample(mid).p, opts.tol_m, 60);
        if model.joints[joint].limit.violated_bound(qm[joint]).is_some() {
            hi = mid;
        } else {
            lo = mid;
            q_lo = qm;
        }
    }
    hi
}

/// The error for a limit crossing, with the most extreme value the joint reaches
/// beyond that bound (its minimum past a lower bound, its maximum past an upper one).
fn limit_error<const N: usize>(model: &Model<N>, report: &PreflightReport<N>, c: LimitCrossing) -> PreflightError {
    let i = c.joint;
    let j = &model.joints[i];
    let worst = if c.limit == j.limit.lower_rad { report.q_min[i] } else { report.q_max[i] };
    PreflightError::JointLimit { t_s: c.t_s, joint: i, name: j.name.clone(), kind: j.kind, limit: c.limit, worst }
}
