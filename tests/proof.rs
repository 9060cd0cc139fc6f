//! The proof must not lie: reports and figures of real runs agree with their samples,
//! and a run that did not do what it was asked fails, saying why.

mod common;
use common::*;
use monitor::report::Report;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output as ProcOutput};
use std::time::Duration;

fn tmp(tag: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("proof-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `rtbot run ARGS --out OUT --view none --no-rt` to its end.
fn run(args: &[&str], out: &Path) -> ProcOutput {
    Command::new(exe())
        .arg("run")
        .args(args)
        .args(["--view", "none", "--no-rt", "--out"])
        .arg(out)
        .current_dir(root())
        .output()
        .expect("run rtbot run")
}

fn scenario_file(name: &str) -> String {
    root().join("config/scenarios").join(name).display().to_string()
}

/// `samples.csv` as rows of named cells.
fn rows(dir: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines.map(|l| head.iter().cloned().zip(l.split(',').map(String::from)).collect()).collect()
}

fn num(r: &HashMap<String, String>, k: &str) -> Option<f64> {
    r.get(k).and_then(|v| v.parse().ok())
}

#[test]
fn a_real_runs_report_and_figures_agree_with_its_samples() {
    let _alone = alone();
    let out = tmp("agree");
    // Timing is not this test's subject: the deadline rule is lifted.
    let o =
        run(&["--duration", "3", "--scenario", &tolerant_scenario(), "--no-figures", "--max-miss-fraction", "1"], &out);
    assert!(o.status.code().is_some_and(|c| c == 0 || c == 3), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Report = monitor::report::read(&out).unwrap();
    let rows = rows(&out);
    // One row per tick the monitor received; the closing sample has none.
    assert_eq!(rows.len() as u64 + r.streams.telemetry.missed, r.ticks);
    assert!(rows.iter().all(|r| num(r, "flags").unwrap() as u32 & 8 == 0), "a FINAL row");
    let t: Vec<f64> = rows.iter().map(|r| num(r, "t_s").unwrap()).collect();
    assert!(t.windows(2).all(|w| w[1] > w[0]), "t_s is the run's time on every row");
    assert!((t.last().unwrap() - 3.0).abs() < 0.1, "the last row is the last tick: {}", t.last().unwrap());
    // The tracking figures are recomputable from the rows: the tip against the
    // reference of its own instant, over running ticks; unknown ones are empty.
    let (mut max, mut sq, mut n, mut unknown) = (0.0f64, 0.0, 0u64, 0u64);
    for row in rows.iter().filter(|r| num(r, "phase") == Some(2.0)) {
        let Some(e) = num(row, "tracking_error_m") else {
            unknown += 1;
            continue;
        };
        let d = ["_x", "_y", "_z"]
            .map(|a| num(row, &format!("ee_ref_at_ee{a}")).unwrap() - num(row, &format!("ee{a}")).unwrap());
        let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((dist - e).abs() < 1e-12, "{dist} vs {e}");
        (max, sq, n) = (max.max(dist), sq + dist * dist, n + 1);
    }
    assert_eq!((n, unknown), (r.tracking.samples, r.tracking.unknown_ticks));
    assert!((max - r.tracking.ee_error_max_m).abs() <= 1e-12 * max.max(1e-9), "{max} vs {}", r.tracking.ee_error_max_m);
    let rms = (sq / n as f64).sqrt();
    assert!((rms - r.tracking.ee_error_rms_m).abs() < 1e-9 * rms, "{rms} vs {}", r.tracking.ee_error_rms_m);
    assert!(max > 0.0 && max < 0.01, "the arm tracked: {max} m");
    // Each state is stamped at the release of the tick that answers it (the simulator's
    // clock on the controller's grid), so the tip is compared with the reference of the
    // instant it was at: the release (publish - compute - wake latency) less the state's
    // `measured_at_ns` is the time from the step's end to the telemetry's publish stamp
    // (`publish_ns` of the row: 16 us median in a release run here, more in this build).
    // Off the grid it is a random fraction of a period, below the bound about one run
    // in seven.
    // (Off the grid, it was the same fraction of a period on every row: 0.85 ms in one run.)
    let mut lead: Vec<f64> = rows
        .iter()
        .filter(|r| num(r, "phase") == Some(2.0) && num(r, "measured_at_ns").is_some_and(|m| m > 0.0))
        .map(|r| {
            let release =
                num(r, "publish_ns").unwrap() - num(r, "compute_ns").unwrap() - num(r, "wake_latency_ns").unwrap();
            release - num(r, "measured_at_ns").unwrap()
        })
        .collect();
    lead.sort_by(f64::total_cmp);
    assert!(!lead.is_empty(), "running rows with a state");
    let median = lead[lead.len() / 2];
    assert!((0.0..150e3).contains(&median), "the states' stamps are {median} ns before their ticks' releases");
    // The figures of this real folder.
    let f = Command::new(exe()).arg("figures").arg(&out).output().unwrap();
    assert!(f.status.success(), "{}", String::from_utf8_lossy(&f.stderr));
    for name in ["rt_ee_path.png", "rt_torques.png", "rt_tracking_error.png", "rt_joint_angles.png"] {
        let bytes = std::fs::read(out.join(name)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{name}");
    }
}

#[test]
fn a_run_whose_hardware_refuses_every_command_fails_and_shows_the_references_own_motion() {
    let _alone = alone();
    let out = tmp("refused");
    // The snake's 5 N m servos cannot hold its body up: every command is beyond the
    // effort limit. With the preflight's torque check lifted, the hardware refuses them.
    let sc = scenario_file("snake-bench.toml");
    let o = run(&["--scenario", &sc, "--duration", "4", "--ignore-effort-limits", "--no-figures"], &out);
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stdout));
    let r: Report = monitor::report::read(&out).unwrap();
    assert_eq!(r.verdict, monitor::Verdict::Fail);
    let has = |w: &str| r.verdict_reasons.iter().any(|s| s.contains(w));
    assert!(has("the hardware rejected"), "{:?}", r.verdict_reasons);
    assert!(has("the hardware ignored the controller"), "{:?}", r.verdict_reasons);
    if r.safety.safe_stop_events > 0 {
        // The controller's first commands (before its feed-forward reaches the servos'
        // limit) can reach the hardware and be applied, depending on when its first
        // state came: the watchdog is then armed, and when every later command is
        // refused it stops the arm, as it must. The run says so.
        eprintln!("the hardware applied the first commands, then stopped the arm: {:?}", r.verdict_reasons);
        assert!(has("safe stops"), "{:?}", r.verdict_reasons);
        let hw: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("hardware.json")).unwrap()).unwrap();
        assert!(hw["commands_applied"].as_u64().is_some_and(|n| n > 0), "a safe stop without a command: {hw}");
    } else {
        assert!(has("the tip was up to"), "{:?}", r.verdict_reasons);
        // The arm never moved: its tracking error is the reference's own motion, 5 cm up
        // and down from where the tip stands (never a 0 that means unknown).
        let e = r.tracking.ee_error_max_m;
        assert!((e - 0.05).abs() < 0.005, "tracking error {e} m for a reference that moves 0.05 m");
    }
    let last = String::from_utf8_lossy(&o.stdout).lines().last().unwrap_or_default().to_string();
    assert!(last.starts_with("rtbot run: verdict FAIL:") && last.contains("rejected"), "{last}");
}

