//! The pure aggregation of a run: every received sample goes through
//! [`Aggregator::on_telemetry`], [`Aggregator::on_state`] or [`Aggregator::on_command`],
//! which validate it, account for its sequence number and fold it into histograms and
//! statistics. No I/O, no clocks: the same samples always give the same result.

use crate::check::SampleCheck;
use contract::ownership::Owner;
use contract::wire::{
    CommandSample, Header, MAGIC, ProcessInfo, Reject, SequenceTracker, StateSample, Status, TelemetryFlags,
    TelemetrySample, kind, phase,
};
use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Highest latency the histograms resolve (ns): 100 s. Larger values are recorded as this.
pub const LATENCY_HIGH_NS: u64 = contract::latency::HIGH_NS;
/// Significant decimal digits of the latency histograms (0.1 % resolution).
pub const LATENCY_SIGFIG: u8 = contract::latency::SIGFIG;
pub use contract::latency::LatencySummary;
/// Deadline misses kept with their tick and time; all are counted.
pub const DEADLINE_MISS_KEEP: usize = 1000;
/// The newest deadline misses kept for the live view (a ring: the oldest drops out).
pub const NEWEST_MISSES_KEEP: usize = 32;
/// Rejected samples kept with their reason text; all are counted.
pub const REJECT_NOTES_KEEP: usize = 20;

/// The latencies the monitor measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LatencyKind {
    /// Wake-up latency: actual minus scheduled release (telemetry `wake_latency_ns`).
    Wake,
    /// Tick compute time (telemetry `compute_ns`).
    Compute,
    /// Command publish to the hardware's receipt (from states: `command_receive_ns -
    /// command_publish_ns`, once per new `command_sequence`).
    CommandDelivery,
    /// State publish to the publish of the command that answers it (telemetry `round_trip_ns`).
    RoundTrip,
    /// Age of the state the tick used, at wake-up (telemetry `state_age_ns`).
    StateAge,
}

impl LatencyKind {
    /// Every kind, in report order.
    pub const ALL: [LatencyKind; 5] = [
        LatencyKind::Wake,
        LatencyKind::Compute,
        LatencyKind::CommandDelivery,
        LatencyKind::RoundTrip,
        LatencyKind::StateAge,
    ];

    /// The key in `report.json` and the stem of the `.hlog` / `.hgrm` files.
    pub fn name(self) -> &'static str {
        match self {
            LatencyKind::Wake => "wake",
            LatencyKind::Compute => "compute",
            LatencyKind::CommandDelivery => "command_delivery",
            LatencyKind::RoundTrip => "round_trip",
            LatencyKind::StateAge => "state_age",
        }
    }

    /// One line saying what is measured.
    pub fn description(self) -> &'static str {
        match self {
            LatencyKind::Wake => "wake-up latency: actual minus scheduled release",
            LatencyKind::Compute => "tick compute time",
            LatencyKind::CommandDelivery => "command publish to the hardware's receipt (one-way IPC)",
            LatencyKind::RoundTrip => "state publish to the publish of the command answering it",
            LatencyKind::StateAge => "age of the state used by the tick, at wake-up",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// A new latency histogram: 1 ns to [`LATENCY_HIGH_NS`], [`LATENCY_SIGFIG`] digits.
pub fn latency_histogram() -> Result<Histogram<u64>, hdrhistogram::CreationError> {
    contract::latency::histogram()
}

/// The sample streams the monitor subscribes to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StreamKind {
    /// Controller telemetry.
    Telemetry,
    /// Hardware states.
    State,
    /// Controller commands.
    Command,
}

impl StreamKind {
    /// The sample kind the stream carries (`header.kind`).
    pub fn kind(self) -> u16 {
        match self {
            StreamKind::Telemetry => kind::TELEMETRY,
            StreamKind::State => kind::STATE,
            StreamKind::Command => kind::COMMAND,
        }
    }

    /// Name in reports.
    pub fn name(self) -> &'static str {
        match self {
            StreamKind::Telemetry => "telemetry",
            StreamKind::State => "state",
            StreamKind::Command => "command",
        }
    }
}

/// Counters of one stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamCounts {
    /// Samples received.
    pub received: u64,
    /// Samples that passed validation and were aggregated.
    pub accepted: u64,
    /// Samples that failed validation (counted, not used).
    pub rejected: u64,
    /// Samples missed by the monitor: gaps in a sender's sequence numbers that no
    /// received sample (rejected ones included) fills: samples that never arrived.
    pub missed: u64,
    /// Samples a sender published before the monitor first heard from it (its first
    /// sequence number minus 1): the monitor started late or the peer restarted.
    pub missed_before_attach: u64,
    /// Samples that came out of order or twice.
    pub out_of_order: u64,
    /// Senders seen (a restarted peer is a new sender).
    pub senders: u64,
    /// Samples of a second publisher while the stream's one publisher was alive
    /// (refused: a second controller or hardware side).
    #[serde(default)]
    pub second_publisher: u64,
    /// Publishers that owned the stream in turn: 1, plus one per take-over by a
    /// restarted controller or hardware side.
    #[serde(default)]
    pub owners: u64,
}

