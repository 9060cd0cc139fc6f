//! Task code of the seed's elbow arm (Question 1): its closed-form IK with both
//! branches ([`elbow`]), its exact workspace under the joint limits ([`workspace`]), and
//! the seed's own inverse-velocity method kept for comparison ([`seed_method`]). The
//! general algorithms for any arm are in [`crate::kinematics`], [`crate::dynamics`] and
//! [`crate::ik`].

pub mod elbow;
pub mod seed_method;
pub mod workspace;
