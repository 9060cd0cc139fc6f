//! Tracking, measured honestly: the tip (FK of the measured q) against the reference
//! at the instant the measurement describes (the state's `measured_at_ns`), from a
//! ring of the last ticks' references, interpolated. When no reference of that
//! instant is kept (no fresh state, or one older than the ring), or the controller held
//! the arm then (brakes: no reference to track), the errors are unknown, and said so,
//! never 0.

use glam::{DQuat, DVec3};
use robot::JVec;

/// Ticks of references kept.
pub(crate) const RING: usize = 64;

/// A reference at an instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RefPoint<const N: usize> {
    /// The instant (ns, CLOCK_MONOTONIC).
    pub t_ns: u64,
    /// Tip position (m).
    pub pos: DVec3,
    /// Tip orientation.
    pub rot: DQuat,
    /// Joint reference (rad).
    pub q_d: JVec<N>,
    /// The controller held the arm (brakes: hardware lost or in safe stop): there was
    /// no reference to track at this instant.
    pub held: bool,
}

/// The tracking errors of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Errors {
    /// The reference tip position at the measurement's instant (m).
    pub ref_pos: DVec3,
    /// The reference tip orientation at that instant.
    pub ref_rot: DQuat,
    /// `|p_ref - p|` (m).
    pub position_m: f64,
    /// Angle between the reference and the measured orientation (rad).
    pub orientation_rad: f64,
    /// Largest `|q_d - q|` (rad).
    pub joint_rad: f64,
}

/// The last [`RING`] references, oldest overwritten first (no allocation).
pub(crate) struct RefRing<const N: usize> {
    points: [Option<RefPoint<N>>; RING],
    next: usize,
    /// A measurement up to this much after the newest reference still uses it (ns).
    slack_ns: u64,
}

impl<const N: usize> RefRing<N> {
    /// An empty ring; `slack_ns` is how far past the newest reference a measurement may be.
    pub fn new(slack_ns: u64) -> Self {
        RefRing { points: [None; RING], next: 0, slack_ns }
    }

    /// Keep this tick's reference.
    #[inline]
    pub fn push(&mut self, p: RefPoint<N>) {
        self.points[self.next] = Some(p);
        self.next = (self.next + 1) % RING;
    }

    /// The reference at `t_ns`: interpolated between the two kept references around
    /// it; the newest one for up to `slack_ns` after it; `None` outside.
    #[inline]
    pub fn at(&self, t_ns: u64) -> Option<RefPoint<N>> {
        let (mut before, mut after): (Option<RefPoint<N>>, Option<RefPoint<N>>) = (None, None);
        for p in self.points.iter().flatten() {
            if p.t_ns <= t_ns && before.is_none_or(|b| p.t_ns > b.t_ns) {
                before = Some(*p);
            }
            if p.t_ns >= t_ns && after.is_none_or(|a| p.t_ns < a.t_ns) {
                after = Some(*p);
            }
        }
        match (before, after) {
            (Some(b), Some(a)) if b.held || a.held => None,
            (Some(b), Some(a)) if a.t_ns > b.t_ns => {
                let s = (t_ns - b.t_ns) as f64 / (a.t_ns - b.t_ns) as f64;
                Some(RefPoint {
                    t_ns,
                    pos: b.pos.lerp(a.pos, s),
                    rot: b.rot.slerp(a.rot, s),
                    q_d: b.q_d + (a.q_d - b.q_d) * s,
                    held: false,
                })
            }
            (Some(b), _) if !b.held && t_ns - b.t_ns <= self.slack_ns => Some(b),
            _ => None,
        }
    }
}

/// The errors of the measured tip pose `(pos, rot)` and joints `q` against `r`.
#[inline]
pub(crate) fn errors<const N: usize>(r: &RefPoint<N>, pos: DVec3, rot: DQuat, q: &JVec<N>) -> Errors {
    Errors {
        ref_pos: r.pos,
        ref_rot: r.rot,
        position_m: (r.pos - pos).length(),
        orientation_rad: r.rot.angle_between(rot),
        joint_rad: (r.q_d - q).amax(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(t_ns: u64, x: f64) -> RefPoint<1> {
        RefPoint { t_ns, pos: DVec3::new(x, 0.0, 0.0), rot: DQuat::IDENTITY, q_d: JVec::<1>::new(x), held: false }
    }

    #[test]
    fn the_reference_of_an_instant_is_interpolated_or_unknown() {
        let mut ring = RefRing::<1>::new(500);
        assert_eq!(ring.at(0), None, "empty");
        ring.push(point(1000, 1.0));
        ring.push(point(2000, 3.0));
        assert_eq!(ring.at(1500).unwrap().pos.x, 2.0);
        assert_eq!(ring.at(1000).unwrap().pos.x, 1.0);
        assert_eq!(ring.at(2400).unwrap().pos.x, 3.0, "within the slack of the newest");
        assert_eq!(ring.at(2600), None, "past the newest and its slack");
        assert_eq!(ring.at(999), None, "older than the ring");
        for k in 0..RING as u64 {
            ring.push(point(3000 + k * 1000, 0.0));
        }
        assert_eq!(ring.at(1500), None, "overwritten");
    }

    #[test]
    fn an_instant_at_which_the_arm_was_held_has_no_reference() {
        let mut ring = RefRing::<1>::new(500);
        ring.push(point(1000, 1.0));
        ring.push(RefPoint { held: true, ..point(2000, 1.0) });
        ring.push(point(3000, 5.0));
        assert_eq!(ring.at(1000).unwrap().pos.x, 1.0, "a running instant");
        assert_eq!(ring.at(1500), None, "between a running and a held tick");
        assert_eq!(ring.at(2500), None, "between a held and a running tick");
        assert_eq!(ring.at(3200).unwrap().pos.x, 5.0, "after the hold, in the newest's slack");
        ring.push(RefPoint { held: true, ..point(4000, 5.0) });
        assert_eq!(ring.at(4200), None, "the newest is held");
    }

    #[test]
    fn errors_are_position_orientation_and_the_largest_joint_error() {
        let r = RefPoint { t_ns: 0, pos: DVec3::X, rot: DQuat::IDENTITY, q_d: JVec::<2>::new(0.1, -0.2), held: false };
        let e = errors(&r, DVec3::new(1.0, 0.003, 0.004), DQuat::from_rotation_z(0.25), &JVec::<2>::new(0.1, 0.1));
        assert!((e.position_m - 0.005).abs() < 1e-15);
        assert!((e.orientation_rad - 0.25).abs() < 1e-12);
        assert!((e.joint_rad - 0.3).abs() < 1e-15);
    }
}