/// Senders tracked at once per stream (more are evicted oldest first; their counts stay).
const MAX_SENDERS: usize = 64;

/// One stream's counters, with a [`SequenceTracker`] per sender, so that samples of
/// another sender (a restarted peer, a stray or faulty publisher) never disturb the
/// continuity accounting of the others.
#[derive(Clone, Debug)]
struct Stream {
    trackers: Vec<(u128, SequenceTracker)>,
    /// Per publisher: samples refused unread (bad magic, another kind) since its last
    /// sequence number; they arrived, so they close as much of its next gap.
    unread: Vec<(u128, u64)>,
    counts: StreamCounts,
    /// The one publisher the stream has at a time ([`contract::ownership`]).
    owner: Owner,
}

impl Default for Stream {
    fn default() -> Self {
        Stream {
            trackers: Vec::new(),
            unread: Vec::new(),
            counts: StreamCounts::default(),
            owner: Owner::new(OWNER_TAKEOVER_NS),
        }
    }
}

/// A publisher silent for this long may be replaced by another on its stream; another
/// one within it is a second controller or hardware side, refused (ns). This is the
/// fallback: the monitor's node looks the owner up in iceoryx2 when another publisher's
/// sample comes, and a dead owner is taken over at once ([`Aggregator::owner_gone`]),
/// however fast its successor started.
pub const OWNER_TAKEOVER_NS: u64 = 100_000_000;

impl Stream {
    /// Account for the sequence number of a sample of `origin` (an iceoryx2 publisher):
    /// one tracker per publisher and payload `sender_id` (a publisher that changes its
    /// sender id is a sender of its own).
    fn observe(&mut self, origin: u128, h: &Header) {
        let unread = self.take_unread(origin);
        let same = |(o, t): &(u128, SequenceTracker)| *o == origin && t.senders > 0 && t.sender_id == h.sender_id;
        let i = match self.trackers.iter().position(same) {
            Some(i) => i,
            None => {
                if self.trackers.len() >= MAX_SENDERS {
                    self.trackers.remove(0);
                }
                self.counts.senders += 1;
                let before = h.sequence.saturating_sub(1).saturating_sub(unread);
                self.counts.missed_before_attach = self.counts.missed_before_attach.saturating_add(before);
                self.trackers.push((origin, SequenceTracker::default()));
                self.trackers.len() - 1
            }
        };
        let t = &mut self.trackers[i].1;
        let out_of_order = t.out_of_order;
        let gap = t.observe(h).saturating_sub(unread);
        // The gaps are summed here, saturating: the tracker's own sum is kept at 0 so
        // that absurd sequence numbers from a faulty peer cannot overflow it.
        t.missed = 0;
        self.counts.missed = self.counts.missed.saturating_add(gap);
        self.counts.out_of_order += t.out_of_order - out_of_order;
    }

    /// A sample of `origin` arrived whose header is not read (bad magic, another kind).
    fn arrived_unread(&mut self, origin: u128) {
        match self.unread.iter_mut().find(|(o, _)| *o == origin) {
            Some((_, n)) => *n = n.saturating_add(1),
            None => {
                if self.unread.len() >= MAX_SENDERS {
                    self.unread.remove(0);
                }
                self.unread.push((origin, 1));
            }
        }
    }

    fn take_unread(&mut self, origin: u128) -> u64 {
        let i = self.unread.iter().position(|(o, _)| *o == origin);
        i.map_or(0, |i| self.unread.swap_remove(i).1)
    }
}

/// A running total reported by each peer (it restarts from 0 when the peer restarts):
/// the newest value per sender, summed over senders.
#[derive(Clone, Debug, Default)]
struct PeerTotal {
    base: u64,
    peers: Vec<(u64, u64)>,
}

impl PeerTotal {
    fn update(&mut self, sender: u64, value: u64) {
        match self.peers.iter_mut().find(|(s, _)| *s == sender) {
            Some((_, v)) => *v = (*v).max(value),
            None => {
                if self.peers.len() >= MAX_SENDERS {
                    let (_, v) = self.peers.remove(0);
                    self.base = self.base.saturating_add(v);
                }
                self.peers.push((sender, value));
            }
        }
    }
    fn total(&self) -> u64 {
        self.peers.iter().fold(self.base, |a, (_, v)| a.saturating_add(*v))
    }
}

/// Count, mean, population standard deviation, RMS and maximum of a series (Welford).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Running {
    /// Values.
    pub n: u64,
    mean: f64,
    m2: f64,
    sum_sq: f64,
    max: f64,
}

