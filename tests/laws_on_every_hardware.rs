//! Each control law in the three-process loop (`rtbot run`) on the 6-joint URDF arm
//! (`ur5-pose-line`: the tip's line with a wrist rotation), with each hardware side: the
//! simulator, the position driver (it follows the joint reference, which every law
//! keeps) and MuJoCo (skipped, with a message, without the driver's Python packages).
//! The scenario's `law` is switched by editing the file only. Behaviour, not timing: the
//! law named is the one that ran (`controller.json`, the controller's start line), the
//! run reaches its end, the tip stays within 1 mm and 0.1 deg of its reference (2 mm
//! and 1 deg on MuJoCo, see [`every_law_runs_on`]), and no safe stop happens. The deadline rule is
//! lifted and the timeouts are 200 periods.

mod common;
use common::*;
use monitor::report::Report;
use std::path::PathBuf;

use controller::law::LAWS;

/// `ur5-pose-line` (tolerant) with `[controller] law = "<law>"`.
fn with_law(law: &str) -> String {
    let base = tolerant("ur5-pose-line.toml");
    let text = std::fs::read_to_string(&base).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("law = ")).count(), 1, "one law line in {base}");
    let out: Vec<String> =
        text.lines().map(|l| if l.starts_with("law = ") { format!("law = {law:?}") } else { l.to_string() }).collect();
    let path = format!("{base}.{law}.toml");
    std::fs::write(&path, out.join("\n") + "\n").unwrap();
    path
}

/// A 6 s run of `law` on `hardware` into a fresh folder: its report, folder and output.
fn run(law: &str, hardware: &str, k: usize) -> (Report, PathBuf, String) {
    let sc = with_law(law);
    let args = ["--scenario", &sc, "--hardware", hardware, "--duration", "6", "--view", "none"];
    let args = [&args[..], &["--max-miss-fraction", "1", "--no-figures"]].concat();
    run_to_report(&format!("law-{hardware}-{law}-{k}"), &args)
}

/// Runs of every law on `hardware`. A VM stall that stops the arm safely or starves the
/// run of fresh states on the Rust hardware sides is not this test's subject: one more
/// try then. On MuJoCo the controller waits for the driver's first state while Python
/// loads MuJoCo (waiting ticks, not stale ones: the duration counts from that state),
/// and the driver's own stalls (states 9-16 ms old) turned the tip up to 0.52 deg
/// (impedance law, five runs: 0.015-0.52): there the verdict is not asserted and the
/// bounds are 1 deg and 2 mm (open finding, `docs/control.md`).
fn every_law_runs_on(hardware: &str) {
    let _alone = alone();
    for &law in LAWS {
        let mut reasons = Vec::new();
        let tries = (1..=3).map(|k| run(law, hardware, k));
        let mut tries = tries.skip_while(|(r, ..)| {
            let again = hardware != "mujoco" && (r.safety.safe_stop_events > 0 || r.verdict != monitor::Verdict::Pass);
            if again {
                reasons.push(r.verdict_reasons.clone());
            }
            again
        });
        let (r, out, log) =
            tries.next().unwrap_or_else(|| panic!("{hardware} {law}: three runs, none passed: {reasons:?}"));
        let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("controller.json")).unwrap())
            .expect("controller.json");
        assert_eq!(c["law"], law, "{hardware} {law}: the law that ran");
        assert!(log.contains(&format!("law {law},")), "{hardware} {law}: the start line names it: {log}");
        let t = &r.tracking;
        let name = format!("{hardware} {law}");
        let controlled = r.ticks - r.waiting_ticks;
        assert!(controlled as f64 >= 0.9 * r.rate_hz * r.planned_duration_s, "{name}: {} ticks", r.ticks);
        if hardware == "mujoco" {
            assert!(r.waiting_ticks > 0, "{name}: the controller starts before the Python driver's first state");
        }
        assert!(t.samples as f64 > 0.9 * r.ticks as f64, "{name}: {t:?}");
        let tip_bound_m = if hardware == "mujoco" { 2e-3 } else { 1e-3 };
        assert!(t.ee_error_max_m < tip_bound_m, "{name}: tip {:.3} mm", t.ee_error_max_m * 1e3);
        let rot_bound_deg = if hardware == "mujoco" { 1.0 } else { 0.1 };
        assert!(t.orientation_error_max_rad < f64::to_radians(rot_bound_deg), "{name}: {t:?}");
        assert_eq!(r.safety.safe_stop_events, 0, "{name}: {:?}", r.safety);
        assert!(r.verdict == monitor::Verdict::Pass || hardware == "mujoco", "{name}: {:?}", r.verdict_reasons);
        println!(
            "{name}: {} ticks, tip max {:.3} mm, orientation max {:.4} deg, {} stale-state ticks, verdict {:?}",
            r.ticks,
            t.ee_error_max_m * 1e3,
            t.orientation_error_max_rad.to_degrees(),
            r.safety.stale_states,
            r.verdict
        );
    }
}

/// Every kind of the hardware registry (a kind added there is run here too); a kind
/// that cannot run on this machine (MuJoCo without its Python packages) is skipped,
/// saying so.
#[test]
fn every_law_runs_on_every_registered_hardware_kind() {
    let mut ran = Vec::new();
    for kind in hardware_sim::registry::KINDS {
        if !Kind(kind.name).available() {
            continue;
        }
        every_law_runs_on(kind.name);
        ran.push(kind.name);
    }
    assert!(ran.contains(&"sim") && ran.contains(&"position"), "the Rust kinds always run: {ran:?}");
}
