//! The frame of every link for the 3-D panel (`foxglove.FrameTransforms`) from the
//! robot's FK, and the robot description (URDF) the panel draws, with frame names that
//! match the URDF's links.
//!
//! Frames form a chain: the root link (`base` for a TOML robot, the URDF's root link
//! otherwise), then the child link of each movable joint (`link1..linkN` for a TOML
//! robot, as `rtbot export urdf` names them), then the tool. Each transform is the pose
//! of a link in the previous one, `link[i-1]^-1 * link[i]`, from
//! [`robot::kinematics::forward_kinematics`] of the measured q. The model's body frames
//! are turned so that each joint's axis is their z; the published link frame undoes
//! that turn, `link[i] = body[i] * body_in_link[i]^T`
//! ([`robot::spec::JointInfo::body_in_link`]), so that it is the URDF's own link frame
//! and the meshes and fixed links the panel takes from the URDF sit where they belong.

use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3};
use glam::{DMat3, DQuat};
use robot::kinematics::forward_kinematics;
use robot::spec::RobotSpec;
use robot::{Data, JVec, Model, Pose};
use std::path::Path;

/// FK of every body of a chain whose joint count is known at run time.
trait BodyFk: Send {
    /// Fill `bodies` with the pose of every body (base frame) and return the tool's.
    fn poses(&mut self, q: &[f64], bodies: &mut Vec<Pose>) -> Pose;
    /// A copy with fresh work buffers.
    fn boxed_clone(&self) -> Box<dyn BodyFk>;
}

struct Fk<const N: usize> {
    model: Model<N>,
    data: Data<N>,
}

impl<const N: usize> BodyFk for Fk<N> {
    fn poses(&mut self, q: &[f64], bodies: &mut Vec<Pose>) -> Pose {
        let mut v = JVec::<N>::zeros();
        for (i, x) in q.iter().take(N).enumerate() {
            v[i] = *x;
        }
        let tool = forward_kinematics(&self.model, &mut self.data, &v);
        bodies.clear();
        bodies.extend_from_slice(&self.data.body);
        tool
    }

    fn boxed_clone(&self) -> Box<dyn BodyFk> {
        Box::new(Fk { model: self.model.clone(), data: Data::new(&self.model) })
    }
}

struct MakeFk;

impl robot::DofVisitor for MakeFk {
    type Output = Box<dyn BodyFk>;
    fn visit<const N: usize>(self, model: Model<N>) -> Box<dyn BodyFk> {
        let data = Data::new(&model);
        Box::new(Fk { model, data })
    }
}

/// The frames of one robot and the FK that places them.
pub struct Frames {
    /// The root frame (the base).
    pub root: String,
    /// One frame per movable joint's child link, base to tip.
    pub bodies: Vec<String>,
    /// The tool frame.
    pub tool: String,
    /// Joint names, base to tip.
    pub joints: Vec<String>,
    fk: Box<dyn BodyFk>,
    /// Per body: the rotation from the model's body frame back to the URDF link frame.
    link_in_body: Vec<DMat3>,
    poses: Vec<Pose>,
}

impl Clone for Frames {
    fn clone(&self) -> Self {
        Frames {
            root: self.root.clone(),
            bodies: self.bodies.clone(),
            tool: self.tool.clone(),
            joints: self.joints.clone(),
            fk: self.fk.boxed_clone(),
            link_in_body: self.link_in_body.clone(),
            poses: self.poses.clone(),
        }
    }
}

impl Frames {
    /// The frames of `spec` (names as in its URDF: exported for a TOML robot, the file's own
    /// otherwise). Fails for a joint count the robot crate does not dispatch.
    pub fn new(spec: &RobotSpec) -> Result<Frames, robot::DofMismatch> {
        let chain = spec.chain.clone();
        let joints: Vec<String> = chain.joints.iter().map(|j| j.name.clone()).collect();
        let n = joints.len();
        let (root, bodies, tool) = if spec.dh.is_empty() {
            let bodies: Vec<String> = spec.info.joints.iter().map(|j| j.child.clone()).collect();
            let tip = spec.info.tip.clone();
            let tool = if bodies.last() == Some(&tip) { format!("{tip}_tool") } else { tip };
            (spec.info.root.clone(), bodies, tool)
        } else {
            ("base".to_string(), (1..=n).map(|i| format!("link{i}")).collect(), "tool".to_string())
        };
        let link_in_body = spec.info.joints.iter().map(|j| j.body_in_link.transpose()).collect();
        let fk = robot::dispatch(chain, MakeFk)?;
        Ok(Frames { root, bodies, tool, joints, fk, link_in_body, poses: Vec::with_capacity(n) })
    }

    /// FK of `q` into `bodies`: every body's link frame (the URDF's), base frame; returns
    /// the tool's pose.
    fn link_poses(&mut self, q: &[f64], bodies: &mut Vec<Pose>) -> Pose {
        let tool = self.fk.poses(q, bodies);
        for (p, r) in bodies.iter_mut().zip(&self.link_in_body) {
            p.rot *= *r;
        }
        tool
    }