impl Running {
    /// Add a finite value (non-finite values are ignored).
    pub fn push(&mut self, x: f64) {
        if !x.is_finite() {
            return;
        }
        if self.n == 0 || x > self.max {
            self.max = x;
        }
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
        self.sum_sq += x * x;
    }
    /// Mean (0 when empty).
    pub fn mean(&self) -> f64 {
        if self.n == 0 { 0.0 } else { self.mean }
    }
    /// Population standard deviation (0 when empty).
    pub fn std(&self) -> f64 {
        if self.n == 0 { 0.0 } else { (self.m2 / self.n as f64).max(0.0).sqrt() }
    }
    /// Root mean square (0 when empty).
    pub fn rms(&self) -> f64 {
        if self.n == 0 { 0.0 } else { (self.sum_sq / self.n as f64).sqrt() }
    }
    /// Largest value (0 when empty).
    pub fn max(&self) -> f64 {
        if self.n == 0 { 0.0 } else { self.max }
    }
}

/// An empty vector whose capacity `n` is allocated and written once, so that filling it
/// later does not grow the resident memory (a soak run then shows no growth after the
/// first seconds; without this the first 1000 misses took ten minutes to fill it).
fn reserved_and_touched(n: usize) -> Vec<DeadlineMiss> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, DeadlineMiss { tick: 0, t_s: 0.0, time_s: 0.0, publish_after_release_ns: 0 });
    v.clear();
    v
}

/// A tick whose command was published after its deadline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeadlineMiss {
    /// The controller tick.
    pub tick: u64,
    /// Run time of the tick (s).
    pub t_s: f64,
    /// When it happened: telemetry publish time minus the first sample's publish time (s).
    pub time_s: f64,
    /// Command publish time minus scheduled release (ns).
    pub publish_after_release_ns: u64,
}

/// A rejected sample, kept for the report (the first [`REJECT_NOTES_KEEP`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RejectNote {
    /// `telemetry`, `state` or `command`.
    pub stream: String,
    /// [`Reject::CODE_NAMES`] entry.
    pub reason: String,
    /// The full message.
    pub message: String,
    /// The sample's sequence number (as sent; not trusted).
    pub sequence: u64,
}

/// How often flags were seen in accepted samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FlagCounts {
    /// Telemetry ticks flagged `OVERRUN`.
    pub overrun_ticks: u64,
    /// Telemetry ticks flagged `HARDWARE_LOST`.
    pub hardware_lost_ticks: u64,
    /// Telemetry ticks flagged `STATE_REJECTED`.
    pub state_rejected_ticks: u64,
    /// Telemetry ticks flagged `LIMIT_CLAMPED`.
    pub limit_clamped_ticks: u64,
    /// Telemetry ticks flagged `HARDWARE_SAFE_STOP`.
    pub hardware_safe_stop_ticks: u64,
    /// States with `SAFE_STOP`.
    pub safe_stop_states: u64,
    /// States with `WATCHDOG`.
    pub watchdog_states: u64,
    /// States with `CONTACT`.
    pub contact_states: u64,
    /// States with `SATURATED`.
    pub saturated_states: u64,
    /// States with `COMMAND_REJECTED`.
    pub command_rejected_states: u64,
    /// Commands published after their `deadline_ns` (seen on the command stream).
    pub late_commands: u64,
    /// States whose `command_receive_ns` precedes `command_publish_ns` (not recorded).
    pub delivery_clock_anomalies: u64,
}

/// Aggregates a run's samples. See the module docs.
pub struct Aggregator {
    pub(crate) check: Box<dyn SampleCheck>,
    total: Vec<Histogram<u64>>,
    interval: Vec<Histogram<u64>>,
    telemetry: Stream,
    state: Stream,
    command: Stream,
    pub(crate) rejected_by_code: [u64; Reject::CODES],
    pub(crate) reject_notes: Vec<RejectNote>,
    pub(crate) deadline_misses_seen: u64,
    pub(crate) deadline_miss_ticks: Vec<DeadlineMiss>,
    newest_misses: std::collections::VecDeque<DeadlineMiss>,
    ticks: PeerTotal,
    ctrl_deadline_misses: PeerTotal,
    ctrl_overruns: PeerTotal,
    ctrl_rejected_states: PeerTotal,
    ctrl_stale_states: PeerTotal,
    hw_safe_stops: PeerTotal,
    hw_rejected_commands: PeerTotal,
    hw_ignored_commands: PeerTotal,
    hw_missed_commands: PeerTotal,
    pub(crate) tracking: Running,
    pub(crate) orientation: Running,
    pub(crate) joint_error: Running,
    /// The joint error over the running ticks of joint-space moves (`JOINT_MOVE`).
    pub(crate) joint_move_error: Running,
    pub(crate) tracking_unknown_ticks: u64,
    /// Ticks in phase WAITING: before the hardware's first state.
    waiting_ticks: u64,
    pub(crate) contact_force: Running,
    /// The contact force counts from this trajectory time on: the wrench's ramp is
    /// over (s).
    force_after_traj_s: f64,
    pub(crate) flags: FlagCounts,
    last_command_sequence: u64,
    last_telemetry: Option<TelemetrySample>,
    final_telemetry: Option<TelemetrySample>,
    planned_duration_s: f64,
    last_state: Option<StateSample>,
    last_command: Option<CommandSample>,
    pub(crate) controller_process: Option<ProcessInfo>,
    pub(crate) hardware_process: Option<ProcessInfo>,
    t0_ns: Option<u64>,
    pub(crate) first_telemetry_ns: Option<u64>,
    pub(crate) last_telemetry_ns: Option<u64>,
    final_seen: bool,
    now_ns: Option<u64>,
}

