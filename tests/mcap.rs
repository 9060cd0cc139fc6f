//! `run.mcap`: a real run's recording read back with the `mcap` crate agrees with the
//! run's CSV files and report, its frames with the FK of the recorded q; a SIGKILLed
//! monitor leaves a file the streaming reader reads up to its last flush; `rtbot export
//! mcap` rebuilds the file of a run folder, and refuses a truncated CSV naming the line.

mod common;
use common::*;
use glam::{DMat3, DQuat, DVec3};
use mcap::read::{MessageStream, Options, Summary};
use monitor::mcap::foxglove::Decode;
use monitor::mcap::foxglove::messages::FrameTransforms;
use robot::{Data, JVec, Pose};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn tmp(tag: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mcap-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// One real 3 s run for the tests of this file (its folder). Its verdict is not the
/// subject (exit 3, a failed verdict, is fine); its files are.
fn the_run() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let _alone = alone();
        let out = tmp("run");
        let o = Command::new(exe())
            .args(["run", "--duration", "3", "--scenario", &tolerant_scenario(), "--no-figures"])
            .args(["--max-miss-fraction", "1", "--view", "none", "--no-rt", "--out"])
            .arg(&out)
            .current_dir(root())
            .output()
            .expect("run rtbot run");
        let finished = o.status.success() || (o.status.code() == Some(3) && out.join("report.json").exists());
        assert!(finished, "run failed ({}): {}", o.status, String::from_utf8_lossy(&o.stderr));
        out
    })
}

/// One message as the test sees it.
struct Msg {
    topic: String,
    schema: (String, String),
    log_time: u64,
    publish_time: u64,
    data: Vec<u8>,
}

/// Every message of `bytes` in file order, and whether the stream ended in an error
/// (a file cut short) rather than at its end.
fn messages(bytes: &[u8]) -> (Vec<Msg>, bool) {
    let stream = MessageStream::new_with_options(bytes, Options::IgnoreEndMagic.into()).expect("an MCAP header");
    let mut out = Vec::new();
    for m in stream {
        let Ok(m) = m else { return (out, true) };
        let schema = m.channel.schema.as_ref().map(|s| (s.name.clone(), s.encoding.clone())).unwrap_or_default();
        out.push(Msg {
            topic: m.channel.topic.clone(),
            schema,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data.into_owned(),
        });
    }
    (out, false)
}

fn by_topic(msgs: &[Msg]) -> BTreeMap<&str, Vec<&Msg>> {
    let mut m: BTreeMap<&str, Vec<&Msg>> = BTreeMap::new();
    for x in msgs {
        m.entry(x.topic.as_str()).or_default().push(x);
    }
    m
}

fn json(m: &Msg) -> Value {
    serde_json::from_slice(&m.data).expect("a JSON message")
}

/// Data rows of a CSV file, as cells.
fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    (head, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

fn col(head: &[String], name: &str) -> usize {
    head.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The `clock` metadata record: (monotonic_ns, unix_ns).
fn clock_metadata(bytes: &[u8]) -> (u64, u64) {
    for r in mcap::read::LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into()).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = r
            && m.name == "clock"
        {
            return (m.metadata["monotonic_ns"].parse().unwrap(), m.metadata["unix_ns"].parse().unwrap());
        }
    }
    panic!("no clock metadata");
}

const SCHEMAS: &[(&str, &str, &str)] = &[
    ("/joint_states", "rtbot.JointStates", "jsonschema"),
    ("/commands", "rtbot.Command", "jsonschema"),
    ("/telemetry", "rtbot.Telemetry", "jsonschema"),
    ("/tip/pose", "foxglove.PoseInFrame", "protobuf"),
    ("/tip/reference", "foxglove.PoseInFrame", "protobuf"),
    ("/contact_force", "foxglove.Vector3", "protobuf"),
    ("/scene", "foxglove.SceneUpdate", "protobuf"),
    ("/tf", "foxglove.FrameTransforms", "protobuf"),
    ("/robot_description", "std_msgs/String", "jsonschema"),
    ("/log/loop", "foxglove.Log", "protobuf"),
];

