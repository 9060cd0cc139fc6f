//! The chain from the tree: each movable joint's frame turned so that its z axis is
//! the joint axis, the joints off the chain locked, and every link's mass lumped into
//! the chain body it rides on (parallel-axis theorem, rotated inertial frames).

use super::tree::{MAX_CHAIN_JOINTS, Tree};
use super::xml::{Cx, JointType, RawJoint};
use crate::dynamics::crba::parallel_axis;
use crate::model::{Chain, Joint, JointKind, JointLimit, LinkInertia};
use crate::spatial::{Pose, rot_from_axis_angle};
use crate::spec::{ChainInfo, JointInfo, LockedJoint, RobotSpec, SpecError};
use glam::{DMat3, DVec3};
use std::collections::HashMap;

/// Gravity of every URDF robot: -9.81 m/s^2 along z of the root link.
pub const URDF_GRAVITY_M_S2: DVec3 = DVec3::new(0.0, 0.0, -9.81);

/// Where a link rides: on the base (`None`) or on chain body `i`, at `pose` in that
/// body's frame.
#[derive(Clone, Copy)]
struct Placed {
    body: Option<usize>,
    pose: Pose,
}

/// Mass, centre of mass and inertia about it, accumulated in one body's frame.
#[derive(Clone, Copy)]
struct Lump {
    m: f64,
    c: DVec3,
    i: DMat3,
}

impl Lump {
    const EMPTY: Lump = Lump { m: 0.0, c: DVec3::ZERO, i: DMat3::ZERO };

    fn add(&mut self, m: f64, c: DVec3, i: DMat3) {
        if m == 0.0 && i == DMat3::ZERO {
            return;
        }
        if self.m == 0.0 && self.i == DMat3::ZERO {
            *self = Lump { m, c, i };
            return;
        }
        let total = self.m + m;
        let cc = if total > 0.0 { (self.c * self.m + c * m) / total } else { self.c };
        self.i = self.i + parallel_axis(self.m, self.c - cc) + i + parallel_axis(m, c - cc);
        self.m = total;
        self.c = cc;
    }
}

/// The rotation whose z column is the unit `axis` (`None` for +z itself, so that a
/// joint about z keeps its frame to the last bit).
fn axis_frame(axis: DVec3) -> Option<DMat3> {
    if axis == DVec3::Z {
        return None;
    }
    let x = axis.any_orthonormal_vector();
    Some(DMat3::from_cols(x, axis.cross(x), axis))
}

/// Where an off-chain joint is locked: zero, or the middle of its limits when zero is
/// outside them.
fn lock_value(j: &RawJoint) -> (f64, &'static str) {
    let (lo, hi) = (j.limit.lower, j.limit.upper);
    if !j.ty.is_movable() || (lo <= 0.0 && 0.0 <= hi) {
        (0.0, "zero")
    } else {
        (0.5 * (lo + hi), "middle of its limits")
    }
}

/// The movable joints of the root-to-tip path, checked.
fn chain_joints(cx: &Cx, tree: &Tree, tip: usize) -> Result<Vec<usize>, SpecError> {
    let mut chain = Vec::new();
    for k in tree.path_to(tip) {
        let j = &tree.robot.joints[k];
        if matches!(j.ty, JointType::Floating | JointType::Planar) {
            return Err(cx.err(
                j.at,
                format!("{}/@type", j.path),
                format!("a {} joint on the chain is not supported (only on a locked branch)", j.ty.name()),
            ));
        }
        if !j.ty.is_movable() {
            continue;
        }
        if let Some((_, at)) = &j.mimic {
            return Err(cx.err(
                *at,
                format!("{}/mimic", j.path),
                format!("joint `{}` on the chain mimics another; a chain joint must move on its own", j.name),
            ));
        }
        for (attr, v) in [("velocity", j.limit.velocity), ("effort", j.limit.effort)] {
            if v <= 0.0 {
                let f = format!("{}/limit/@{attr}", j.path);
                return Err(cx.err(j.limit.at, f, format!("must be positive for a joint on the chain, got {v}")));
            }
        }
        chain.push(k);
        if chain.len() > MAX_CHAIN_JOINTS {
            return Err(cx.err(
                j.at,
                j.path.clone(),
                format!("more than {MAX_CHAIN_JOINTS} movable joints on the chain to the tip (this is the 13th)"),
            ));
        }
    }
    if chain.is_empty() {
        let l = &tree.robot.links[tip];
        return Err(cx.err(
            l.at,
            l.path.clone(),
            format!("no movable joint between the root and the tip `{}`", l.name),
        ));
    }
    Ok(chain)
}

/// The model's joint for chain joint `j`, with its frame turned onto the axis.
fn chain_joint(j: &RawJoint, parent: &Pose) -> (Joint, Option<DMat3>) {
    let q = axis_frame(j.axis);
    let placed = parent.mul(&j.origin);
    let placement = match q {
        Some(r) => placed.mul(&Pose { rot: r, pos: DVec3::ZERO }),
        None => placed,
    };
    let kind = if j.ty == JointType::Prismatic { JointKind::Prismatic } else { JointKind::Revolute };
    let l = j.limit;
    let limit = JointLimit { lower_rad: l.lower, upper_rad: l.upper, velocity_rad_s: l.velocity, effort_nm: l.effort };
    (Joint { name: j.name.clone(), placement, kind, limit }, q)
}

