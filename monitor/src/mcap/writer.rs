//! The recorder that runs in its own thread: it turns samples into the messages of
//! `run.mcap` (and of the live server, which shares its foxglove context), stamps each
//! with the log time of [`ClockMap`], derives the log messages (deadline misses, safety
//! events), and finishes an MCAP chunk every [`FLUSH_NS`] so that a killed monitor
//! leaves a file readable up to its last flush.

use super::clock::ClockMap;
use super::frames::{Frames, timestamp, vector};
use super::messages::{self as m};
use super::scene::scene;
use contract::wire::{
    CommandSample, OperatorSample, StateSample, Status, TelemetryFlags, TelemetrySample, operator_request, stop_cause,
};
use foxglove::messages::{FrameTransforms, Log, Pose as FgPose, PoseInFrame, Quaternion, SceneUpdate, Vector3};
use foxglove::{Channel, Context, McapWriteOptions, McapWriterHandle, RawChannel, Schema};
use glam::DVec3;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

/// An MCAP chunk is finished and the file flushed at least this often (ns).
pub const FLUSH_NS: u64 = 250_000_000;
/// The 3-D scene (arm line, force arrow) is written at most this often (ns): 50 Hz.
pub const SCENE_PERIOD_NS: u64 = 20_000_000;

/// One thing to record.
pub enum Event {
    /// An accepted telemetry sample.
    Telemetry(TelemetrySample),
    /// An accepted state sample.
    State(StateSample),
    /// An accepted command sample.
    Command(CommandSample),
    /// An operator request, with its sender (`node (pid N)`) and whether it was valid.
    Operator(OperatorSample, String, bool),
}

/// The channels of one context.
struct Channels {
    joint_states: Arc<RawChannel>,
    commands: Arc<RawChannel>,
    telemetry: Arc<RawChannel>,
    robot_description: Arc<RawChannel>,
    tip_pose: Channel<PoseInFrame>,
    tip_reference: Channel<PoseInFrame>,
    contact_force: Channel<Vector3>,
    scene: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    log_operator: Channel<Log>,
    log_safety: Channel<Log>,
    log_loop: Channel<Log>,
}

fn json_channel(ctx: &Arc<Context>, topic: &str, name: &str, schema: Vec<u8>) -> Result<Arc<RawChannel>, String> {
    ctx.channel_builder(topic)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema))
        .build_raw()
        .map_err(|e| format!("cannot make channel {topic}: {e}"))
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Channels, String> {
        Ok(Channels {
            joint_states: json_channel(ctx, m::TOPIC_JOINT_STATES, "rtbot.JointStates", m::joint_states_schema())?,
            commands: json_channel(ctx, m::TOPIC_COMMANDS, "rtbot.Command", m::command_schema())?,
            telemetry: json_channel(ctx, m::TOPIC_TELEMETRY, "rtbot.Telemetry", m::telemetry_schema())?,
            robot_description: json_channel(
                ctx,
                m::TOPIC_ROBOT_DESCRIPTION,
                "std_msgs/String",
                m::robot_description_schema(),
            )?,
            tip_pose: ctx.channel_builder(m::TOPIC_TIP_POSE).build(),
            tip_reference: ctx.channel_builder(m::TOPIC_TIP_REFERENCE).build(),
            contact_force: ctx.channel_builder(m::TOPIC_CONTACT_FORCE).build(),
            scene: ctx.channel_builder(m::TOPIC_SCENE).build(),
            tf: ctx.channel_builder(m::TOPIC_TF).build(),
            log_operator: ctx.channel_builder(m::TOPIC_LOG_OPERATOR).build(),
            log_safety: ctx.channel_builder(m::TOPIC_LOG_SAFETY).build(),
            log_loop: ctx.channel_builder(m::TOPIC_LOG_LOOP).build(),
        })
    }
}

