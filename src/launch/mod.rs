//! The one way the stack's processes are started: `rtbot run`, `rtbot chaos` and the
//! end-to-end tests build their command lines here and start them with
//! [`rtsys::child::ChildProc`] (a death signal: none outlives its launcher).
//!
//! - [`check`]: every option and scenario value the processes would refuse, checked
//!   before anything starts or any folder is made, with the processes' own messages;
//! - [`python`]: the Python of a hardware kind written in Python (its venv made by
//!   `rtbot setup KIND`), and whether it has the packages;
//! - [`terminal`]: the terminal put back when a monitor owning it was killed.

pub mod check;
pub mod python;
pub mod terminal;

use hardware_sim::registry::{HardwareKind, Launch};
use rtsys::child::{ChildProc, Output};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The repository this binary was built from (scripts, config and venvs live there).
pub fn repo_root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A file of the repository: relative to the current folder if it is there, else to
/// the source tree this binary was built from.
pub fn repo_file(rel: &str) -> Option<PathBuf> {
    [PathBuf::from(rel), repo_root().join(rel)].into_iter().find(|p| p.exists())
}

/// This host's name (the default machine name of the commands that reach another
/// machine: their certificate's common name).
pub fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into our buffer.
    let ok = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) } == 0;
    let end = buf.iter().position(|&b| b == 0).unwrap_or(0);
    if ok && end > 0 { String::from_utf8_lossy(&buf[..end]).into_owned() } else { "rtbot".into() }
}

/// The three roles of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// The monitor.
    Monitor,
    /// The hardware side.
    Hardware,
    /// The controller.
    Controller,
}

impl Role {
    /// The log file of the role in a run folder.
    pub fn log_name(self) -> &'static str {
        match self {
            Role::Monitor => "monitor.log",
            Role::Hardware => "hardware.log",
            Role::Controller => "controller.log",
        }
    }
}

/// What every process of one run is started with.
#[derive(Clone, Debug)]
pub struct Plan {
    /// This binary.
    pub exe: PathBuf,
    /// The scenario file.
    pub scenario: PathBuf,
    /// The run prefix.
    pub prefix: String,
    /// The hardware side.
    pub hardware: &'static HardwareKind,
    /// The options given to every process (rate, clock, run folder, limits, rt).
    pub common: Vec<String>,
}

impl Plan {
    /// A plan for `exe` on `scenario` and `prefix`, with the hardware `kind`.
    pub fn new(exe: PathBuf, scenario: &Path, prefix: &str, kind: &'static HardwareKind) -> Plan {
        Plan { exe, scenario: scenario.to_path_buf(), prefix: prefix.into(), hardware: kind, common: Vec::new() }
    }

    /// Add options every process gets.
    pub fn with_common(mut self, args: &[String]) -> Plan {
        self.common.extend_from_slice(args);
        self
    }

    /// The command line of `role` with `extra` options.
    pub fn command(&self, role: Role, extra: &[String]) -> Command {
        let mut cmd = match (role, self.hardware.launch) {
            (Role::Hardware, Launch::Python { script, .. }) => {
                let mut c = Command::new(python::python_for(self.hardware));
                c.arg(repo_file(script).unwrap_or_else(|| PathBuf::from(script))).env("RTBOT_BIN", &self.exe);
                c
            }
            (Role::Hardware, Launch::Subcommand { name, .. }) => {
                let mut c = Command::new(&self.exe);
                c.arg(name);
                c
            }
            (Role::Monitor, _) => {
                let mut c = Command::new(&self.exe);
                c.arg("monitor");
                c
            }
            (Role::Controller, _) => {
                let mut c = Command::new(&self.exe);
                c.arg("controller");
                c
            }
        };
        cmd.arg("--scenario").arg(&self.scenario).args(["--prefix", &self.prefix]);
        cmd.args(&self.common).args(extra);
        cmd
    }

    /// Start `role` with `extra` options, its output to `output`.
    pub fn spawn(&self, role: Role, extra: &[String], output: &Output) -> std::io::Result<ChildProc> {
        let name = match role {
            Role::Monitor => "monitor",
            Role::Hardware => self.hardware.name,
            Role::Controller => "controller",
        };
        ChildProc::spawn(name, self.command(role, extra), output)
    }
}
