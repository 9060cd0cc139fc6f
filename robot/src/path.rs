//! Tip paths made of segments: Cartesian moves of the tip pose (the point along a
//! straight line, the orientation turned about one fixed axis, i.e. a slerp, both with
//! the segment's timing profile) and holds, run once, `n` times or forever. Closed
//! form: position, velocity and acceleration, orientation, angular velocity and
//! acceleration at any time, without allocation (at most [`MAX_SEGMENTS`] segments,
//! stored inline so that a path is `Copy`).

use crate::spatial::rot_from_axis_angle;
use crate::trajectory::{CartesianSample, Line, PoseSample, Profile};
use glam::{DMat3, DVec3};

/// The most segments a path holds.
pub const MAX_SEGMENTS: usize = 16;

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
        let empty = Segment { t0_s: 0.0, line: hold(start, 1.0), turn_rad: DVec3::ZERO, rel_start: DMat3::IDENTITY };
        let mut segs = [empty; MAX_SEGMENTS];
        let (mut p, mut rel, mut t) = (start, DMat3::IDENTITY, 0.0);
        for (k, m) in moves.iter().enumerate() {
            let (line, turn) = match *m {
                Move::Pose { by_m, turn_rad, duration_s, profile } => {
                    let len = by_m.length();
                    let direction = if len > 0.0 { by_m / len } else { DVec3::X };
                    (Line { start: p, direction, length_m: len, duration_s, profile }, turn_rad)
                }
                Move::Hold { duration_s } => (hold(p, duration_s), DVec3::ZERO),
            };
            segs[k] = Segment { t0_s: t, line, turn_rad: turn, rel_start: rel };
            p = line.end();
            rel = turn_matrix(turn, 1.0) * rel;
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
        let t = match self.repeat {
            _ if t_s <= 0.0 => 0.0,
            Repeat::Times(n) if t_s >= self.pass_s * n as f64 => self.pass_s,
            _ if t_s >= self.pass_s => t_s % self.pass_s,
            _ => t_s,
        };
        let k = self.segs[..self.len].iter().rposition(|s| s.t0_s <= t).unwrap_or(0);
        let s = &self.segs[k];
        (s, (t - s.t0_s).min(s.line.duration_s))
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
