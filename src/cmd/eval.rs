//! `rtbot eval`: kinematics and dynamics for JSON lines.
//!
//! Each non-blank stdin line is one query
//! `{"q":[..], "qd":[..], "qdd":[..], "wrench":[fx,fy,fz,mx,my,mz]}` (rad, rad/s,
//! rad/s^2, N and N m; `qd`, `qdd` and `wrench` default to zero). `wrench` is what the
//! end effector exerts on the environment, base frame, moment about the end-effector
//! point (ERRATA 5). Each query gets one JSON line on stdout, flushed at once so the
//! command works as a coprocess:
//!
//! - `line`: the 1-based input line number;
//! - `fk`: the 4x4 end-effector pose, row-major (m);
//! - `jacobian`: the 6 x n geometric Jacobian, linear rows first, base frame;
//! - `jdot_qd`: `Jdot(q, qd) qd`, linear part first (m/s^2, rad/s^2);
//! - `mass`: the n x n mass matrix `M(q)` (kg m^2, CRBA);
//! - `coriolis`: `C(q, qd) qd` (N m, RNEA);
//! - `coriolis_matrix`: `C(q, qd)` by Christoffel symbols (N m s/rad);
//! - `gravity`: `g(q)` (N m);
//! - `tau`: `M qdd + C qd + g + J^T w` (N m, RNEA).
//!
//! A malformed line gets `{"line": N, "error": "..."}` and the following lines are
//! still answered. A robot file that does not load ends the command with its
//! `file:line:column` message on stderr and exit status 2.

use anyhow::{Context, Result};
use robot::dynamics::Wrench;
use robot::dynamics::coriolis::coriolis_matrix;
use robot::dynamics::crba::crba;
use robot::dynamics::gravity::gravity;
use robot::dynamics::rnea::{coriolis_torque, rnea};
use robot::kinematics::{forward_kinematics, jacobian, jdot_qd};
use robot::spec::RobotSpec;
use robot::{Data, DofVisitor, JMat, JVec, Model};
use serde::{Deserialize, Serialize};
use std::io::{self, BufRead, Write};
use std::path::PathBuf;

/// Options of `rtbot eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot description file.
    #[arg(long, default_value = "config/robots/arm.toml")]
    pub robot: PathBuf,
}

/// Run the command on stdin and stdout.
pub fn run(args: Args) -> Result<()> {
    let label = args.robot.display().to_string();
    let spec = match std::fs::read_to_string(&args.robot) {
        Err(e) => Err(format!("cannot read robot file {label}: {e}")),
        Ok(text) => RobotSpec::parse(&text, &label).map_err(|e| e.to_string()),
    };
    // A bad robot file is the user's mistake, not a crash: one clear line, no backtrace.
    let spec = spec.unwrap_or_else(|msg| {
        eprintln!("rtbot eval: {msg}");
        std::process::exit(2)
    });
    let stdin = io::stdin().lock();
    let stdout = io::stdout().lock();
    match robot::dispatch(spec.chain, Eval { input: stdin, output: stdout })? {
        Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("eval: I/O error"),
    }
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

/// One answer line.
#[derive(Serialize)]
struct Answer {
    line: usize,
    fk: [[f64; 4]; 4],
    jacobian: Vec<Vec<f64>>,
    jdot_qd: Vec<f64>,
    mass: Vec<Vec<f64>>,
    coriolis: Vec<f64>,
    coriolis_matrix: Vec<Vec<f64>>,
    gravity: Vec<f64>,
    tau: Vec<f64>,
}

/// The error answer of a malformed line.
#[derive(Serialize)]
struct ErrorLine<'a> {
    line: usize,
    error: &'a str,
}

/// The read-evaluate-write loop, generic over the joint count by [`robot::dispatch`].
struct Eval<R, W> {
    input: R,
    output: W,
}

impl<R: BufRead, W: Write> DofVisitor for Eval<R, W> {
    type Output = io::Result<()>;

    fn visit<const N: usize>(mut self, model: Model<N>) -> io::Result<()> {
        let mut data = Data::new(&model);
        let mut buf = Vec::new();
        let mut line = 0usize;
        loop {
            buf.clear();
            if self.input.read_until(b'\n', &mut buf)? == 0 {
                return Ok(());
            }
            line += 1;
            if buf.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            let out = match answer(&model, &mut data, &buf, line) {
                Ok(a) => serde_json::to_string(&a),
                Err(e) => serde_json::to_string(&ErrorLine { line, error: &e }),
            }
            .map_err(io::Error::other)?;
            writeln!(self.output, "{out}")?;
            self.output.flush()?;
        }
    }
}

/// Evaluate one line, or say what is wrong with it.
fn answer<const N: usize>(model: &Model<N>, data: &mut Data<N>, text: &[u8], line: usize) -> Result<Answer, String> {
    let query: Query = serde_json::from_slice(text).map_err(|e| format!("invalid query: {e}"))?;
    let q = joint_vector::<N>(model, "q", Some(&query.q))?;
    let qd = joint_vector::<N>(model, "qd", query.qd.as_deref())?;
    let qdd = joint_vector::<N>(model, "qdd", query.qdd.as_deref())?;
    let w = match &query.wrench {
        None => Wrench::ZERO,
        Some(v) => {
            let arr: [f64; 6] = v
                .as_slice()
                .try_into()
                .map_err(|_| format!("`wrench` has {} values, expected 6 [fx, fy, fz, mx, my, mz]", v.len()))?;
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
    // JSON has no inf or NaN (serde_json would write `null`): refuse rather than mislead.
    let all = a.fk.iter().flatten().chain(a.jacobian.iter().flatten()).chain(&a.jdot_qd);
    let all = all.chain(a.mass.iter().flatten()).chain(&a.coriolis).chain(a.coriolis_matrix.iter().flatten());
    if !all.chain(&a.gravity).chain(&a.tau).all(|x| x.is_finite()) {
        return Err("the result is not finite (inputs too large?)".to_string());
    }
    Ok(a)
}

/// A joint-space vector from an optional JSON array (zero when absent).
fn joint_vector<const N: usize>(model: &Model<N>, key: &str, v: Option<&[f64]>) -> Result<JVec<N>, String> {
    let Some(v) = v else { return Ok(JVec::zeros()) };
    if v.len() != N {
        return Err(format!("`{key}` has {} values, but robot `{}` has {N} joints", v.len(), model.name));
    }
    finite(key, v)?;
    Ok(JVec::from_column_slice(v))
}

fn finite(key: &str, v: &[f64]) -> Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!("`{key}[{i}]` is not a finite number")),
        None => Ok(()),
    }
}

fn rows<const N: usize>(m: &JMat<N>) -> Vec<Vec<f64>> {
    (0..N).map(|r| m.row(r).iter().copied().collect()).collect()
}
