//! JSON-line queries: one line of text in, one answer out (the core of `rtbot eval`).
//!
//! A query is `{"q":[..], "qd":[..], "qdd":[..], "wrench":[fx,fy,fz,mx,my,mz]}` (rad,
//! rad/s, rad/s^2, N and N m; `qd`, `qdd` and `wrench` default to zero; no other keys).
//! `wrench` is what the end effector exerts on the environment, in the base frame, the
//! moment taken about the end-effector point. Pure: text to values, no I/O, so any
//! caller (the command line, a fuzzer, a test) runs exactly the same code.
//!
//! ```
//! use robot::{query, spec::RobotSpec, Data};
//! let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml")).unwrap();
//! let model = RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap();
//! let mut data = Data::new(&model);
//! let a = query::answer(&model, &mut data, br#"{"q":[0, 0.785398, -0.785398]}"#, 1).unwrap();
//! assert!((a.fk[0][3] - 1.70711).abs() < 1e-5);
//! let bad = query::answer(&model, &mut data, br#"{"q":[0, 0]}"#, 2).unwrap_err();
//! assert_eq!(bad.to_string(), "`q` has 2 values, but robot `seed-elbow-arm` has 3 joints");
//! ```

use crate::dynamics::Wrench;
use crate::dynamics::coriolis::coriolis_matrix;
use crate::dynamics::crba::crba;
use crate::dynamics::gravity::gravity;
use crate::dynamics::rnea::{coriolis_torque, rnea};
use crate::kinematics::{forward_kinematics, jacobian, jdot_qd};
use crate::{Data, JMat, JVec, Model};
use serde::{Deserialize, Serialize};

/// Why a query line got no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QueryError {
    /// Not JSON, or not the query's shape (unknown key, missing `q`, a string for a number).
    #[error("invalid query: {0}")]
    Json(String),
    /// A joint vector of the wrong length.
    #[error("`{key}` has {got} values, but robot `{robot}` has {expected} joints")]
    JointCount {
        /// `q`, `qd` or `qdd`.
        key: &'static str,
        /// Values given.
        got: usize,
        /// The robot's joint count.
        expected: usize,
        /// The robot's name.
        robot: String,
    },
    /// A wrench that is not six values.
    #[error("`wrench` has {got} values, expected 6 [fx, fy, fz, mx, my, mz]")]
    WrenchLength {
        /// Values given.
        got: usize,
    },
    /// An input value that is NaN or infinite (JSON text cannot spell one, and
    /// serde_json refuses an overflowing literal as [`QueryError::Json`]; kept so that
    /// the check does not depend on the parser).
    #[error("`{key}[{index}]` is not a finite number")]
    NotFinite {
        /// The array.
        key: &'static str,
        /// Index within it.
        index: usize,
    },
    /// Finite inputs whose result overflowed (JSON has no inf or NaN).
    #[error("the result is not finite (inputs too large?)")]
    ResultNotFinite,
}

/// One query line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Query {
    q: Vec<f64>,
    #[serde(default)]
    qd: Option<Vec<f64>>,
    #[serde(default)]
    qdd: Option<Vec<f64>>,
    #[serde(default)]
    wrench: Option<Vec<f64>>,
}

/// The answer to one query; every number is finite.
#[derive(Debug, Clone, Serialize)]
pub struct Answer {
    /// The 1-based input line number.
    pub line: usize,
    /// The 4x4 end-effector pose, row-major (m).
    pub fk: [[f64; 4]; 4],
    /// The 6 x n geometric Jacobian, linear rows first, base frame.
    pub jacobian: Vec<Vec<f64>>,
    /// `Jdot(q, qd) qd`, linear part first (m/s^2, rad/s^2).
    pub jdot_qd: Vec<f64>,
    /// The n x n mass matrix `M(q)` (kg m^2, CRBA).
    pub mass: Vec<Vec<f64>>,
    /// `C(q, qd) qd` (N m, RNEA).
    pub coriolis: Vec<f64>,
    /// `C(q, qd)` by Christoffel symbols (N m s/rad).
    pub coriolis_matrix: Vec<Vec<f64>>,
    /// `g(q)` (N m).
    pub gravity: Vec<f64>,
    /// `M qdd + C qd + g + J^T w` (N m, RNEA).
    pub tau: Vec<f64>,
}