impl Aggregator {
    /// An empty aggregation validating with `check`.
    pub fn new(check: Box<dyn SampleCheck>) -> Result<Self, crate::MonitorError> {
        let hists = || LatencyKind::ALL.iter().map(|_| latency_histogram()).collect::<Result<Vec<_>, _>>();
        Ok(Aggregator {
            check,
            total: hists()?,
            interval: hists()?,
            telemetry: Stream::default(),
            state: Stream::default(),
            command: Stream::default(),
            rejected_by_code: [0; Reject::CODES],
            reject_notes: Vec::new(),
            deadline_misses_seen: 0,
            deadline_miss_ticks: reserved_and_touched(DEADLINE_MISS_KEEP),
            newest_misses: reserved_and_touched(NEWEST_MISSES_KEEP).into(),
            ticks: PeerTotal::default(),
            ctrl_deadline_misses: PeerTotal::default(),
            ctrl_overruns: PeerTotal::default(),
            ctrl_rejected_states: PeerTotal::default(),
            ctrl_stale_states: PeerTotal::default(),
            hw_safe_stops: PeerTotal::default(),
            hw_rejected_commands: PeerTotal::default(),
            hw_ignored_commands: PeerTotal::default(),
            hw_missed_commands: PeerTotal::default(),
            tracking: Running::default(),
            orientation: Running::default(),
            joint_error: Running::default(),
            joint_move_error: Running::default(),
            tracking_unknown_ticks: 0,
            waiting_ticks: 0,
            contact_force: Running::default(),
            force_after_traj_s: 0.0,
            flags: FlagCounts::default(),
            last_command_sequence: 0,
            last_telemetry: None,
            final_telemetry: None,
            planned_duration_s: 0.0,
            last_state: None,
            last_command: None,
            controller_process: None,
            hardware_process: None,
            t0_ns: None,
            first_telemetry_ns: None,
            last_telemetry_ns: None,
            final_seen: false,
            now_ns: None,
        })
    }

    /// The checker (joint count, names).
    pub fn check(&self) -> &dyn SampleCheck {
        self.check.as_ref()
    }

    fn stream_mut(&mut self, s: StreamKind) -> &mut Stream {
        match s {
            StreamKind::Telemetry => &mut self.telemetry,
            StreamKind::State => &mut self.state,
            StreamKind::Command => &mut self.command,
        }
    }

    /// Count a sample of `origin` dropped unread because its publisher is ignored
    /// ([`contract::senders`]): rejected with [`Reject::IgnoredSender`]. Its sequence
    /// number is accounted for (it was received, not lost).
    pub fn ignored(&mut self, stream: StreamKind, origin: u128, h: &Header, bad_in_a_row: u32) -> Reject {
        self.stream_mut(stream).counts.received += 1;
        self.observe_if_ours(stream, origin, h);
        self.reject(stream, h, Reject::IgnoredSender { bad_in_a_row })
    }

    /// The receiver's clock (ns, CLOCK_MONOTONIC) for the next samples: with it, a
    /// sample published later than this plus [`contract::wire::FUTURE_MARGIN_NS`] is
    /// refused. Without it (samples from another machine's clock) there is no such check.
    pub fn set_clock(&mut self, now_ns: u64) {
        self.now_ns = Some(now_ns);
    }

    /// Sequence accounting of a received sample, refused or not, so that a refused
    /// sample is never counted as missed. A header with the contract's magic and the
    /// stream's kind is read for its `sender_id` and `sequence`, at any
    /// `contract_version` (every version keeps the header's layout) and whatever else
    /// it fails (model hash, ranges). Of any other (bad magic, another kind) nothing is
    /// read: it arrived from its iceoryx2 publisher, and closes one sample of that
    /// publisher's next gap.
    fn observe_if_ours(&mut self, stream: StreamKind, origin: u128, h: &Header) {
        let s = self.stream_mut(stream);
        if h.magic == MAGIC && h.kind == stream.kind() {
            s.observe(origin, h);
        } else {
            s.arrived_unread(origin);
        }
    }

