//! URDF robot files: the serial chain from the root link to a tip link.
//!
//! Read with `roxmltree` (a maintained, dependency-free XML tree with the byte range of
//! every element and attribute, so every error names the line and the element or
//! attribute; `urdf-rs` drops the positions). What is read and how:
//!
//! - `<joint type>`: `revolute`, `continuous` (revolute without position limits),
//!   `prismatic`, `fixed` (merged into the next placement); `floating` and `planar`
//!   only off the chain. `<origin xyz rpy>` (`Rz(yaw) Ry(pitch) Rx(roll)`), `<axis xyz>`
//!   (normalized; default `1 0 0`; zero is an error), `<limit lower upper velocity
//!   effort>`, `<mimic joint>`.
//! - `<link>` with an optional `<inertial>` (`<origin>`, `<mass value>`, `<inertia>`,
//!   about the centre of mass in the inertial frame). Visual and collision geometry
//!   are ignored, so missing `package://` meshes do not matter.
//! - The chain: the joints on the path from the root link to the tip link (see
//!   [`tree`]). Joints off it (grippers, fingers, sensors, mimic joints) are locked at
//!   zero, or at the middle of their limits when zero is outside them, and their links'
//!   mass is lumped into the chain body they hang from. Links fixed to the root (and
//!   the root's own mass) are the fixed base: not in the dynamics.
//! - The base frame is the root link's frame, the tool frame the tip link's; gravity is
//!   -9.81 m/s^2 along the root's z. Joint `i` of the model is the `i`-th movable joint
//!   from the root; its body frame is the child link's frame turned so that z is the
//!   joint axis (the model's convention, [`crate::model`]).

mod build;
mod inertia;
pub mod tree;
mod xml;

pub use build::URDF_GRAVITY_M_S2;

use crate::spec::{RobotSpec, SpecError};

/// Parse and validate a URDF text; `file` labels it in errors. The chain ends at the
/// link `tip`, or without one at the only leaf link, or at the leaf whose chain has the
/// most movable joints (an error lists the candidates when several tie).
pub fn parse(src: &str, file: &str, tip: Option<&str>) -> Result<RobotSpec, SpecError> {
    let cx = xml::Cx { src, file };
    let robot = xml::read(&cx)?;
    let tree = tree::Tree::new(&cx, &robot)?;
    let tip = tree.tip(&cx, tip)?;
    build::build(&cx, &tree, tip)
}
