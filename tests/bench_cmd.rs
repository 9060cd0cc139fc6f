//! `rtbot bench --quick` end to end: the table and the files are produced and
//! well-formed. Figures are never asserted (they depend on the machine).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const FIELDS: [&str; 7] = ["count", "p50_ns", "p90_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A figure: exactly the 7 fields, all integers, ordered percentiles; returns count.
fn figure(v: &Value, what: &str) -> u64 {
    let o = v.as_object().unwrap_or_else(|| panic!("{what}: not an object: {v}"));
    let mut keys: Vec<&str> = o.keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut want = FIELDS.to_vec();
    want.sort_unstable();
    assert_eq!(keys, want, "{what}: fields");
    for f in FIELDS {
        assert!(o[f].is_u64(), "{what}.{f} is not a non-negative integer: {}", o[f]);
    }
    let p: Vec<u64> = FIELDS[1..].iter().map(|f| o[*f].as_u64().unwrap()).collect();
    assert!(p.windows(2).all(|w| w[0] <= w[1]), "{what}: percentiles not ordered: {p:?}");
    o["count"].as_u64().unwrap()
}

fn nonempty(v: &Value, what: &str) {
    assert!(figure(v, what) > 0, "{what}: count is 0");
}

fn hgrm(dir: &Path, name: &str) {
    let text = std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let lines = monitor::hdr::parse_percentile_distribution(&text).unwrap_or_else(|| panic!("{name}: malformed"));
    assert!(!lines.is_empty(), "{name}: no data lines");
    assert!(text.contains("#[Max"), "{name}: no footer");
}

#[test]
fn bench_quick_writes_the_table_json_markdown_and_histograms() {
    let out = std::env::temp_dir().join(format!("rtbot-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_rtbot"))
        .args(["bench", "--quick", "--rates", "1000", "--duration", "1", "--compute-ticks", "20000", "--out"])
        .arg(&out)
        .current_dir(root())
        .output()
        .expect("start rtbot bench");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "rtbot bench failed: {}\nstdout:\n{stdout}\nstderr:\n{stderr}", o.status);

    // The table: a header and one row per measurement.
    for s in [
        "measurement",
        "p99.99",
        "floor wake 1000 Hz",
        "iceoryx2 round trip, busy-poll",
        "iceoryx2 round trip, event-woken",
        "Unix-socket round trip",
        "arm tick compute",
        "snake tick compute",
        "arm simulator step",
        "system 1000 Hz controller: wake",
        "system 1000 Hz controller: command delivery",
        "system 1000 Hz hardware: round trip",
        "What the suite must show",
    ] {
        assert!(stdout.contains(s), "table lacks `{s}`:\n{stdout}");
    }

    // bench.json: every required key, every figure well-formed.
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench.json")).expect("bench.json"))
        .expect("bench.json is JSON");
    let floor = &doc["floor"];
    let wake = floor["wake"].as_array().expect("floor.wake is a list");
    assert_eq!(wake.len(), 1, "one floor entry per rate");
    assert_eq!(wake[0]["rate_hz"], 1000);
    let tool = wake[0]["tool"].as_str().expect("floor.wake[0].tool");
    assert!(tool == "cyclictest" || tool == "timer-loop", "tool {tool}");
    nonempty(&wake[0]["latency"], "floor.wake[0].latency");
    assert!(wake[0]["late_fraction"].is_number());
    for k in ["ipc_poll_round_trip", "ipc_event_round_trip", "uds_round_trip"] {
        nonempty(&floor[k], &format!("floor.{k}"));
    }
    for k in ["arm_tick", "snake_tick", "arm_sim_step"] {
        let n = figure(&doc["compute"][k], &format!("compute.{k}"));
        assert_eq!(n, 20_000, "compute.{k}: one value per tick");
    }
    let system = doc["system"].as_array().expect("system is a list");
    assert_eq!(system.len(), 2, "one entry per rate and clock mode");
    let clocks: Vec<&str> = system.iter().map(|e| e["clock"].as_str().unwrap()).collect();
    assert_eq!(clocks, ["controller", "hardware"]);
    for e in system {
        let c = e["clock"].as_str().unwrap();
        assert_eq!(e["rate_hz"], 1000);
        assert!(e["ticks"].as_u64().is_some_and(|t| t > 0), "{c}: ticks {}", e["ticks"]);
        assert!(e["deadline_misses"].is_u64(), "{c}: deadline_misses");
        for k in ["wake", "command_delivery", "round_trip"] {
            nonempty(&e[k], &format!("system[{c}].{k}"));
        }
    }
    let ratios = doc["ratios"].as_object().expect("ratios");
    for k in [
        "wake_vs_floor",
        "command_delivery_vs_half_event_round_trip",
        "uds_over_ipc_poll_p50",
        "uds_over_ipc_event_p50",
        "miss_fraction_vs_floor_late_fraction",
    ] {
        assert!(ratios.contains_key(k), "ratios.{k}");
    }
    assert!(ratios["uds_over_ipc_event_p50"].is_number());
    assert_eq!(ratios["wake_vs_floor"].as_array().map(Vec::len), Some(2));
    assert!(ratios["wake_vs_floor"][0]["p99"].is_number());
    let criteria = doc["criteria"].as_array().expect("criteria");
    assert!(criteria.len() >= 6);
    assert!(criteria.iter().all(|c| c["name"].is_string() && (c["held"].is_boolean() || c["held"].is_null())));

    // bench.md and the histograms.
    let md = std::fs::read_to_string(out.join("bench.md")).expect("bench.md");
    assert!(md.contains("| measurement |") && md.contains("system 1000 Hz hardware: wake"), "bench.md:\n{md}");
    for f in [
        "floor-wake-1000hz.hgrm",
        "ipc-poll-round-trip.hgrm",
        "ipc-event-round-trip.hgrm",
        "uds-round-trip.hgrm",
        "arm-tick.hgrm",
        "snake-tick.hgrm",
        "arm-sim-step.hgrm",
    ] {
        hgrm(&out, f);
    }
    // Each system run keeps its own folder with the monitor's report and histograms.
    for c in ["controller", "hardware"] {
        let d = out.join(format!("system/1000hz-{c}"));
        let r = monitor::report::read(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        hgrm(&d, "wake.hgrm");
        // bench.json carries each run's verdict and reasons as its report gives them.
        let e = system.iter().find(|e| e["clock"] == c).unwrap();
        assert_eq!(e["verdict"], r.verdict.as_str(), "{c}");
        assert_eq!(e["verdict_reasons"], serde_json::json!(r.verdict_reasons), "{c}");
        assert!(md.contains(&format!("verdict {}", r.verdict.as_str())), "bench.md names the verdict:\n{md}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