    /// FK of `q`: the link frame of every body and then the tool's pose, in the base frame.
    pub fn poses(&mut self, q: &[f64]) -> (Vec<Pose>, Pose) {
        let mut b = Vec::new();
        let tool = self.link_poses(q, &mut b);
        (b, tool)
    }

    /// The transforms of the chain at `q`, each in its parent frame, stamped `unix_ns`.
    pub fn transforms(&mut self, q: &[f64], unix_ns: u64) -> FrameTransforms {
        let mut poses = std::mem::take(&mut self.poses);
        let tool = self.link_poses(q, &mut poses);
        self.poses = poses;
        let stamp = timestamp(unix_ns);
        let mut out = Vec::with_capacity(self.poses.len() + 1);
        let mut parent = (self.root.as_str(), Pose::IDENTITY);
        for (name, pose) in self.bodies.iter().zip(&self.poses) {
            out.push(transform(stamp, parent, name, pose));
            parent = (name.as_str(), *pose);
        }
        out.push(transform(stamp, parent, &self.tool, &tool));
        FrameTransforms { transforms: out }
    }
}

fn transform(stamp: Timestamp, parent: (&str, Pose), child: &str, pose: &Pose) -> FrameTransform {
    let rel = parent.1.inverse().mul(pose);
    FrameTransform {
        timestamp: Some(stamp),
        parent_frame_id: parent.0.to_string(),
        child_frame_id: child.to_string(),
        translation: Some(vector(rel.pos.to_array())),
        rotation: Some(quaternion_of(&rel)),
    }
}

/// A foxglove vector.
pub fn vector(v: [f64; 3]) -> Vector3 {
    Vector3 { x: v[0], y: v[1], z: v[2] }
}

/// The orientation of a pose as a unit quaternion.
pub fn quaternion_of(p: &Pose) -> Quaternion {
    let q = DQuat::from_mat3(&p.rot).normalize();
    Quaternion { x: q.x, y: q.y, z: q.z, w: q.w }
}

/// A foxglove timestamp of `unix_ns` (ns since the epoch).
pub fn timestamp(unix_ns: u64) -> Timestamp {
    let sec = (unix_ns / 1_000_000_000).min(u32::MAX as u64) as u32;
    Timestamp::new(sec, (unix_ns % 1_000_000_000) as u32)
}