#[test]
fn preflight_refuses_a_torque_infeasible_scenario_with_the_joint_and_the_instant() {
    let _alone = alone();
    let out = tmp("effort");
    let sc = scenario_file("snake-bench.toml");
    let o = run(&["--scenario", &sc], &out);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("joint 1 (theta1) needs 11.111 N m at t = 0.000 s, beyond its effort limit 5 N m"), "{err}");
    assert!(!out.exists(), "nothing is written");
    let p = Command::new(exe()).args(["plan", &sc, "--out"]).arg(&out).current_dir(root()).output().unwrap();
    assert_eq!(p.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&p.stderr).contains("beyond its effort limit 5 N m"));
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_hardware_side_that_dies_fails_the_run() {
    let _alone = alone();
    let (p, out) = (prefix("hwdies"), tmp("hwdies"));
    let mut w = Watch::new(&p);
    let mut c = Command::new(exe());
    c.args(["run", "--scenario", &tolerant_scenario(), "--prefix", &p, "--duration", "6", "--view", "none"]);
    c.args(["--no-rt", "--no-figures", "--out"]).arg(&out).current_dir(root());
    let mut launcher = Proc::spawn("rtbot run", c, &Output::Null).unwrap();
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == contract::wire::phase::RUNNING));
    // The hardware side: the process of the run whose command line says hardware-sim.
    let hw = std::fs::read_dir("/proc").unwrap().flatten().find_map(|e| {
        let cmd = std::fs::read(e.path().join("cmdline")).ok()?;
        let args: Vec<String> = String::from_utf8_lossy(&cmd).split('\0').map(String::from).collect();
        (args.iter().any(|a| a == "hardware-sim") && args.iter().any(|a| a == &p)).then(|| e.file_name())
    });
    let pid: i32 = hw.expect("the hardware side runs").to_string_lossy().parse().unwrap();
    // It freezes first, until the controller has held for 100 ticks without a state
    // (ticks that measured nothing), then dies.
    // SAFETY: kill(2) on a process of this test's run.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    let lost = |t: &contract::wire::TelemetrySample| t.flags.contains(contract::wire::TelemetryFlags::HARDWARE_LOST);
    let called_lost = w.until_telemetry(Duration::from_secs(30), lost);
    let first = w.telemetry_log.iter().find(|(_, t)| lost(t)).map_or(0, |(_, t)| t.header.tick);
    let held = called_lost && w.until_telemetry(Duration::from_secs(30), |t| lost(t) && t.header.tick >= first + 100);
    // Killed before any assertion: a stopped process would outlive a failed test.
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    assert!(called_lost && held, "the controller did not hold 100 ticks without a state ({called_lost}, {held})");
    let st = launcher.wait_timeout(Duration::from_secs(60));
    assert_eq!(st.and_then(|s| s.code()), Some(3), "a run whose hardware died must fail");
    let r: Report = monitor::report::read(&out).unwrap();
    assert!(
        r.verdict_reasons.iter().any(|s| s.contains("the sim exited") && s.contains("killed by signal 9")),
        "{:?}",
        r.verdict_reasons
    );
    assert!(r.verdict_reasons.iter().any(|s| s.contains("less than 99 %")), "{:?}", r.verdict_reasons);
    // The ticks without a state measured nothing: their measured cells are empty (no
    // 0 a figure would draw as a point at the origin), and this folder's figures draw.
    let rows = rows(&out);
    let lost = |r: &HashMap<String, String>| num(r, "flags").unwrap() as u32 & 4 != 0;
    let n_lost = rows.iter().filter(|r| lost(r)).count();
    // 100 ticks by tick number; a loaded machine skips releases (overruns), so fewer rows.
    assert!(n_lost >= 10, "{n_lost} hardware-lost rows");
    for row in &rows {
        for (k, v) in row.iter().filter(|(k, _)| measured_column(k)) {
            assert_eq!(v.is_empty(), lost(row), "tick {}: `{k}` is `{v}`", row["tick"]);
        }
    }
    let f = Command::new(exe()).arg("figures").arg(&out).output().unwrap();
    assert!(f.status.success(), "{}", String::from_utf8_lossy(&f.stderr));
    for name in ["rt_ee_path.png", "rt_joint_angles.png", "rt_contact_force.png", "rt_torques.png"] {
        assert!(std::fs::read(out.join(name)).unwrap().starts_with(b"\x89PNG"), "{name}");
    }
}