    fn reject(&mut self, stream: StreamKind, h: &Header, r: Reject) -> Reject {
        self.stream_mut(stream).counts.rejected += 1;
        let code = r.code().min(Reject::CODES - 1);
        self.rejected_by_code[code] += 1;
        if self.reject_notes.len() < REJECT_NOTES_KEEP {
            self.reject_notes.push(RejectNote {
                stream: stream.name().to_string(),
                reason: Reject::CODE_NAMES[code].to_string(),
                message: r.to_string(),
                sequence: h.sequence,
            });
        }
        r
    }

    /// Sequence accounting, then the header check (and the publish time, with a clock).
    fn admit(&mut self, stream: StreamKind, origin: u128, h: &Header) -> Result<(), Reject> {
        self.stream_mut(stream).counts.received += 1;
        self.observe_if_ours(stream, origin, h);
        let checked = h.check(stream.kind(), &self.check.expect());
        let checked = checked.and_then(|()| self.now_ns.map_or(Ok(()), |now| h.check_not_future(now)));
        // Ownership by the sample's publish time: the same clock for every publisher.
        let checked = checked.and_then(|()| {
            let s = self.stream_mut(stream);
            let r = s.owner.admit(origin, h.publish_time_ns);
            (s.counts.second_publisher, s.counts.owners) = (s.owner.refused, s.owner.owners);
            r
        });
        checked.map_err(|r| self.reject(stream, h, r))
    }

    fn accepted(&mut self, stream: StreamKind, h: &Header) {
        self.stream_mut(stream).counts.accepted += 1;
        if self.t0_ns.is_none() {
            self.t0_ns = Some(h.publish_time_ns);
        }
    }

    fn record(&mut self, k: LatencyKind, v: u64) {
        self.total[k.index()].saturating_record(v);
        self.interval[k.index()].saturating_record(v);
    }

    /// [`Aggregator::on_telemetry_from`] with the payload's `sender_id` as the origin.
    pub fn on_telemetry(&mut self, s: &TelemetrySample) -> Result<(), Reject> {
        self.on_telemetry_from(u128::from(s.header.sender_id), s)
    }

    /// Fold in a telemetry sample of `origin` (its iceoryx2 publisher). `Err` tells why
    /// it was rejected (counted, not used).
    pub fn on_telemetry_from(&mut self, origin: u128, s: &TelemetrySample) -> Result<(), Reject> {
        self.admit(StreamKind::Telemetry, origin, &s.header)?;
        if let Err(r) = self.check.telemetry(s) {
            return Err(self.reject(StreamKind::Telemetry, &s.header, r));
        }
        self.accepted(StreamKind::Telemetry, &s.header);
        let t = s.header.publish_time_ns;
        self.first_telemetry_ns = Some(self.first_telemetry_ns.map_or(t, |f| f.min(t)));
        self.last_telemetry_ns = Some(self.last_telemetry_ns.map_or(t, |l| l.max(t)));
        self.controller_process = Some(s.process);
        self.planned_duration_s = s.planned_duration_s;
        if s.flags.contains(TelemetryFlags::FINAL) {
            self.fold_final(s);
        } else {
            self.fold_tick(s);
        }
        Ok(())
    }

    /// The controller's closing sample: no tick of its own, no timings; why it ended.
    fn fold_final(&mut self, s: &TelemetrySample) {
        let sender = s.header.sender_id;
        self.final_seen = true;
        self.ticks.update(sender, s.header.sequence.saturating_sub(1));
        self.ctrl_deadline_misses.update(sender, s.deadline_misses_total);
        self.ctrl_overruns.update(sender, s.overruns_total);
        self.final_telemetry = Some(*s);
    }

