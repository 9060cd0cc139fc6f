//! The workspace of any chain by sampling: tip positions at joint configurations drawn
//! uniformly within the joint limits (+/- pi for a revolute joint without limits). The
//! seed elbow arm's exact workspace is [`crate::arms::workspace`].

use crate::JVec;
use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use glam::DVec3;

/// The range joint `i` is sampled in (rad or m).
pub fn sample_range<const N: usize>(model: &Model<N>, i: usize) -> (f64, f64) {
    let l = model.joints[i].limit;
    match model.joints[i].kind {
        JointKind::Revolute => (l.lower_rad.max(-std::f64::consts::PI), l.upper_rad.min(std::f64::consts::PI)),
        JointKind::Prismatic => (l.lower_rad, l.upper_rad),
    }
}

/// `n` tip positions (m, base frame) at configurations drawn from a seeded xorshift
/// generator. A prismatic joint without finite limits has no sampled range: `None`.
pub fn sample_tip_positions<const N: usize>(model: &Model<N>, n: usize, seed: u64) -> Option<Vec<DVec3>> {
    let ranges: [(f64, f64); N] = std::array::from_fn(|i| sample_range(model, i));
    if ranges.iter().any(|(lo, hi)| !(lo.is_finite() && hi.is_finite())) {
        return None;
    }
    let mut rng = crate::rng::XorShift::new(seed);
    let mut data = Data::new(model);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        let q = JVec::<N>::from_fn(|i, _| rng.uniform(ranges[i].0, ranges[i].1));
        out.push(forward_kinematics(model, &mut data, &q).pos);
    }
    Some(out)
}
