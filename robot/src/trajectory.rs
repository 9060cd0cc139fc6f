//! Cartesian trajectories of the end-effector point: straight lines with a timing
//! profile, once or back and forth forever. Each gives position, velocity and
//! acceleration at any time, in closed form.

use crate::path::Path;
use glam::{DMat3, DVec3};

/// Position (m), velocity (m/s) and acceleration (m/s^2) of the end-effector point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CartesianSample {
    /// Position (m, base frame).
    pub p: DVec3,
    /// Velocity (m/s).
    pub v: DVec3,
    /// Acceleration (m/s^2).
    pub a: DVec3,
}

/// A reference of the whole tip pose: the point's position (m), velocity (m/s) and
/// acceleration (m/s^2), and the orientation with its angular velocity (rad/s) and
/// angular acceleration (rad/s^2), all in the base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseSample {
    /// Position (m).
    pub p: DVec3,
    /// Velocity (m/s).
    pub v: DVec3,
    /// Acceleration (m/s^2).
    pub a: DVec3,
    /// Orientation (base frame).
    pub rot: DMat3,
    /// Angular velocity (rad/s).
    pub w: DVec3,
    /// Angular acceleration (rad/s^2).
    pub dw: DVec3,
}

impl PoseSample {
    /// A point sample with a fixed orientation `rot` (no angular motion).
    #[inline]
    pub fn from_point(c: CartesianSample, rot: DMat3) -> Self {
        PoseSample { p: c.p, v: c.v, a: c.a, rot, w: DVec3::ZERO, dw: DVec3::ZERO }
    }

    /// The point part.
    #[inline]
    pub fn point(&self) -> CartesianSample {
        CartesianSample { p: self.p, v: self.v, a: self.a }
    }
}

/// How the path parameter moves from 0 to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// Constant speed (the seed's task); velocity jumps at both ends.
    Constant,
    /// Minimum-jerk quintic `10 tau^3 - 15 tau^4 + 6 tau^5`: zero velocity and
    /// acceleration at both ends.
    Quintic,
    /// Trapezoidal speed: constant acceleration for `blend_fraction` of the duration
    /// at each end (0 < fraction <= 0.5).
    Trapezoid {
        /// Share of the duration spent accelerating, and again decelerating.
        blend_fraction: f64,
    },
}

impl Profile {
    /// `(s, ds/dtau, d2s/dtau2)` for `tau` in [0, 1].
    #[inline]
    pub fn eval(&self, tau: f64) -> (f64, f64, f64) {
        match *self {
            Profile::Constant => (tau, 1.0, 0.0),
            Profile::Quintic => {
                let t2 = tau * tau;
                let t3 = t2 * tau;
                (
                    10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2,
                    30.0 * t2 - 60.0 * t3 + 30.0 * t3 * tau,
                    60.0 * tau - 180.0 * t2 + 120.0 * t3,
                )
            }
            Profile::Trapezoid { blend_fraction } => {
                let b = blend_fraction.clamp(1e-6, 0.5);
                let vmax = 1.0 / (1.0 - b);
                let acc = vmax / b;
                if tau < b {
                    (0.5 * acc * tau * tau, acc * tau, acc)
                } else if tau <= 1.0 - b {
                    (0.5 * acc * b * b + vmax * (tau - b), vmax, 0.0)
                } else {
                    let r = 1.0 - tau;
                    (1.0 - 0.5 * acc * r * r, acc * r, -acc)
                }
            }
        }
    }
}

/// A straight segment from `start` along `direction` over `length_m` in `duration_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Line {
    /// Start point (m).
    pub start: DVec3,
    /// Unit direction.
    pub direction: DVec3,
    /// Length (m).
    pub length_m: f64,
    /// Duration (s).
    pub duration_s: f64,
    /// Timing.
    pub profile: Profile,
}

impl Line {
    /// Sample at `t_s`; before 0 the start, after the duration the end (at rest).
    #[inline]
    pub fn sample(&self, t_s: f64) -> CartesianSample {
        let tau = (t_s / self.duration_s).clamp(0.0, 1.0);
        let (s, ds, dds) = self.profile.eval(tau);
        let inside = t_s >= 0.0 && t_s <= self.duration_s;
        let (ds, dds) = if inside { (ds, dds) } else { (0.0, 0.0) };
        let d = self.direction * self.length_m;
        CartesianSample {
            p: self.start + d * s,
            v: d * (ds / self.duration_s),
            a: d * (dds / (self.duration_s * self.duration_s)),
        }
    }

    /// The end point (m).
    pub fn end(&self) -> DVec3 {
        self.start + self.direction * self.length_m
    }
}

/// A trajectory: a line once, back and forth along it forever, or a path of segments
/// that may also turn the tip ([`crate::path`]). `Copy`, the path's segments inline:
/// sampling never touches the heap.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // inline on purpose (see above)
pub enum Trajectory {
    /// Run the line once, then hold the end.
    Once(Line),
    /// Out along the line and back, period `2 * duration_s`, forever.
    BackAndForth(Line),
    /// Segments (moves of the tip pose, holds), once, `n` times or forever.
    Path(Path),
}

