//! Access control: a process of another user (`nobody`) can neither publish a command
//! nor read a state of a run started by root, and the files iceoryx2 creates for the
//! run's services are owner-only (except iceoryx2's 16-byte, version-tagged
//! `*.global_mgmt` file in /dev/shm, which is 0666 by design and carries no samples).
//!
//! Needs root (to start the stack as root and drop to `nobody`) and `setpriv` or
//! `runuser`; otherwise it is skipped with the reason printed.

mod common;
use common::*;
use contract::wire::Status;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

const NOBODY: u32 = 65534;

/// A command line prefix that runs a program as `nobody`, or why there is none.
fn as_nobody() -> Result<Vec<String>, String> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Err("not root: cannot start a process as another user".into());
    }
    let has = |tool: &str| {
        Command::new(tool)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if has("setpriv") {
        return Ok(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--"].map(String::from).to_vec());
    }
    if has("runuser") {
        return Ok(["runuser", "-u", "nobody", "--"].map(String::from).to_vec());
    }
    Err("neither setpriv nor runuser is installed".into())
}

fn nobody_command(wrap: &[String], program: &str, args: &[&str]) -> Command {
    let mut c = Command::new(&wrap[0]);
    c.args(&wrap[1..]).arg(program).args(args).current_dir(root()).stdin(Stdio::null());
    // No iceoryx2 config from root's home; nobody's HOME does not exist.
    c.env("HOME", "/nonexistent");
    c
}

/// Run to completion (killed after `timeout`); returns the exit code (None: killed or signalled).
fn run_with_timeout(c: Command, timeout: Duration) -> (Option<i32>, String) {
    let mut p = Proc::spawn("probe", c, &Output::Piped).expect("start the probe");
    let st = p.wait_timeout(timeout);
    let mut err = String::new();
    if let Some(mut e) = p.take_stderr() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    (st.and_then(|s| s.code()), err)
}

/// The service hashes of this prefix: `/tmp/iceoryx2/services/iox2_<hash>.service`
/// files whose static config names `rtbot/<prefix>/`.
fn service_hashes(prefix: &str) -> Vec<String> {
    let needle = format!("rtbot/{prefix}/");
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir("/tmp/iceoryx2/services") else { return out };
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(hash) = name.strip_prefix("iox2_").and_then(|n| n.strip_suffix(".service")) else { continue };
        if std::fs::read(e.path()).is_ok_and(|b| String::from_utf8_lossy(&b).contains(&needle)) {
            out.push(hash.to_string());
        }
    }
    out
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        out.push(p.clone());
        if e.file_type().is_ok_and(|t| t.is_dir()) {
            walk(&p, out);
        }
    }
}

#[test]
fn another_user_can_neither_command_nor_read_and_files_are_owner_only() {
    let wrap = match as_nobody() {
        Ok(w) => w,
        Err(why) => {
            println!("SKIPPED access control test: {why}");
            return;
        }
    };
    let p = prefix("acl");
    let started = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_secs() as i64 - 1;
    let mut w = Watch::new(&p);
    let _hw = hardware(&p, &[]);
    assert!(w.until_state(Duration::from_secs(30), |_| true), "the hardware side never published");

    // 1. Files: every file of this prefix's services is owner-only; directories give no
    //    access to others and no write access to the group.
    let hashes = service_hashes(&p);
    assert!(hashes.len() >= 4, "found only {} service files of prefix {p}", hashes.len());
    let mut files: Vec<PathBuf> = Vec::new();
    walk(Path::new("/tmp/iceoryx2"), &mut files);
    if let Ok(rd) = std::fs::read_dir("/dev/shm") {
        files.extend(rd.flatten().map(|e| e.path()).filter(|p| p.to_string_lossy().contains("iox2_")));
    }
    let mut ours_shm = Vec::new();
    let mut checked = 0;
    for f in &files {
        let Ok(md) = std::fs::symlink_metadata(f) else { continue };
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        if name.ends_with(".global_mgmt") {
            continue;
        }
        let mode = md.permissions().mode() & 0o7777;
        if md.is_dir() {
            assert_eq!(mode & 0o027, 0, "{} is {mode:o}: group-writable or open to others", f.display());
        } else {
            assert_eq!(mode & 0o077, 0, "{} is {mode:o}: not owner-only", f.display());
            assert_eq!(md.uid(), 0, "{} is not owned by root", f.display());
        }
        checked += 1;
        // The shared-memory names use another hash than the service files: the
        // run's are those created since the hardware side started.
        if f.starts_with("/dev/shm") && md.mtime() >= started {
            ours_shm.push(f.clone());
        }
    }
    println!(
        "checked {checked} iceoryx2 files and folders; {} shared-memory files created since the start",
        ours_shm.len()
    );
    assert!(!ours_shm.is_empty(), "no /dev/shm file of this run found");

    // 2. nobody cannot read or write the shared memory directly.
    for f in &ours_shm {
        let f = f.display().to_string();
        let (code, _) = run_with_timeout(
            nobody_command(&wrap, "sh", &["-c", &format!("cat '{f}' >/dev/null")]),
            Duration::from_secs(30),
        );
        assert_ne!(code, Some(0), "nobody could read {f}");
        let (code, _) = run_with_timeout(
            nobody_command(&wrap, "sh", &["-c", &format!("printf x >> '{f}'")]),
            Duration::from_secs(30),
        );
        assert_ne!(code, Some(0), "nobody could write {f}");
    }

    // 3. A controller run by nobody: it must not get a command applied.
    let sc = scenario();
    let args = ["controller", "--scenario", &sc, "--prefix", &p, "--no-rt", "--duration", "2"];
    let (code, err) = run_with_timeout(nobody_command(&wrap, exe(), &args), Duration::from_secs(30));
    w.pump(Duration::from_millis(500));
    println!("controller as nobody: exit {code:?}; {}", err.lines().find(|l| l.contains("rror")).unwrap_or(""));
    assert!(
        w.state_log.iter().all(|(_, s)| s.command_sequence == 0 && s.status.contains(Status::WAITING)),
        "a command from nobody's controller was applied"
    );
    assert_ne!(code, Some(0), "nobody's controller ran to completion");

    // 4. A monitor run by nobody, into a folder nobody owns: no state recorded.
    let dir = std::env::temp_dir().join(format!("rtbot-acl-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::chown(&dir, Some(NOBODY), Some(NOBODY)).unwrap();
    let run_dir = dir.join("run");
    let rd = run_dir.display().to_string();
    let args = ["monitor", "--scenario", &sc, "--prefix", &p, "--duration", "2", "--view", "none", "--run-dir", &rd];
    let (code, err) = run_with_timeout(nobody_command(&wrap, exe(), &args), Duration::from_secs(30));
    println!("monitor as nobody: exit {code:?}; {}", err.lines().find(|l| l.contains("rror")).unwrap_or(""));
    let rows = std::fs::read_to_string(run_dir.join("states.csv")).map_or(0, |t| t.lines().count().saturating_sub(1));
    assert_eq!(rows, 0, "nobody's monitor recorded {rows} states");
    assert!(code != Some(0) || rows == 0);
    let _ = std::fs::remove_dir_all(&dir);
}
