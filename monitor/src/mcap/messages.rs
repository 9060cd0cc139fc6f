//! The JSON messages of `run.mcap` that no Foxglove well-known schema fits, with their
//! JSON schemas (encoding `jsonschema`): joint states, commands, telemetry and the robot
//! description. Each carries `publish_ns`, the sample's own CLOCK_MONOTONIC publish
//! time, beside the MCAP log time (the wall clock, [`super::clock`]). Pure: samples in,
//! bytes out.

use contract::wire::{CommandSample, StateSample, TelemetryFlags, TelemetrySample, mode, phase};
use serde::Serialize;
use serde_json::{Value, json};

/// Joint states: `rtbot.JointStates`.
pub const TOPIC_JOINT_STATES: &str = "/joint_states";
/// Commands: `rtbot.Command`.
pub const TOPIC_COMMANDS: &str = "/commands";
/// Telemetry of every tick: `rtbot.Telemetry`.
pub const TOPIC_TELEMETRY: &str = "/telemetry";
/// Measured tip pose: `foxglove.PoseInFrame`.
pub const TOPIC_TIP_POSE: &str = "/tip/pose";
/// The tick's reference tip pose: `foxglove.PoseInFrame`.
pub const TOPIC_TIP_REFERENCE: &str = "/tip/reference";
/// Measured contact force at the tip (N, base frame): `foxglove.Vector3`.
pub const TOPIC_CONTACT_FORCE: &str = "/contact_force";
/// The arrow of the contact force at the tip, for the 3-D panel: `foxglove.SceneUpdate`.
pub const TOPIC_SCENE: &str = "/scene";
/// The frame of every link: `foxglove.FrameTransforms`.
pub const TOPIC_TF: &str = "/tf";
/// The URDF text, once: `std_msgs/String` in JSON (`{"data": ...}`), which the 3-D
/// panel's URDF layer reads from a topic.
pub const TOPIC_ROBOT_DESCRIPTION: &str = "/robot_description";
/// Operator requests: `foxglove.Log`.
pub const TOPIC_LOG_OPERATOR: &str = "/log/operator";
/// Safety events of the hardware side (safe stop, fault, rejected commands): `foxglove.Log`.
pub const TOPIC_LOG_SAFETY: &str = "/log/safety";
/// Events of the control loop (each deadline miss with its tick, hardware lost and
/// back, the run's end): `foxglove.Log`.
pub const TOPIC_LOG_LOOP: &str = "/log/loop";

/// One JSON schema document.
fn schema(title: &str, description: &str, properties: Value) -> Vec<u8> {
    let doc = json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
    });
    serde_json::to_vec(&doc).unwrap_or_default()
}

fn num(d: &str) -> Value {
    json!({"type": "number", "description": d})
}

fn int(d: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": d})
}

fn nums(d: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "description": d})
}

fn nums_or_null(d: &str) -> Value {
    json!({"type": ["array", "null"], "items": {"type": "number"}, "description": d})
}

fn text(d: &str) -> Value {
    json!({"type": "string", "description": d})
}

/// The JSON schema of `rtbot.JointStates`.
pub fn joint_states_schema() -> Vec<u8> {
    let p = json!({
        "publish_ns": int("publish time of the state sample (ns, CLOCK_MONOTONIC)"),
        "measured_at_ns": int("instant the measurement describes (ns, CLOCK_MONOTONIC)"),
        "sequence": int("the hardware's sample counter"),
        "tick": int("tick of the last applied command"),
        "status": int("Status bits (docs/contract.md)"),
        "status_names": text("names of the status bits set, comma-separated"),
        "name": {"type": "array", "items": {"type": "string"}, "description": "joint names"},
        "position": nums("measured q (rad or m)"),
        "velocity": nums("measured qd (rad/s or m/s)"),
        "effort": nums("torque applied in the last period (N m or N)"),
        "wrench": nums("measured wrench the tip exerts (N, N m; base frame)"),
    });
    schema("rtbot.JointStates", "The hardware's measured joint state, one per state sample", p)
}

/// The JSON schema of `rtbot.Command`.
pub fn command_schema() -> Vec<u8> {
    let p = json!({
        "publish_ns": int("publish time of the command (ns, CLOCK_MONOTONIC)"),
        "sequence": int("the controller's command counter"),
        "tick": int("controller tick"),
        "mode": int("control mode (docs/contract.md)"),
        "mode_name": text("HOLD, TORQUE, IMPEDANCE or POSITION"),
        "flags": int("CommandFlags bits"),
        "q_d": nums("desired q (rad)"),
        "qd_d": nums("desired qd (rad/s)"),
        "qdd_d": nums("desired qdd (rad/s^2)"),
        "tau_ff": nums("feed-forward torque as sent (N m; in impedance mode the law's torque at the answered state less the joint PD there, docs/contract.md)"),
        "tau_fb": nums("the law's feedback torque on the measured state (N m)"),
    });
    schema("rtbot.Command", "The controller's command, one per tick", p)
}

