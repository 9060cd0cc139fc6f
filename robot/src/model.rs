//! The immutable robot model: a serial chain of fixed placements and one-axis joints.
//!
//! Joint `i` turns (revolute) or slides (prismatic) body `i` about or along the z axis
//! of its joint frame. The joint frame is placed by `joints[i].placement` relative to
//! body `i-1` (the base for `i = 0`), so the pose of body `i` is
//! `body[i-1] * placement[i] * Rz(q[i])` or `body[i-1] * placement[i] * Tz(q[i])`.
//! The end-effector (tool) frame is `body[N-1] * tool`. A joint about or along any
//! other unit axis is brought to this form when the model is built: the joint frame
//! is turned so that its z axis is the joint axis, and the body's inertia and the next
//! placement are expressed in that frame ([`crate::spec::urdf`]). Every algorithm has
//! one code path for both kinds. Denavit-Hartenberg tables ([`crate::spec`]) and URDF
//! files are two ways to build a model.

use crate::spatial::Pose;
use glam::{DMat3, DVec3};

/// Position, velocity and effort limits of one joint. The fields are named for a
/// revolute joint; for a prismatic joint they are in m, m/s and N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit {
    /// Lower position limit (rad, or m); `-inf` when unlimited.
    pub lower_rad: f64,
    /// Upper position limit (rad, or m); `+inf` when unlimited.
    pub upper_rad: f64,
    /// Maximum speed (rad/s, or m/s).
    pub velocity_rad_s: f64,
    /// Maximum torque (N m, or force in N).
    pub effort_nm: f64,
}

impl JointLimit {
    /// No limits at all.
    pub const NONE: JointLimit = JointLimit {
        lower_rad: f64::NEG_INFINITY,
        upper_rad: f64::INFINITY,
        velocity_rad_s: f64::INFINITY,
        effort_nm: f64::INFINITY,
    };

    /// Whether `q_rad` lies within the position limits (inclusive).
    #[inline]
    pub fn contains(&self, q_rad: f64) -> bool {
        q_rad >= self.lower_rad && q_rad <= self.upper_rad
    }

    /// The nearest position limit that `q_rad` violates, if any.
    #[inline]
    pub fn violated_bound(&self, q_rad: f64) -> Option<f64> {
        if q_rad < self.lower_rad {
            Some(self.lower_rad)
        } else if q_rad > self.upper_rad {
            Some(self.upper_rad)
        } else {
            None
        }
    }
}

/// How a joint moves its body.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum JointKind {
    /// Turns about the z axis of its joint frame by `q` (rad). A URDF `continuous`
    /// joint is a revolute joint without position limits.
    #[default]
    Revolute,
    /// Slides along the z axis of its joint frame by `q` (m).
    Prismatic,
}

impl JointKind {
    /// `v` (rad) in degrees for a revolute joint; `None` for a prismatic one, whose
    /// value is a length (m), not an angle.
    pub fn degrees(self, v: f64) -> Option<f64> {
        (self == JointKind::Revolute).then(|| v.to_degrees())
    }

    /// `revolute` or `prismatic`.
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// A joint value in this kind's unit for messages: `-60.00 deg` or `0.2000 m`.
    pub fn show(self, v: f64) -> JointValue {
        JointValue { kind: self, v, per_s: false }
    }

    /// A joint speed in this kind's unit for messages: `1.234 rad/s` or `0.500 m/s`.
    pub fn show_speed(self, v: f64) -> JointValue {
        JointValue { kind: self, v, per_s: true }
    }
}

/// A joint value or speed with its unit (see [`JointKind::show`]).
#[derive(Clone, Copy, Debug)]
pub struct JointValue {
    kind: JointKind,
    v: f64,
    per_s: bool,
}

impl std::fmt::Display for JointValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.kind, self.per_s) {
            (JointKind::Revolute, false) => write!(f, "{:.2} deg", self.v.to_degrees()),
            (JointKind::Prismatic, false) => write!(f, "{:.4} m", self.v),
            (JointKind::Revolute, true) => write!(f, "{:.3} rad/s", self.v),
            (JointKind::Prismatic, true) => write!(f, "{:.3} m/s", self.v),
        }
    }
}

/// One joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Name used in messages and files.
    pub name: String,
    /// Joint frame relative to the previous body (m, rad); the joint axis is its z axis.
    pub placement: Pose,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Limits.
    pub limit: JointLimit,
}

impl Joint {
    /// A revolute joint about the z axis of `placement`.
    pub fn revolute(name: impl Into<String>, placement: Pose, limit: JointLimit) -> Joint {
        Joint { name: name.into(), placement, kind: JointKind::Revolute, limit }
    }
}

/// Mass properties of one body, in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkInertia {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the body frame (m).
    pub com_m: DVec3,
    /// Rotational inertia about the centre of mass, body axes (kg m^2).
    pub inertia_kg_m2: DMat3,
}

impl LinkInertia {
    /// A massless body.
    pub const ZERO: LinkInertia = LinkInertia { mass_kg: 0.0, com_m: DVec3::ZERO, inertia_kg_m2: DMat3::ZERO };

    /// Inertia of a body that is symmetric about the unit `axis` through its centre of
    /// mass: `I = I_t (E - a a^T) + I_a a a^T` (kg m^2).
    pub fn axisymmetric(mass_kg: f64, com_m: DVec3, axis: DVec3, axial_kg_m2: f64, transverse_kg_m2: f64) -> Self {
        let a = axis.normalize();
        let aat = DMat3::from_cols(a * a.x, a * a.y, a * a.z);
        LinkInertia { mass_kg, com_m, inertia_kg_m2: (DMat3::IDENTITY - aat) * transverse_kg_m2 + aat * axial_kg_m2 }
    }
}

