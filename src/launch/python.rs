//! The Python of a hardware kind written in Python (`hardware_sim::registry`,
//! `Launch::Python`): `$RTBOT_PYTHON` if set, else the kind's venv made by
//! `rtbot setup KIND` (`.venvs/KIND/` in the repository), else `python3`.

use super::repo_root;
use hardware_sim::registry::{HardwareKind, Launch};
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};

/// The venv `rtbot setup KIND` makes.
pub fn venv_dir(kind: &HardwareKind) -> PathBuf {
    repo_root().join(".venvs").join(kind.name)
}

/// The Python that runs `kind`.
pub fn python_for(kind: &HardwareKind) -> PathBuf {
    if let Some(p) = std::env::var_os("RTBOT_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = venv_dir(kind).join("bin/python");
    if venv.is_file() { venv } else { PathBuf::from("python3") }
}

/// Why a Python kind cannot start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the {kind} hardware side needs the Python packages {modules} and `{python}` cannot import them{why}; run `cargo run --release -- setup {kind}` once (it makes {venv} and the launcher then uses it), or point RTBOT_PYTHON to a Python that has them"
)]
pub struct MissingPackages {
    /// The kind.
    pub kind: &'static str,
    /// The modules, comma-separated.
    pub modules: String,
    /// The Python tried.
    pub python: String,
    /// What Python said (its last line), with a leading `: `.
    pub why: String,
    /// The venv `rtbot setup` makes.
    pub venv: String,
}

/// `Ok(python)` when `kind` is not a Python kind or its Python imports its modules.
pub fn check(kind: &'static HardwareKind) -> Result<Option<PathBuf>, MissingPackages> {
    let Launch::Python { modules, .. } = kind.launch else { return Ok(None) };
    let python = python_for(kind);
    let script = modules.iter().map(|m| format!("import {m}")).collect::<Vec<_>>().join("; ");
    let out = Command::new(&python).args(["-c", &script]).stdin(Stdio::null()).output();
    let why = match out {
        Ok(o) if o.status.success() => return Ok(Some(python)),
        Ok(o) => {
            String::from_utf8_lossy(&o.stderr).lines().last().map(|l| format!(" ({})", l.trim())).unwrap_or_default()
        }
        Err(e) => format!(" ({e})"),
    };
    Err(MissingPackages {
        kind: kind.name,
        modules: modules.join(", "),
        python: python.display().to_string(),
        why,
        venv: venv_dir(kind).display().to_string(),
    })
}

/// `rtbot setup KIND`: make the kind's venv and install its requirements into it,
/// showing pip's progress; then check the imports.
pub fn setup(kind: &'static HardwareKind) -> anyhow::Result<()> {
    use anyhow::{Context, bail};
    let Launch::Python { requirements, .. } = kind.launch else {
        println!("rtbot setup: `{}` is built into rtbot; nothing to set up", kind.name);
        return Ok(());
    };
    let venv = venv_dir(kind);
    let py = venv.join("bin/python");
    if !py.is_file() {
        println!("rtbot setup: making the venv {}", venv.display());
        let base = std::env::var_os("RTBOT_BASE_PYTHON").unwrap_or_else(|| "python3".into());
        let st = Command::new(&base).arg("-m").arg("venv").arg(&venv).status().context("starting python3 -m venv")?;
        if !st.success() {
            bail!("`python3 -m venv {}` failed ({st}); on Debian: apt-get install python3-venv", venv.display());
        }
    }
    let req = repo_root().join(requirements);
    println!("rtbot setup: installing {} (this takes a minute)", req.display());
    let mut child = Command::new(&py)
        .args(["-m", "pip", "install", "--progress-bar", "off", "-r"])
        .arg(&req)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .context("starting pip")?;
    if let Some(out) = child.stdout.take() {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if line.starts_with("Collecting") || line.starts_with("Successfully") || line.starts_with("Requirement") {
                println!("  {line}");
            }
        }
    }
    let st = child.wait()?;
    if !st.success() {
        bail!("pip install -r {} failed ({st})", req.display());
    }
    match check(kind) {
        Ok(_) => {
            println!("rtbot setup: {} is ready: `cargo run --release -- run --hardware {}`", kind.name, kind.name);
            Ok(())
        }
        Err(e) => bail!("{e}"),
    }
}