/// The error answer of a malformed line.
#[derive(Serialize)]
struct ErrorLine<'a> {
    line: usize,
    error: &'a str,
}

/// Evaluate one line of text, or say what is wrong with it.
pub fn answer<const N: usize>(
    model: &Model<N>,
    data: &mut Data<N>,
    text: &[u8],
    line: usize,
) -> Result<Answer, QueryError> {
    let query: Query = serde_json::from_slice(text).map_err(|e| QueryError::Json(e.to_string()))?;
    let q = joint_vector::<N>(model, "q", Some(&query.q))?;
    let qd = joint_vector::<N>(model, "qd", query.qd.as_deref())?;
    let qdd = joint_vector::<N>(model, "qdd", query.qdd.as_deref())?;
    let w = match &query.wrench {
        None => Wrench::ZERO,
        Some(v) => {
            let arr: [f64; 6] = v.as_slice().try_into().map_err(|_| QueryError::WrenchLength { got: v.len() })?;
            finite("wrench", &arr)?;
            Wrench::from_array(arr)
        }
    };

    let fk = forward_kinematics(model, data, &q).to_matrix4();
    let jac = *jacobian(model, data, &q);
    let jdot = jdot_qd(model, data, &q, &qd);
    let mass = crba(model, data, &q);
    let coriolis = coriolis_torque(model, data, &q, &qd);
    let cmat = coriolis_matrix(model, data, &q, &qd);
    let grav = gravity(model, data, &q);
    let tau = rnea(model, data, &q, &qd, &qdd, &w);

    let a = Answer {
        line,
        fk,
        jacobian: (0..6).map(|r| jac.row(r).iter().copied().collect()).collect(),
        jdot_qd: jdot.iter().copied().collect(),
        mass: rows(&mass),
        coriolis: coriolis.iter().copied().collect(),
        coriolis_matrix: rows(&cmat),
        gravity: grav.iter().copied().collect(),
        tau: tau.iter().copied().collect(),
    };
    // serde_json would write inf and NaN as `null`: refuse rather than mislead.
    if !a.numbers().all(f64::is_finite) {
        return Err(QueryError::ResultNotFinite);
    }
    Ok(a)
}

/// The output line for one input line: the answer, or `{"line": N, "error": "..."}`.
pub fn answer_line<const N: usize>(model: &Model<N>, data: &mut Data<N>, text: &[u8], line: usize) -> String {
    let out = match answer(model, data, text, line) {
        Ok(a) => serde_json::to_string(&a),
        Err(e) => serde_json::to_string(&ErrorLine { line, error: &e.to_string() }),
    };
    // Serializing plain numbers and strings cannot fail; say so if it ever did.
    out.unwrap_or_else(|e| format!("{{\"line\":{line},\"error\":\"cannot write the answer: {e}\"}}"))
}

impl Answer {
    /// Every number of the answer, in field order.
    pub fn numbers(&self) -> impl Iterator<Item = f64> + '_ {
        let all = self.fk.iter().flatten().chain(self.jacobian.iter().flatten()).chain(&self.jdot_qd);
        let all = all.chain(self.mass.iter().flatten()).chain(&self.coriolis);
        all.chain(self.coriolis_matrix.iter().flatten()).chain(&self.gravity).chain(&self.tau).copied()
    }
}

/// A joint-space vector from an optional JSON array (zero when absent).
fn joint_vector<const N: usize>(model: &Model<N>, key: &'static str, v: Option<&[f64]>) -> Result<JVec<N>, QueryError> {
    let Some(v) = v else { return Ok(JVec::zeros()) };
    if v.len() != N {
        return Err(QueryError::JointCount { key, got: v.len(), expected: N, robot: model.name.clone() });
    }
    finite(key, v)?;
    Ok(JVec::from_column_slice(v))
}

fn finite(key: &'static str, v: &[f64]) -> Result<(), QueryError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(QueryError::NotFinite { key, index }),
        None => Ok(()),
    }
}

fn rows<const N: usize>(m: &JMat<N>) -> Vec<Vec<f64>> {
    (0..N).map(|r| m.row(r).iter().copied().collect()).collect()
}
