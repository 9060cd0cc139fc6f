//! What the 3-D panel draws besides the frames: the arm as a line through its joints and
//! the tool (the exported URDF has no visual geometry), and the measured contact force
//! as an arrow at the tip (`foxglove.SceneUpdate`).

use super::frames::{timestamp, vector};
use foxglove::messages::{
    ArrowPrimitive, Color, LinePrimitive, Point3, Pose as FgPose, Quaternion, SceneEntity, SceneUpdate,
};
use glam::{DQuat, DVec3};
use robot::Pose;

/// Length of the force arrow per newton (m/N): 10 N is 0.1 m.
pub const ARROW_M_PER_N: f64 = 0.01;

fn point(p: DVec3) -> Point3 {
    Point3 { x: p.x, y: p.y, z: p.z }
}

/// The scene at one state: the arm's line (base, every body's origin, the tool) and the
/// force arrow (`force_n` in the base frame, N), all in frame `root`.
pub fn scene(root: &str, bodies: &[Pose], tool: &Pose, force_n: DVec3, unix_ns: u64) -> SceneUpdate {
    let stamp = Some(timestamp(unix_ns));
    let mut points = vec![point(DVec3::ZERO)];
    points.extend(bodies.iter().map(|b| point(b.pos)));
    points.push(point(tool.pos));
    let line = LinePrimitive {
        r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
        pose: Some(identity()),
        thickness: 0.04,
        scale_invariant: false,
        points,
        color: Some(Color { r: 0.55, g: 0.6, b: 0.7, a: 1.0 }),
        colors: Vec::new(),
        indices: Vec::new(),
    };
    let arm = SceneEntity {
        timestamp: stamp,
        frame_id: root.to_string(),
        id: "arm".into(),
        lines: vec![line],
        ..Default::default()
    };
    let len = force_n.length() * ARROW_M_PER_N;
    let mut arrows = Vec::new();
    if len > 1e-6 {
        // The arrow points along its +x; rotate +x onto the force.
        let q = DQuat::from_rotation_arc(DVec3::X, force_n.normalize());
        arrows.push(ArrowPrimitive {
            pose: Some(FgPose {
                position: Some(vector(tool.pos.to_array())),
                orientation: Some(Quaternion { x: q.x, y: q.y, z: q.z, w: q.w }),
            }),
            shaft_length: len * 0.8,
            shaft_diameter: 0.01,
            head_length: len * 0.2,
            head_diameter: 0.025,
            color: Some(Color { r: 0.9, g: 0.2, b: 0.1, a: 1.0 }),
        });
    }
    let force =
        SceneEntity { timestamp: stamp, frame_id: root.to_string(), id: "force".into(), arrows, ..Default::default() };
    SceneUpdate { deletions: Vec::new(), entities: vec![arm, force] }
}

fn identity() -> FgPose {
    FgPose { position: Some(vector([0.0; 3])), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arrow_points_along_the_force_with_its_length_per_newton() {
        let tool = Pose { pos: DVec3::new(1.0, 0.0, 0.5), ..Pose::IDENTITY };
        let s = scene("base", &[Pose::IDENTITY], &tool, DVec3::new(0.0, 10.0, 0.0), 1);
        let a = &s.entities[1].arrows[0];
        assert!((a.shaft_length + a.head_length - 0.1).abs() < 1e-12);
        let o = a.pose.unwrap().orientation.unwrap();
        let dir = DQuat::from_xyzw(o.x, o.y, o.z, o.w) * DVec3::X;
        assert!((dir - DVec3::Y).length() < 1e-12, "{dir:?}");
        assert_eq!(s.entities[0].lines[0].points.len(), 3, "base, one body, the tool");
        let none = scene("base", &[], &tool, DVec3::ZERO, 1);
        assert!(none.entities[1].arrows.is_empty(), "no force, no arrow");
    }
}
