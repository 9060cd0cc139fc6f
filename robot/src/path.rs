//! Tip paths made of segments: Cartesian moves of the tip pose (the point along a
//! straight line, the orientation turned about one fixed axis, i.e. a slerp, both with
//! the segment's timing profile), joint-space moves and holds, run once, `n` times or
//! forever. Closed form: position, velocity and acceleration, orientation, angular
//! velocity and acceleration at any time, without allocation (at most
//! [`MAX_SEGMENTS`] segments, stored inline so that a path is `Copy`).
//!
//! A joint-space move takes the joints from wherever the joint reference is when the
//! move begins to a target, all joints with the move's timing profile
//! ([`Path::joint_move`] gives the target and the profile's value and rates; the
//! controller interpolates). Its tip path is not a straight line: [`Path::sample`]
//! gives, during such a move, only the straight line between the tip at its two ends
//! (for distances and bookkeeping); the tip's true reference is FK of the joint
//! reference. Cartesian moves after it start at the tip pose of its target, which the
//! scenario computes by FK.

use crate::spatial::rot_from_axis_angle;
use crate::trajectory::{CartesianSample, Line, PoseSample, Profile};
use glam::{DMat3, DVec3};

/// The most segments a path holds.
pub const MAX_SEGMENTS: usize = 16;

/// The most joints a joint-space move's target holds.
pub const MAX_MOVE_JOINTS: usize = 12;

/// A joint-space target (rad or m per joint; the first `dof` entries used).
pub type JointTarget = [f64; MAX_MOVE_JOINTS];

/// One move of a path, as a scenario gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Move {
    /// Move the tip point by `by_m` (m, base frame) and turn the tip by the rotation
    /// vector `turn_rad` (rad, base frame) over `duration_s` with `profile`.
    Pose {
        /// Displacement of the tip point (m).
        by_m: DVec3,
        /// Rotation vector of the tip over the move (rad, base frame).
        turn_rad: DVec3,
        /// Duration (s).
        duration_s: f64,
        /// Timing.
        profile: Profile,
    },
    /// Move the joints to `to` over `duration_s` with `profile`; the tip reaches the
    /// pose `tip_m`, `tip_rel` (FK of `to`: position in m, orientation relative to the
    /// path's start orientation, `R(to) R_start^T`).
    Joint {
        /// Joint target (rad or m).
        to: JointTarget,
        /// Duration (s).
        duration_s: f64,
        /// Timing.
        profile: Profile,
        /// The tip's position at `to` (m).
        tip_m: DVec3,
        /// The tip's orientation at `to` relative to the path's start orientation.
        tip_rel: DMat3,
    },
    /// Stay for `duration_s`.
    Hold {
        /// Duration (s).
        duration_s: f64,
    },
}

/// How often a path runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Repeat {
    /// `n` passes (at least 1), then the end held.
    Times(u32),
    /// Forever.
    Forever,
}

/// A path that cannot be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PathError {
    /// No segments, or more than [`MAX_SEGMENTS`].
    #[error("a path needs 1 to {MAX_SEGMENTS} segments, got {0}")]
    Count(usize),
    /// A repeated path does not end where it starts.
    #[error("a repeated path must end where it starts: it ends {distance_m:.6} m and {angle_deg:.4} deg away")]
    NotClosed {
        /// Distance of the end point from the start (m).
        distance_m: f64,
        /// Angle between the end and start orientations (deg).
        angle_deg: f64,
    },
}

/// One segment, placed in time.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    t0_s: f64,
    line: Line,
    turn_rad: DVec3,
    /// Orientation at the segment's start relative to the path's start orientation.
    rel_start: DMat3,
    /// The target of a joint-space move.
    joint: Option<JointTarget>,
}

/// Where a joint-space move is at a path time ([`Path::joint_move`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointMoveSample {
    /// Which move of which pass: changes when a new joint-space move begins.
    pub key: u64,
    /// The target (rad or m).
    pub to: JointTarget,
    /// The timing profile's value, 0 at the move's start, 1 at its end.
    pub s: f64,
    /// Its rate (1/s).
    pub ds: f64,
    /// Its second rate (1/s^2).
    pub dds: f64,
}

