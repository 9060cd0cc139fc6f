//! Pure robot math for the rtbot control stack.
//!
//! An immutable [`Model`] (joint placements, limits, link inertias) is separate from
//! [`Data`], the preallocated buffers every algorithm writes into, as in Pinocchio.
//! The joint count `N` is a const generic so that every vector and matrix is a
//! fixed-size stack value: no algorithm allocates after `Data::new`.
//!
//! Scoped like Pinocchio: the general algorithms for any serial chain (models from TOML
//! DH tables or URDF files in [`spec`]; [`kinematics`], [`dynamics`], [`ik`],
//! [`trajectory`], [`preflight`], [`workspace`], [`query`]) at the top, the seed's task
//! code where its name says so: [`arms`] (the elbow arm's closed-form IK, exact
//! workspace and the seed's own method) and [`snake`] (gaits, head IVK, locomotion).
//! `ERRATA n` in the docs and comments is item `n` of `docs/errata.md`.
//!
//! ```
//! use robot::{spec::RobotSpec, Data, JVec, kinematics::forward_kinematics};
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml")).unwrap();
//! let model = RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap();
//! let mut data = Data::new(&model);
//! let q = JVec::<3>::new(0.0, 45f64.to_radians(), -45f64.to_radians());
//! let ee = forward_kinematics(&model, &mut data, &q).pos;
//! assert!((ee.x - 1.70711).abs() < 1e-5 && (ee.z - 1.90711).abs() < 1e-5);
//! ```
#![warn(missing_docs)]

pub mod arms;
pub mod data;
pub mod dynamics;
pub mod ik;
pub mod kinematics;
pub mod model;
pub mod path;
pub mod preflight;
pub mod query;
pub mod rng;
pub mod snake;
pub mod spatial;
pub mod spec;
pub mod trajectory;
pub mod workspace;

pub use data::Data;
pub use model::{Chain, DofMismatch, Joint, JointKind, JointLimit, LinkInertia, Model};
pub use spatial::Pose;

/// A joint-space vector (rad, rad/s, rad/s^2 or N m, by context).
pub type JVec<const N: usize> = nalgebra::SVector<f64, N>;
/// A joint-space square matrix.
pub type JMat<const N: usize> = nalgebra::SMatrix<f64, N, N>;

/// Code generic over the joint count, run on a chain whose count is known at run time.
pub trait DofVisitor {
    /// What the visit returns.
    type Output;
    /// Called with the chain fixed to `N` joints.
    fn visit<const N: usize>(self, model: Model<N>) -> Self::Output;
}

/// Joint counts that [`dispatch`] supports.
pub const SUPPORTED_DOFS: &[usize] = &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];

/// Run `visitor` on `chain` with its joint count as a compile-time constant.
pub fn dispatch<V: DofVisitor>(chain: Chain, visitor: V) -> Result<V::Output, DofMismatch> {
    macro_rules! arms {
        ($($n:literal),*) => {
            match chain.dof() {
                $($n => Ok(visitor.visit(chain.into_model::<$n>()?)),)*
                other => Err(DofMismatch { name: chain.name, expected: 12, found: other }),
            }
        };
    }
    arms!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12)
}
