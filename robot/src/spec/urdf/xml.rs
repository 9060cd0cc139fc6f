//! The URDF elements this project reads (`<link>` with `<inertial>`, `<joint>` with
//! `<origin>`, `<axis>`, `<limit>`, `<mimic>`), each value checked where it is written
//! and kept with its byte offset, so that later checks can point at it too. Visual
//! and collision geometry (and so meshes) are not read.

use crate::spatial::{Pose, rot_from_rpy};
use crate::spec::SpecError;
use glam::{DMat3, DVec3};
use roxmltree::Node;

/// The text and its label, for located errors.
pub(super) struct Cx<'a> {
    pub src: &'a str,
    pub file: &'a str,
}

impl Cx<'_> {
    pub fn err(&self, at: usize, field: impl Into<String>, message: impl Into<String>) -> SpecError {
        SpecError::at(self.src, self.file, at, field, message)
    }
}

/// A `<link>`.
pub(super) struct RawLink {
    pub name: String,
    pub path: String,
    pub at: usize,
    pub inertial: Option<Inertial>,
}

/// An `<inertial>`: mass, and the inertia about the centre of mass in the frame
/// `origin` (relative to the link frame).
#[derive(Clone, Copy)]
pub(super) struct Inertial {
    pub origin: Pose,
    pub mass_kg: f64,
    pub inertia_kg_m2: DMat3,
}

/// A `<joint type>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl JointType {
    pub fn name(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
            JointType::Floating => "floating",
            JointType::Planar => "planar",
        }
    }

    /// One degree of freedom the chain can carry.
    pub fn is_movable(self) -> bool {
        matches!(self, JointType::Revolute | JointType::Continuous | JointType::Prismatic)
    }
}

/// A `<limit>` (unlimited position for a continuous joint; infinite velocity and effort
/// where the file gives none).
#[derive(Clone, Copy)]
pub(super) struct Limit {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
    /// Where the `<limit>` element is (the joint element when there is none).
    pub at: usize,
}

/// A `<joint>`.
pub(super) struct RawJoint {
    pub name: String,
    pub path: String,
    pub at: usize,
    pub ty: JointType,
    pub parent: String,
    pub parent_at: usize,
    pub child: String,
    pub child_at: usize,
    pub origin: Pose,
    /// Unit axis in the joint frame.
    pub axis: DVec3,
    pub limit: Limit,
    /// The `<mimic joint>` value and its offset.
    pub mimic: Option<(String, usize)>,
}

/// The robot's links and joints in file order, and its name.
pub(super) struct RawRobot {
    pub name: String,
    pub links: Vec<RawLink>,
    pub joints: Vec<RawJoint>,
}

/// Parse the XML and read every `<link>` and `<joint>` of the `<robot>`.
pub(super) fn read(cx: &Cx) -> Result<RawRobot, SpecError> {
    let opts = roxmltree::ParsingOptions { allow_dtd: false, nodes_limit: 1_000_000, ..Default::default() };
    let doc = roxmltree::Document::parse_with_options(cx.src, opts).map_err(|e| {
        let p = e.pos();
        SpecError {
            file: cx.file.to_string(),
            line: p.row as usize,
            column: p.col as usize,
            field: "(xml)".into(),
            message: format!("malformed XML: {e}"),
        }
    })?;
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(cx.err(
            root.range().start,
            format!("/{}", root.tag_name().name()),
            "the top element must be <robot>",
        ));
    }
    let name = required(cx, root, "name", "/robot")?.0.to_string();
    let mut links = Vec::new();
    let mut joints = Vec::new();
    for node in root.children().filter(Node::is_element) {
        match node.tag_name().name() {
            "link" => links.push(read_link(cx, node)?),
            "joint" => joints.push(read_joint(cx, node)?),
            _ => {} // materials, transmissions, gazebo tags: not part of the chain
        }
    }
    Ok(RawRobot { name, links, joints })
}

/// An attribute that must be there: its value and the value's offset.
fn required<'a>(cx: &Cx, node: Node<'a, '_>, attr: &str, path: &str) -> Result<(&'a str, usize), SpecError> {
    match node.attribute_node(attr) {
        Some(a) => Ok((a.value(), a.range_value().start)),
        None => Err(cx.err(node.range().start, format!("{path}/@{attr}"), format!("missing attribute `{attr}`"))),
    }
}

/// The first child element named `tag`.
fn child<'a, 'i>(node: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    node.children().find(|c| c.is_element() && c.tag_name().name() == tag)
}