impl JointMoveSample {
    /// The move's nominal path from `from` (rad or m), the one place its formula lives:
    /// `q = from + (to - from) s`, with `qd`, `qdd` its time derivatives.
    #[inline]
    pub fn nominal<const N: usize>(&self, from: &crate::JVec<N>) -> (crate::JVec<N>, crate::JVec<N>, crate::JVec<N>) {
        let d = crate::JVec::<N>::from_fn(|i, _| self.to[i]) - from;
        (from + d * self.s, d * self.ds, d * self.dds)
    }
}

/// See the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    segs: [Segment; MAX_SEGMENTS],
    len: usize,
    pass_s: f64,
    repeat: Repeat,
}

impl Path {
    /// The path from `start` (m) through `moves`.
    pub fn new(start: DVec3, moves: &[Move], repeat: Repeat) -> Result<Path, PathError> {
        if moves.is_empty() || moves.len() > MAX_SEGMENTS {
            return Err(PathError::Count(moves.len()));
        }
        let hold = |p: DVec3, t: f64| Line {
            start: p,
            direction: DVec3::X,
            length_m: 0.0,
            duration_s: t,
            profile: Profile::Constant,
        };
        let empty = Segment {
            t0_s: 0.0,
            line: hold(start, 1.0),
            turn_rad: DVec3::ZERO,
            rel_start: DMat3::IDENTITY,
            joint: None,
        };
        let mut segs = [empty; MAX_SEGMENTS];
        let (mut p, mut rel, mut t) = (start, DMat3::IDENTITY, 0.0);
        for (k, m) in moves.iter().enumerate() {
            let line_by = |by_m: DVec3, duration_s: f64, profile: Profile| {
                let len = by_m.length();
                let direction = if len > 0.0 { by_m / len } else { DVec3::X };
                Line { start: p, direction, length_m: len, duration_s, profile }
            };
            let (line, turn, joint, rel_end) = match *m {
                Move::Pose { by_m, turn_rad, duration_s, profile } => {
                    (line_by(by_m, duration_s, profile), turn_rad, None, turn_matrix(turn_rad, 1.0) * rel)
                }
                Move::Joint { to, duration_s, profile, tip_m, tip_rel } => {
                    let turn = crate::spatial::rot_log(tip_rel * rel.transpose());
                    (line_by(tip_m - p, duration_s, profile), turn, Some(to), tip_rel)
                }
                Move::Hold { duration_s } => (hold(p, duration_s), DVec3::ZERO, None, rel),
            };
            segs[k] = Segment { t0_s: t, line, turn_rad: turn, rel_start: rel, joint };
            p = line.end();
            rel = rel_end;
            t += line.duration_s;
        }
        if repeat != Repeat::Times(1) {
            let distance_m = (p - start).length();
            let angle_deg = crate::spatial::rot_log(rel).length().to_degrees();
            if distance_m > 1e-9 || angle_deg > 1e-7 {
                return Err(PathError::NotClosed { distance_m, angle_deg });
            }
        }
        let repeat = if let Repeat::Times(n) = repeat { Repeat::Times(n.max(1)) } else { repeat };
        Ok(Path { segs, len: moves.len(), pass_s: t, repeat })
    }

    /// The start point (m).
    pub fn start(&self) -> DVec3 {
        self.segs[0].line.start
    }

    /// The duration of one pass (s).
    pub fn pass_s(&self) -> f64 {
        self.pass_s
    }

    /// Time after which nothing new happens (`None` when it repeats forever).
    pub fn duration_s(&self) -> Option<f64> {
        match self.repeat {
            Repeat::Times(n) => Some(self.pass_s * n as f64),
            Repeat::Forever => None,
        }
    }

    /// The straight lines of the path's segments (holds included, of length 0).
    pub fn lines(&self) -> impl Iterator<Item = &Line> {
        self.segs[..self.len].iter().map(|s| &s.line)
    }

