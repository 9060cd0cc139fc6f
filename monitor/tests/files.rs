//! The run folder's files: report.json keys and types, report.md, .hgrm, .hlog, CSV,
//! and the refusal to overwrite a report.

mod common;

use common::*;
use contract::wire::TelemetryFlags;
use hdrhistogram::serialization::Deserializer;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use monitor::aggregate::latency_histogram;
use monitor::aggregate::{DEADLINE_MISS_KEEP, DeadlineMiss};
use monitor::hdr::{IntervalLog, parse_percentile_distribution, write_percentile_distribution};
use monitor::record::{CsvRecorder, samples_header, states_header};
use monitor::report::{ensure_no_report, prewarm_partial_report, write_partial_report, write_report};
use monitor::{Aggregator, LatencyKind, MonitorError, Report, RunMeta};
use robot::rng::XorShift;
use serde_json::Value;
use std::time::{Duration, SystemTime};

fn fed() -> Aggregator {
    let mut a = aggregator();
    for seq in 1..=500u64 {
        let mut t = telemetry(seq);
        t.wake_latency_ns = 5_000 + (seq * 7919) % 50_000;
        t.tracking_error_m = 1e-4 * (seq % 5) as f64;
        if seq == 250 {
            t.flags |= TelemetryFlags::DEADLINE_MISS;
        }
        a.on_telemetry(&t).unwrap();
        let mut s = contact_state(seq, [10.0 + (seq % 3) as f64 * 0.1, 0.0, 0.0]);
        s.command_sequence = seq;
        s.command_publish_ns = 1_000 * seq;
        s.command_receive_ns = 1_000 * seq + 4_000;
        a.on_state(&s).unwrap();
        a.on_command(&command(seq)).unwrap();
    }
    // The controller's closing sample: no tick of its own.
    let mut fin = telemetry(501);
    fin.flags = TelemetryFlags::FINAL;
    fin.deadline_misses_total = 1;
    a.on_telemetry(&fin).unwrap();
    a
}

fn meta() -> RunMeta {
    RunMeta {
        rate_hz: None,
        scenario_rate_hz: 1000.0,
        scenario_name: "test".into(),
        scenario_path: "test.toml".into(),
        prefix: "t".into(),
        clock: Some("controller".into()),
        machine: monitor::report::MachineInfo { cpu: "cpu".into(), cores: 2, kernel: "k".into() },
        monitor_process: contract::wire::ProcessInfo { pid: 7, core: -1, ..Default::default() },
        stop_reason: None,
        monitor_elapsed_s: 1.0,
        max_miss_fraction: 0.001,
        rules: None,
    }
}

fn obj<'a>(v: &'a Value, key: &str) -> &'a serde_json::Map<String, Value> {
    v.get(key).and_then(Value::as_object).unwrap_or_else(|| panic!("`{key}` is not an object in {v}"))
}

