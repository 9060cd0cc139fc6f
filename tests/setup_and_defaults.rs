//! What a new user meets first: `rtbot setup KIND` and the launcher finding the venv it
//! makes by itself (`rtbot::launch::python`), the MuJoCo driver started by hand without
//! its packages (one sentence, exit 2, no traceback), and the default `--scenario` of
//! the processes, which works from any folder and whose `--help` says where it is
//! looked up (`contract::scenario::locate`). None of these installs a package.

mod common;
use common::*;
use hardware_sim::registry::{HardwareKind, Launch};
use rtbot::launch::python;
use std::path::{Path, PathBuf};
use std::process::{Command, Output as ProcOutput, Stdio};
use std::time::Duration;

fn text(o: &ProcOutput) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A folder of its own outside the repository (the current folder of a command).
fn elsewhere(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtbot-setup-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whitespace collapsed (clap wraps long help lines).
fn flat(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

#[test]
fn the_mujoco_driver_started_by_hand_without_its_packages_names_the_setup_command() {
    // `-I -S`: no site packages, so none of iceoryx2, mujoco, numpy can be imported,
    // whatever this machine has installed. From a folder outside the repository.
    let driver = root().join("drivers/mujoco/driver.py");
    let o = Command::new("python3")
        .args(["-I", "-S"])
        .arg(&driver)
        .args(["--prefix", "nopackages", "--no-rt"])
        .current_dir(elsewhere("nopkg"))
        .stdin(Stdio::null())
        .output();
    let Ok(o) = o else {
        println!("skipped: no python3 here");
        return;
    };
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "stdout {out} stderr {err}");
    assert!(!err.contains("Traceback"), "a traceback instead of a sentence: {err}");
    assert_eq!(err.lines().count(), 1, "one sentence: {err}");
    assert!(err.contains("cargo run --release -- setup mujoco"), "{err}");
    assert!(err.contains("No module named"), "says what is missing: {err}");
    assert!(out.is_empty(), "{out}");
}

#[test]
fn the_mujoco_drivers_help_works_without_its_packages_and_says_where_the_scenario_is_looked_up() {
    let driver = root().join("drivers/mujoco/driver.py");
    let Ok(o) = Command::new("python3").args(["-I", "-S"]).arg(&driver).arg("--help").output() else {
        println!("skipped: no python3 here");
        return;
    };
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let help = flat(&out);
    assert!(help.contains("--scenario"), "{help}");
    assert!(help.contains("looked up in the current folder, then in the repository"), "{help}");
}

#[test]
fn setup_of_a_built_in_kind_has_nothing_to_do_and_an_unknown_kind_is_refused() {
    let o = Command::new(exe()).args(["setup", "sim"]).output().unwrap();
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(out.contains("`sim` is built into rtbot; nothing to set up"), "{out}");
    for bad in [&["setup"][..], &["setup", "no-such-kind"]] {
        let o = Command::new(exe()).args(bad).output().unwrap();
        let (_, err) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{bad:?}: {err}");
        // clap lists the kinds it takes.
        assert!(bad.len() == 1 || (err.contains("mujoco") && err.contains("sim")), "{bad:?}: {err}");
    }
}

/// A Python kind of the registry's shape, named for this test only, whose venv the test
/// makes by hand: the lookup `rtbot setup` and the launcher share, not pip.
struct FakeKind {
    kind: &'static HardwareKind,
    venv: PathBuf,
}

impl FakeKind {
    fn new(tag: &str) -> FakeKind {
        let name: &'static str = Box::leak(format!("test-{tag}-{}", std::process::id()).into_boxed_str());
        let kind = Box::leak(Box::new(HardwareKind {
            name,
            about: "a test's",
            launch: Launch::Python {
                script: "drivers/none.py",
                requirements: "drivers/none.txt",
                modules: &["some_module", "other_module"],
            },
        }));
        let venv = python::venv_dir(kind);
        assert_eq!(venv, rtbot::launch::repo_root().join(".venvs").join(name));
        let _ = std::fs::remove_dir_all(&venv);
        FakeKind { kind, venv }
    }

    /// `bin/python` of the venv: a shell script that logs its arguments and runs `body`.
    fn python(&self, body: &str) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let py = self.venv.join("bin/python");
        std::fs::create_dir_all(py.parent().unwrap()).unwrap();
        let log = self.venv.join("calls");
        std::fs::write(&py, format!("#!/bin/sh\necho \"$@\" >> {}\n{body}\n", log.display())).unwrap();
        std::fs::set_permissions(&py, std::fs::Permissions::from_mode(0o755)).unwrap();
        py
    }

    fn calls(&self) -> String {
        std::fs::read_to_string(self.venv.join("calls")).unwrap_or_default()
    }
}

