//! The elbow arm's workspace under its joint limits: exact reachability, distance to
//! the workspace, the boundary of the r-z cross-section and sampled 3D points.
//!
//! With joint 1 unlimited the workspace is the r-z section (signed reach `r`, height
//! `z`, the image of the `(q2, q3)` limit rectangle) revolved about the z axis. The
//! section's boundary lies on the images of the rectangle's four edges and of the
//! singular line `q3 = 0`; a point of those curves is on the boundary when points
//! just beside it are outside the section.

use super::elbow::ElbowIk;
use glam::DVec3;

/// A point of the r-z plane: signed horizontal reach (m) and height (m).
pub type Rz = (f64, f64);

/// The workspace of an elbow arm.
#[derive(Clone, Debug, PartialEq)]
pub struct ElbowWorkspace {
    ik: ElbowIk,
}

impl ElbowWorkspace {
    /// The workspace of `ik`'s arm. Joint 1 must be unlimited.
    pub fn new(ik: ElbowIk) -> Result<Self, crate::ik::IkError> {
        if ik.limits[0].0.is_finite() || ik.limits[0].1.is_finite() {
            return Err(crate::ik::IkError::NotApplicable("the workspace assumes joint 1 has no limits".into()));
        }
        Ok(ElbowWorkspace { ik })
    }

    /// The IK it is based on.
    pub fn ik(&self) -> &ElbowIk {
        &self.ik
    }

    fn lim(&self, j: usize) -> (f64, f64) {
        let (lo, hi) = self.ik.limits[j];
        (lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI))
    }

    fn planar(&self, q2: f64, q3: f64) -> Rz {
        let ik = &self.ik;
        (
            ik.l2_m * q2.cos() + ik.l3_m * (q2 + q3).cos(),
            ik.shoulder_height_m + ik.l2_m * q2.sin() + ik.l3_m * (q2 + q3).sin(),
        )
    }

    /// Whether the point `(r, z)` of the section is reachable within the limits
    /// (exact: by the closed-form solutions).
    pub fn section_contains(&self, rz: Rz) -> bool {
        let (sols, n) = self.ik.all_solutions(DVec3::new(rz.0, 0.0, rz.1), 0.0);
        sols.iter().take(n).flatten().any(|s| {
            // Only the solutions in this meridian (signed r) count.
            let same_side = if rz.0 >= 0.0 { !s.branch.shoulder_flipped } else { s.branch.shoulder_flipped };
            (same_side || rz.0.abs() < 1e-12) && s.violation.is_none()
        })
    }

    /// Whether the 3D point is reachable within the limits.
    pub fn contains(&self, p: DVec3) -> bool {
        let rho = p.x.hypot(p.y);
        self.section_contains((rho, p.z)) || self.section_contains((-rho, p.z))
    }

    /// The candidate boundary curves, each a parametric `(q2, q3)` segment.
    fn candidate_curves(&self) -> [((f64, f64), (f64, f64)); 5] {
        let (a2, b2) = self.lim(1);
        let (a3, b3) = self.lim(2);
        let mid3 = 0.0f64.clamp(a3, b3);
        [
            ((a2, a3), (b2, a3)),
            ((b2, a3), (b2, b3)),
            ((b2, b3), (a2, b3)),
            ((a2, b3), (a2, a3)),
            ((a2, mid3), (b2, mid3)),
        ]
    }

    /// Distance (m) from `p` to the workspace; 0 inside.
    pub fn distance(&self, p: DVec3) -> f64 {
        if self.contains(p) {
            return 0.0;
        }
        let rho = p.x.hypot(p.y);
        let mut best = f64::INFINITY;
        for target in [(rho, p.z), (-rho, p.z)] {
            for (s, e) in self.candidate_curves() {
                best = best.min(self.curve_distance(target, s, e));
            }
        }
        best
    }

    fn curve_distance(&self, target: Rz, s: (f64, f64), e: (f64, f64)) -> f64 {
        let at = |u: f64| {
            let (r, z) = self.planar(s.0 + (e.0 - s.0) * u, s.1 + (e.1 - s.1) * u);
            ((r - target.0).powi(2) + (z - target.1).powi(2)).sqrt()
        };
        let n = 400;
        let mut best_u = 0.0;
        let mut best = f64::INFINITY;
        for k in 0..=n {
            let u = k as f64 / n as f64;
            let d = at(u);
            if d < best {
                best = d;
                best_u = u;
            }
        }
        // Golden-section refinement around the best sample.
        let (mut lo, mut hi) = ((best_u - 1.0 / n as f64).max(0.0), (best_u + 1.0 / n as f64).min(1.0));
        let g = 0.618_033_988_749_894_9;
        for _ in 0..80 {
            let m1 = hi - g * (hi - lo);
            let m2 = lo + g * (hi - lo);
            if at(m1) < at(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        best.min(at(0.5 * (lo + hi)))
    }

    /// The boundary of the r-z section as polylines (m), each a run of boundary points
    /// along one candidate curve, `samples` points per curve before filtering.
    pub fn section_boundary(&self, samples: usize) -> Vec<Vec<Rz>> {
        let mut out = Vec::new();
        let eps = 1e-4;
        for (s, e) in self.candidate_curves() {
            let mut run: Vec<Rz> = Vec::new();
            for k in 0..=samples {
                let u = k as f64 / samples as f64;
                let (q2, q3) = (s.0 + (e.0 - s.0) * u, s.1 + (e.1 - s.1) * u);
                let p = self.planar(q2, q3);
                // Normal of the curve in the plane, from its tangent.
                let p2 = self.planar(q2 + (e.0 - s.0) * 1e-6, q3 + (e.1 - s.1) * 1e-6);
                let (tx, tz) = (p2.0 - p.0, p2.1 - p.1);
                let l = tx.hypot(tz).max(1e-300);
                let (nx, nz) = (-tz / l * eps, tx / l * eps);
                let on_boundary =
                    !self.section_contains((p.0 + nx, p.1 + nz)) || !self.section_contains((p.0 - nx, p.1 - nz));
                if on_boundary {
                    run.push(p);
                } else if run.len() > 1 {
                    out.push(std::mem::take(&mut run));
                } else {
                    run.clear();
                }
            }
            if run.len() > 1 {
                out.push(run);
            }
        }
        out
    }

    /// Points of the section on an `n x n` grid of the limit rectangle (m).
    pub fn section_samples(&self, n: usize) -> Vec<Rz> {
        let (a2, b2) = self.lim(1);
        let (a3, b3) = self.lim(2);
        let mut out = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let q2 = a2 + (b2 - a2) * i as f64 / (n - 1).max(1) as f64;
                let q3 = a3 + (b3 - a3) * j as f64 / (n - 1).max(1) as f64;
                out.push(self.planar(q2, q3));
            }
        }
        out
    }

    /// The 3D workspace as points: the section's boundary swept about z in `turns`
    /// steps, plus grid points of the section on every other sweep (m).
    pub fn cloud(&self, section_n: usize, turns: usize) -> Vec<DVec3> {
        let section = self.section_samples(section_n);
        let mut out = Vec::with_capacity(section.len() * turns);
        for k in 0..turns {
            let a = std::f64::consts::TAU * k as f64 / turns as f64;
            let (s, c) = a.sin_cos();
            for &(r, z) in &section {
                out.push(DVec3::new(c * r, s * r, z));
            }
        }
        out
    }
}