/// The URDF of a robot: exported from the DH table of a TOML robot
/// ([`robot::spec::urdf_write::to_urdf`]), the file's own text for a URDF robot.
pub fn robot_description(spec: &RobotSpec, robot_path: &Path) -> Result<String, String> {
    if spec.dh.is_empty() {
        std::fs::read_to_string(robot_path).map_err(|e| format!("cannot read {}: {e}", robot_path.display()))
    } else {
        robot::spec::urdf_write::to_urdf(spec).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DMat3, DVec3};

    fn arm() -> RobotSpec {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml");
        let text = std::fs::read_to_string(path).unwrap();
        RobotSpec::parse(&text, path).unwrap()
    }

    fn pose_of(t: &FrameTransform) -> Pose {
        let (r, p) = (t.rotation.unwrap(), t.translation.unwrap());
        let q = DQuat::from_xyzw(r.x, r.y, r.z, r.w);
        Pose { rot: DMat3::from_quat(q), pos: DVec3::new(p.x, p.y, p.z) }
    }

    #[test]
    fn the_chain_of_transforms_composes_to_the_fk_of_the_tool() {
        let spec = arm();
        let mut f = Frames::new(&spec).unwrap();
        assert_eq!(f.bodies, ["link1", "link2", "link3"]);
        let q = [0.3, -0.7, 1.1];
        let tf = f.transforms(&q, 42);
        assert_eq!(tf.transforms.len(), 4);
        assert_eq!(tf.transforms[0].parent_frame_id, "base");
        assert_eq!(tf.transforms[3].child_frame_id, "tool");
        let mut acc = Pose::IDENTITY;
        for (i, t) in tf.transforms.iter().enumerate() {
            if i > 0 {
                assert_eq!(t.parent_frame_id, tf.transforms[i - 1].child_frame_id, "a chain");
            }
            acc = acc.mul(&pose_of(t));
        }
        let model = spec.chain.clone().into_model::<3>().unwrap();
        let mut d = Data::new(&model);
        let fk = forward_kinematics(&model, &mut d, &JVec::<3>::from(q));
        assert!((acc.pos - fk.pos).length() < 1e-12, "{:?} vs {:?}", acc.pos, fk.pos);
        assert!((acc.rot - fk.rot).to_cols_array().iter().all(|e| e.abs() < 1e-12), "orientation");
        // Independent of the FK code: the elbow arm's planar formula.
        let planar = robot::arms::elbow::ElbowIk::from_model(&model).unwrap().forward(&JVec::<3>::from(q));
        assert!((acc.pos - planar).length() < 1e-12, "{:?} vs {planar:?}", acc.pos);
    }

    /// The value of `attr="..."` in the first `<tag ...>` of `block`.
    fn attr<'a>(block: &'a str, tag: &str, attr: &str) -> Option<&'a str> {
        let start = block.find(&format!("<{tag} "))?;
        let element = &block[start..start + block[start..].find('>')?];
        let at = element.find(&format!(" {attr}=\""))? + attr.len() + 3;
        Some(&element[at..at + element[at..].find('"')?])
    }

    fn triple(v: Option<&str>, default: [f64; 3]) -> DVec3 {
        v.map_or(DVec3::from_array(default), |t| {
            let n: Vec<f64> = t.split_whitespace().map(|x| x.parse().unwrap()).collect();
            DVec3::new(n[0], n[1], n[2])
        })
    }

    /// Every link's frame in the root's at joint values `q` (by joint name), composed
    /// from the URDF text alone: each joint's `origin` (xyz, then `Rz(yaw) Ry(pitch)
    /// Rx(roll)`), then the rotation by its q about its unit `axis`.
    fn urdf_link_frames(text: &str, q: &std::collections::HashMap<&str, f64>) -> Vec<(String, Pose)> {
        let mut placed: Vec<(String, Pose)> = Vec::new();
        let joints: Vec<&str> = text.split("<joint ").skip(1).map(|b| &b[..b.find("</joint>").unwrap()]).collect();
        let root = attr(text, "link", "name").unwrap().to_string();
        placed.push((root, Pose::IDENTITY));
        for _ in 0..joints.len() {
            for j in &joints {
                let block = format!("<joint {j}");
                let (parent, child) = (attr(&block, "parent", "link").unwrap(), attr(&block, "child", "link").unwrap());
                let Some(p) = placed.iter().find(|(n, _)| n == parent).map(|x| x.1) else { continue };
                if placed.iter().any(|(n, _)| n == child) {
                    continue;
                }
                let (xyz, rpy) =
                    (triple(attr(&block, "origin", "xyz"), [0.0; 3]), triple(attr(&block, "origin", "rpy"), [0.0; 3]));
                let rot = DMat3::from_rotation_z(rpy.z) * DMat3::from_rotation_y(rpy.y) * DMat3::from_rotation_x(rpy.x);
                let axis = triple(attr(&block, "axis", "xyz"), [1.0, 0.0, 0.0]).normalize();
                let turn = q
                    .get(attr(&block, "joint", "name").unwrap())
                    .map_or(DMat3::IDENTITY, |&a| DMat3::from_axis_angle(axis, a));
                placed.push((
                    child.to_string(),
                    p.mul(&Pose { rot, pos: xyz }).mul(&Pose { rot: turn, pos: DVec3::ZERO }),
                ));
            }
        }
        placed
    }

    #[test]
    fn the_published_frames_of_the_ur5_are_its_urdf_link_frames() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/ur5-like.urdf");
        let text = std::fs::read_to_string(path).unwrap();
        let spec = RobotSpec::parse(&text, path).unwrap();
        let mut f = Frames::new(&spec).unwrap();
        assert_eq!(f.tool, "ee_link");
        let mut rng = robot::rng::XorShift::from_state(12);
        for _ in 0..20 {
            let q: Vec<f64> = (0..6).map(|_| rng.uniform(-3.0, 3.0)).collect();
            let by_name = f.joints.iter().map(String::as_str).zip(q.iter().copied()).collect();
            let expect = urdf_link_frames(&text, &by_name);
            let tf = f.transforms(&q, 1);
            assert_eq!(tf.transforms.len(), 7, "six links and the tool");
            let mut acc = Pose::IDENTITY;
            for t in &tf.transforms {
                acc = acc.mul(&pose_of(t));
                let (_, link) = expect.iter().find(|(n, _)| *n == t.child_frame_id).expect("a URDF link");
                let rot_err = (acc.rot - link.rot).to_cols_array().iter().fold(0.0f64, |a, e| a.max(e.abs()));
                assert!(rot_err < 1e-12, "`{}` is turned against the URDF's frame by {rot_err:e}", t.child_frame_id);
                assert!((acc.pos - link.pos).length() < 1e-12, "`{}` origin", t.child_frame_id);
            }
            // `poses` gives the same link frames.
            let (bodies, _) = f.poses(&q);
            for (name, b) in f.bodies.iter().zip(&bodies) {
                let (_, link) = expect.iter().find(|(n, _)| n == name).unwrap();
                assert!((b.rot - link.rot).to_cols_array().iter().all(|e| e.abs() < 1e-12), "poses: `{name}`");
            }
        }
    }

    #[test]
    fn the_description_of_a_toml_robot_names_the_frames_it_gets() {
        let spec = arm();
        let urdf = robot_description(&spec, Path::new("unused")).unwrap();
        let f = Frames::new(&spec).unwrap();
        for name in f.bodies.iter().chain([&f.root, &f.tool]) {
            assert!(urdf.contains(&format!(r#"<link name="{name}""#)), "URDF has no link `{name}`");
        }
    }
}