/// `K` finite numbers separated by white space in attribute `attr`, if present.
fn numbers<const K: usize>(cx: &Cx, node: Node, attr: &str, path: &str) -> Result<Option<[f64; K]>, SpecError> {
    let Some(a) = node.attribute_node(attr) else { return Ok(None) };
    let field = format!("{path}/@{attr}");
    let at = a.range_value().start;
    let mut out = [0.0; K];
    let mut n = 0;
    for word in a.value().split_whitespace() {
        let v: f64 = word.parse().map_err(|_| cx.err(at, &field, format!("`{word}` is not a number")))?;
        if !v.is_finite() {
            return Err(cx.err(at, &field, format!("must be a finite number, got `{word}`")));
        }
        if n < K {
            out[n] = v;
        }
        n += 1;
    }
    if n != K {
        return Err(cx.err(at, &field, format!("needs {K} number(s), got {n}")));
    }
    Ok(Some(out))
}

fn number(cx: &Cx, node: Node, attr: &str, path: &str) -> Result<Option<f64>, SpecError> {
    Ok(numbers::<1>(cx, node, attr, path)?.map(|[v]| v))
}

/// An `<origin xyz rpy>` child of `node` (identity when absent; each attribute defaults
/// to zeros).
fn origin(cx: &Cx, node: Node, path: &str) -> Result<Pose, SpecError> {
    let Some(o) = child(node, "origin") else { return Ok(Pose::IDENTITY) };
    let path = format!("{path}/origin");
    let xyz = numbers::<3>(cx, o, "xyz", &path)?.unwrap_or([0.0; 3]);
    let rot = match numbers::<3>(cx, o, "rpy", &path)? {
        Some([r, p, y]) if (r, p, y) != (0.0, 0.0, 0.0) => rot_from_rpy(r, p, y),
        _ => DMat3::IDENTITY,
    };
    Ok(Pose { rot, pos: DVec3::from_array(xyz) })
}

fn read_link(cx: &Cx, node: Node) -> Result<RawLink, SpecError> {
    let (name, _) = required(cx, node, "name", "/robot/link")?;
    let path = format!("/robot/link[@name=\"{name}\"]");
    let inertial = match child(node, "inertial") {
        None => None,
        Some(i) => Some(read_inertial(cx, i, &format!("{path}/inertial"))?),
    };
    Ok(RawLink { name: name.to_string(), path, at: node.range().start, inertial })
}

fn read_inertial(cx: &Cx, node: Node, path: &str) -> Result<Inertial, SpecError> {
    let origin = origin(cx, node, path)?;
    let Some(m) = child(node, "mass") else {
        return Err(cx.err(node.range().start, format!("{path}/mass"), "an <inertial> needs a <mass value>"));
    };
    let mpath = format!("{path}/mass");
    let mass = number(cx, m, "value", &mpath)?
        .ok_or_else(|| cx.err(m.range().start, format!("{mpath}/@value"), "missing attribute `value`"))?;
    if mass < 0.0 {
        let at = m.attribute_node("value").map_or(m.range().start, |a| a.range_value().start);
        return Err(cx.err(at, format!("{mpath}/@value"), format!("the mass is negative ({mass} kg)")));
    }
    let Some(i) = child(node, "inertia") else {
        return Err(cx.err(node.range().start, format!("{path}/inertia"), "an <inertial> needs an <inertia>"));
    };
    let ipath = format!("{path}/inertia");
    let mut v = [0.0; 6];
    for (k, attr) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"].into_iter().enumerate() {
        v[k] = number(cx, i, attr, &ipath)?.ok_or_else(|| {
            cx.err(i.range().start, format!("{ipath}/@{attr}"), format!("missing attribute `{attr}`"))
        })?;
    }
    let [ixx, ixy, ixz, iyy, iyz, izz] = v;
    let inertia = DMat3::from_cols(DVec3::new(ixx, ixy, ixz), DVec3::new(ixy, iyy, iyz), DVec3::new(ixz, iyz, izz));
    super::inertia::check(inertia).map_err(|why| cx.err(i.range().start, ipath, why))?;
    Ok(Inertial { origin, mass_kg: mass, inertia_kg_m2: inertia })
}

fn joint_type(cx: &Cx, node: Node, path: &str) -> Result<JointType, SpecError> {
    let (ty, at) = required(cx, node, "type", path)?;
    Ok(match ty {
        "revolute" => JointType::Revolute,
        "continuous" => JointType::Continuous,
        "prismatic" => JointType::Prismatic,
        "fixed" => JointType::Fixed,
        "floating" => JointType::Floating,
        "planar" => JointType::Planar,
        other => {
            return Err(cx.err(
                at,
                format!("{path}/@type"),
                format!("unknown joint type `{other}` (revolute, continuous, prismatic, fixed, floating or planar)"),
            ));
        }
    })
}