    /// One tick's telemetry: latencies, misses, counters, tracking, flags.
    fn fold_tick(&mut self, s: &TelemetrySample) {
        let (sender, t) = (s.header.sender_id, s.header.publish_time_ns);
        self.ticks.update(sender, s.header.sequence);
        self.waiting_ticks += u64::from(s.phase == phase::WAITING);
        self.record(LatencyKind::Wake, s.wake_latency_ns);
        self.record(LatencyKind::Compute, s.compute_ns);
        // A tick without a fresh state used none: its 0 is no age.
        if s.phase != phase::WAITING && !s.flags.contains(TelemetryFlags::HARDWARE_LOST) {
            self.record(LatencyKind::StateAge, s.state_age_ns);
        }
        if s.round_trip_ns > 0 {
            self.record(LatencyKind::RoundTrip, s.round_trip_ns);
        }
        if s.flags.contains(TelemetryFlags::DEADLINE_MISS) {
            self.deadline_misses_seen += 1;
            let t0 = self.t0_ns.unwrap_or(t);
            let miss = DeadlineMiss {
                tick: s.header.tick,
                t_s: s.t_s,
                time_s: t.saturating_sub(t0) as f64 * 1e-9,
                publish_after_release_ns: s.publish_ns.saturating_sub(s.release_ns),
            };
            if self.deadline_miss_ticks.len() < DEADLINE_MISS_KEEP {
                self.deadline_miss_ticks.push(miss);
            }
            if self.newest_misses.len() >= NEWEST_MISSES_KEEP {
                self.newest_misses.pop_front();
            }
            self.newest_misses.push_back(miss);
        }
        self.ctrl_deadline_misses.update(sender, s.deadline_misses_total);
        self.ctrl_overruns.update(sender, s.overruns_total);
        self.ctrl_rejected_states.update(sender, s.rejected_states_total);
        self.ctrl_stale_states.update(sender, s.stale_states_total);
        if s.phase == phase::RUNNING {
            if s.flags.contains(TelemetryFlags::TRACKING_UNKNOWN) {
                self.tracking_unknown_ticks += 1;
            } else {
                self.tracking.push(s.tracking_error_m.abs());
                self.orientation.push(s.orientation_error_rad.abs());
                self.joint_error.push(s.joint_error_rad.abs());
                if s.flags.contains(TelemetryFlags::JOINT_MOVE) {
                    self.joint_move_error.push(s.joint_error_rad.abs());
                }
            }
        }
        let f = &mut self.flags;
        let flag = |bit: TelemetryFlags| u64::from(s.flags.contains(bit));
        f.overrun_ticks += flag(TelemetryFlags::OVERRUN);
        f.hardware_lost_ticks += flag(TelemetryFlags::HARDWARE_LOST);
        f.state_rejected_ticks += flag(TelemetryFlags::STATE_REJECTED);
        f.limit_clamped_ticks += flag(TelemetryFlags::LIMIT_CLAMPED);
        f.hardware_safe_stop_ticks += flag(TelemetryFlags::HARDWARE_SAFE_STOP);
        self.last_telemetry = Some(*s);
    }

    /// [`Aggregator::on_state_from`] with the payload's `sender_id` as the origin.
    pub fn on_state(&mut self, s: &StateSample) -> Result<(), Reject> {
        self.on_state_from(u128::from(s.header.sender_id), s)
    }

