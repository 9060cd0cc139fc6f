//! The robot model's snake lying on the ground, as the planar snake of
//! [`super::locomotion`].
//!
//! # How a 3-D snake maps onto the planar model
//!
//! Liljeback's model is a chain of identical rigid links on flat ground joined by
//! joints whose axes are normal to the ground. A robot model's snake (for example the
//! seed's `config/robots/snake.toml`: ten 0.1 m modules, joints alternately pitching and
//! yawing) is mapped by what each joint can do while the body lies flat:
//!
//! * The ground normal is `-gravity` of the model. At `q = 0` the snake must lie
//!   straight and flat: every joint origin and the tool on one line in the ground plane
//!   (checked; otherwise [`GroundSnakeError::NotStraight`]).
//! * A joint whose axis is normal to the ground (yaw) bends the body in the ground plane:
//!   it is a joint of the planar snake. A joint whose axis lies in the ground plane
//!   (pitch or roll) would lift the body off the ground, which the planar model cannot
//!   describe: it is held at 0, so the modules on either side of it move as one rigid
//!   piece. Any other axis is an error ([`GroundSnakeError::TiltedAxis`]).
//! * The planar links are the rigid pieces between consecutive yaw joints. A piece
//!   without mass at either end (nothing before a yaw joint at the base) is no link, and
//!   that yaw joint pushes against nothing, so it is no planar joint either.
//!
//! This is the physically defensible mapping: treating every module as a planar link
//! (N modules, N - 1 planar joints) would let the pitch joints bend the body sideways,
//! which they cannot. For the seed's snake (yaw joints 2, 4, 6, 8, 10; gravity along -y)
//! it gives 5 planar joints and 6 pieces: modules 2+3, 4+5, 6+7, 8+9 (0.2 m, 0.5 kg
//! each, joined across a held pitch joint) and the single end modules 1 and 10
//! (0.1 m, 0.25 kg). For the planar variant (every axis vertical,
//! [`crate::snake::planar_model`]) it gives the 10 modules as 10 links with 9 joints
//! (joint 1, at the base, has no body before it).
//!
//! **The one approximation.** Liljeback's links are identical, so the planar snake takes
//! the interior pieces' length, mass and inertia (they must agree, and each one's centre
//! of mass must be at its middle, else [`GroundSnakeError::UnequalLinks`] /
//! [`GroundSnakeError::OffCentre`]) for every link, the two end pieces included. Where the
//! robot's end pieces differ (the seed's snake: one module, half an interior piece), the
//! planar snake is longer and heavier than the robot (seed: 6 x 0.2 m = 1.2 m and 3.0 kg
//! where the robot is 1.0 m and 2.5 kg); the yaw joints' spacing, the interior links and
//! the joints' limits are exact. [`PlanarSnake::pieces`] keeps the robot's own pieces.
//!
//! The link inertia is about the axis normal to the ground through the piece's middle,
//! summed over its bodies with the parallel-axis term (for two 0.1 m cylinders in a row
//! it equals one 0.2 m cylinder's `m (3 r^2 + L^2) / 12`). The joint limit is the
//! smallest `min(-lower, upper)` over the planar joints, the torque saturation their
//! smallest effort limit; the held joints only need to admit 0. Ground friction and the
//! PD gains are not in a robot file: they are [`FrictionAndGains`].

use super::locomotion::{LocomotionError, SnakeParams};
use crate::JVec;
use crate::data::Data;
use crate::kinematics::forward_kinematics;
use crate::model::{JointKind, Model};
use glam::DVec3;

/// Relative tolerance of the geometric checks (straightness, identical pieces, centred
/// centre of mass), relative to the body length or the piece's value.
const REL_TOL: f64 = 1e-6;

