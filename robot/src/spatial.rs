//! 3D geometry: rigid poses and rotation utilities (glam, f64).
//!
//! Rotations are proper orthogonal 3x3 matrices (`DMat3`); a [`Pose`] maps
//! coordinates of a child frame into its parent: `p_parent = rot * p_child + pos`.

use glam::{DMat3, DQuat, DVec3};

/// A rigid transform (rotation + translation, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Orientation of the child frame in the parent frame.
    pub rot: DMat3,
    /// Origin of the child frame in the parent frame (m).
    pub pos: DVec3,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity transform.
    pub const IDENTITY: Pose = Pose { rot: DMat3::IDENTITY, pos: DVec3::ZERO };

    /// A pure rotation about z by `angle_rad`.
    #[inline]
    pub fn rot_z(angle_rad: f64) -> Pose {
        Pose { rot: DMat3::from_rotation_z(angle_rad), pos: DVec3::ZERO }
    }

    /// A pure rotation about x by `angle_rad`.
    #[inline]
    pub fn rot_x(angle_rad: f64) -> Pose {
        Pose { rot: DMat3::from_rotation_x(angle_rad), pos: DVec3::ZERO }
    }

    /// A pure translation (m).
    #[inline]
    pub fn translation(v: DVec3) -> Pose {
        Pose { rot: DMat3::IDENTITY, pos: v }
    }

    /// Standard Denavit-Hartenberg transform `Rz(theta) Tz(d) Tx(a) Rx(alpha)`.
    pub fn dh(a_m: f64, alpha_rad: f64, d_m: f64, theta_rad: f64) -> Pose {
        let (st, ct) = theta_rad.sin_cos();
        let (sa, ca) = alpha_rad.sin_cos();
        Pose {
            rot: DMat3::from_cols(
                DVec3::new(ct, st, 0.0),
                DVec3::new(-st * ca, ct * ca, sa),
                DVec3::new(st * sa, -ct * sa, ca),
            ),
            pos: DVec3::new(a_m * ct, a_m * st, d_m),
        }
    }

    /// Composition `self * other` (apply `other` first, in `self`'s child frame).
    #[inline]
    pub fn mul(&self, other: &Pose) -> Pose {
        Pose { rot: self.rot * other.rot, pos: self.rot * other.pos + self.pos }
    }

    /// `self * Rz(angle)` computed from a precomputed `(sin, cos)` pair.
    #[inline]
    pub fn mul_rot_z(&self, sin: f64, cos: f64) -> Pose {
        let x = self.rot.x_axis;
        let y = self.rot.y_axis;
        Pose { rot: DMat3::from_cols(x * cos + y * sin, y * cos - x * sin, self.rot.z_axis), pos: self.pos }
    }

    /// The inverse transform.
    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose { rot: rt, pos: -(rt * self.pos) }
    }

    /// Transform a point from the child into the parent frame.
    #[inline]
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rot * p + self.pos
    }

    /// Row-major 4x4 homogeneous matrix.
    pub fn to_matrix4(&self) -> [[f64; 4]; 4] {
        let r = self.rot;
        let p = self.pos;
        [
            [r.x_axis.x, r.y_axis.x, r.z_axis.x, p.x],
            [r.x_axis.y, r.y_axis.y, r.z_axis.y, p.y],
            [r.x_axis.z, r.y_axis.z, r.z_axis.z, p.z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }
}

/// The skew-symmetric matrix `[v]x` with `[v]x w = v x w`.
#[inline]
pub fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(DVec3::new(0.0, v.z, -v.y), DVec3::new(-v.z, 0.0, v.x), DVec3::new(v.y, -v.x, 0.0))
}

/// Rotation from intrinsic Z-Y-X Euler angles (yaw, pitch, roll; rad): `Rz(yaw) Ry(pitch) Rx(roll)`.
pub fn rot_from_euler_zyx(yaw_rad: f64, pitch_rad: f64, roll_rad: f64) -> DMat3 {
    DMat3::from_rotation_z(yaw_rad) * DMat3::from_rotation_y(pitch_rad) * DMat3::from_rotation_x(roll_rad)
}