/// The arm's model.
fn arm() -> robot::Model<3> {
    let path = root().join("config/robots/arm.toml");
    let spec = robot::spec::RobotSpec::parse(&std::fs::read_to_string(&path).unwrap(), "arm.toml").unwrap();
    spec.chain.into_model::<3>().unwrap()
}

/// Compose the transforms of one `/tf` message from `base` to `tool`.
fn tool_pose(tf: &FrameTransforms) -> Pose {
    let mut acc = Pose::IDENTITY;
    let mut frame = "base".to_string();
    for t in &tf.transforms {
        assert_eq!(t.parent_frame_id, frame, "a chain from the base");
        let (r, p) = (t.rotation.unwrap(), t.translation.unwrap());
        let rel = Pose { rot: DMat3::from_quat(DQuat::from_xyzw(r.x, r.y, r.z, r.w)), pos: DVec3::new(p.x, p.y, p.z) };
        acc = acc.mul(&rel);
        frame = t.child_frame_id.clone();
    }
    assert_eq!(frame, "tool");
    acc
}

/// Every `/tf` message against the FK of the q of the `/joint_states` message of the
/// same state (same log time); returns the largest error (m, and matrix entries).
fn frames_against_fk(topics: &BTreeMap<&str, Vec<&Msg>>) -> f64 {
    let model = arm();
    let mut data = Data::new(&model);
    let q_at: BTreeMap<u64, Vec<f64>> = topics["/joint_states"]
        .iter()
        .map(|m| (m.log_time, serde_json::from_value(json(m)["position"].clone()).unwrap()))
        .collect();
    let mut worst: f64 = 0.0;
    for m in &topics["/tf"] {
        let tf = FrameTransforms::decode(m.data.as_slice()).expect("a FrameTransforms");
        let q = &q_at[&m.log_time];
        let fk = robot::kinematics::forward_kinematics(&model, &mut data, &JVec::<3>::from_column_slice(q));
        let got = tool_pose(&tf);
        worst = worst.max((got.pos - fk.pos).length());
        for (a, b) in got.rot.to_cols_array().iter().zip(fk.rot.to_cols_array()) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

#[test]
fn a_runs_mcap_has_every_channel_and_agrees_with_its_csv_files_and_report() {
    let dir = the_run();
    let bytes = std::fs::read(dir.join("run.mcap")).expect("run.mcap in the run folder");
    assert!(Summary::read(&bytes).unwrap().is_some(), "a finished file has its summary");
    let (msgs, cut) = messages(&bytes);
    assert!(!cut, "a finished file reads to its end");
    let topics = by_topic(&msgs);
    for (topic, schema, encoding) in SCHEMAS {
        let Some(v) = topics.get(topic) else { panic!("no messages on {topic}: {:?}", topics.keys()) };
        assert_eq!(v[0].schema, (schema.to_string(), encoding.to_string()), "{topic}");
    }
    assert_eq!(topics["/robot_description"].len(), 1, "published once");
    assert!(
        json(topics["/robot_description"][0])["data"].as_str().unwrap().contains("<robot name=\"seed-elbow-arm\">")
    );

    let (sh, samples) = csv_rows(&dir.join("samples.csv"));
    let (_, states) = csv_rows(&dir.join("states.csv"));
    assert!(samples.len() > 1000 && states.len() > 1000, "a 3 s run at 1 kHz");
    for t in ["/telemetry", "/tip/reference"] {
        assert_eq!(topics[t].len(), samples.len(), "{t}: one per row of samples.csv");
    }
    let ee_x = col(&sh, "ee_x");
    let measured = samples.iter().filter(|r| !r[ee_x].is_empty()).count();
    assert_eq!(topics["/tip/pose"].len(), measured, "/tip/pose: one per row with a measured tip");
    for t in ["/joint_states", "/tf", "/contact_force"] {
        assert_eq!(topics[t].len(), states.len(), "{t}: one per row of states.csv");
    }
    let report = monitor::report::read(dir).expect("report.json");
    assert_eq!(topics["/commands"].len() as u64, report.streams.command.accepted);
    // The same ticks, in the same order, as samples.csv.
    let tick = col(&sh, "tick");
    let ticks: Vec<u64> = topics["/telemetry"].iter().map(|m| json(m)["tick"].as_u64().unwrap()).collect();
    assert_eq!(ticks, samples.iter().map(|r| r[tick].parse::<u64>().unwrap()).collect::<Vec<_>>());
    // Each deadline miss is one log message with its tick.
    let flags = col(&sh, "flags");
    let missed: Vec<u64> = samples
        .iter()
        .filter(|r| r[flags].parse::<u32>().unwrap() & 1 != 0)
        .map(|r| r[tick].parse().unwrap())
        .collect();
    let logs: Vec<String> = topics["/log/loop"]
        .iter()
        .map(|m| monitor::mcap::foxglove::messages::Log::decode(m.data.as_slice()).unwrap().message)
        .filter(|l| l.starts_with("deadline miss"))
        .collect();
    assert_eq!(logs.len(), missed.len(), "{logs:?}");
    for (l, t) in logs.iter().zip(&missed) {
        assert!(l.starts_with(&format!("deadline miss at tick {t} ")), "{l}");
    }
    // Log times: monotonic per channel, the publish time mapped by the metadata's pair.
    for (t, v) in &topics {
        assert!(v.windows(2).all(|w| w[0].log_time <= w[1].log_time), "{t}: log times go back");
        assert!(v.iter().all(|m| m.publish_time == m.log_time), "{t}");
    }
    let (mono, unix) = clock_metadata(&bytes);
    for t in ["/telemetry", "/joint_states", "/commands"] {
        for m in &topics[t] {
            let p = json(m)["publish_ns"].as_u64().unwrap();
            assert_eq!(m.log_time as i128, unix as i128 + p as i128 - mono as i128, "{t}");
        }
    }
    let worst = frames_against_fk(&topics);
    assert!(worst < 1e-9, "frames differ from the FK of the recorded q by {worst:e}");
    layout_reads_what_the_file_has(&topics);
}

/// Every topic and field docs/foxglove-layout.json plots or shows is in the file.
fn layout_reads_what_the_file_has(topics: &BTreeMap<&str, Vec<&Msg>>) {
    let text = std::fs::read_to_string(root().join("docs/foxglove-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).expect("the layout is JSON");
    let panels = layout["configById"].as_object().unwrap();
    let mut plotted = 0;
    for (id, cfg) in panels {
        for p in cfg["paths"].as_array().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            let (topic, field) = path.split_once('.').unwrap();
            let field = field.split('[').next().unwrap();
            let msgs = topics.get(topic).unwrap_or_else(|| panic!("{id} plots {path}: no topic {topic}"));
            if msgs[0].schema.1 == "jsonschema" {
                assert!(json(msgs[0]).get(field).is_some(), "{id} plots {path}: no field {field}");
            }
            plotted += 1;
        }
        if let Some(t) = cfg["topicToRender"].as_str() {
            assert!(["/log/loop", "/log/safety", "/log/operator"].contains(&t), "{id}: {t}");
        }
    }
    assert!(plotted >= 10 && panels.keys().any(|k| k.starts_with("3D!")));
    assert_eq!(layout["configById"]["3D!rtbot"]["layers"]["urdf"]["topic"], "/robot_description");
}

#[test]
fn export_mcap_rebuilds_a_run_folders_file_and_refuses_a_truncated_csv() {
    let run = the_run();
    let dir = tmp("export");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["samples.csv", "states.csv", "report.json", "wake.hlog"] {
        std::fs::copy(run.join(f), dir.join(f)).unwrap();
    }
    let o = Command::new(exe()).args(["export", "mcap"]).arg(&dir).current_dir(root()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let (msgs, cut) = messages(&bytes);
    assert!(!cut);
    let topics = by_topic(&msgs);
    let (live, _) = messages(&std::fs::read(run.join("run.mcap")).unwrap());
    let live = by_topic(&live);
    for t in ["/telemetry", "/joint_states", "/tf", "/tip/pose", "/contact_force", "/robot_description"] {
        assert_eq!(topics.get(t).map_or(0, |v| v.len()), live[t].len(), "{t}");
    }
    assert!(!topics.contains_key("/commands"), "the CSV files hold no commands");
    // The numbers come back bit for bit from the CSV.
    for (a, b) in topics["/telemetry"].iter().zip(&live["/telemetry"]) {
        let (a, b) = (json(a), json(b));
        for k in ["tick", "q", "q_d", "tau", "force", "tracking_error_m", "publish_ns"] {
            assert_eq!(a[k], b[k], "{k}");
        }
    }
    assert!(frames_against_fk(&topics) < 1e-9);
    let again = Command::new(exe()).args(["export", "mcap"]).arg(&dir).output().unwrap();
    assert!(!again.status.success(), "never over an existing file");

    // A samples.csv cut in the middle of a row: an error naming the file and line, no file.
    std::fs::remove_file(dir.join("run.mcap")).unwrap();
    let text = std::fs::read_to_string(dir.join("samples.csv")).unwrap();
    let cut_at = text.len() - text.len() / 3;
    let cut_text = &text[..cut_at];
    let line = cut_text.matches('\n').count() + 1;
    std::fs::write(dir.join("samples.csv"), cut_text).unwrap();
    let o = Command::new(exe()).args(["export", "mcap"]).arg(&dir).current_dir(root()).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains(&format!("samples.csv:{line}:")), "names the line {line}: {err}");
    assert!(!dir.join("run.mcap").exists() && !dir.join("run.mcap.tmp").exists(), "nothing half-done");
}

#[test]
fn a_killed_monitor_leaves_a_file_the_streaming_reader_reads_to_its_last_flush() {
    let _alone = alone();
    let p = prefix("mcapkill");
    let dir = tmp("killed");
    let sc = tolerant_scenario();
    let d = dir.display().to_string();
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let mut mon =
        spawn("monitor", &["--scenario", &sc, "--prefix", &p, "--run-dir", &d, "--view", "none", "--no-lock-memory"]);
    let mut ctl = controller_in(&sc, &p, "20", &[]);
    // Wait for a few seconds of states on disk.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        let rows = std::fs::read_to_string(dir.join("states.csv")).map_or(0, |t| t.lines().count());
        if rows > 2500 {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    mon.signal(libc::SIGKILL);
    let _ = mon.wait_timeout(Duration::from_secs(5));
    ctl.stop(Duration::from_secs(2));
    let bytes = std::fs::read(dir.join("run.mcap")).expect("run.mcap of the killed monitor");
    assert!(Summary::read(&bytes).is_err() || Summary::read(&bytes).unwrap().is_none(), "no summary after a kill");
    let (msgs, _) = messages(&bytes);
    let topics = by_topic(&msgs);
    let (_, states) = csv_rows(&dir.join("states.csv"));
    let n = topics.get("/joint_states").map_or(0, |v| v.len());
    // Both files lose at most what was not flushed yet (250 ms each, plus the recorder's queue).
    assert!(n > 1500, "only {n} joint states read back (states.csv has {})", states.len());
    assert!(n + 2000 >= states.len() && n <= states.len() + 2000, "{n} joint states, {} rows", states.len());
    let seq: Vec<u64> = topics["/joint_states"].iter().map(|m| json(m)["sequence"].as_u64().unwrap()).collect();
    assert!(seq.windows(2).all(|w| w[0] < w[1]), "in order, none twice");
    assert_eq!(topics["/tf"].len(), n, "each state's frames, as far as the file goes");
}