#[test]
fn report_json_has_every_required_key_with_its_type() {
    let dir = tempfile::tempdir().unwrap();
    let a = fed();
    let r = Report::build(&a, &meta());
    let files = write_report(dir.path(), &r, &a).unwrap();
    assert!(files.iter().any(|p| p.ends_with("report.md")));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("report.json")).unwrap()).unwrap();

    for k in ["rate_hz", "duration_s"] {
        assert!(v[k].is_f64(), "{k}");
    }
    for k in ["ticks", "deadline_misses", "overruns"] {
        assert!(v[k].is_u64(), "{k}");
    }
    assert_eq!(v["ticks"], 500);
    assert_eq!(v["deadline_misses"], 1);
    assert_eq!(v["verdict"], "fail", "1 miss in 500 ticks is above 0.1 %");
    assert_eq!(v["rate_hz"], 1000.0);
    let lat = obj(&v, "latency");
    for name in ["wake", "compute", "command_delivery", "round_trip", "state_age"] {
        let l = lat.get(name).and_then(Value::as_object).unwrap_or_else(|| panic!("latency.{name}"));
        for k in ["count", "p50_ns", "p90_ns", "p99_ns", "p999_ns", "p9999_ns", "max_ns"] {
            assert!(l.get(k).is_some_and(Value::is_u64), "latency.{name}.{k}");
        }
        assert!(l["p50_ns"].as_u64() <= l["p99_ns"].as_u64() && l["p99_ns"].as_u64() <= l["max_ns"].as_u64());
    }
    assert_eq!(lat["command_delivery"]["count"], 500);
    let tr = obj(&v, "tracking");
    for k in ["ee_error_max_m", "ee_error_rms_m"] {
        assert!(tr[k].is_f64(), "tracking.{k}");
    }
    let cf = obj(&v, "contact_force");
    for k in ["mean_n", "std_n"] {
        assert!(cf[k].is_f64(), "contact_force.{k}");
    }
    assert!((cf["mean_n"].as_f64().unwrap() - 10.1).abs() < 0.01);
    let sf = obj(&v, "safety");
    for k in ["safe_stop_events", "rejected_commands", "rejected_samples", "monitor_missed"] {
        assert!(sf[k].is_u64(), "safety.{k}");
    }
    let m = obj(&v, "machine");
    assert!(m["cpu"].is_string() && m["kernel"].is_string() && m["cores"].is_u64());
    for p in ["controller", "hardware"] {
        let p = m[p].as_object().unwrap_or_else(|| panic!("machine.{p}"));
        assert!(p["pid"].is_u64());
        assert!(p["core"].is_i64() || p["core"].is_null());
        assert!(p["policy"].is_string());
        assert!(p["priority"].is_i64());
        assert!(p["memory_locked"].is_boolean());
        assert!(p["dma_latency_held"].is_boolean());
    }
    assert_eq!(m["controller"]["policy"], "SCHED_FIFO");
    assert_eq!(m["monitor"]["core"], Value::Null);
    // Additions.
    assert!(v["incomplete"].is_boolean() && !v["incomplete"].as_bool().unwrap());
    assert!(v["incomplete_reason"].is_null());
    assert_eq!(v["deadline_miss_ticks"].as_array().unwrap().len(), 1);
    assert_eq!(v["deadline_miss_ticks"][0]["tick"], 249);
    assert_eq!(v["prefix"], "t");
    assert_eq!(v["clock"], "controller");
    assert!(v["scenario"]["name"].is_string());

    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    for k in LatencyKind::ALL {
        assert!(md.contains(&format!("| {} |", k.name())), "{}", k.name());
    }
    assert!(md.contains("FAIL"));
}

#[test]
fn the_prewarmed_buffer_holds_a_partial_report_with_its_lists_full() {
    let a = fed();
    let mut buf = Vec::new();
    let worst = prewarm_partial_report(Report::build(&a, &meta()), &mut buf).unwrap();
    let (cap, ptr) = (buf.capacity(), buf.as_ptr());
    assert!(buf.is_empty() && cap >= 2 * worst, "capacity {cap} for a worst case of {worst} bytes");
    // An hour-long run's report: the miss list full, with realistic values.
    let mut r = Report::build(&a, &meta());
    let miss = DeadlineMiss {
        tick: 3_599_123,
        t_s: 3599.123456789,
        time_s: 3601.987654321,
        publish_after_release_ns: 164_000_123,
    };
    r.deadline_miss_ticks = vec![miss; DEADLINE_MISS_KEEP];
    let dir = tempfile::tempdir().unwrap();
    write_partial_report(dir.path(), &r, &mut buf).unwrap();
    assert!(buf.len() <= worst, "{} bytes written, worst case {worst}", buf.len());
    assert_eq!((buf.capacity(), buf.as_ptr()), (cap, ptr), "the buffer was reallocated");
    let back: Value = serde_json::from_slice(&std::fs::read(dir.path().join("report.partial.json")).unwrap()).unwrap();
    assert_eq!(back["deadline_miss_ticks"].as_array().unwrap().len(), DEADLINE_MISS_KEEP);
}

#[test]
fn a_run_folder_with_a_report_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("report.json"), "{\"old\": true}").unwrap();
    assert!(matches!(ensure_no_report(dir.path()), Err(MonitorError::ReportExists(_))));
    let a = fed();
    let err = write_report(dir.path(), &Report::build(&a, &meta()), &a).unwrap_err();
    assert!(matches!(err, MonitorError::ReportExists(_)), "{err}");
    assert!(err.to_string().contains("never overwrites"));
    assert_eq!(std::fs::read_to_string(dir.path().join("report.json")).unwrap(), "{\"old\": true}");
    assert!(!dir.path().join("report.md").exists(), "nothing else written either");
}

