//! Robot description files and their validation: TOML Denavit-Hartenberg tables
//! ([`dh`]) and URDF files ([`urdf`]), chosen by the file name's extension. Every error
//! names the file, the line and the field (TOML) or the element and attribute (URDF).
//! Parsing is pure: callers pass the text and a label for messages.

pub mod dh;
pub mod urdf;
pub mod urdf_write;

pub use dh::square_tube_inertia;

use crate::model::{Chain, Joint, JointKind, LinkInertia};
use glam::{DMat3, DVec3};

/// A robot file that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: field `{field}`: {message}")]
pub struct SpecError {
    /// File name or other label of the text.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Dotted path of the offending field (`dh[2].link.mass_kg`), or `(syntax)`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl SpecError {
    /// An error at byte `offset` of the text `src` (labelled `file`), with the line and
    /// column computed from the offset.
    pub fn at(src: &str, file: &str, offset: usize, field: impl Into<String>, message: impl Into<String>) -> SpecError {
        let offset = offset.min(src.len());
        let before = &src[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rfind('\n').map_or(offset, |p| offset - p - 1) + 1;
        SpecError { file: file.to_string(), line, column, field: field.into(), message: message.into() }
    }

    /// A TOML syntax or type error, located, with the field name toml's message gives.
    pub fn from_toml(src: &str, file: &str, e: &toml::de::Error) -> SpecError {
        let start = e.span().map_or(0, |s| s.start);
        let msg = e.message().to_string();
        SpecError::at(src, file, start, dh::field_from_toml_message(&msg), msg)
    }
}

/// A parsed and validated robot description.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSpec {
    /// The chain it describes.
    pub chain: Chain,
    /// The DH rows as written (for drawing every DH frame and for export); empty for a
    /// URDF file.
    pub dh: Vec<DhRow>,
    /// What the file said about the chain, for people (`rtbot robot info`).
    pub info: ChainInfo,
}

/// One row of the DH table, in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct DhRow {
    /// Label such as `"0-1"`.
    pub frame: String,
    /// Link length a (m).
    pub a_m: f64,
    /// Link twist alpha (rad).
    pub alpha_rad: f64,
    /// Link offset d (m).
    pub d_m: f64,
    /// Fixed angle, or the joint's offset for a joint row (rad).
    pub theta_rad: f64,
    /// Index of the joint this row carries, if any.
    pub joint: Option<usize>,
}

/// What a robot file said about its chain, for people: names, kinds, axes and limits
/// as written, the joints that were locked and where their mass went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ChainInfo {
    /// The link whose frame is the base frame.
    pub root: String,
    /// The link whose frame is the tool frame.
    pub tip: String,
    /// The chain's joints, root to tip.
    pub joints: Vec<JointInfo>,
    /// Joints off the chain, locked.
    pub locked: Vec<LockedJoint>,
    /// Links whose mass is fixed to the base and so not in the dynamics (kg).
    pub base_mass_kg: f64,
}

/// One joint of the chain as the file wrote it.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// Name.
    pub name: String,
    /// `revolute`, `continuous` or `prismatic`.
    pub kind: String,
    /// Axis (unit) in the joint's own frame (the child link's frame).
    pub axis: DVec3,
    /// The child link (URDF) or the DH row's frame label (TOML).
    pub child: String,
    /// Orientation of the model's body frame (`Data::body`) in the child link's frame:
    /// the rotation whose z column is `axis` (identity when the axis is +z, and for a
    /// TOML robot). The URDF link frame is `body * body_in_link^T`.
    pub body_in_link: DMat3,
}

/// A joint off the chain, locked at a fixed position.
#[derive(Clone, Debug, PartialEq)]
pub struct LockedJoint {
    /// Name.
    pub name: String,
    /// The URDF type (`revolute`, `prismatic`, ..., with ` (mimic)` for a mimic joint).
    pub kind: String,
    /// Where it is locked (rad or m).
    pub value: f64,
    /// Why there: `zero` or `middle of its limits`.
    pub why: &'static str,
    /// The mass of the links it carries (kg).
    pub mass_kg: f64,
    /// The chain link that mass was lumped into, or `None` for the fixed base.
    pub into: Option<String>,
}

impl ChainInfo {
    /// The info of a DH-built chain: base to tool, revolute joints about z.
    pub(crate) fn of_dh(joints: &[Joint], _links: &[LinkInertia]) -> ChainInfo {
        ChainInfo {
            root: "base".into(),
            tip: "tool".into(),
            joints: joints
                .iter()
                .map(|j| JointInfo {
                    name: j.name.clone(),
                    kind: kind_name(j).into(),
                    axis: DVec3::Z,
                    child: format!("body of {}", j.name),
                    body_in_link: DMat3::IDENTITY,
                })
                .collect(),
            locked: Vec::new(),
            base_mass_kg: 0.0,
        }
    }
}

/// `continuous` for a revolute joint without position limits.
pub(crate) fn kind_name(j: &Joint) -> &'static str {
    match j.kind {
        JointKind::Revolute if j.limit.lower_rad == f64::NEG_INFINITY && j.limit.upper_rad == f64::INFINITY => {
            "continuous"
        }
        k => k.name(),
    }
}

impl RobotSpec {
    /// Parse and validate a robot file: URDF when `file` ends in `.urdf` (any case),
    /// TOML otherwise. `file` labels the text in error messages. A URDF chain ends at
    /// the tip chosen by [`urdf::parse`] without a `tip`.
    pub fn parse(src: &str, file: &str) -> Result<RobotSpec, SpecError> {
        RobotSpec::parse_with_tip(src, file, None)
    }

    /// [`RobotSpec::parse`] with the chain's tip link named (URDF only; a TOML robot
    /// has no link names, so a `tip` for one is an error).
    pub fn parse_with_tip(src: &str, file: &str, tip: Option<&str>) -> Result<RobotSpec, SpecError> {
        if is_urdf(file) {
            return urdf::parse(src, file, tip);
        }
        if let Some(t) = tip {
            return Err(SpecError::at(
                src,
                file,
                0,
                "tip",
                format!("a tip link (`{t}`) applies to URDF files; a TOML robot's chain is its whole DH table"),
            ));
        }
        RobotSpec::parse_toml(src, file)
    }
}

/// Whether the file name says URDF (`.urdf`, any case).
pub fn is_urdf(file: &str) -> bool {
    std::path::Path::new(file).extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
}