/// The JSON schema of `rtbot.Telemetry`.
pub fn telemetry_schema() -> Vec<u8> {
    let p = json!({
        "publish_ns": int("publish time of the telemetry sample (ns, CLOCK_MONOTONIC)"),
        "tick": int("controller tick"),
        "t_s": num("run time of the tick's wake-up (s)"),
        "t_traj_s": num("trajectory time (s)"),
        "phase": int("controller phase"),
        "phase_name": text("WAITING, APPROACH, RUNNING, HOLDING or FINISHED"),
        "flags": int("TelemetryFlags bits"),
        "flag_names": text("names of the flags set, comma-separated"),
        "deadline_miss": {"type": "boolean", "description": "this tick's command was late"},
        "wake_latency_ns": int("wake minus scheduled release (ns)"),
        "compute_ns": int("tick compute (ns)"),
        "state_age_ns": int("age of the state used at wake-up (ns)"),
        "round_trip_ns": int("state publish to command publish (ns)"),
        "command_delivery_ns": int("command publish to the hardware's receipt (ns; 0 unknown)"),
        "overruns_total": int("releases skipped so far"),
        "deadline_misses_total": int("deadline misses so far"),
        "q_d": nums("desired q (rad)"),
        "q": nums_or_null("measured q used by the tick (rad); null without a fresh state (HARDWARE_LOST)"),
        "tau": nums_or_null("commanded total torque (N m); null without a fresh state (the controller sent HOLD)"),
        "tracking_error_m": {"type": ["number", "null"], "description": "|reference - tip| at the measurement (m); null when unknown"},
        "orientation_error_rad": {"type": ["number", "null"], "description": "as above, orientation (rad)"},
        "joint_error_rad": {"type": ["number", "null"], "description": "largest |q_d - q| (rad)"},
        "force": nums_or_null("measured tip force (N); null without a fresh state"),
    });
    schema("rtbot.Telemetry", "What the control loop did at each tick", p)
}

/// The JSON schema of the robot description (`std_msgs/String`).
pub fn robot_description_schema() -> Vec<u8> {
    schema("std_msgs/String", "The robot's URDF", json!({"data": text("URDF XML")}))
}

#[derive(Serialize)]
struct JointStatesMsg<'a> {
    publish_ns: u64,
    measured_at_ns: u64,
    sequence: u64,
    tick: u64,
    status: u32,
    status_names: String,
    name: &'a [String],
    position: &'a [f64],
    velocity: &'a [f64],
    effort: &'a [f64],
    wrench: &'a [f64; 6],
}

/// `rtbot.JointStates` of a state sample with `names.len()` joints, into `out`.
pub fn joint_states(s: &StateSample, names: &[String], out: &mut Vec<u8>) {
    let n = names.len().min(contract::wire::MAX_JOINTS);
    let m = JointStatesMsg {
        publish_ns: s.header.publish_time_ns,
        measured_at_ns: s.measured_at_ns,
        sequence: s.header.sequence,
        tick: s.header.tick,
        status: s.status.bits(),
        status_names: s.status.names(),
        name: names,
        position: &s.q[..n],
        velocity: &s.qd[..n],
        effort: &s.tau_applied[..n],
        wrench: &s.wrench,
    };
    write(out, &m);
}

#[derive(Serialize)]
struct CommandMsg<'a> {
    publish_ns: u64,
    sequence: u64,
    tick: u64,
    mode: u32,
    mode_name: &'static str,
    flags: u32,
    q_d: &'a [f64],
    qd_d: &'a [f64],
    qdd_d: &'a [f64],
    tau_ff: &'a [f64],
    tau_fb: &'a [f64],
}

/// `rtbot.Command` of a command sample for `n` joints, into `out`.
pub fn command(s: &CommandSample, n: usize, out: &mut Vec<u8>) {
    let n = n.min(contract::wire::MAX_JOINTS);
    let m = CommandMsg {
        publish_ns: s.header.publish_time_ns,
        sequence: s.header.sequence,
        tick: s.header.tick,
        mode: s.mode,
        mode_name: mode::name(s.mode),
        flags: s.flags.bits(),
        q_d: &s.q_d[..n],
        qd_d: &s.qd_d[..n],
        qdd_d: &s.qdd_d[..n],
        tau_ff: &s.tau_ff[..n],
        tau_fb: &s.tau_fb[..n],
    };
    write(out, &m);
}

#[derive(Serialize)]
struct TelemetryMsg<'a> {
    publish_ns: u64,
    tick: u64,
    t_s: f64,
    t_traj_s: f64,
    phase: u32,
    phase_name: &'static str,
    flags: u32,
    flag_names: String,
    deadline_miss: bool,
    wake_latency_ns: u64,
    compute_ns: u64,
    state_age_ns: u64,
    round_trip_ns: u64,
    command_delivery_ns: u64,
    overruns_total: u64,
    deadline_misses_total: u64,
    q_d: &'a [f64],
    q: Option<&'a [f64]>,
    tau: Option<&'a [f64]>,
    tracking_error_m: Option<f64>,
    orientation_error_rad: Option<f64>,
    joint_error_rad: Option<f64>,
    force: Option<&'a [f64; 3]>,
}