/// The URDF `rpy` rotation `Rz(yaw) Ry(pitch) Rx(roll)` (rad), entry by entry. With `pitch = 0` each entry is the same
/// product of sines and cosines as [`Pose::dh`]'s `Rz(theta) Rx(alpha)`, so a DH row
/// written as `rpy = "alpha 0 theta"` gives its rotation to the last bit.
pub fn rot_from_rpy(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> DMat3 {
    let (sr, cr) = roll_rad.sin_cos();
    let (sp, cp) = pitch_rad.sin_cos();
    let (sy, cy) = yaw_rad.sin_cos();
    DMat3::from_cols(
        DVec3::new(cy * cp, sy * cp, -sp),
        DVec3::new(cy * sp * sr - sy * cr, sy * sp * sr + cy * cr, cp * sr),
        DVec3::new(cy * sp * cr + sy * sr, sy * sp * cr - cy * sr, cp * cr),
    )
}

/// Rotation by `angle_rad` about the unit `axis` (Rodrigues' formula, computed independently of glam's).
pub fn rot_from_axis_angle(axis: DVec3, angle_rad: f64) -> DMat3 {
    let k = axis.normalize();
    let kx = skew(k);
    let (s, c) = angle_rad.sin_cos();
    DMat3::IDENTITY + kx * s + (kx * kx) * (1.0 - c)
}

/// Rotation matrix of a quaternion (normalised first).
pub fn rot_from_quat(q: DQuat) -> DMat3 {
    DMat3::from_quat(q.normalize())
}

/// The rotation vector (axis * angle, rad) of a rotation matrix: the matrix logarithm.
///
/// Accurate near zero and near pi.
pub fn rot_log(r: DMat3) -> DVec3 {
    let q = DQuat::from_mat3(&r).normalize();
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    if s < 1e-12 {
        return 2.0 * v;
    }
    let angle = 2.0 * s.atan2(q.w);
    v * (angle / s)
}

/// How far `r` is from a rotation: `max(|R^T R - I|_max, |det R - 1|)`.
pub fn rotation_defect(r: DMat3) -> f64 {
    let e = r.transpose() * r - DMat3::IDENTITY;
    let m = e.x_axis.abs().max_element().max(e.y_axis.abs().max_element()).max(e.z_axis.abs().max_element());
    m.max((r.determinant() - 1.0).abs())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dh_matches_product_of_elementary_transforms() {
        let (a, alpha, d, theta) = (0.3, 0.7, -0.2, 1.1);
        let p = Pose::rot_z(theta)
            .mul(&Pose::translation(DVec3::new(0.0, 0.0, d)))
            .mul(&Pose::translation(DVec3::new(a, 0.0, 0.0)))
            .mul(&Pose::rot_x(alpha));
        let q = Pose::dh(a, alpha, d, theta);
        assert!((p.rot - q.rot).abs_diff_eq(DMat3::ZERO, 1e-14));
        assert!(p.pos.abs_diff_eq(q.pos, 1e-14));
    }

    #[test]
    fn mul_rot_z_equals_composition() {
        let p = Pose::dh(0.1, 0.4, 0.2, 0.3);
        let a = p.mul(&Pose::rot_z(0.9));
        let (s, c) = 0.9f64.sin_cos();
        let b = p.mul_rot_z(s, c);
        assert!((a.rot - b.rot).abs_diff_eq(DMat3::ZERO, 1e-14));
    }

    #[test]
    fn log_inverts_axis_angle() {
        for &(axis, ang) in &[(DVec3::X, 0.3), (DVec3::new(1.0, 2.0, -0.5), 3.0), (DVec3::Z, 1e-9)] {
            let r = rot_from_axis_angle(axis, ang);
            let w = rot_log(r);
            assert!(w.abs_diff_eq(axis.normalize() * ang, 1e-9), "{w:?}");
        }
    }

    #[test]
    fn inverse_composes_to_identity() {
        let p = Pose::dh(0.1, 0.4, 0.2, 0.3);
        let i = p.mul(&p.inverse());
        assert!((i.rot - DMat3::IDENTITY).abs_diff_eq(DMat3::ZERO, 1e-14));
        assert!(i.pos.length() < 1e-14);
    }
}