/// The `link` attribute of the `<parent>` or `<child>` element.
fn end(cx: &Cx, node: Node, tag: &str, path: &str) -> Result<(String, usize), SpecError> {
    let Some(e) = child(node, tag) else {
        return Err(cx.err(node.range().start, format!("{path}/{tag}"), format!("a <joint> needs a <{tag} link>")));
    };
    let (l, at) = required(cx, e, "link", &format!("{path}/{tag}"))?;
    Ok((l.to_string(), at))
}

fn read_joint(cx: &Cx, node: Node) -> Result<RawJoint, SpecError> {
    let (name, _) = required(cx, node, "name", "/robot/joint")?;
    let path = format!("/robot/joint[@name=\"{name}\"]");
    let ty = joint_type(cx, node, &path)?;
    let (parent, parent_at) = end(cx, node, "parent", &path)?;
    let (child_link, child_at) = end(cx, node, "child", &path)?;
    let origin = origin(cx, node, &path)?;
    let axis = match child(node, "axis") {
        None => DVec3::X, // the URDF default
        Some(a) => {
            let apath = format!("{path}/axis");
            let v = DVec3::from_array(numbers::<3>(cx, a, "xyz", &apath)?.unwrap_or([1.0, 0.0, 0.0]));
            let len = v.length();
            if ty.is_movable() && len <= 1e-9 {
                let at = a.attribute_node("xyz").map_or(a.range().start, |x| x.range_value().start);
                return Err(cx.err(at, format!("{apath}/@xyz"), "the joint axis is zero"));
            }
            if len == 1.0 || len <= 1e-9 { v } else { v / len }
        }
    };
    let limit = read_limit(cx, node, ty, &path)?;
    let mimic = match child(node, "mimic") {
        None => None,
        Some(m) => {
            let (j, at) = required(cx, m, "joint", &format!("{path}/mimic"))?;
            Some((j.to_string(), at))
        }
    };
    let (parent_s, child_s) = (parent, child_link);
    Ok(RawJoint {
        name: name.to_string(),
        path,
        at: node.range().start,
        ty,
        parent: parent_s,
        parent_at,
        child: child_s,
        child_at,
        origin,
        axis,
        limit,
        mimic,
    })
}

fn read_limit(cx: &Cx, node: Node, ty: JointType, path: &str) -> Result<Limit, SpecError> {
    let inf = f64::INFINITY;
    let Some(l) = child(node, "limit") else {
        if matches!(ty, JointType::Revolute | JointType::Prismatic) {
            return Err(cx.err(
                node.range().start,
                format!("{path}/limit"),
                format!("a {} joint needs a <limit effort velocity>", ty.name()),
            ));
        }
        return Ok(Limit { lower: -inf, upper: inf, velocity: inf, effort: inf, at: node.range().start });
    };
    let lpath = format!("{path}/limit");
    let bounded = matches!(ty, JointType::Revolute | JointType::Prismatic);
    let get = |attr: &str, default: Option<f64>| -> Result<f64, SpecError> {
        match (number(cx, l, attr, &lpath)?, default) {
            (Some(v), _) => Ok(v),
            (None, Some(d)) => Ok(d),
            (None, None) => {
                Err(cx.err(l.range().start, format!("{lpath}/@{attr}"), format!("missing attribute `{attr}`")))
            }
        }
    };
    let req = if bounded { None } else { Some(inf) };
    let effort = get("effort", req)?;
    let velocity = get("velocity", req)?;
    let (mut lower, mut upper) = (get("lower", Some(0.0))?, get("upper", Some(0.0))?);
    for (attr, v) in [("effort", effort), ("velocity", velocity)] {
        if v < 0.0 {
            let at = l.attribute_node(attr).map_or(l.range().start, |a| a.range_value().start);
            return Err(cx.err(at, format!("{lpath}/@{attr}"), format!("must not be negative, got {v}")));
        }
    }
    if !bounded {
        (lower, upper) = (-inf, inf);
    } else if lower > upper {
        let at = l.attribute_node("lower").map_or(l.range().start, |a| a.range_value().start);
        return Err(cx.err(
            at,
            format!("{lpath}/@lower"),
            format!("lower limit {lower} is above the upper limit {upper}"),
        ));
    }
    Ok(Limit { lower, upper, velocity, effort, at: l.range().start })
}