/// Place every link, root first.
fn place_links(tree: &Tree, chain_of: &HashMap<usize, usize>, joints: &mut [Joint]) -> Vec<Placed> {
    let robot = tree.robot;
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (k, &(p, _)) in tree.ends.iter().enumerate() {
        children[p].push(k);
    }
    let mut place = vec![Placed { body: None, pose: Pose::IDENTITY }; robot.links.len()];
    let mut stack = vec![tree.root];
    while let Some(p) = stack.pop() {
        for &k in &children[p] {
            let j = &robot.joints[k];
            let c = tree.ends[k].1;
            place[c] = match chain_of.get(&k) {
                Some(&i) => {
                    let (joint, q) = chain_joint(j, &place[p].pose);
                    joints[i] = joint;
                    let pose = q.map_or(Pose::IDENTITY, |r| Pose { rot: r.transpose(), pos: DVec3::ZERO });
                    Placed { body: Some(i), pose }
                }
                None => {
                    let (v, _) = lock_value(j);
                    let mut pose = place[p].pose.mul(&j.origin);
                    if v != 0.0 {
                        let motion = match j.ty {
                            JointType::Prismatic => Pose::translation(j.axis * v),
                            _ => Pose { rot: rot_from_axis_angle(j.axis, v), pos: DVec3::ZERO },
                        };
                        pose = pose.mul(&motion);
                    }
                    Placed { body: place[p].body, pose }
                }
            };
            stack.push(c);
        }
    }
    place
}

/// Build the chain from the root to `tip`.
pub(super) fn build(cx: &Cx, tree: &Tree, tip: usize) -> Result<RobotSpec, SpecError> {
    let robot = tree.robot;
    let chain = chain_joints(cx, tree, tip)?;
    let chain_of: HashMap<usize, usize> = chain.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let mut joints = vec![Joint::revolute("", Pose::IDENTITY, JointLimit::NONE); chain.len()];
    let place = place_links(tree, &chain_of, &mut joints);

    let mut lumps = vec![Lump::EMPTY; chain.len()];
    let mut base_mass_kg = 0.0;
    let mut link_mass = vec![0.0; robot.links.len()];
    for (l, link) in robot.links.iter().enumerate() {
        let Some(inertial) = &link.inertial else { continue };
        link_mass[l] = inertial.mass_kg;
        let Some(b) = place[l].body else {
            base_mass_kg += inertial.mass_kg;
            continue;
        };
        let f = place[l].pose.mul(&inertial.origin);
        let i = if f.rot == DMat3::IDENTITY {
            inertial.inertia_kg_m2
        } else {
            f.rot * inertial.inertia_kg_m2 * f.rot.transpose()
        };
        lumps[b].add(inertial.mass_kg, f.pos, i);
    }
    let links: Vec<LinkInertia> =
        lumps.iter().map(|l| LinkInertia { mass_kg: l.m, com_m: l.c, inertia_kg_m2: l.i }).collect();
    let tool = place[tip].pose;
    let info = info(tree, &chain, &chain_of, &place, &link_mass, tip, base_mass_kg);
    Ok(RobotSpec {
        chain: Chain { name: robot.name.clone(), joints, links, tool, gravity: URDF_GRAVITY_M_S2 },
        dh: Vec::new(),
        info,
    })
}

/// Names, kinds and axes of the chain; the locked joints and where their mass went.
fn info(
    tree: &Tree,
    chain: &[usize],
    chain_of: &HashMap<usize, usize>,
    place: &[Placed],
    link_mass: &[f64],
    tip: usize,
    base_mass_kg: f64,
) -> ChainInfo {
    let robot = tree.robot;
    let joints = chain
        .iter()
        .map(|&k| {
            let j = &robot.joints[k];
            JointInfo {
                name: j.name.clone(),
                kind: j.ty.name().into(),
                axis: j.axis,
                child: j.child.clone(),
                body_in_link: axis_frame(j.axis).unwrap_or(DMat3::IDENTITY),
            }
        })
        .collect();
    let body_link = |b: usize| robot.joints[chain[b]].child.clone();
    let mut locked = Vec::new();
    for (k, j) in robot.joints.iter().enumerate() {
        if chain_of.contains_key(&k) || j.ty == JointType::Fixed || tree.path_to(tip).contains(&k) {
            continue;
        }
        let (value, why) = lock_value(j);
        let child = tree.ends[k].1;
        let mass_kg = (0..robot.links.len()).filter(|&l| tree.path_to(l).contains(&k)).map(|l| link_mass[l]).sum();
        let kind = if j.mimic.is_some() { format!("{} (mimic)", j.ty.name()) } else { j.ty.name().to_string() };
        locked.push(LockedJoint {
            name: j.name.clone(),
            kind,
            value,
            why,
            mass_kg,
            into: place[child].body.map(body_link),
        });
    }
    ChainInfo {
        root: robot.links[tree.root].name.clone(),
        tip: robot.links[tip].name.clone(),
        joints,
        locked,
        base_mass_kg,
    }
}