/// A serial chain with `N` joints (the number known at compile time).
///
/// Immutable after construction; all algorithms write into a separate
/// [`crate::Data`] of preallocated buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Model<const N: usize> {
    /// Robot name.
    pub name: String,
    /// Joints, base to tip.
    pub joints: [Joint; N],
    /// Body `i` moves with joint `i`.
    pub links: [LinkInertia; N],
    /// End-effector frame in the last body's frame.
    pub tool: Pose,
    /// Gravity acceleration in the base frame (m/s^2), e.g. `(0, 0, -9.81)`.
    pub gravity: DVec3,
    /// Stable 64-bit hash of every number above and of the joint kinds (FNV-1a over
    /// [`Model::hash_words`]); peers compare it to be sure they compute with the same
    /// robot.
    pub hash: u64,
}

/// A chain whose joint count is known only at run time (as read from a file).
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    /// Robot name.
    pub name: String,
    /// Joints, base to tip.
    pub joints: Vec<Joint>,
    /// One body per joint.
    pub links: Vec<LinkInertia>,
    /// End-effector frame in the last body's frame.
    pub tool: Pose,
    /// Gravity in the base frame (m/s^2).
    pub gravity: DVec3,
}

/// The chain has another number of joints than the code was compiled for.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("robot `{name}` has {found} joints, but this code path is built for {expected}")]
pub struct DofMismatch {
    /// Robot name.
    pub name: String,
    /// Joints the code expects.
    pub expected: usize,
    /// Joints the chain has.
    pub found: usize,
}

impl Chain {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Fix the joint count at compile time.
    pub fn into_model<const N: usize>(self) -> Result<Model<N>, DofMismatch> {
        if self.joints.len() != N || self.links.len() != N {
            return Err(DofMismatch { name: self.name, expected: N, found: self.joints.len() });
        }
        let mut joints = self.joints.into_iter();
        let mut links = self.links.into_iter();
        let joints: [Joint; N] = std::array::from_fn(|_| joints.next().expect("length checked"));
        let links: [LinkInertia; N] = std::array::from_fn(|_| links.next().expect("length checked"));
        Ok(Model::new(self.name, joints, links, self.tool, self.gravity))
    }
}

impl<const N: usize> Model<N> {
    /// Build a model and compute its hash.
    pub fn new(name: String, joints: [Joint; N], links: [LinkInertia; N], tool: Pose, gravity: DVec3) -> Self {
        let mut m = Model { name, joints, links, tool, gravity, hash: 0 };
        m.hash = m.compute_hash();
        m
    }

    /// Number of joints.
    pub const DOF: usize = N;

    /// Lower position limits (rad).
    pub fn lower(&self) -> [f64; N] {
        std::array::from_fn(|i| self.joints[i].limit.lower_rad)
    }

    /// Upper position limits (rad).
    pub fn upper(&self) -> [f64; N] {
        std::array::from_fn(|i| self.joints[i].limit.upper_rad)
    }

    /// Total mass (kg).
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// A copy with every joint's position limits removed (velocity and effort kept).
    pub fn without_position_limits(&self) -> Self {
        let mut m = self.clone();
        for j in &mut m.joints {
            j.limit.lower_rad = f64::NEG_INFINITY;
            j.limit.upper_rad = f64::INFINITY;
        }
        m
    }

    /// The 64-bit words the hash is computed from, in order: the joint count, then per
    /// joint the placement (rotation columns, then position), the limits, the mass,
    /// the centre of mass and the inertia columns, followed by [`PRISMATIC_TAG`] for a
    /// prismatic joint (a revolute joint adds no word, so chains of revolute joints
    /// hash as before joint kinds existed), then the tool pose and gravity. Numbers are
    /// their f64 bits, -0.0 written as 0.0.
    pub fn hash_words(&self) -> Vec<u64> {
        let mut w = Vec::with_capacity(1 + N * 30 + 15);
        w.push(N as u64);
        let num = |w: &mut Vec<u64>, v: f64| w.push(if v == 0.0 { 0.0f64 } else { v }.to_bits());
        let vec = |w: &mut Vec<u64>, v: DVec3| {
            for x in [v.x, v.y, v.z] {
                num(w, x);
            }
        };
        let pose = |w: &mut Vec<u64>, p: &Pose| {
            for c in [p.rot.x_axis, p.rot.y_axis, p.rot.z_axis, p.pos] {
                vec(w, c);
            }
        };
        for (j, l) in self.joints.iter().zip(&self.links) {
            pose(&mut w, &j.placement);
            for v in [j.limit.lower_rad, j.limit.upper_rad, j.limit.velocity_rad_s, j.limit.effort_nm, l.mass_kg] {
                num(&mut w, v);
            }
            vec(&mut w, l.com_m);
            for c in [l.inertia_kg_m2.x_axis, l.inertia_kg_m2.y_axis, l.inertia_kg_m2.z_axis] {
                vec(&mut w, c);
            }
            if j.kind == JointKind::Prismatic {
                w.push(PRISMATIC_TAG);
            }
        }
        pose(&mut w, &self.tool);
        vec(&mut w, self.gravity);
        w
    }

    fn compute_hash(&self) -> u64 {
        fnv1a(&self.hash_words())
    }
}

/// The hash word that marks a prismatic joint: the bits of a NaN, which no number of a
/// model can be, so the words of different models never run together.
pub const PRISMATIC_TAG: u64 = 0x7ff8_7072_6973_6d00;

/// 64-bit FNV-1a over the little-endian bytes of `words`.
pub fn fnv1a(words: &[u64]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for w in words {
        for b in w.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}
