//! The trajectory's own clock, which an operator's hold slows to rest and a resume
//! brings back, smoothly: the reference decelerates along its path (bounded
//! deceleration, no jump in velocity) instead of stopping dead.
//!
//! The trajectory time `tau` advances at `speed` (0 to 1) times real time. A change of
//! speed is a smoothstep `s = 3 u^2 - 2 u^3` over `ramp_s`, so `d speed/dt` starts and ends
//! at 0 and is at most `1.5 / ramp_s`. A reference `p(tau)` then has velocity
//! `p'(tau) speed` and acceleration `p''(tau) speed^2 + p'(tau) d speed/dt`
//! ([`TimeScale::scale`]).

use robot::path::JointMoveSample;
use robot::trajectory::{CartesianSample, PoseSample};

/// See the module docs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeScale {
    /// Trajectory time (s).
    pub tau_s: f64,
    speed: f64,
    from: f64,
    to: f64,
    ramp_start_s: f64,
    ramp_s: f64,
    dspeed: f64,
}

impl TimeScale {
    /// At trajectory time 0, full speed; speed changes take `ramp_s`.
    pub fn new(ramp_s: f64) -> Self {
        TimeScale {
            tau_s: 0.0,
            speed: 1.0,
            from: 1.0,
            to: 1.0,
            ramp_start_s: 0.0,
            ramp_s: ramp_s.max(1e-3),
            dspeed: 0.0,
        }
    }

    /// Restart at trajectory time `tau_s`, at full speed.
    pub fn restart(&mut self, tau_s: f64) {
        *self = TimeScale { tau_s, ..TimeScale::new(self.ramp_s) };
    }

    /// Go on from trajectory time `tau_s` at `speed` (clamped to 0 to 1), steady until
    /// the next [`TimeScale::ramp_to`].
    pub fn resume_at(&mut self, tau_s: f64, speed: f64) {
        let speed = speed.clamp(0.0, 1.0);
        *self = TimeScale { tau_s, speed, from: speed, to: speed, ..TimeScale::new(self.ramp_s) };
    }

    /// Go to `speed` (0 to 1) smoothly from `t_s` on.
    pub fn ramp_to(&mut self, speed: f64, t_s: f64) {
        if speed != self.to {
            (self.from, self.to, self.ramp_start_s) = (self.speed, speed, t_s);
        }
    }

    /// Stop now, without a ramp (the arm is not controlled: hardware lost).
    pub fn freeze(&mut self) {
        (self.speed, self.from, self.to, self.dspeed) = (0.0, 0.0, 0.0, 0.0);
    }

    /// Advance to real time `t_s` by `dt` (s); returns the trajectory time.
    #[inline]
    pub fn advance(&mut self, t_s: f64, dt: f64) -> f64 {
        let u = ((t_s - self.ramp_start_s) / self.ramp_s).clamp(0.0, 1.0);
        let s = u * u * (3.0 - 2.0 * u);
        let before = self.speed;
        self.speed = self.from + (self.to - self.from) * s;
        self.dspeed = (self.to - self.from) * 6.0 * u * (1.0 - u) / self.ramp_s;
        self.tau_s += 0.5 * (before + self.speed) * dt;
        self.tau_s
    }

    /// The speed now (0 to 1).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// At rest (a hold reached its end).
    pub fn at_rest(&self) -> bool {
        self.speed == 0.0 && self.to == 0.0
    }

    /// A sample of the trajectory at `tau_s`, its velocity and acceleration scaled to
    /// real time.
    #[inline]
    pub fn scale(&self, mut c: CartesianSample) -> CartesianSample {
        c.a = c.a * (self.speed * self.speed) + c.v * self.dspeed;
        c.v *= self.speed;
        c
    }

    /// [`TimeScale::scale`] for a joint-space move's profile rates.
    #[inline]
    pub fn scale_joint_move(&self, mut j: JointMoveSample) -> JointMoveSample {
        j.dds = j.dds * (self.speed * self.speed) + j.ds * self.dspeed;
        j.ds *= self.speed;
        j
    }

    /// [`TimeScale::scale`] for a pose sample: the angular velocity and acceleration by
    /// the same chain rule.
    #[inline]
    pub fn scale_pose(&self, mut c: PoseSample) -> PoseSample {
        let point = self.scale(c.point());
        (c.v, c.a) = (point.v, point.a);
        c.dw = c.dw * (self.speed * self.speed) + c.w * self.dspeed;
        c.w *= self.speed;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hold_decelerates_smoothly_to_rest_and_a_resume_back() {
        let mut ts = TimeScale::new(0.5);
        let dt = 1e-3;
        let mut t = 0.0;
        for _ in 0..1000 {
            t += dt;
            ts.advance(t, dt);
        }
        assert!((ts.tau_s - 1.0).abs() < 1e-9, "full speed: tau follows real time");
        ts.ramp_to(0.0, t);
        let (mut prev, mut max_dspeed) = (ts.speed(), 0.0f64);
        for _ in 0..600 {
            t += dt;
            ts.advance(t, dt);
            max_dspeed = max_dspeed.max((prev - ts.speed()).abs() / dt);
            assert!(ts.speed() <= prev + 1e-12, "it never speeds up while stopping");
            prev = ts.speed();
        }
        assert!(ts.at_rest());
        assert!(max_dspeed <= 1.5 / 0.5 + 1e-6, "bounded deceleration: {max_dspeed}");
        // Half of the ramp's 0.5 s covered at the average speed 1/2.
        assert!((ts.tau_s - 1.25).abs() < 1e-3, "{}", ts.tau_s);
        let tau_rest = ts.tau_s;
        for _ in 0..100 {
            t += dt;
            ts.advance(t, dt);
        }
        assert_eq!(ts.tau_s, tau_rest, "at rest the trajectory time stands");
        ts.ramp_to(1.0, t);
        for _ in 0..600 {
            t += dt;
            ts.advance(t, dt);
        }
        assert!((ts.speed() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_scaled_sample_is_the_chain_rule() {
        let mut ts = TimeScale::new(1.0);
        ts.ramp_to(0.0, 0.0);
        ts.advance(0.5, 1e-3);
        let c = CartesianSample { p: glam::DVec3::ZERO, v: glam::DVec3::X, a: glam::DVec3::Y };
        let s = ts.scale(c);
        let (sp, ds) = (ts.speed(), -1.5);
        assert!((s.v.x - sp).abs() < 1e-12);
        assert!((s.a.y - sp * sp).abs() < 1e-12 && (s.a.x - ds).abs() < 1e-12, "{:?}", s.a);
    }
}
