//! Closed-form position IK of the elbow arm (vertical joint 1, then two parallel
//! horizontal joints), both elbow branches and the shoulder flip, with joint limits.
//!
//! The planar part: with `r` the signed horizontal reach and `h = z - h0`,
//! `r = l2 cos q2 + l3 cos(q2 + q3)`, `h = l2 sin q2 + l3 sin(q2 + q3)`, so
//! `cos q3 = (r^2 + h^2 - l2^2 - l3^2) / (2 l2 l3)` and
//! `q2 = atan2(h, r) - atan2(l3 sin q3, l2 + l3 cos q3)`.

use crate::JVec;
use crate::data::Data;
use crate::ik::{IkError, LimitViolation};
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use glam::DVec3;

/// Which of the (up to four) solutions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Branch {
    /// Joint 1 turned by pi, reaching over the base.
    pub shoulder_flipped: bool,
    /// `q3 > 0` ("elbow up" for the unflipped shoulder in the seed's convention).
    pub elbow_positive: bool,
}

/// One closed-form solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Solution {
    /// Which branch.
    pub branch: Branch,
    /// Joint angles (rad).
    pub q: JVec<3>,
    /// The first joint limit it violates, if any.
    pub violation: Option<LimitViolation>,
}

/// Geometry of an elbow arm, extracted from and checked against a [`Model<3>`].
#[derive(Clone, Debug, PartialEq)]
pub struct ElbowIk {
    /// Height of the shoulder (joint 2 axis) above the base (m).
    pub shoulder_height_m: f64,
    /// Upper-arm length (m).
    pub l2_m: f64,
    /// Forearm length to the end-effector point (m).
    pub l3_m: f64,
    /// Position limits (rad), lower then upper per joint.
    pub limits: [(f64, f64); 3],
}

impl ElbowIk {
    /// Extract the geometry and verify, by FK at test configurations, that the model
    /// is an elbow arm of this convention.
    pub fn from_model(model: &Model<3>) -> Result<ElbowIk, IkError> {
        let mut d = Data::new(model);
        forward_kinematics(model, &mut d, &JVec::zeros());
        let o2 = d.body[1].pos;
        let o3 = d.body[2].pos;
        let tool = d.tool.pos;
        let ik = ElbowIk {
            shoulder_height_m: o2.z,
            l2_m: (o3 - o2).length(),
            l3_m: (tool - o3).length(),
            limits: std::array::from_fn(|i| (model.joints[i].limit.lower_rad, model.joints[i].limit.upper_rad)),
        };
        for q in [[0.3, 0.2, -0.5], [-2.0, -0.7, 1.1], [1.0, 1.3, 0.4]] {
            let q = JVec::<3>::from(q);
            let p = forward_kinematics(model, &mut d, &q).pos;
            let e = ik.forward(&q);
            if (p - e).length() > 1e-9 {
                return Err(IkError::NotApplicable(format!(
                    "robot `{}` does not follow the elbow convention (FK differs by {:.3e} m)",
                    model.name,
                    (p - e).length()
                )));
            }
        }
        Ok(ik)
    }

    /// End-effector position by the planar formula (m).
    pub fn forward(&self, q: &JVec<3>) -> DVec3 {
        let r = self.l2_m * q[1].cos() + self.l3_m * (q[1] + q[2]).cos();
        let h = self.l2_m * q[1].sin() + self.l3_m * (q[1] + q[2]).sin();
        DVec3::new(q[0].cos() * r, q[0].sin() * r, self.shoulder_height_m + h)
    }

    /// First limit violated by `q`.
    pub fn violation(&self, q: &JVec<3>) -> Option<LimitViolation> {
        (0..3).find_map(|j| {
            let (lo, hi) = self.limits[j];
            if q[j] < lo {
                Some(LimitViolation { joint: j, kind: JointKind::Revolute, value: q[j], limit: lo })
            } else if q[j] > hi {
                Some(LimitViolation { joint: j, kind: JointKind::Revolute, value: q[j], limit: hi })
            } else {
                None
            }
        })
    }

    /// Every solution for `target` regardless of limits (up to four, each marked with
    /// its violation). Empty when the point is out of reach; `q1` is undefined (and set
    /// to `q1_hint`) when the target is on joint 1's axis.
    pub fn all_solutions(&self, target: DVec3, q1_hint: f64) -> ([Option<Solution>; 4], usize) {
        let mut out = [None; 4];
        let mut n = 0;
        let rho = target.x.hypot(target.y);
        let base = if rho < 1e-12 { q1_hint } else { target.y.atan2(target.x) };
        let h = target.z - self.shoulder_height_m;
        for flipped in [false, true] {
            let q1 = if flipped { wrap(base + std::f64::consts::PI) } else { base };
            let r = if flipped { -rho } else { rho };
            let c3 = (r * r + h * h - self.l2_m * self.l2_m - self.l3_m * self.l3_m) / (2.0 * self.l2_m * self.l3_m);
            if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&c3) {
                continue;
            }
            let a3 = c3.clamp(-1.0, 1.0).acos();
            for positive in [false, true] {
                let q3 = if positive { a3 } else { -a3 };
                let q2 = h.atan2(r) - (self.l3_m * q3.sin()).atan2(self.l2_m + self.l3_m * q3.cos());
                let q = JVec::<3>::new(q1, wrap(q2), q3);
                out[n] = Some(Solution {
                    branch: Branch { shoulder_flipped: flipped, elbow_positive: positive },
                    q,
                    violation: self.violation(&q),
                });
                n += 1;
            }
        }
        (out, n)
    }

    /// The solution within the limits closest to `q_near` (rad, Euclidean), or why
    /// there is none. `distance_m` in errors comes from `distance`, the distance to the
    /// workspace under the joint limits (see [`crate::arms::workspace`]).
    pub fn solve(&self, target: DVec3, q_near: &JVec<3>, distance: impl Fn(DVec3) -> f64) -> Result<JVec<3>, IkError> {
        if !target.is_finite() {
            return Err(IkError::Unreachable { target, distance_m: f64::INFINITY });
        }
        let (sols, n) = self.all_solutions(target, q_near[0]);
        if n == 0 {
            return Err(IkError::Unreachable { target, distance_m: distance(target) });
        }
        let mut best: Option<JVec<3>> = None;
        let mut best_d = f64::INFINITY;
        let mut least_bad: Option<LimitViolation> = None;
        let mut least_excess = f64::INFINITY;
        for s in sols.iter().take(n).flatten() {
            match s.violation {
                None => {
                    let mut dq = s.q - q_near;
                    dq[0] = wrap(dq[0]);
                    let d = dq.norm();
                    if d < best_d {
                        best_d = d;
                        best = Some(s.q);
                    }
                }
                Some(v) => {
                    let excess = (v.value - v.limit).abs();
                    if excess < least_excess {
                        least_excess = excess;
                        least_bad = Some(v);
                    }
                }
            }
        }
        match (best, least_bad) {
            (Some(mut q), _) => {
                // Keep joint 1 continuous with the hint (no 2 pi jumps).
                q[0] = q_near[0] + wrap(q[0] - q_near[0]);
                Ok(q)
            }
            (None, Some(v)) => Err(IkError::OutsideLimits { target, violation: v, distance_m: distance(target) }),
            (None, None) => Err(IkError::Unreachable { target, distance_m: distance(target) }),
        }
    }
}

/// Wrap an angle to (-pi, pi].
pub fn wrap(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut x = a % two_pi;
    if x <= -std::f64::consts::PI {
        x += two_pi;
    } else if x > std::f64::consts::PI {
        x -= two_pi;
    }
    x
}
