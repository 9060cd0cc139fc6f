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
//! The robot is a TOML (DH) or URDF file (by its extension); for a URDF the chain runs
//! from the root link to `--tip LINK` (or the automatic tip, see `robot::spec::urdf`),
//! and the joint order is along the chain from the root. `fk` is then the tip link's
//! frame, and the Jacobian and wrench refer to its origin.
//!
//! A malformed line gets `{"line": N, "error": "..."}` and the following lines are
//! still answered. A robot file that does not load ends the command with its
//! `file:line:column` message on stderr and exit status 2. The parsing and evaluation
//! of a line is [`robot::query`] (pure, fuzzed); this module is the I/O around it.

use anyhow::{Context, Result};
use robot::spec::RobotSpec;
use robot::{Data, DofVisitor, Model};
use std::io::{self, BufRead, Write};
use std::path::PathBuf;

/// Options of `rtbot eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Robot description file.
    #[arg(long, default_value = "config/robots/arm.toml")]
    pub robot: PathBuf,
    /// URDF only: the link that ends the chain (default: the only leaf, or the leaf
    /// with the most movable joints).
    #[arg(long, value_name = "LINK")]
    pub tip: Option<String>,
}

/// Run the command on stdin and stdout.
pub fn run(args: Args) -> Result<()> {
    let label = args.robot.display().to_string();
    let spec = match std::fs::read_to_string(&args.robot) {
        Err(e) => Err(format!("cannot read robot file {label}: {e}")),
        Ok(text) => RobotSpec::parse_with_tip(&text, &label, args.tip.as_deref()).map_err(|e| e.to_string()),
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
            let out = robot::query::answer_line(&model, &mut data, &buf, line);
            writeln!(self.output, "{out}")?;
            self.output.flush()?;
        }
    }
}
