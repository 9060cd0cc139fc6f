//! Every option and scenario value the processes would refuse is refused by `rtbot run`,
//! `plan`, `bench` and `chaos` before anything starts or any folder is made: exit code
//! 2, the process's own message (each cause once), nothing written. Among them: a prefix
//! a live hardware side owns, a Foxglove address in use, a remote endpoint without its
//! certificates or with a file that is not PEM, an `--out` under a file, scenario values
//! the scenario's loader refuses, `--view tui` without a terminal, and the scenarios
//! `bench`'s compute stage cannot time. A controller started alone refuses an
//! unreachable start with the launcher's message.

mod common;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A folder of its own per case, the current folder of the command (its default
/// `runs/` would appear there).
fn work_dir(i: usize) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rtbot-bad-options-{}-{i}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn files_in(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = walk(d).into_iter().map(|p| p.strip_prefix(d).unwrap().display().to_string()).collect();
    v.sort();
    v
}

fn walk(d: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        }
        out.push(p);
    }
    out
}

#[test]
fn every_refused_option_exits_2_with_the_message_and_writes_nothing() {
    let root = common::root();
    let scenario = |name: &str| root.join("config/scenarios").join(name).display().to_string();
    let (default, seed_line) = (scenario("default.toml"), scenario("seed-line.toml"));
    // Files every case finds in its folder: a malformed scenario, a used output folder.
    // A start 9 m away, out of the 3 m arm's reach.
    let arm = root.join("config/robots/arm.toml").display().to_string();
    let far = std::fs::read_to_string(&default)
        .unwrap()
        .replace("\"../robots/arm.toml\"", &format!("{arm:?}"))
        .replace("point_m = [1.70711, 0.0, 1.90711]", "point_m = [9.0, 0.0, 1.9]");
    // Scenario values the loader refuses: a negative duration, no substeps, a joint-space
    // move's target beyond its joint's limit (the ur5's elbow, +/-180 deg).
    let arm_scenario =
        std::fs::read_to_string(&default).unwrap().replace("\"../robots/arm.toml\"", &format!("{arm:?}"));
    let negative_duration = arm_scenario.replace("duration_s = 30.0", "duration_s = -1.0");
    let no_substeps = arm_scenario.replace("substeps = 10", "substeps = 0");
    let fast = arm_scenario.replace("rate_hz = 1000.0", "rate_hz = 50000.0");
    let ur5 = root.join("config/robots/ur5-like.urdf").display().to_string();
    let beyond = std::fs::read_to_string(scenario("ur5-joint-moves.toml"))
        .unwrap()
        .replace("\"../robots/ur5-like.urdf\"", &format!("{ur5:?}"))
        .replace("q_deg = [20.0, -62.0, 96.0,", "q_deg = [20.0, -62.0, 200.0,");
    assert!(negative_duration.contains("duration_s = -1.0") && no_substeps.contains("substeps = 0"));
    assert!(fast.contains("rate_hz = 50000.0"));
    assert!(beyond.contains("200.0") && beyond.contains(&ur5), "the joint target's scenario is changed");
    let setup = |d: &Path| {
        std::fs::write(d.join("far.toml"), &far).unwrap();
        std::fs::write(d.join("negdur.toml"), &negative_duration).unwrap();
        std::fs::write(d.join("nosub.toml"), &no_substeps).unwrap();
        std::fs::write(d.join("fast.toml"), &fast).unwrap();
        std::fs::write(d.join("beyond.toml"), &beyond).unwrap();
        std::fs::create_dir_all(d.join("pemless")).unwrap();
        for f in ["ca.pem", "me.pem", "me.key"] {
            std::fs::write(d.join("pemless").join(f), "not a certificate").unwrap();
        }
        std::fs::write(d.join("bad.toml"), "name = \"x\"\nrate_hz = [1\n").unwrap();
        std::fs::create_dir_all(d.join("used")).unwrap();
        std::fs::write(d.join("used/report.json"), "{}").unwrap();
        std::fs::write(d.join("file"), "not a folder").unwrap();
    };
    // A live hardware side (publishing on its own clock) owns this prefix's state service.
    let live = common::prefix("live");
    let mut w = common::Watch::new(&live);
    let _hw = common::hardware(&live, &["--clock", "hardware"]);
    assert!(w.until_state(std::time::Duration::from_secs(30), |_| true), "the hardware side never published");
    drop(w);
    let owned =
        format!("--prefix {live}: `rtbot/{live}/state` already has its hardware side: node `rtbot-{live}-hardware`");
    // An address in use while the cases run.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken_addr = taken.local_addr().unwrap().to_string();
    let in_use = format!("--foxglove {taken_addr}: cannot serve there: Address already in use");
    let under_file = "--out file/sub: cannot be made: file is not a folder";
    let negative = |opt: &str, v: &str, why: &str| {
        format!("invalid value '{v}' for '--{opt} <{}>': {why}", opt.to_uppercase().replace('-', "_"))
    };
    let remote = "quic/127.0.0.1:7447";
    let missing = "missing.toml: cannot read: No such file or directory (os error 2)";
    let malformed = "bad.toml:2:";
    let preflight = "joint 3 (q3) passes its limit -60.00 deg at t = 5.859 s";
    let rate = "--rate 50000 Hz is outside 100..=10000 Hz";
    let dur = |v: &str| format!("--duration {v} s is not a positive number of seconds (at most 1e6)");
    let cpus = "--cpus 99: this machine has";
    let fraction = "invalid value '2' for '--max-miss-fraction <MAX_MISS_FRACTION>': must be in [0, 1], got 2";
    let prefix = "run prefix `bad/x` is invalid";
    let used = "the folder exists and is not empty; refusing to overwrite an earlier run";
    let tui = "--view tui: stdout is not a terminal, so the live view has nowhere to draw; use --view line";
    let compute = |opt: &str, sc: &str, n: usize, robot: &str, found: usize| {
        format!(
            "{opt} {sc}: the compute stage times a {n}-joint robot, and `{robot}` has {found} joints (give a {n}-joint scenario, or leave compute out of --stages)"
        )
    };
    let ur5_line = scenario("ur5-pose-line.toml");
    let mut cases: Vec<(Vec<&str>, String)> = vec![
        (vec!["run", "--rate", "50000"], rate.into()),
        (vec!["run", "--rate", "50"], "--rate 50 Hz is outside 100..=10000 Hz".into()),
        (
            vec!["run", "--scenario", "negdur.toml"],
            "field `duration_s`: must be a number in [0.001, 1000000], got -1".into(),
        ),
        (vec!["run", "--scenario", "nosub.toml"], "field `hardware.substeps`: must be in 1..=1000".into()),
        (vec!["run", "--scenario", "fast.toml"], "field `rate_hz`: must be a number in [100, 10000], got 50000".into()),
        (
            vec!["run", "--scenario", "beyond.toml"],
            "joint 3 (elbow_joint): 200.00 deg is beyond its limit 180.00 deg".into(),
        ),
        (vec!["run", "--view", "tui"], tui.into()),
        (vec!["run", "--foxglove-hz", "20000"], "--foxglove-hz must be in (0, 10000] Hz, got 20000".into()),
        (
            vec!["run", "--remote-hardware", remote, "--tls-dir", "pemless", "--name", "me"],
            "--tls-dir pemless: TLS file pemless/ca.pem: not a PEM file".into(),
        ),
        (vec!["bench", "--round-trips", "0"], "--round-trips must be at least 1, got 0".into()),
        (vec!["bench", "--scenario", &ur5_line], compute("--scenario", &ur5_line, 3, "ur5-like", 6)),
        (vec!["bench", "--snake-scenario", &default], compute("--snake-scenario", &default, 10, "seed-elbow-arm", 3)),
        (vec!["run", "--duration", "0"], dur("0")),
        (vec!["run", "--duration", "-1"], dur("-1")),
        (vec!["run", "--cpus", "99"], cpus.into()),
        (vec!["run", "--cpus", "0,1,0"], "--cpus takes at most two cores (controller, hardware), got 3".into()),
        (vec!["run", "--scenario", "missing.toml"], missing.into()),
        (vec!["run", "--scenario", "bad.toml"], malformed.into()),
        (vec!["run", "--scenario", &seed_line], preflight.into()),
        (vec!["run", "--max-miss-fraction", "2"], fraction.into()),
        (
            vec!["run", "--scenario", "far.toml"],
            "far.toml, [start]: the start pose (9.00000, 0.00000, 1.90000) m is not reached from the hint".into(),
        ),
        (vec!["run", "--hardware", "bogus"], "invalid value 'bogus' for '--hardware <HARDWARE>'".into()),
        (vec!["run", "--max-csv-mb", "0"], "--max-csv-mb must be a positive number of MB, got 0".into()),
        (vec!["run", "--foxglove-hz", "0"], "--foxglove-hz must be in (0, 10000] Hz, got 0".into()),
        (vec!["run", "--prefix", "bad/x"], prefix.into()),
        (vec!["run", "--out", "used"], used.into()),
        (vec!["run", "--out", "file/sub"], under_file.into()),
        (vec!["run", "--prefix", &live], owned.clone()),
        (vec!["run", "--foxglove", "notanaddr"], "--foxglove notanaddr: `notanaddr` is not HOST:PORT".into()),
        (vec!["run", "--foxglove", &taken_addr], in_use),
        (
            vec!["run", "--remote-hardware", "bogus"],
            "--remote-hardware bogus: endpoint `bogus` is not `quic/<host>:<port>`".into(),
        ),
        (
            vec!["run", "--remote-hardware", remote, "--tls-dir", "nocerts", "--name", "me"],
            "--tls-dir nocerts: TLS file nocerts/ca.pem: No such file or directory (os error 2)".into(),
        ),
        (
            vec!["run", "--max-miss-fraction", "-0.1"],
            negative("max-miss-fraction", "-0.1", "must be in [0, 1], got -0.1"),
        ),
        (vec!["run", "--cpus", "-1"], negative("cpus", "-1", "invalid digit found in string")),
        (vec!["plan", "missing.toml"], missing.into()),
        (vec!["plan", "bad.toml"], malformed.into()),
        (vec!["plan", &default, "--dt", "0"], "--dt 0: must be in (0, 0.1] s".into()),
        (vec!["plan", &default, "--dt", "-1"], "--dt -1: must be in (0, 0.1] s".into()),
        (vec!["plan", &seed_line], preflight.into()),
        (vec!["plan", &default, "--out", "used"], used.into()),
        (vec!["plan", &default, "--out", "file/sub"], under_file.into()),
        (vec!["bench", "--rates", "1000,50000"], rate.into()),
        (vec!["bench", "--duration", "0"], dur("0")),
        (vec!["bench", "--duration", "-1"], dur("-1")),
        (vec!["bench", "--cpus", "99"], cpus.into()),
        (vec!["bench", "--scenario", "missing.toml"], missing.into()),
        (vec!["bench", "--snake-scenario", "bad.toml"], malformed.into()),
        (vec!["bench", "--scenario", &seed_line], preflight.into()),
        (vec!["bench", "--compute-ticks", "0"], "--compute-ticks must be at least 1, got 0".into()),
        (vec!["bench", "--out", "used"], used.into()),
        (vec!["bench", "--out", "file/sub"], under_file.into()),
        (vec!["bench", "--compute-ticks", "-1"], negative("compute-ticks", "-1", "invalid digit found in string")),
        (vec!["chaos", "--duration", "0"], dur("0")),
        (vec!["chaos", "--duration", "-1"], dur("-1")),
        (vec!["chaos", "--scenario", "missing.toml"], missing.into()),
        (vec!["chaos", "--scenario", "bad.toml"], malformed.into()),
        (vec!["chaos", "--scenario", &seed_line], preflight.into()),
        (vec!["chaos", "--max-miss-fraction", "2"], fraction.into()),
        (
            vec!["chaos", "--safe-stop-slack-ms", "-1"],
            "--safe-stop-slack-ms must be a number of ms >= 0, got -1".into(),
        ),
        (vec!["chaos", "--prefix", "bad/x"], prefix.into()),
        (vec!["chaos", "--out", "used"], used.into()),
        (vec!["chaos", "--out", "file/sub"], under_file.into()),
        (vec!["chaos", "--prefix", &live], owned.clone()),
        (
            vec!["chaos", "--max-miss-fraction", "-0.1"],
            negative("max-miss-fraction", "-0.1", "must be in [0, 1], got -0.1"),
        ),
        (
            vec!["chaos", "--seed", "-1"],
            negative("seed", "-1", "must be a whole number from 0 to 18446744073709551615, got -1"),
        ),
    ];
    // Only where cyclictest is not installed (.ci/run installs it).
    let no_cyclictest = "--floor-tool cyclictest: cyclictest is not installed (apt-get install rt-tests)";
    let cyclictest_dirs = ["/usr/bin", "/usr/sbin", "/usr/local/bin"];
    let path = std::env::var_os("PATH").unwrap_or_default();
    if std::env::split_paths(&path).chain(cyclictest_dirs.map(PathBuf::from)).all(|d| !d.join("cyclictest").is_file()) {
        cases.push((vec!["bench", "--floor-tool", "cyclictest"], no_cyclictest.into()));
    } else {
        eprintln!("cyclictest is installed: the case of `bench --floor-tool cyclictest` without it is not run");
    }
    for (i, (args, want)) in cases.iter().enumerate() {
        let d = work_dir(i);
        setup(&d);
        let before = files_in(&d);
        // Every command but plan's positional case gets an --out of its own, which must not appear.
        let mut full: Vec<&str> = args.clone();
        if !args.contains(&"--out") {
            full.extend(["--out", "out"]);
        }
        let o = Command::new(common::exe()).args(&full).current_dir(&d).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let what = format!("rtbot {}", full.join(" "));
        assert_eq!(o.status.code(), Some(2), "{what}: exit code 2\n{err}");
        assert_eq!(err.matches(want.as_str()).count(), 1, "{what}: says {want:?} once:\n{err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
        // The cause once: no line repeats the OS error of another.
        assert!(err.matches("(os error").count() <= 1, "{what}: {err}");
        assert!(!d.join("out").exists() && !d.join("runs").exists(), "{what}: no folder made");
        assert_eq!(files_in(&d), before, "{what}: nothing written");
        std::fs::remove_dir_all(&d).unwrap();
    }
    drop(taken);
}

#[test]
fn without_out_a_default_runs_that_cannot_hold_run_folders_is_refused() {
    let default = common::root().join("config/scenarios/default.toml").display().to_string();
    let want = "runs (the default folder of run folders; --out gives another): exists and is not a folder";
    for (i, args) in [vec!["run"], vec!["plan", &default], vec!["bench"], vec!["chaos"]].iter().enumerate() {
        let d = work_dir(100 + i);
        std::fs::write(d.join("runs"), "a file, not a folder").unwrap();
        let o = Command::new(common::exe()).args(args).current_dir(&d).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let what = format!("rtbot {}", args.join(" "));
        assert_eq!(o.status.code(), Some(2), "{what}: exit code 2\n{err}");
        assert_eq!(err.matches(want).count(), 1, "{what}: says {want:?} once:\n{err}");
        assert_eq!(files_in(&d), ["runs"], "{what}: nothing written");
        std::fs::remove_dir_all(&d).unwrap();
    }
}

/// `rtbot controller` alone on a start out of reach refuses it as `rtbot run` does: exit
/// 2, the launcher's message, its cause once.
#[test]
fn a_controller_alone_refuses_an_unreachable_start_with_the_launchers_message() {
    let root = common::root();
    let arm = root.join("config/robots/arm.toml").display().to_string();
    let far = std::fs::read_to_string(root.join("config/scenarios/default.toml"))
        .unwrap()
        .replace("\"../robots/arm.toml\"", &format!("{arm:?}"))
        .replace("point_m = [1.70711, 0.0, 1.90711]", "point_m = [9.0, 0.0, 1.9]");
    let d = work_dir(200);
    std::fs::write(d.join("far.toml"), &far).unwrap();
    let rtbot = |args: &[&str]| Command::new(common::exe()).args(args).current_dir(&d).output().unwrap();
    let prefix = common::prefix("farstart");
    let ctl = rtbot(&["controller", "--scenario", "far.toml", "--prefix", &prefix, "--no-rt", "--duration", "1"]);
    let run = rtbot(&["run", "--scenario", "far.toml", "--out", "out"]);
    let (ctl_err, run_err) = (String::from_utf8_lossy(&ctl.stderr), String::from_utf8_lossy(&run.stderr));
    assert_eq!(ctl.status.code(), Some(2), "controller: exit code 2\n{ctl_err}");
    assert_eq!(run.status.code(), Some(2), "rtbot run: exit code 2\n{run_err}");
    let message = |err: &str, tag: &str| -> String {
        err.lines().find_map(|l| l.strip_prefix(tag)).unwrap_or_else(|| panic!("{tag:?} in {err}")).to_string()
    };
    let said = message(&ctl_err, "controller: ");
    assert_eq!(said, message(&run_err, "rtbot run: "), "the same message");
    assert!(said.starts_with("far.toml, [start]: the start pose (9.00000, 0.00000, 1.90000) m"), "{said}");
    assert!(said.ends_with("; refusing to move"), "{said}");
    // The cause once: `the start pose` appears once in all the controller says.
    assert_eq!(ctl_err.matches("the start pose").count(), 1, "{ctl_err}");
    assert!(!d.join("out").exists(), "no run folder");
    std::fs::remove_dir_all(&d).unwrap();
}