/// Why a robot model's snake cannot be the planar snake.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GroundSnakeError {
    /// Zero gravity: no ground normal.
    #[error("the model has no gravity, so no ground plane")]
    NoGravity,
    /// A prismatic joint.
    #[error("joint {joint_number} (`{name}`) is prismatic; the planar snake's joints are revolute")]
    Prismatic {
        /// 1-based joint number.
        joint_number: usize,
        /// Joint name.
        name: String,
    },
    /// At `q = 0` a joint origin or the tool is off the straight line on the ground.
    #[error("at q = 0 the snake is not straight and flat on the ground: {what} is {off_m:.3e} m off the body's line")]
    NotStraight {
        /// The point (`joint N` or `the tool`).
        what: String,
        /// Its distance from the line through the first joint and the tool along the ground (m).
        off_m: f64,
    },
    /// A joint axis neither normal to the ground nor in its plane.
    #[error("joint {joint_number} (`{name}`) is {angle_deg:.3} deg from the ground normal: neither yaw nor pitch")]
    TiltedAxis {
        /// 1-based joint number.
        joint_number: usize,
        /// Joint name.
        name: String,
        /// Angle between its axis and the ground normal (deg).
        angle_deg: f64,
    },
    /// A joint held at 0 whose limits exclude 0.
    #[error("joint {joint_number} (`{name}`) is held at 0 but its limits exclude 0")]
    CannotHoldZero {
        /// 1-based joint number.
        joint_number: usize,
        /// Joint name.
        name: String,
    },
    /// No joint acts in the ground plane between two bodies with mass.
    #[error("no joint bends the body in the ground plane (yaw axis with a body on both sides)")]
    NoPlanarJoint,
    /// Interior pieces that are not identical (Liljeback's links are).
    #[error("planar link {link} differs from link {reference}: {what} {value} vs {expected}")]
    UnequalLinks {
        /// 0-based planar link (tail first).
        link: usize,
        /// The link it is compared with.
        reference: usize,
        /// `length_m`, `mass_kg` or `inertia_kg_m2`.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The reference link's value.
        expected: f64,
    },
    /// A link's centre of mass is not at its middle (Liljeback's links' are).
    #[error("planar link {link}'s centre of mass is {off_m:.3e} m from its middle")]
    OffCentre {
        /// 0-based planar link (tail first).
        link: usize,
        /// Distance (m).
        off_m: f64,
    },
    /// The derived parameters are not valid (e.g. an unlimited planar joint).
    #[error(transparent)]
    Params(#[from] LocomotionError),
}

/// What a robot file does not say: ground friction and the joint controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionAndGains {
    /// Tangential viscous friction coefficient `c_t` (N s/m per link), along the link.
    pub c_t: f64,
    /// Normal viscous friction coefficient `c_n` (N s/m per link), across the link.
    pub c_n: f64,
    /// Joint PD stiffness `k_p` (N m/rad).
    pub kp: f64,
    /// Joint PD damping `k_d` (N m s/rad).
    pub kd: f64,
}

impl FrictionAndGains {
    /// Liljeback's example: `c_t = 1`, `c_n = 10 N s/m`, `k_p = 20 N m/rad`, `k_d = 5 N m s/rad`.
    pub fn liljeback() -> Self {
        FrictionAndGains { c_t: 1.0, c_n: 10.0, kp: 20.0, kd: 5.0 }
    }
}

/// One rigid piece of the robot between yaw joints (or a yaw joint and an end).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// The model's bodies in it (0-based; body `i` moves with joint `i`).
    pub bodies: std::ops::Range<usize>,
    /// Length along the body line (m).
    pub length_m: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Inertia about the ground normal through the piece's middle (kg m^2).
    pub inertia_kg_m2: f64,
    /// Distance of its centre of mass from its middle (m).
    pub com_offset_m: f64,
}

/// A robot model's snake as the planar snake, with what the mapping kept and dropped.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarSnake {
    /// The planar snake's parameters.
    pub params: SnakeParams,
    /// The model's joints (0-based) that are the planar joints, tail to head: planar
    /// joint `k` is model joint `planar_joints[k]`.
    pub planar_joints: Vec<usize>,
    /// The model's joints (0-based) held at 0 (axes in the ground plane, or a yaw joint
    /// with no body on one side).
    pub held_joints: Vec<usize>,
    /// The robot's rigid pieces, tail to head: planar link `i` stands for `pieces[i]`.
    pub pieces: Vec<Piece>,
}

impl PlanarSnake {
    /// The robot's length from its first joint to its tool (m).
    pub fn robot_length_m(&self) -> f64 {
        self.pieces.iter().map(|p| p.length_m).sum()
    }

    /// The robot's mass (kg), the pieces' sum.
    pub fn robot_mass_kg(&self) -> f64 {
        self.pieces.iter().map(|p| p.mass_kg).sum()
    }