    /// Fold in a state sample of `origin`. `Err` tells why it was rejected (counted, not used).
    pub fn on_state_from(&mut self, origin: u128, s: &StateSample) -> Result<(), Reject> {
        self.admit(StreamKind::State, origin, &s.header)?;
        if let Err(r) = self.check.state(s) {
            return Err(self.reject(StreamKind::State, &s.header, r));
        }
        self.accepted(StreamKind::State, &s.header);
        if s.command_sequence != 0 && s.command_sequence != self.last_command_sequence {
            self.last_command_sequence = s.command_sequence;
            match s.command_receive_ns.checked_sub(s.command_publish_ns) {
                Some(d) if s.command_publish_ns != 0 => self.record(LatencyKind::CommandDelivery, d),
                _ => self.flags.delivery_clock_anomalies += 1,
            }
        }
        // The force the task asks for is exerted while the controller runs the trajectory,
        // once the wrench's ramp is over; approach and hold phases are not part of the
        // statistic, nor the states after the controller's closing sample (it ran no more:
        // the live view's last frame, drawn then, gives the report's figure).
        let after = self.force_after_traj_s;
        let running =
            !self.final_seen && self.last_telemetry.is_some_and(|t| t.phase == phase::RUNNING && t.t_traj_s >= after);
        if s.status.contains(Status::CONTACT) && running {
            let w = &s.wrench;
            self.contact_force.push((w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt());
        }
        let sender = s.header.sender_id;
        self.hw_safe_stops.update(sender, s.safe_stop_events);
        self.hw_rejected_commands.update(sender, s.rejected_commands);
        self.hw_ignored_commands.update(sender, s.ignored_commands);
        self.hw_missed_commands.update(sender, s.missed_commands);
        let f = &mut self.flags;
        let flag = |bit: Status| u64::from(s.status.contains(bit));
        f.safe_stop_states += flag(Status::SAFE_STOP);
        f.watchdog_states += flag(Status::WATCHDOG);
        f.contact_states += flag(Status::CONTACT);
        f.saturated_states += flag(Status::SATURATED);
        f.command_rejected_states += flag(Status::COMMAND_REJECTED);
        self.hardware_process = Some(s.process);
        self.last_state = Some(*s);
        Ok(())
    }

    /// [`Aggregator::on_command_from`] with the payload's `sender_id` as the origin.
    pub fn on_command(&mut self, s: &CommandSample) -> Result<(), Reject> {
        self.on_command_from(u128::from(s.header.sender_id), s)
    }

    /// Fold in a command sample of `origin`. `Err` tells why it was rejected (counted, not used).
    pub fn on_command_from(&mut self, origin: u128, s: &CommandSample) -> Result<(), Reject> {
        self.admit(StreamKind::Command, origin, &s.header)?;
        if let Err(r) = self.check.command(s) {
            return Err(self.reject(StreamKind::Command, &s.header, r));
        }
        self.accepted(StreamKind::Command, &s.header);
        if s.deadline_ns != 0 && s.header.publish_time_ns > s.deadline_ns {
            self.flags.late_commands += 1;
        }
        self.last_command = Some(*s);
        Ok(())
    }

    /// Whole-run histogram of a latency (ns).
    pub fn histogram(&self, k: LatencyKind) -> &Histogram<u64> {
        &self.total[k.index()]
    }

    /// Histogram of a latency since the last [`Aggregator::reset_interval`] (ns).
    pub fn interval_histogram(&self, k: LatencyKind) -> &Histogram<u64> {
        &self.interval[k.index()]
    }

    /// Start a new interval (after writing the interval histograms).
    pub fn reset_interval(&mut self) {
        for h in &mut self.interval {
            h.reset();
        }
    }

    /// Whole-run percentiles of a latency.
    pub fn summary(&self, k: LatencyKind) -> LatencySummary {
        LatencySummary::of(self.histogram(k))
    }

    /// Counters of a stream.
    pub fn stream(&self, s: StreamKind) -> StreamCounts {
        match s {
            StreamKind::Telemetry => self.telemetry.counts,
            StreamKind::State => self.state.counts,
            StreamKind::Command => self.command.counts,
        }
    }

    /// Samples that never arrived, on all streams (sequence gaps; rejected samples
    /// arrived and are not counted).
    pub fn monitor_missed(&self) -> u64 {
        self.telemetry.counts.missed.saturating_add(self.state.counts.missed).saturating_add(self.command.counts.missed)
    }

    /// Samples published before the monitor attached to their sender, on all streams.
    pub fn missed_before_attach(&self) -> u64 {
        self.telemetry
            .counts
            .missed_before_attach
            .saturating_add(self.state.counts.missed_before_attach)
            .saturating_add(self.command.counts.missed_before_attach)
    }

    /// The publisher (origin) that owns a stream now, if any.
    pub fn owner(&self, stream: StreamKind) -> Option<u128> {
        match stream {
            StreamKind::Telemetry => self.telemetry.owner.origin(),
            StreamKind::State => self.state.owner.origin(),
            StreamKind::Command => self.command.owner.origin(),
        }
    }

    /// The owner of `stream` is gone (the caller found its publisher disconnected or its
    /// node dead): the next valid sample of another publisher takes the stream over at
    /// once, not a second publisher.
    pub fn owner_gone(&mut self, stream: StreamKind) {
        self.stream_mut(stream).owner.release();
    }

    /// Samples of a second publisher on a stream while its publisher was alive: a
    /// second controller (command, telemetry) or hardware side (state).
    pub fn second_publishers(&self) -> [(StreamKind, u64); 3] {
        [
            (StreamKind::Command, self.command.owner.refused),
            (StreamKind::Telemetry, self.telemetry.owner.refused),
            (StreamKind::State, self.state.owner.refused),
        ]
    }

    /// Samples rejected by the monitor's own validation, on all streams.
    pub fn rejected_samples(&self) -> u64 {
        self.rejected_by_code.iter().fold(0u64, |a, b| a.saturating_add(*b))
    }

    /// Rejected samples per [`Reject::code`].
    pub fn rejected_by_code(&self) -> &[u64; Reject::CODES] {
        &self.rejected_by_code
    }

    /// Controller ticks run: the sum over controller senders of their last telemetry
    /// sequence number (one telemetry sample per tick), so ticks the monitor missed count.
    pub fn ticks(&self) -> u64 {
        self.ticks.total()
    }

    /// Ticks received in phase WAITING: the controller waited for the hardware's first
    /// state (not counted as ticks without a fresh state).
    pub fn waiting_ticks(&self) -> u64 {
        self.waiting_ticks
    }

    /// Deadline misses: the larger of the flagged telemetry samples seen and the
    /// controller's own running totals (which also cover samples the monitor missed).
    pub fn deadline_misses(&self) -> u64 {
        self.deadline_misses_seen.max(self.ctrl_deadline_misses.total())
    }

    /// Deadline misses flagged in telemetry samples the monitor received.
    pub fn deadline_misses_seen(&self) -> u64 {
        self.deadline_misses_seen
    }

    /// The first [`DEADLINE_MISS_KEEP`] deadline misses with their tick and time.
    pub fn deadline_miss_ticks(&self) -> &[DeadlineMiss] {
        &self.deadline_miss_ticks
    }

    /// The newest [`NEWEST_MISSES_KEEP`] deadline misses, oldest first (the live view's).
    pub fn newest_deadline_misses(&self) -> impl DoubleEndedIterator<Item = &DeadlineMiss> {
        self.newest_misses.iter()
    }

    /// Releases skipped by the controller (its `overruns_total`, over restarts).
    pub fn overruns(&self) -> u64 {
        self.ctrl_overruns.total()
    }

    /// States the controller rejected (its `rejected_states_total`, over restarts).
    pub fn controller_rejected_states(&self) -> u64 {
        self.ctrl_rejected_states.total()
    }

    /// Ticks the controller ran without a fresh state (its `stale_states_total`).
    pub fn controller_stale_states(&self) -> u64 {
        self.ctrl_stale_states.total()
    }

    /// Safe stops the hardware entered (its `safe_stop_events`, over restarts).
    pub fn safe_stop_events(&self) -> u64 {
        self.hw_safe_stops.total()
    }

    /// Commands the hardware rejected (its `rejected_commands`, over restarts).
    pub fn hardware_rejected_commands(&self) -> u64 {
        self.hw_rejected_commands.total()
    }

    /// Commands the hardware dropped unread, their publisher ignored (its
    /// `ignored_commands`, over restarts).
    pub fn hardware_ignored_commands(&self) -> u64 {
        self.hw_ignored_commands.total()
    }

    /// Hardware periods without a fresh command (its `missed_commands`, over restarts).
    pub fn hardware_missed_commands(&self) -> u64 {
        self.hw_missed_commands.total()
    }

    /// End-effector tracking error over ticks in phase RUNNING whose tracking is known
    /// (m): count, max, RMS.
    pub fn tracking(&self) -> &Running {
        &self.tracking
    }

    /// Count the contact force only from trajectory time `ramp_s` on (the scenario's
    /// `[wrench] ramp_s`: the force asked for grows to its value over it; s).
    pub fn count_force_after(&mut self, ramp_s: f64) {
        self.force_after_traj_s = ramp_s;
    }

    /// Contact force magnitude `|wrench[0..3]|` over states flagged CONTACT while the
    /// controller runs the trajectory, once the wrench's ramp is over (N).
    pub fn contact_force(&self) -> &Running {
        &self.contact_force
    }

    /// Flag counters.
    pub fn flags(&self) -> &FlagCounts {
        &self.flags
    }

    /// The newest accepted telemetry sample of a tick (never the closing `FINAL` one).
    pub fn last_telemetry(&self) -> Option<&TelemetrySample> {
        self.last_telemetry.as_ref()
    }

    /// The controller's closing `FINAL` sample (its `stop_cause`, run time), once it came.
    pub fn final_telemetry(&self) -> Option<&TelemetrySample> {
        self.final_telemetry.as_ref()
    }

    /// The run's planned duration, from the controller's telemetry (s; 0 before any).
    pub fn planned_duration_s(&self) -> f64 {
        self.planned_duration_s
    }

    /// Orientation error over running ticks whose tracking is known (rad).
    pub fn orientation(&self) -> &Running {
        &self.orientation
    }

    /// Largest joint error over running ticks whose tracking is known (rad).
    pub fn joint_error(&self) -> &Running {
        &self.joint_error
    }

    /// Largest joint error over the running ticks of joint-space moves whose tracking
    /// is known (rad).
    pub fn joint_move_error(&self) -> &Running {
        &self.joint_move_error
    }

    /// Running ticks whose tracking error is unknown (`TRACKING_UNKNOWN`).
    pub fn tracking_unknown_ticks(&self) -> u64 {
        self.tracking_unknown_ticks
    }

    /// The newest accepted state sample.
    pub fn last_state(&self) -> Option<&StateSample> {
        self.last_state.as_ref()
    }

    /// The newest accepted command sample.
    pub fn last_command(&self) -> Option<&CommandSample> {
        self.last_command.as_ref()
    }

    /// Publish time of the first accepted sample (ns, CLOCK_MONOTONIC): time zero of the run.
    pub fn t0_ns(&self) -> Option<u64> {
        self.t0_ns
    }

    /// Span between the first and the last accepted telemetry sample (s).
    pub fn telemetry_span_s(&self) -> f64 {
        match (self.first_telemetry_ns, self.last_telemetry_ns) {
            (Some(a), Some(b)) => b.saturating_sub(a) as f64 * 1e-9,
            _ => 0.0,
        }
    }

    /// Whether the controller's FINAL telemetry sample arrived.
    pub fn final_seen(&self) -> bool {
        self.final_seen
    }

    /// The controller's real-time settings (newest telemetry).
    pub fn controller_process(&self) -> Option<ProcessInfo> {
        self.controller_process
    }

    /// The hardware's real-time settings (newest state).
    pub fn hardware_process(&self) -> Option<ProcessInfo> {
        self.hardware_process
    }

    /// The first rejected samples with their reasons.
    pub fn reject_notes(&self) -> &[RejectNote] {
        &self.reject_notes
    }
}