/// What the recorder needs to start.
#[derive(Clone)]
pub struct Setup {
    /// The robot's frames and FK.
    pub frames: Frames,
    /// The URDF text (or why there is none).
    pub description: Result<String, String>,
    /// The clock mapping.
    pub clock: ClockMap,
    /// Metadata record `run` (scenario, prefix, robot, rate...).
    pub run: BTreeMap<String, String>,
}

/// The recorder: a foxglove context with its channels, the MCAP file and (when live)
/// the WebSocket server as its sinks.
pub struct Recorder {
    ctx: Arc<Context>,
    ch: Channels,
    mcap: Option<McapWriterHandle<BufWriter<File>>>,
    frames: Frames,
    clock: ClockMap,
    description: Option<Arc<Vec<u8>>>,
    buf: Vec<u8>,
    n: usize,
    last_status: Option<Status>,
    last_rejected: u64,
    last_flags: TelemetryFlags,
    next_scene_ns: u64,
    /// Messages written, per topic.
    pub counts: BTreeMap<&'static str, u64>,
}

/// The MCAP options: zstd chunks of at most 4 MiB (a flush finishes one earlier).
pub fn write_options() -> McapWriteOptions {
    McapWriteOptions::default().chunk_size(Some(4 << 20)).compression(Some(foxglove::McapCompression::Zstd))
}

impl Recorder {
    /// A recorder writing `path` (a new file; none when `None`), with the metadata
    /// records `clock` and `run` and the robot description written first.
    pub fn open(path: Option<&Path>, setup: Setup) -> Result<Recorder, String> {
        let ctx = Context::new();
        let mcap = match path {
            Some(p) => {
                let h = ctx
                    .mcap_writer_with_options(write_options())
                    .create_new_buffered_file(p)
                    .map_err(|e| format!("cannot create {}: {e}", p.display()))?;
                let meta = |name: &str, map| h.write_metadata(name, map).map_err(|e| format!("{}: {e}", p.display()));
                meta("clock", setup.clock.metadata())?;
                meta("run", setup.run)?;
                Some(h)
            }
            None => None,
        };
        let ch = Channels::new(&ctx)?;
        let n = setup.frames.joints.len();
        let mut r = Recorder {
            ctx,
            ch,
            mcap,
            frames: setup.frames,
            clock: setup.clock,
            description: setup.description.ok().map(|d| Arc::new(m::robot_description(&d))),
            buf: Vec::with_capacity(4096),
            n,
            last_status: None,
            last_rejected: 0,
            last_flags: TelemetryFlags::empty(),
            next_scene_ns: 0,
            counts: BTreeMap::new(),
        };
        if let Some(d) = r.description.clone() {
            r.ch.robot_description.log_with_meta(&d, foxglove::PartialMetadata::with_log_time(r.clock.unix_ns));
            r.count(m::TOPIC_ROBOT_DESCRIPTION);
        }
        Ok(r)
    }

    /// The foxglove context (for the live server).
    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// The robot description channel and its message (for a client that subscribes late).
    pub fn description(&self) -> Option<(Arc<RawChannel>, Arc<Vec<u8>>)> {
        self.description.clone().map(|d| (self.ch.robot_description.clone(), d))
    }

    fn count(&mut self, topic: &'static str) {
        *self.counts.entry(topic).or_default() += 1;
    }

    /// Record one event.
    pub fn handle(&mut self, ev: &Event) {
        match ev {
            Event::Telemetry(t) => self.telemetry(t),
            Event::State(s) => self.state(s),
            Event::Command(c) => {
                let t = self.clock.to_unix_ns(c.header.publish_time_ns);
                m::command(c, self.n, &mut self.buf);
                self.ch.commands.log_with_meta(&self.buf, foxglove::PartialMetadata::with_log_time(t));
                self.count(m::TOPIC_COMMANDS);
            }
            Event::Operator(o, who, valid) => {
                let t = self.clock.to_unix_ns(o.header.publish_time_ns);
                let req = operator_request::name(o.request);
                let text = format!("operator request `{req}` from {who}{}", if *valid { "" } else { " (invalid)" });
                let level = if *valid { LogLevel::Info } else { LogLevel::Warning };
                self.log(Which::Operator, level, "operator", text, t);
            }
        }
    }