    /// Whether every piece (the ends included) is the planar link exactly, i.e. the
    /// mapping needs no approximation.
    pub fn exact(&self) -> bool {
        let p = &self.params;
        self.pieces.iter().all(|q| {
            close(q.length_m, 2.0 * p.half_length_m)
                && close(q.mass_kg, p.mass_kg)
                && close(q.inertia_kg_m2, p.inertia_kg_m2)
        })
    }

    /// Map `model` onto the planar snake (see the module docs); `ground` gives the
    /// friction and the PD gains. Pure: reads only the model.
    pub fn from_model<const N: usize>(model: &Model<N>, ground: &FrictionAndGains) -> Result<Self, GroundSnakeError> {
        let g = model.gravity.length();
        if !(g.is_finite() && g > 0.0) {
            return Err(GroundSnakeError::NoGravity);
        }
        let up = -model.gravity / g;
        if let Some(i) = model.joints.iter().position(|j| j.kind != JointKind::Revolute) {
            return Err(GroundSnakeError::Prismatic { joint_number: i + 1, name: model.joints[i].name.clone() });
        }
        let mut data = Data::new(model);
        forward_kinematics(model, &mut data, &JVec::<N>::zeros());
        check_straight(&data, up)?;
        let yaw = yaw_joints(model, &data, up)?;
        let (pieces, planar_joints) = pieces(model, &data, up, &yaw);
        if planar_joints.is_empty() {
            return Err(GroundSnakeError::NoPlanarJoint);
        }
        let link = link_of(&pieces)?;
        let held_joints: Vec<usize> = (0..N).filter(|j| !planar_joints.contains(j)).collect();
        for &j in &held_joints {
            if !model.joints[j].limit.contains(0.0) {
                return Err(GroundSnakeError::CannotHoldZero {
                    joint_number: j + 1,
                    name: model.joints[j].name.clone(),
                });
            }
        }
        let limits = planar_joints.iter().map(|&j| &model.joints[j].limit);
        let joint_limit_rad = limits.clone().map(|l| (-l.lower_rad).min(l.upper_rad)).fold(f64::INFINITY, f64::min);
        let max_torque_nm = limits.map(|l| l.effort_nm).fold(f64::INFINITY, f64::min);
        let params = SnakeParams {
            links: pieces.len(),
            half_length_m: 0.5 * link.length_m,
            mass_kg: link.mass_kg,
            inertia_kg_m2: link.inertia_kg_m2,
            c_t: ground.c_t,
            c_n: ground.c_n,
            kp: ground.kp,
            kd: ground.kd,
            max_torque_nm,
            joint_limit_rad,
        };
        params.validate()?;
        Ok(PlanarSnake { params, planar_joints, held_joints, pieces })
    }
}