impl Drop for FakeKind {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.venv);
    }
}

#[test]
fn the_launcher_finds_the_venv_of_a_kind_by_itself() {
    let k = FakeKind::new("venv");
    let from_env = std::env::var_os("RTBOT_PYTHON").map(PathBuf::from);
    // No venv yet: python3 (or $RTBOT_PYTHON, which always wins).
    let none = from_env.clone().unwrap_or_else(|| PathBuf::from("python3"));
    assert_eq!(python::python_for(k.kind), none);
    let py = k.python("exit 0");
    let Some(from_env) = from_env else {
        // The venv `rtbot setup` makes, found with no variable set.
        assert_eq!(python::python_for(k.kind), py);
        let got = python::check(k.kind).expect("its python imports the modules");
        assert_eq!(got.as_deref(), Some(py.as_path()));
        assert_eq!(k.calls().trim(), "-c import some_module; import other_module", "the import check ran in the venv");
        // A venv without the packages: refused, naming the command that installs them.
        k.python("echo \"ModuleNotFoundError: No module named 'other_module'\" >&2; exit 1");
        let e = python::check(k.kind).expect_err("the modules are missing");
        assert_eq!(e.python, py.display().to_string());
        assert_eq!(e.venv, k.venv.display().to_string());
        let msg = e.to_string();
        assert!(msg.contains("No module named 'other_module'"), "{msg}");
        assert!(msg.contains(&format!("cargo run --release -- setup {}", k.kind.name)), "{msg}");
        return;
    };
    println!("RTBOT_PYTHON is set: it wins over the venv");
    assert_eq!(python::python_for(k.kind), from_env);
}

fn wait_ok(p: &mut Proc, what: &str) {
    let st = p.wait_timeout(Duration::from_secs(60));
    assert!(st.is_some_and(|s| s.success()), "{what}: {st:?}");
}

#[test]
fn the_processes_default_scenario_works_from_any_folder_and_their_help_says_where_it_is_looked_up() {
    for sub in ["controller", "hardware-sim", "position-driver", "monitor"] {
        let o = Command::new(exe()).args([sub, "--help"]).output().unwrap();
        let help = flat(&text(&o).0);
        assert!(
            help.contains("a relative path is looked up in the current folder, then in the source tree"),
            "rtbot {sub} --help: {help}"
        );
    }
    // The three processes with their default scenario, from a folder outside the tree.
    let (dir, p) = (elsewhere("defaults"), prefix("defaults"));
    let start = |args: &[&str]| {
        let mut c = Command::new(exe());
        c.args(args).current_dir(&dir);
        Proc::spawn(args[0], c, &Output::Stderr).expect("start")
    };
    let run_dir = dir.join("run").display().to_string();
    let mut hw = start(&["hardware-sim", "--prefix", &p, "--no-rt"]);
    let mut mon = start(&["monitor", "--prefix", &p, "--view", "none", "--no-lock-memory", "--run-dir", &run_dir]);
    let mut ctl = start(&["controller", "--prefix", &p, "--no-rt", "--duration", "0.5"]);
    wait_ok(&mut ctl, "controller");
    wait_ok(&mut mon, "monitor");
    hw.signal(libc::SIGINT);
    wait_ok(&mut hw, "hardware-sim");
    assert!(Path::new(&run_dir).join("report.json").is_file(), "the monitor wrote its report");
}