/// A column of `samples.csv` that holds what the tick measured (or commanded from it).
fn measured_column(k: &str) -> bool {
    let joint = |stem: &str| k.strip_prefix(stem).is_some_and(|i| i.parse::<u32>().is_ok());
    let timing = ["state_age_ns", "round_trip_ns", "measured_at_ns"];
    joint("q")
        || joint("tau")
        || k.starts_with("force_")
        || timing.contains(&k)
        || (k.starts_with("ee_") && !k.starts_with("ee_ref"))
}

#[test]
fn the_mujoco_driver_without_its_packages_is_refused_before_anything_starts() {
    let _alone = alone();
    let out = tmp("nomujoco");
    let o = Command::new(exe())
        .args(["run", "--hardware", "mujoco", "--view", "none", "--out"])
        .arg(&out)
        .env("RTBOT_PYTHON", "/usr/bin/python3-without-packages")
        .current_dir(root())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("needs the Python packages mujoco, iceoryx2") && err.contains("setup mujoco"), "{err}");
    assert_eq!(err.lines().count(), 1, "one sentence: {err}");
    assert!(!out.exists(), "nothing is written");
}

/// `rtbot operator REQ` on `prefix`.
fn operator(req: &str, sc: &str, prefix: &str) {
    let st =
        Command::new(exe()).args(["operator", req, "--prefix", prefix, "--scenario", sc]).current_dir(root()).status();
    assert!(st.is_ok_and(|s| s.success()), "operator {req}");
}