impl Trajectory {
    /// Sample at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> CartesianSample {
        match self {
            Trajectory::Once(l) => l.sample(t_s),
            Trajectory::BackAndForth(l) => {
                if t_s <= 0.0 {
                    return l.sample(0.0);
                }
                let period = 2.0 * l.duration_s;
                let phase = t_s % period;
                if phase <= l.duration_s {
                    l.sample(phase)
                } else {
                    // Mirror in time: position at T - (phase - T), velocity reversed.
                    let s = l.sample(period - phase);
                    CartesianSample { p: s.p, v: -s.v, a: s.a }
                }
            }
            Trajectory::Path(path) => path.sample(t_s),
        }
    }

    /// The tip pose at `t_s`: a line's point with the held orientation `r0`, a path's
    /// pose turned from `r0`.
    #[inline]
    pub fn sample_pose(&self, t_s: f64, r0: &DMat3) -> PoseSample {
        match self {
            Trajectory::Path(path) => path.sample_pose(t_s, r0),
            _ => PoseSample::from_point(self.sample(t_s), *r0),
        }
    }

    /// The joint-space move under way at `t_s` (only a path has them).
    #[inline]
    pub fn joint_move(&self, t_s: f64) -> Option<crate::path::JointMoveSample> {
        match self {
            Trajectory::Path(path) => path.joint_move(t_s),
            _ => None,
        }
    }

    /// The underlying line (a path's first segment).
    pub fn line(&self) -> &Line {
        match self {
            Trajectory::Once(l) | Trajectory::BackAndForth(l) => l,
            Trajectory::Path(p) => p.lines().next().expect("a path has a segment"),
        }
    }

    /// The start point (m).
    pub fn start(&self) -> DVec3 {
        self.sample(0.0).p
    }

    /// Time after which nothing new happens (`None` for a periodic trajectory).
    pub fn duration_s(&self) -> Option<f64> {
        match self {
            Trajectory::Once(l) => Some(l.duration_s),
            Trajectory::BackAndForth(_) => None,
            Trajectory::Path(p) => p.duration_s(),
        }
    }

    /// What a check must walk to have seen everything (s): a one-shot trajectory to its
    /// end, a periodic one for one period.
    pub fn horizon_s(&self) -> f64 {
        match self {
            Trajectory::Once(l) => l.duration_s,
            Trajectory::BackAndForth(l) => 2.0 * l.duration_s,
            Trajectory::Path(p) => p.duration_s().unwrap_or(p.pass_s()),
        }
    }

    /// Distance (m) of `p` from the infinite straight line of the trajectory (from the
    /// nearest segment of a path).
    pub fn distance_from_line(&self, p: DVec3) -> f64 {
        if let Trajectory::Path(path) = self {
            return path.distance(p);
        }
        let l = self.line();
        let r = p - l.start;
        (r - l.direction * r.dot(l.direction)).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(profile: Profile) -> Line {
        Line {
            start: DVec3::new(1.70711, 0.0, 1.90711),
            direction: -DVec3::Z,
            length_m: 0.707,
            duration_s: 10.0,
            profile,
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for profile in [Profile::Constant, Profile::Quintic, Profile::Trapezoid { blend_fraction: 0.2 }] {
            for traj in [Trajectory::Once(line(profile)), Trajectory::BackAndForth(line(profile))] {
                let h = 1e-6;
                for k in 1..200 {
                    let t = k as f64 * 0.137;
                    // Skip the corners of non-smooth profiles.
                    let near_corner =
                        [0.0, 2.0, 8.0, 10.0, 20.0, 22.0, 28.0, 30.0].iter().any(|c| (t % 20.0 - c).abs() < 1e-3);
                    if near_corner {
                        continue;
                    }
                    let s = traj.sample(t);
                    let v = (traj.sample(t + h).p - traj.sample(t - h).p) / (2.0 * h);
                    let a = (traj.sample(t + h).v - traj.sample(t - h).v) / (2.0 * h);
                    assert!((s.v - v).length() < 1e-6, "{profile:?} v at {t}");
                    assert!((s.a - a).length() < 1e-4, "{profile:?} a at {t}: {:?} vs {:?}", s.a, a);
                }
            }
        }
    }

    #[test]
    fn seed_line_is_constant_speed_and_ends_at_1_2_m() {
        let l = line(Profile::Constant);
        assert!((l.sample(3.0).v.z + 0.0707).abs() < 1e-12);
        assert!((l.sample(10.0).p.z - 1.20011).abs() < 1e-9);
        let q = line(Profile::Quintic);
        assert!(q.sample(0.0).v.length() < 1e-12 && q.sample(10.0).v.length() < 1e-12);
        assert!((q.sample(10.0).p - l.end()).length() < 1e-12);
    }

    #[test]
    fn back_and_forth_returns_to_the_start() {
        let t = Trajectory::BackAndForth(line(Profile::Quintic));
        assert!((t.sample(20.0).p - t.sample(0.0).p).length() < 1e-12);
        assert!((t.sample(10.0).p - line(Profile::Quintic).end()).length() < 1e-12);
        assert!(t.sample(15.0).v.z > 0.0, "going back up");
    }
}
