//! The seed's snake (Question 3): joint-space gaits and the head's inverse velocity
//! kinematics on the snake's chain model ([`gaits`], the `Model<10>` of
//! `config/robots/snake.toml` and its planar variant [`planar_model`]), and planar
//! locomotion with anisotropic ground friction ([`locomotion`]) of the same robot model
//! lying on the ground ([`ground`]: its yaw joints bend the body, its pitch joints are
//! held at 0).

pub mod gaits;
pub mod ground;
pub mod locomotion;
mod planar;

pub use planar::{PlanarError, planar_model};