/// A run of 8 s with an operator's hold at about 1.5 s into the task and a resume
/// 1.5 s later; its run folder and prefix.
fn hold_and_resume_run(attempt: u32) -> (Report, PathBuf, String) {
    let tag = format!("holdresume{attempt}");
    let (p, out, sc) = (prefix(&tag), tmp(&tag), tolerant_scenario());
    let mut w = Watch::new(&p);
    let mut c = Command::new(exe());
    // Real-time (SCHED_FIFO, pinned) so that the tests beside it do not disturb the
    // tracking; deadlines are not this test's subject.
    c.args(["run", "--scenario", &sc, "--prefix", &p, "--duration", "8", "--view", "none", "--no-figures"]);
    c.args(["--max-miss-fraction", "1", "--out"]).arg(&out).current_dir(root());
    let mut launcher = Proc::spawn("rtbot run", c, &Output::Null).unwrap();
    assert!(w.until_telemetry(Duration::from_secs(30), |t| t.phase == contract::wire::phase::RUNNING));
    w.pump(Duration::from_millis(1500));
    operator("hold", &sc, &p);
    assert!(w.until_telemetry(Duration::from_secs(5), |t| t.phase == contract::wire::phase::HOLDING), "no hold");
    w.pump(Duration::from_millis(1500));
    operator("resume", &sc, &p);
    assert!(w.until_telemetry(Duration::from_secs(5), |t| t.phase == contract::wire::phase::RUNNING), "no resume");
    assert!(launcher.wait_timeout(Duration::from_secs(60)).is_some());
    (monitor::report::read(&out).unwrap(), out, p)
}

