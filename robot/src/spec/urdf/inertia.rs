//! Physical plausibility of an inertia tensor.

use glam::DMat3;
use nalgebra::Matrix3;

/// `Ok` when the symmetric tensor `i` (kg m^2, about the centre of mass) is positive
/// semidefinite and its principal moments satisfy the triangle inequality
/// `I_a <= I_b + I_c` (every rigid body's do), each to a relative tolerance of 1e-9 of
/// the largest moment; otherwise what is wrong.
pub(crate) fn check(i: DMat3) -> Result<(), String> {
    let m = Matrix3::from_fn(|r, c| i.col(c)[r]);
    let eig = m.symmetric_eigen().eigenvalues;
    let (mut e, scale) = ([eig[0], eig[1], eig[2]], eig.abs().max());
    e.sort_by(f64::total_cmp);
    let tol = 1e-9 * scale;
    if e[0] < -tol {
        return Err(format!(
            "the inertia is not positive semidefinite (principal moments {:.6e}, {:.6e}, {:.6e} kg m^2)",
            e[0], e[1], e[2]
        ));
    }
    if e[2] > e[0] + e[1] + tol {
        return Err(format!(
            "the principal moments {:.6e}, {:.6e}, {:.6e} kg m^2 break the triangle inequality (no rigid body has them)",
            e[0], e[1], e[2]
        ));
    }
    Ok(())
}
