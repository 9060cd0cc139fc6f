//! The snake's planar variant: the same modules with every joint axis vertical, for the
//! serpenoid gaits (whose joints all yaw).

use crate::model::Model;
use crate::spec::{RobotSpec, SpecError};

/// Why a planar variant cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanarError {
    /// A joint without finite position limits (the gaits clamp to them).
    #[error("the snake's joint {joint_number} has no finite position limits")]
    Unlimited {
        /// 1-based joint number.
        joint_number: usize,
    },
    /// The generated table did not load (a bug, reported rather than hidden).
    #[error("the planar snake's table does not load: {0}")]
    Spec(#[from] SpecError),
}

/// The snake `model` with every joint axis vertical (base y): a fixed DH row turns z
/// onto y, then one joint row of a = 0.1 m per joint with `model`'s limits and link
/// masses (solid cylinders of radius 0.03 m).
pub fn planar_model<const N: usize>(model: &Model<N>) -> Result<Model<N>, PlanarError> {
    let mut t = String::from(
        "name = \"seed-snake-10-planar\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\n\n[[dh]]\nframe = \"0-p\"\na_m = 0.0\n\
         alpha_deg = -90.0\ntheta_deg = 0.0\nd_m = 0.0\n",
    );
    for (i, j) in model.joints.iter().enumerate() {
        let (lo, hi) = (j.limit.lower_rad.to_degrees(), j.limit.upper_rad.to_degrees());
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(PlanarError::Unlimited { joint_number: i + 1 });
        }
        t.push_str(&format!(
            "\n[[dh]]\nframe = \"{i}-{}\"\na_m = 0.1\nalpha_deg = 0.0\ntheta_deg = 0.0\nd_m = 0.0\n\
             joint = {{ name = \"theta{}\", lower_deg = {lo}, upper_deg = {hi}, velocity_limit_rad_s = {}, effort_limit_nm = {} }}\n\
             link = {{ solid_cylinder = {{ radius_m = 0.03, mass_kg = {} }} }}\n",
            i + 1,
            i + 1,
            j.limit.velocity_rad_s,
            j.limit.effort_nm,
            model.links[i].mass_kg.max(1e-6),
        ));
    }
    let spec = RobotSpec::parse(&t, "planar snake (generated)")?;
    Ok(spec.chain.into_model::<N>().expect("one row per joint of the N-joint model"))
}