impl SnakeParams {
    /// The planar snake of a robot model's snake ([`PlanarSnake::from_model`], whose
    /// module docs say how the 3-D snake maps onto it): links, half link length, link
    /// mass and inertia from the model, the joint limit and torque saturation from its
    /// planar joints' limits, friction and PD gains from `ground`.
    pub fn from_model<const N: usize>(model: &Model<N>, ground: &FrictionAndGains) -> Result<Self, GroundSnakeError> {
        PlanarSnake::from_model(model, ground).map(|s| s.params)
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL_TOL * a.abs().max(b.abs())
}

/// Every joint origin and the tool on one line along the ground (from the FK at q = 0).
fn check_straight<const N: usize>(data: &Data<N>, up: DVec3) -> Result<(), GroundSnakeError> {
    let start = data.joint_origin(0);
    let axis = data.tool_position() - start;
    let len = axis.length();
    let along = (axis - up * axis.dot(up)).normalize_or_zero();
    let points = (0..N).map(|i| (format!("joint {}", i + 1), data.joint_origin(i)));
    let mut last_s = 0.0;
    for (what, p) in points.chain(std::iter::once(("the tool".to_string(), data.tool_position()))) {
        let d = p - start;
        let s = d.dot(along);
        let off = (d - along * s).length();
        if !(off <= REL_TOL * len && len > 0.0 && s >= last_s - REL_TOL * len) {
            return Err(GroundSnakeError::NotStraight { what, off_m: off });
        }
        last_s = s;
    }
    Ok(())
}

/// The joints (0-based) whose axes are normal to the ground; the others must lie in it.
fn yaw_joints<const N: usize>(model: &Model<N>, data: &Data<N>, up: DVec3) -> Result<Vec<usize>, GroundSnakeError> {
    let mut yaw = Vec::new();
    for i in 0..N {
        let c = data.joint_axis(i).dot(up).abs();
        if c >= 1.0 - REL_TOL {
            yaw.push(i);
        } else if c > REL_TOL {
            let (joint_number, name) = (i + 1, model.joints[i].name.clone());
            return Err(GroundSnakeError::TiltedAxis { joint_number, name, angle_deg: c.acos().to_degrees() });
        }
    }
    Ok(yaw)
}

/// The rigid pieces between the yaw joints `yaw` and the planar joints among them: a
/// piece without mass at an end is dropped with the yaw joint next to it.
fn pieces<const N: usize>(model: &Model<N>, data: &Data<N>, up: DVec3, yaw: &[usize]) -> (Vec<Piece>, Vec<usize>) {
    let mut bounds = vec![0];
    bounds.extend(yaw.iter().copied().filter(|&j| j > 0));
    bounds.push(N);
    let mut pieces: Vec<Piece> = bounds.windows(2).map(|w| piece(model, data, up, w[0]..w[1])).collect();
    // Planar joint k separates pieces k and k + 1: the bounds between them.
    let mut joints: Vec<usize> = bounds[1..bounds.len() - 1].to_vec();
    while pieces.last().is_some_and(|p| p.mass_kg <= 0.0) && !joints.is_empty() {
        pieces.pop();
        joints.pop();
    }
    while pieces.first().is_some_and(|p| p.mass_kg <= 0.0) && !joints.is_empty() {
        pieces.remove(0);
        joints.remove(0);
    }
    (pieces, joints)
}

/// The piece of `bodies`: from the first body's joint origin to the next joint origin
/// (or the tool) after the last body.
fn piece<const N: usize>(model: &Model<N>, data: &Data<N>, up: DVec3, bodies: std::ops::Range<usize>) -> Piece {
    let a = data.joint_origin(bodies.start);
    let b = if bodies.end < N { data.joint_origin(bodies.end) } else { data.tool_position() };
    let middle = 0.5 * (a + b);
    let (mut mass, mut moment, mut inertia) = (0.0, DVec3::ZERO, 0.0);
    for i in bodies.clone() {
        let link = &model.links[i];
        let frame = &data.body[i];
        let com = frame.transform_point(link.com_m);
        let n_body = frame.rot.transpose() * up;
        let r = com - middle;
        let r_plane = r - up * r.dot(up);
        inertia += n_body.dot(link.inertia_kg_m2 * n_body) + link.mass_kg * r_plane.length_squared();
        mass += link.mass_kg;
        moment += com * link.mass_kg;
    }
    let com_offset_m = if mass > 0.0 { (moment / mass - middle).length() } else { 0.0 };
    Piece { bodies, length_m: (b - a).length(), mass_kg: mass, inertia_kg_m2: inertia, com_offset_m }
}

/// The planar link: the interior pieces (all identical, centred), or with only two
/// pieces both of them.
fn link_of(pieces: &[Piece]) -> Result<Piece, GroundSnakeError> {
    let range = if pieces.len() > 2 { 1..pieces.len() - 1 } else { 0..pieces.len() };
    let reference = range.start;
    let r = &pieces[reference];
    for (i, p) in pieces.iter().enumerate().take(range.end).skip(range.start) {
        if p.com_offset_m > REL_TOL * p.length_m.max(f64::MIN_POSITIVE) {
            return Err(GroundSnakeError::OffCentre { link: i, off_m: p.com_offset_m });
        }
        for (what, value, expected) in [
            ("length_m", p.length_m, r.length_m),
            ("mass_kg", p.mass_kg, r.mass_kg),
            ("inertia_kg_m2", p.inertia_kg_m2, r.inertia_kg_m2),
        ] {
            if !close(value, expected) {
                return Err(GroundSnakeError::UnequalLinks { link: i, reference, what, value, expected });
            }
        }
    }
    Ok(r.clone())
}