/// `rtbot.Telemetry` of a telemetry sample for `n` joints, into `out`. A tick without a
/// fresh state (`HARDWARE_LOST`) measured nothing: `q`, `tau`, `force` and the errors
/// are null.
pub fn telemetry(s: &TelemetrySample, n: usize, out: &mut Vec<u8>) {
    let n = n.min(contract::wire::MAX_JOINTS);
    let measured = !s.flags.contains(TelemetryFlags::HARDWARE_LOST);
    let known = measured && !s.flags.contains(TelemetryFlags::TRACKING_UNKNOWN);
    let m = TelemetryMsg {
        publish_ns: s.header.publish_time_ns,
        tick: s.header.tick,
        t_s: s.t_s,
        t_traj_s: s.t_traj_s,
        phase: s.phase,
        phase_name: phase::name(s.phase),
        flags: s.flags.bits(),
        flag_names: s.flags.names(),
        deadline_miss: s.flags.contains(TelemetryFlags::DEADLINE_MISS),
        wake_latency_ns: s.wake_latency_ns,
        compute_ns: s.compute_ns,
        state_age_ns: s.state_age_ns,
        round_trip_ns: s.round_trip_ns,
        command_delivery_ns: s.command_delivery_ns,
        overruns_total: s.overruns_total,
        deadline_misses_total: s.deadline_misses_total,
        q_d: &s.q_d[..n],
        q: measured.then_some(&s.q[..n]),
        tau: measured.then_some(&s.tau[..n]),
        tracking_error_m: known.then_some(s.tracking_error_m),
        orientation_error_rad: known.then_some(s.orientation_error_rad),
        joint_error_rad: known.then_some(s.joint_error_rad),
        force: measured.then_some(&s.force),
    };
    write(out, &m);
}

/// The robot description message: `{"data": urdf}`.
pub fn robot_description(urdf: &str) -> Vec<u8> {
    serde_json::to_vec(&json!({ "data": urdf })).unwrap_or_default()
}

fn write(out: &mut Vec<u8>, m: &impl Serialize) {
    out.clear();
    // Writing into a Vec fails only on a serializer error, which these plain structs
    // (numbers, strings, slices) cannot produce.
    let _ = serde_json::to_writer(&mut *out, m);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_reads_back_with_its_numbers_bit_for_bit() {
        let mut s = StateSample::default();
        s.header.publish_time_ns = 123_456_789;
        s.header.sequence = 7;
        s.q[..3].copy_from_slice(&[0.1, -2.5e-17, std::f64::consts::PI]);
        s.qd[1] = 1.0 / 3.0;
        let names: Vec<String> = ["q1", "q2", "q3"].map(String::from).to_vec();
        let mut out = Vec::new();
        joint_states(&s, &names, &mut out);
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["publish_ns"], 123_456_789);
        assert_eq!(v["sequence"], 7);
        let q: Vec<f64> = serde_json::from_value(v["position"].clone()).unwrap();
        assert_eq!(
            q.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            s.q[..3].iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert_eq!(v["velocity"][1].as_f64().unwrap().to_bits(), (1.0f64 / 3.0).to_bits());
        assert_eq!(v["name"][2], "q3");
    }

    #[test]
    fn unknown_tracking_is_null_and_every_field_has_a_schema_entry() {
        let t = TelemetrySample {
            flags: TelemetryFlags::TRACKING_UNKNOWN | TelemetryFlags::DEADLINE_MISS,
            tracking_error_m: 0.0,
            ..Default::default()
        };
        let mut out = Vec::new();
        telemetry(&t, 3, &mut out);
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert!(v["tracking_error_m"].is_null());
        assert_eq!(v["deadline_miss"], true);
        assert_eq!(v["q"].as_array().map(Vec::len), Some(3), "measured, the errors unknown");
        let lost = TelemetrySample { flags: t.flags | TelemetryFlags::HARDWARE_LOST, ..t };
        let mut lost_out = Vec::new();
        telemetry(&lost, 3, &mut lost_out);
        let l: Value = serde_json::from_slice(&lost_out).unwrap();
        assert!(["q", "tau", "force", "tracking_error_m"].iter().all(|k| l[k].is_null()), "{l}");
        assert_eq!(l["q_d"].as_array().map(Vec::len), Some(3), "the reference is kept");
        let schema: Value = serde_json::from_slice(&telemetry_schema()).unwrap();
        for key in v.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "`{key}` is not in the schema");
        }
        let c = CommandSample::default();
        command(&c, 3, &mut out);
        let v: Value = serde_json::from_slice(&out).unwrap();
        let schema: Value = serde_json::from_slice(&command_schema()).unwrap();
        for key in v.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "`{key}` is not in the command schema");
        }
        joint_states(&StateSample::default(), &["a".to_string()], &mut out);
        let v: Value = serde_json::from_slice(&out).unwrap();
        let schema: Value = serde_json::from_slice(&joint_states_schema()).unwrap();
        for key in v.as_object().unwrap().keys() {
            assert!(schema["properties"].get(key).is_some(), "`{key}` is not in the joint-state schema");
        }
    }
}