#[test]
fn hgrm_is_a_monotone_percentile_table_in_microseconds() {
    let mut h = latency_histogram().unwrap();
    let mut rng = XorShift::from_state(88172645463325252);
    for _ in 0..100_000 {
        h.record(1_000 + rng.next_u64() % 200_000).unwrap();
    }
    h.record(5_000_000).unwrap();
    let mut buf = Vec::new();
    write_percentile_distribution(&h, 1e3, 5, &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)\n\n"), "{text}");
    let lines = parse_percentile_distribution(&text).expect("every data line parses");
    assert!(lines.len() > 20);
    for w in lines.windows(2) {
        assert!(w[1].value >= w[0].value, "{w:?}");
        assert!(w[1].percentile >= w[0].percentile, "{w:?}");
        assert!(w[1].total_count >= w[0].total_count, "{w:?}");
    }
    let last = lines.last().unwrap();
    assert_eq!(last.percentile, 1.0);
    assert_eq!(last.total_count, h.len());
    assert!((last.value - 5000.0).abs() < 5.0, "max in us: {}", last.value);
    assert!(text.contains("#[Max     ="));
    assert!(text.contains("Total count    =       100001]"));
}

#[test]
fn hlog_intervals_read_back() {
    let start = SystemTime::now();
    let mut log = IntervalLog::new(Vec::new(), start, "[test]");
    let mut h = latency_histogram().unwrap();
    for i in 0..3u64 {
        h.reset();
        for v in 0..(100 * (i + 1)) {
            h.record(1_000 + v).unwrap();
        }
        log.write_interval(&h, Duration::from_secs(i), Duration::from_secs(1)).unwrap();
    }
    let bytes = log.into_inner();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.contains("\"StartTimestamp\",\"Interval_Length\""));
    assert!(text.contains("#[StartTime: "));
    let mut counts = Vec::new();
    for e in IntervalLogIterator::new(&bytes) {
        if let LogEntry::Interval(ih) = e.unwrap() {
            let raw = base64_decode(ih.encoded_histogram());
            let d: hdrhistogram::Histogram<u64> = Deserializer::new().deserialize(&mut &raw[..]).unwrap();
            counts.push(d.len());
        }
    }
    assert_eq!(counts, [100, 200, 300]);
}

fn base64_decode(s: &str) -> Vec<u8> {
    let val = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let mut out = Vec::new();
    let bytes: Vec<u8> = s.bytes().filter(|&c| c != b'=').collect();
    for chunk in bytes.chunks(4) {
        let mut acc = 0u32;
        for (i, &c) in chunk.iter().enumerate() {
            acc |= (val(c) as u32) << (18 - 6 * i);
        }
        let n = chunk.len() * 6 / 8;
        for i in 0..n {
            out.push((acc >> (16 - 8 * i)) as u8);
        }
    }
    out
}