    fn telemetry(&mut self, s: &TelemetrySample) {
        let t = self.clock.to_unix_ns(s.header.publish_time_ns);
        if s.flags.contains(TelemetryFlags::FINAL) {
            let cause = stop_cause::name(s.stop_cause);
            self.log(Which::Loop, LogLevel::Info, "controller", format!("the run ended: {cause}"), t);
            return;
        }
        m::telemetry(s, self.n, &mut self.buf);
        self.ch.telemetry.log_with_meta(&self.buf, foxglove::PartialMetadata::with_log_time(t));
        self.count(m::TOPIC_TELEMETRY);
        let root = self.frames.root.clone();
        let pose = |p: [f64; 3], q: [f64; 4]| PoseInFrame {
            timestamp: Some(timestamp(t)),
            frame_id: root.clone(),
            pose: Some(FgPose {
                position: Some(vector(p)),
                orientation: Some(Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] }),
            }),
        };
        // A tick without a fresh state measured no tip: no pose (its 0 is not one).
        if !s.flags.contains(TelemetryFlags::HARDWARE_LOST) {
            self.ch.tip_pose.log_with_time(&pose(s.ee, s.ee_quat), t);
            self.count(m::TOPIC_TIP_POSE);
        }
        self.ch.tip_reference.log_with_time(&pose(s.ee_ref, s.ee_ref_quat), t);
        self.count(m::TOPIC_TIP_REFERENCE);
        self.loop_events(s, t);
    }

    /// Each deadline miss with its tick; hardware lost and back.
    fn loop_events(&mut self, s: &TelemetrySample, t: u64) {
        if s.flags.contains(TelemetryFlags::DEADLINE_MISS) {
            let text = format!(
                "deadline miss at tick {} (t = {:.3} s, wake latency {:.1} us, compute {:.1} us)",
                s.header.tick,
                s.t_s,
                s.wake_latency_ns as f64 * 1e-3,
                s.compute_ns as f64 * 1e-3
            );
            self.log(Which::Loop, LogLevel::Warning, "deadline", text, t);
        }
        let lost = TelemetryFlags::HARDWARE_LOST;
        if s.flags.contains(lost) != self.last_flags.contains(lost) {
            let text = if s.flags.contains(lost) {
                format!("no fresh state from the hardware at tick {}: the controller holds", s.header.tick)
            } else {
                format!("states from the hardware again at tick {}", s.header.tick)
            };
            self.log(Which::Loop, LogLevel::Warning, "controller", text, t);
        }
        self.last_flags = s.flags;
    }

    fn state(&mut self, s: &StateSample) {
        let t = self.clock.to_unix_ns(s.header.publish_time_ns);
        let n = self.n.min(contract::wire::MAX_JOINTS);
        m::joint_states(s, &self.frames.joints, &mut self.buf);
        self.ch.joint_states.log_with_meta(&self.buf, foxglove::PartialMetadata::with_log_time(t));
        let tf = self.frames.transforms(&s.q[..n], t);
        self.ch.tf.log_with_time(&tf, t);
        self.ch.contact_force.log_with_time(&vector([s.wrench[0], s.wrench[1], s.wrench[2]]), t);
        for topic in [m::TOPIC_JOINT_STATES, m::TOPIC_TF, m::TOPIC_CONTACT_FORCE] {
            self.count(topic);
        }
        if s.header.publish_time_ns >= self.next_scene_ns {
            self.next_scene_ns = s.header.publish_time_ns + SCENE_PERIOD_NS;
            let (bodies, tool) = self.frames.poses(&s.q[..n]);
            let f = DVec3::new(s.wrench[0], s.wrench[1], s.wrench[2]);
            self.ch.scene.log_with_time(&scene(&self.frames.root, &bodies, &tool, f, t), t);
            self.count(m::TOPIC_SCENE);
        }
        self.safety_events(s, t);
    }

    /// Safe stop entered and left, faults, rejected commands.
    fn safety_events(&mut self, s: &StateSample, t: u64) {
        let prev = self.last_status.unwrap_or(Status::empty());
        let (now, was) = (s.status.contains(Status::SAFE_STOP), prev.contains(Status::SAFE_STOP));
        if now && !was {
            let why = if s.status.contains(Status::FAULT) {
                "a hardware fault"
            } else if s.status.contains(Status::WATCHDOG) {
                "the command watchdog"
            } else {
                "a request"
            };
            let text = format!("safe stop ({why}); status {}", s.status.names());
            self.log(Which::Safety, LogLevel::Error, "hardware", text, t);
        } else if was && !now {
            self.log(Which::Safety, LogLevel::Info, "hardware", "left the safe stop".into(), t);
        }
        if s.rejected_commands > self.last_rejected && self.last_status.is_some() {
            let text = format!(
                "{} command(s) rejected (total {})",
                s.rejected_commands - self.last_rejected,
                s.rejected_commands
            );
            self.log(Which::Safety, LogLevel::Warning, "hardware", text, t);
        }
        self.last_rejected = s.rejected_commands;
        self.last_status = Some(s.status);
    }

    fn log(&mut self, which: Which, level: LogLevel, name: &str, message: String, t: u64) {
        let msg = Log {
            timestamp: Some(timestamp(t)),
            level: level as i32,
            message,
            name: name.into(),
            file: String::new(),
            line: 0,
        };
        let (ch, topic) = match which {
            Which::Operator => (&self.ch.log_operator, m::TOPIC_LOG_OPERATOR),
            Which::Safety => (&self.ch.log_safety, m::TOPIC_LOG_SAFETY),
            Which::Loop => (&self.ch.log_loop, m::TOPIC_LOG_LOOP),
        };
        ch.log_with_time(&msg, t);
        self.count(topic);
    }

    /// Finish the current chunk and flush the file.
    pub fn flush(&mut self) -> Result<(), String> {
        match &self.mcap {
            Some(h) => h.flush().map_err(|e| e.to_string()),
            None => Ok(()),
        }
    }

    /// Stop writing the file (after a failure); the live server goes on.
    pub fn drop_file(&mut self) {
        self.mcap = None;
    }

    /// Write the summary and close the file.
    pub fn close(mut self) -> Result<(), String> {
        match self.mcap.take() {
            Some(h) => {
                let w = h.close().map_err(|e| e.to_string())?;
                let f = w.into_inner().map_err(|e| e.into_error().to_string())?;
                f.sync_all().map_err(|e| e.to_string())
            }
            None => Ok(()),
        }
    }
}

use foxglove::messages::log::Level as LogLevel;

#[derive(Clone, Copy)]
enum Which {
    Operator,
    Safety,
    Loop,
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot::spec::RobotSpec;

    fn recorder() -> Recorder {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml");
        let spec = RobotSpec::parse(&std::fs::read_to_string(path).unwrap(), path).unwrap();
        let frames = Frames::new(&spec).unwrap();
        let setup = Setup { frames, description: Err("none".into()), clock: ClockMap::now(), run: BTreeMap::new() };
        Recorder::open(None, setup).unwrap()
    }

    #[test]
    fn a_tick_without_a_state_has_no_tip_pose_but_its_reference_and_telemetry() {
        let mut r = recorder();
        let mut t = TelemetrySample::default();
        for tick in 0..5 {
            t.header.tick = tick;
            t.flags.set(TelemetryFlags::HARDWARE_LOST, tick >= 2);
            r.handle(&Event::Telemetry(t));
        }
        let count = |topic| r.counts.get(topic).copied().unwrap_or(0);
        assert_eq!((count(m::TOPIC_TIP_POSE), count(m::TOPIC_TIP_REFERENCE), count(m::TOPIC_TELEMETRY)), (2, 5, 5));
    }
}