    /// The segment and the time into it at path time `t_s`.
    #[inline]
    fn locate(&self, t_s: f64) -> (&Segment, f64) {
        let (k, _, ts) = self.locate_index(t_s);
        (&self.segs[k], ts)
    }

    /// The segment's index, the pass (0-based) and the time into the segment at `t_s`.
    #[inline]
    fn locate_index(&self, t_s: f64) -> (usize, u64, f64) {
        let (t, pass) = match self.repeat {
            _ if t_s <= 0.0 => (0.0, 0),
            Repeat::Times(n) if t_s >= self.pass_s * n as f64 => (self.pass_s, u64::from(n) - 1),
            _ if t_s >= self.pass_s => {
                // The pass first, then the time into it: the two always agree.
                let pass = (t_s / self.pass_s).floor();
                ((t_s - pass * self.pass_s).clamp(0.0, self.pass_s), pass as u64)
            }
            _ => (t_s, 0),
        };
        let k = self.segs[..self.len].iter().rposition(|s| s.t0_s <= t).unwrap_or(0);
        let s = &self.segs[k];
        (k, pass, (t - s.t0_s).min(s.line.duration_s))
    }

    /// The joint-space move at `t_s`, if a segment of that kind is under way (`None`
    /// once every pass is over: the end is then held as a pose, FK of the last target).
    #[inline]
    pub fn joint_move(&self, t_s: f64) -> Option<JointMoveSample> {
        if self.ended(t_s) {
            return None;
        }
        let (k, pass, ts) = self.locate_index(t_s);
        let seg = &self.segs[k];
        let to = seg.joint?;
        let l = &seg.line;
        let (s, ds, dds) = l.profile.eval((ts / l.duration_s).clamp(0.0, 1.0));
        let (ds, dds) = (ds / l.duration_s, dds / (l.duration_s * l.duration_s));
        Some(JointMoveSample { key: pass * MAX_SEGMENTS as u64 + k as u64, to, s, ds, dds })
    }

    /// Whether any segment is a joint-space move.
    pub fn has_joint_moves(&self) -> bool {
        self.segs[..self.len].iter().any(|s| s.joint.is_some())
    }

    /// Whether every pass is over at `t_s`.
    #[inline]
    fn ended(&self, t_s: f64) -> bool {
        matches!(self.repeat, Repeat::Times(n) if t_s >= self.pass_s * n as f64)
    }

    /// The tip point at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> CartesianSample {
        let (s, ts) = self.locate(t_s);
        let c = s.line.sample(ts);
        if self.ended(t_s) { CartesianSample { p: c.p, v: DVec3::ZERO, a: DVec3::ZERO } } else { c }
    }

    /// The tip pose at `t_s`, the path starting with the orientation `r0`.
    #[inline]
    pub fn sample_pose(&self, t_s: f64, r0: &DMat3) -> PoseSample {
        let (seg, ts) = self.locate(t_s);
        let l = &seg.line;
        let c = if self.ended(t_s) { CartesianSample { p: l.end(), ..Default::default() } } else { l.sample(ts) };
        let (s, ds, dds) = l.profile.eval((ts / l.duration_s).clamp(0.0, 1.0));
        let (ds, dds) = if self.ended(t_s) { (0.0, 0.0) } else { (ds, dds) };
        let rot = turn_matrix(seg.turn_rad, s) * seg.rel_start * *r0;
        let (w, dw) = (seg.turn_rad * (ds / l.duration_s), seg.turn_rad * (dds / (l.duration_s * l.duration_s)));
        PoseSample { p: c.p, v: c.v, a: c.a, rot, w, dw }
    }

    /// Distance (m) of `p` from the nearest segment of the path.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.lines()
            .map(|l| {
                let r = p - l.start;
                let along = r.dot(l.direction).clamp(0.0, l.length_m);
                (r - l.direction * along).length()
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// The rotation by the fraction `s` of the rotation vector `turn` (rad).
#[inline]
fn turn_matrix(turn: DVec3, s: f64) -> DMat3 {
    let angle = turn.length();
    if angle < 1e-15 { DMat3::IDENTITY } else { rot_from_axis_angle(turn / angle, angle * s) }
}