#[test]
fn csv_rows_equal_samples_fed() {
    let mut samples = CsvRecorder::samples(Vec::new(), 3).unwrap();
    let mut states = CsvRecorder::states(Vec::new(), 3).unwrap();
    let mut a = aggregator();
    let mut fed_t = 0;
    let mut fed_s = 0;
    for seq in 1..=137u64 {
        let t = telemetry(seq);
        if a.on_telemetry(&t).is_ok() {
            samples.telemetry(&t).unwrap();
            fed_t += 1;
        }
        let mut s = state(seq);
        s.command_sequence = seq;
        s.command_publish_ns = 100;
        s.command_receive_ns = 150;
        if a.on_state(&s).is_ok() {
            states.state(&s, a.t0_ns().unwrap()).unwrap();
            fed_s += 1;
        }
    }
    // A rejected sample is not recorded.
    let mut bad = telemetry(138);
    bad.q[0] = f64::NAN;
    assert!(a.on_telemetry(&bad).is_err());
    assert_eq!((samples.rows(), states.rows()), (137, 137));
    let text = String::from_utf8(samples.into_inner()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), fed_t + 1);
    assert_eq!(lines[0], samples_header(3));
    let cols = lines[0].split(',').count();
    assert_eq!(cols, 10 + 3 * 3 + (3 + 4) * 2 + 3 + 3 + 3 + 2);
    assert!(lines[0].starts_with("t_s,t_traj_s,tick,phase,flags,wake_latency_ns,compute_ns,state_age_ns,round_trip_ns,command_delivery_ns,q_d1,q_d2,q_d3,q1,q2,q3,tau1,tau2,tau3,ee_ref_x,ee_ref_y,ee_ref_z,ee_ref_qx,ee_ref_qy,ee_ref_qz,ee_ref_qw,ee_x,ee_y,ee_z,ee_qx,ee_qy,ee_qz,ee_qw,ee_ref_at_ee_x,ee_ref_at_ee_y,ee_ref_at_ee_z,force_x,force_y,force_z,tracking_error_m,orientation_error_rad,joint_error_rad,publish_ns,measured_at_ns"));
    assert!(lines.iter().all(|l| l.split(',').count() == cols));
    let text = String::from_utf8(states.into_inner()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), fed_s + 1);
    assert_eq!(lines[0], states_header(3));
    let cols = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == cols));
    assert!(lines[1].ends_with(",1,50"), "{}", lines[1]);
}

#[test]
fn the_kept_compressor_writes_what_hdrhistogram_writes_and_reads_back() {
    use hdrhistogram::serialization::{Serializer, V2DeflateSerializer};
    use monitor::hdr::KeptDeflateSerializer;
    let mut kept = KeptDeflateSerializer::default();
    let mut rng = XorShift::from_state(0x9e37_79b9_7f4a_7c15);
    for n in [0usize, 1, 10, 1000, 100_000] {
        let mut h = latency_histogram().unwrap();
        for _ in 0..n {
            let x = rng.next_u64();
            // Spread over 1 ns .. 10 s, as wake-ups with stalls are.
            h.record((1 + (x % 10_000_000_000)) >> (x % 23)).unwrap();
        }
        let (mut a, mut b) = (Vec::new(), Vec::new());
        // Twice through the kept one: its state is reset between histograms.
        kept.serialize(&h, &mut Vec::new()).unwrap();
        kept.serialize(&h, &mut a).unwrap();
        V2DeflateSerializer::new().serialize(&h, &mut b).unwrap();
        assert_eq!(a, b, "{n} values: the encodings differ");
        let back: hdrhistogram::Histogram<u64> = Deserializer::new().deserialize(&mut a.as_slice()).unwrap();
        assert_eq!(back, h, "{n} values: the round trip changed the histogram");
    }
}

/// A section added after the run (a remote monitor's, the launcher's network share) is
/// part of the report: written to both files, and still there when the launcher amends
/// the report afterwards.
#[test]
fn sections_added_after_the_run_survive_a_later_amend() {
    use contract::latency::LatencySummary;
    use monitor::report::{NetworkReport, amend, rewrite};
    let dir = tempfile::tempdir().unwrap();
    let a = fed();
    write_report(dir.path(), &Report::build(&a, &meta()), &a).unwrap();
    let hw = LatencySummary { count: 10, p50_ns: 900_000, p99_ns: 990_000, ..Default::default() };
    let ct = LatencySummary { count: 10, p50_ns: 100_000, ..Default::default() };
    rewrite(dir.path(), |r| {
        r.network = Some(NetworkReport {
            hardware_round_trip: hw,
            controller_turnaround: ct,
            network_share_p50_ns: 800_000,
            clocks: "the clocks".into(),
        })
    })
    .unwrap();
    amend(dir.path(), &["a reason".into()], &[], &[]).unwrap();
    let r = monitor::report::read(dir.path()).unwrap();
    assert_eq!(r.network.as_ref().map(|n| n.network_share_p50_ns), Some(800_000));
    assert!(r.remote.is_none());
    let md = std::fs::read_to_string(dir.path().join("report.md")).unwrap();
    assert!(
        md.contains("## Network (remote hardware side)") && md.contains("the network's share at p50: 800.0 us"),
        "{md}"
    );
    assert!(md.contains("a reason") && !md.contains("## Remote"), "{md}");
}