#[test]
fn an_operator_hold_and_resume_keep_the_tip_on_its_reference_and_time_runs_on() {
    let _alone = alone();
    // A stall of the shared VM longer than the state timeout (20 periods) is a real
    // loss of the hardware, and skipped ticks fail the verdict's coverage; this test is
    // about the hold and the resume, so it asks for a run without either (at most 3
    // tries).
    let (r, out, p) = (1..=3)
        .map(hold_and_resume_run)
        .find(|(r, _, _)| {
            let (lost, short) = (r.safety.stale_states, (r.ticks as f64) < 0.99 * r.rate_hz * r.planned_duration_s);
            if lost > 0 || short {
                eprintln!(
                    "hold/resume: {lost} ticks without the hardware, {} ticks run (a machine stall); again",
                    r.ticks
                );
            }
            lost == 0 && !short
        })
        .expect("three runs, each with a loss of the hardware or skipped ticks (machine stalls)");
    assert!(
        r.tracking.ee_error_max_m < 1e-3,
        "tip error {} m through the hold and the resume",
        r.tracking.ee_error_max_m
    );
    assert_eq!(r.verdict, monitor::Verdict::Pass, "{:?}", r.verdict_reasons);
    let asked: Vec<&str> = r.operator_requests.iter().map(|o| o.request.as_str()).collect();
    assert_eq!(asked, ["hold", "resume"]);
    assert!(r.operator_requests.iter().all(|o| o.node.as_deref() == Some(format!("rtbot-{p}-operator").as_str())));
    // Run time on every row; the trajectory's own time stands while holding.
    let rows = rows(&out);
    let t: Vec<f64> = rows.iter().map(|r| num(r, "t_s").unwrap()).collect();
    assert!(t.windows(2).all(|w| w[1] > w[0]), "t_s is the run's time on every row");
    let held: Vec<f64> =
        rows.iter().filter(|r| num(r, "phase") == Some(3.0)).map(|r| num(r, "t_traj_s").unwrap()).collect();
    assert!(held.len() > 500, "{} holding rows", held.len());
    assert!(held.iter().all(|&x| x == held[0] && x > 1.0), "the trajectory's time stands at {} while holding", held[0]);
}

/// A small tmpfs mounted for one test and unmounted when dropped.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: PathBuf, size: &str) -> Option<SmallDisk> {
        std::fs::create_dir_all(&dir).ok()?;
        let st = Command::new("mount").args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"]).arg(&dir).status();
        st.is_ok_and(|s| s.success()).then_some(SmallDisk(dir))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_never_leaves_a_false_file() {
    let _alone = alone();
    let Some(disk) = SmallDisk::mount(tmp("disk"), "3m") else {
        println!("skipped: cannot mount a tmpfs here (needs root)");
        return;
    };
    let out = disk.0.join("run");
    let o = Command::new(exe())
        .args([
            "run",
            "--scenario",
            &tolerant_scenario(),
            "--duration",
            "8",
            "--view",
            "line",
            "--no-rt",
            "--no-figures",
        ])
        .args(["--max-miss-fraction", "1", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    // The loop ran its course: the controller ended normally, whatever its files.
    assert!(text.contains("controller: 4") || text.contains("ticks"), "{text}");
    // Every final file is whole or absent, never empty or half.
    for f in ["report.json", "controller.json", "hardware.json"] {
        let p = out.join(f);
        if let Ok(bytes) = std::fs::read(&p) {
            assert!(
                serde_json::from_slice::<serde_json::Value>(&bytes).is_ok(),
                "{f} is not whole ({} bytes)",
                bytes.len()
            );
        }
    }
    // One message per file that could not be written.
    let samples = text.matches("cannot write").filter(|_| true).count();
    let per_file: HashMap<&str, usize> = text
        .lines()
        .filter(|l| !l.starts_with("rtbot run:") && l.contains("cannot write"))
        .filter_map(|l| l.split("cannot write ").nth(1)?.split(':').next())
        .fold(HashMap::new(), |mut m, f| {
            *m.entry(f).or_default() += 1;
            m
        });
    assert!(samples > 0, "the disk did not fill: {text}");
    assert!(per_file.values().all(|&n| n == 1), "{per_file:?}\n{text}");
    // The space kept for the final files from the start: the report is there, and it
    // says the files are incomplete, and why; the controller's own result is a success.
    let r = monitor::report::read(&out).expect("the report, on the space kept for it");
    assert!(
        !r.recording.complete && r.recording.problems.iter().any(|p| p.contains("samples.csv")),
        "{:?}",
        r.recording
    );
    assert_eq!(r.processes.get("controller").map(String::as_str), Some("exit status 0"), "{:?}", r.processes);
    assert!(text.contains("rtbot run: the recording is incomplete"), "{text}");
    assert!(!out.join(".final-files.reserve").exists());
}
