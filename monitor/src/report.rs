//! The run report: `report.json`, `report.md` and the `.hgrm` percentile distributions.
//!
//! # `report.json`
//!
//! While it runs, the monitor also keeps `report.partial.json` (the same keys, the
//! report so far, `incomplete: true`) up to date once a second; it removes it after
//! writing `report.json`. A folder with a partial report and no `report.json` is a run
//! whose monitor was killed or whose machine stopped.
//!
//! Every key below is always present except `remote` and `network` (numbers are 0 when nothing was measured; the
//! `samples`/`count` fields tell). Times are ns unless the key says otherwise.
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `rate_hz` | number | tick rate (Hz): `--rate`, else the controller's telemetry, else the scenario |
//! | `duration_s` | number | time covered by the controller's telemetry: last minus first publish, plus one period (s) |
//! | `ticks` | integer | controller ticks run (sum over controller starts of the last telemetry sequence number; includes ticks the monitor missed) |
//! | `deadline_misses` | integer | ticks whose command was published after its deadline (max of the flags seen and the controller's own total) |
//! | `overruns` | integer | releases the controller skipped (its `overruns_total`) |
//! | `planned_duration_s`, `stop_cause` | number, string or null | the duration the run was asked for (s); why the controller ended it (`duration`, `operator`, `signal`) |
//! | `verdict` | `"pass"` / `"fail"` | pass only when the run did what it was asked: every rule of [`crate::verdict`] held |
//! | `verdict_reasons` | array of strings | one plain sentence per failed rule (empty on a pass) |
//! | `deadline_verdict` | `"pass"` / `"fail"` | the deadline rule alone: `ticks > 0` and `deadline_misses <= max_miss_fraction * ticks` |
//! | `latency.{wake,compute,command_delivery,round_trip,state_age}` | object | `{count, p50_ns, p90_ns, p99_ns, p999_ns, p9999_ns, max_ns}` |
//! | `tracking` | object | `ee_error_max_m`, `ee_error_rms_m` over ticks in phase RUNNING, `samples` |
//! | `contact_force` | object | `mean_n`, `std_n` (population) of `|f|` over states flagged CONTACT while the controller is running, from the end of the wrench's ramp (`[wrench] ramp_s`) on, `samples` |
//! | `safety` | object | `safe_stop_events`, `rejected_commands` (by the hardware), `rejected_samples` (by the monitor), `monitor_missed` (samples that never arrived: sequence gaps, rejected samples not included), `missed_before_attach`, `rejected_states` (by the controller), `stale_states`, `missed_commands`, `rejected_by_reason`, `bad_senders` (`[{service, publisher_id, node, pid, accepted, rejected, ignored, not_owner, is_ignored, first_reject}]`: every publisher that sent the monitor a bad sample or was refused as not the owner, named) |
//! | `machine` | object | `cpu`, `cores`, `kernel`, and `controller` / `hardware` / `monitor`: `{pid, core, policy, priority, memory_locked, dma_latency_held}` or `null` if never heard from |
//! | `deadline_miss_ticks` | array | the first 1000 misses: `{tick, t_s, time_s, publish_after_release_ns}` |
//! | `deadline_miss_ticks_truncated` | bool | more misses happened than listed |
//! | `deadline_misses_seen` | integer | misses flagged in telemetry the monitor received |
//! | `max_miss_fraction`, `verdict_rule` | number, string | the verdict's rule |
//! | `incomplete`, `incomplete_reason` | bool, string or null | the run ended without the controller's FINAL telemetry, or a signal (SIGINT, SIGTERM) stopped the controller before its planned end (`interrupted: ...`), and why (always `true` in `report.partial.json`, with the time it was written) |
//! | `scenario` | object | `name`, `path` |
//! | `prefix`, `clock` | string, string or null | the run prefix; the clock mode (as given to the monitor) |
//! | `streams.{telemetry,state,command}` | object | `{received, accepted, rejected, missed, missed_before_attach, out_of_order, senders, second_publisher, owners}` (`second_publisher`: samples of another publisher refused while the owner was alive; `owners`: publishers that owned the stream in turn, one more per restart) |
//! | `flags` | object | counts of telemetry/state flags (see [`crate::aggregate::FlagCounts`]) |
//! | `rejected_examples` | array | the first rejected samples: `{stream, reason, message, sequence}` |
//! | `monitor_elapsed_s`, `observed_rate_hz`, `contract_version`, `model_hash`, `joints` | | context |
//! | `recording` | object | whether every file of the run folder is whole |
//! | `processes` | object | how each process ended, as the launcher saw it (`name -> exit status`; empty without the launcher) |
//! | `operator_requests` | array | every operator request seen (the first 200), with its sender: `{time_s, request, node, pid, valid}` |
//! | `operator_requests_total`, `operator_requests_dropped` | integer | operator requests seen in all; of those, not listed in `operator_requests` (beyond the first 200) |
//! | `remote` | object, only from a remote monitor | [`RemoteReport`]: endpoint, `network_round_trip`, `pings_lost`, `samples_refused_on_arrival`, `clocks` |
//! | `network` | object, only with a remote hardware side | [`NetworkReport`]: `hardware_round_trip`, `controller_turnaround`, `network_share_p50_ns`, `clocks` |

use crate::MonitorError;
use crate::aggregate::{
    Aggregator, DeadlineMiss, FlagCounts, LatencyKind, LatencySummary, RejectNote, StreamCounts, StreamKind,
};
use crate::aggregate::{DEADLINE_MISS_KEEP, REJECT_NOTES_KEEP};
use crate::verdict::VerdictRules;
use contract::wire::{ProcessInfo, Reject, stop_cause};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Operator requests kept in the report (all are seen; later ones are not listed).
pub const OPERATOR_NOTES_KEEP: usize = 200;

/// Default of `--max-miss-fraction`: 0.5 % of the ticks may miss their deadline.
///
/// Not 0 because this class of machine (a shared 2-vCPU VM, no PREEMPT_RT) stalls
/// for several milliseconds now and then in every configuration, cyclictest included:
/// measured here, cyclictest alone wakes later than one 1 ms period for 0.1-0.2 % of
/// its cycles. A zero-tolerance verdict would fail every run for reasons outside the
/// stack; one miss per two hundred ticks still fails a loop that misses systematically
/// (a slow tick, a wrong priority, a busy-spinning peer). Pass 0 for a hard check.
pub const DEFAULT_MAX_MISS_FRACTION: f64 = 0.005;

pub use crate::verdict::{Verdict, verdict};

/// The machine the run ran on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineInfo {
    /// CPU model.
    pub cpu: String,
    /// Cores available.
    pub cores: usize,
    /// Kernel release.
    pub kernel: String,
}

/// What the report needs besides the samples: the run's settings and surroundings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunMeta {
    /// `--rate` (Hz), if given.
    pub rate_hz: Option<f64>,
    /// The scenario's rate (Hz).
    pub scenario_rate_hz: f64,
    /// Scenario name.
    pub scenario_name: String,
    /// Scenario file.
    pub scenario_path: String,
    /// Run prefix.
    pub prefix: String,
    /// Clock mode, as given.
    pub clock: Option<String>,
    /// The machine.
    pub machine: MachineInfo,
    /// The monitor's own settings.
    pub monitor_process: ProcessInfo,
    /// Why the run is incomplete although the FINAL telemetry arrived (rare), or why it
    /// stopped (used when FINAL did not arrive).
    pub stop_reason: Option<String>,
    /// How long the monitor ran (s).
    pub monitor_elapsed_s: f64,
    /// The verdict's allowed fraction of missed deadlines (used when `rules` is `None`).
    pub max_miss_fraction: f64,
    /// The verdict's rules; `None`: the deadline rule and completeness only
    /// ([`VerdictRules::deadline_only`]).
    pub rules: Option<VerdictRules>,
}

/// Per-latency summaries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LatencyReport {
    /// Wake-up latency.
    pub wake: LatencySummary,
    /// Tick compute.
    pub compute: LatencySummary,
    /// Command publish to the hardware's receipt.
    pub command_delivery: LatencySummary,
    /// State publish to the answering command's publish.
    pub round_trip: LatencySummary,
    /// Age of the state used.
    pub state_age: LatencySummary,
}

/// Tracking error over ticks in phase RUNNING: the tip against its reference at the
/// instant it was measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackingReport {
    /// Largest end-effector position error (m).
    pub ee_error_max_m: f64,
    /// RMS end-effector position error (m).
    pub ee_error_rms_m: f64,
    /// Largest orientation error (rad).
    pub orientation_error_max_rad: f64,
    /// RMS orientation error (rad).
    pub orientation_error_rms_rad: f64,
    /// Largest joint error (rad).
    pub joint_error_max_rad: f64,
    /// Largest joint error `max_i |q_d,i - q_i|` over the ticks of joint-space moves
    /// (rad); 0 without such ticks.
    #[serde(default)]
    pub joint_move_error_max_rad: f64,
    /// RMS of that error over those ticks (rad).
    #[serde(default)]
    pub joint_move_error_rms_rad: f64,
    /// Running ticks of joint-space moves counted (those whose error is known).
    #[serde(default)]
    pub joint_move_samples: u64,
    /// Running ticks counted (those whose error is known).
    pub samples: u64,
    /// Running ticks whose error is unknown (no measurement at a known instant).
    pub unknown_ticks: u64,
}

/// Contact force over states flagged CONTACT.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactForceReport {
    /// Mean of `|f|` (N).
    pub mean_n: f64,
    /// Population standard deviation of `|f|` (N).
    pub std_n: f64,
    /// States counted.
    pub samples: u64,
}

/// Safety counters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafetyReport {
    /// Safe stops the hardware entered.
    pub safe_stop_events: u64,
    /// Commands the hardware rejected.
    pub rejected_commands: u64,
    /// Samples the monitor rejected (all streams).
    pub rejected_samples: u64,
    /// Samples that never arrived (sequence gaps, all streams; a rejected sample arrived
    /// and is not among them).
    pub monitor_missed: u64,
    /// Samples published before the monitor attached to their sender.
    pub missed_before_attach: u64,
    /// States the controller rejected.
    pub rejected_states: u64,
    /// Ticks the controller ran without a fresh state.
    pub stale_states: u64,
    /// Hardware periods without a fresh command.
    pub missed_commands: u64,
    /// The monitor's rejects per reason.
    pub rejected_by_reason: BTreeMap<String, u64>,
    /// Every publisher that sent the monitor a bad sample or was refused as not the
    /// owner, named (see [`crate::peers`]); filled in by the monitor process, empty from
    /// [`Report::build`].
    pub bad_senders: Vec<contract::senders::SenderReport>,
}

/// A process's real-time settings.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessReport {
    /// Process id.
    pub pid: u32,
    /// Pinned core, or null.
    pub core: Option<i32>,
    /// `SCHED_OTHER`, `SCHED_FIFO` or `unknown(<code>)`.
    pub policy: String,
    /// SCHED_FIFO priority (0 for SCHED_OTHER).
    pub priority: i32,
    /// mlockall succeeded.
    pub memory_locked: bool,
    /// /dev/cpu_dma_latency held at 0.
    pub dma_latency_held: bool,
}

impl From<ProcessInfo> for ProcessReport {
    fn from(p: ProcessInfo) -> Self {
        ProcessReport {
            pid: p.pid,
            core: (p.core >= 0).then_some(p.core),
            policy: match p.sched_policy {
                0 => "SCHED_OTHER".into(),
                1 => "SCHED_FIFO".into(),
                other => format!("unknown({other})"),
            },
            priority: p.sched_priority,
            memory_locked: p.memory_locked != 0,
            dma_latency_held: p.dma_latency_held != 0,
        }
    }
}

/// The machine and what each process got.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MachineReport {
    /// CPU model.
    pub cpu: String,
    /// Cores.
    pub cores: usize,
    /// Kernel release.
    pub kernel: String,
    /// The controller (newest telemetry), or null.
    pub controller: Option<ProcessReport>,
    /// The hardware (newest state), or null.
    pub hardware: Option<ProcessReport>,
    /// The monitor itself.
    pub monitor: Option<ProcessReport>,
}

/// Scenario identity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ScenarioReport {
    /// Name.
    pub name: String,
    /// File.
    pub path: String,
}

/// An operator request the monitor saw, with who sent it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OperatorNote {
    /// When it was published, since the run's first sample (s).
    pub time_s: f64,
    /// `resume`, `hold`, `stop` (or `unknown`).
    pub request: String,
    /// The sending node's name, when it could be looked up.
    pub node: Option<String>,
    /// The sending process.
    pub pid: Option<i32>,
    /// Whether its header was valid for this robot (the controller refuses it otherwise).
    pub valid: bool,
}

/// The operator requests a monitor saw: the first [`OPERATOR_NOTES_KEEP`] kept, all
/// counted.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OperatorLog {
    kept: Vec<OperatorNote>,
    total: u64,
}

impl OperatorLog {
    /// One more request: counted, and kept while fewer than [`OPERATOR_NOTES_KEEP`] are.
    pub fn push(&mut self, note: OperatorNote) {
        self.total += 1;
        if self.kept.len() < OPERATOR_NOTES_KEEP {
            self.kept.push(note);
        }
    }

    /// Into `report`: `operator_requests` (those kept), `operator_requests_total` and
    /// `operator_requests_dropped` (seen, not listed).
    pub fn fill(&self, report: &mut Report) {
        report.operator_requests = self.kept.clone();
        report.operator_requests_total = self.total;
        report.operator_requests_dropped = self.total - self.kept.len() as u64;
    }
}

/// Whether every file of the run folder is whole.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordingReport {
    /// Every file was written in full.
    pub complete: bool,
    /// What could not be written, one sentence per file (a recording that stopped, a
    /// final file that could not be written).
    pub problems: Vec<String>,
}

/// Per-stream counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StreamsReport {
    /// Telemetry.
    pub telemetry: StreamCounts,
    /// States.
    pub state: StreamCounts,
    /// Commands.
    pub command: StreamCounts,
}

/// `report.json`; see the module docs for every key.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Report {
    /// Tick rate (Hz).
    pub rate_hz: f64,
    /// Time covered by telemetry (s).
    pub duration_s: f64,
    /// The run's planned duration, from the controller's telemetry (s).
    pub planned_duration_s: f64,
    /// Why the controller ended the run (`duration`, `operator`, `signal`), or null
    /// without its closing sample.
    pub stop_cause: Option<String>,
    /// Controller ticks.
    pub ticks: u64,
    /// Of those, ticks before the hardware's first state (phase waiting): the run's
    /// duration counts from that state on.
    #[serde(default)]
    pub waiting_ticks: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Skipped releases.
    pub overruns: u64,
    /// Pass or fail: pass only when the run did what it was asked ([`crate::verdict`]).
    pub verdict: Verdict,
    /// Why it fails: one sentence per failed rule (empty when it passes).
    pub verdict_reasons: Vec<String>,
    /// The deadline rule alone: ticks > 0 and misses within the allowed fraction.
    pub deadline_verdict: Verdict,
    /// The rules, in words.
    pub verdict_rule: String,
    /// Allowed fraction of misses.
    pub max_miss_fraction: f64,
    /// Latencies.
    pub latency: LatencyReport,
    /// Tracking error.
    pub tracking: TrackingReport,
    /// Contact force.
    pub contact_force: ContactForceReport,
    /// Safety counters.
    pub safety: SafetyReport,
    /// Machine.
    pub machine: MachineReport,
    /// The first misses with tick and time.
    pub deadline_miss_ticks: Vec<DeadlineMiss>,
    /// More misses than listed.
    pub deadline_miss_ticks_truncated: bool,
    /// Misses flagged in received telemetry.
    pub deadline_misses_seen: u64,
    /// No FINAL telemetry, or the controller was stopped by a signal.
    pub incomplete: bool,
    /// Why.
    pub incomplete_reason: Option<String>,
    /// Scenario.
    pub scenario: ScenarioReport,
    /// Run prefix.
    pub prefix: String,
    /// Clock mode.
    pub clock: Option<String>,
    /// Per-stream counters.
    pub streams: StreamsReport,
    /// Flag counters.
    pub flags: FlagCounts,
    /// First rejected samples.
    pub rejected_examples: Vec<RejectNote>,
    /// Monitor run time (s).
    pub monitor_elapsed_s: f64,
    /// Rate in the newest telemetry (Hz), or null.
    pub observed_rate_hz: Option<f64>,
    /// Contract version of this build.
    pub contract_version: u16,
    /// Model hash expected (hex).
    pub model_hash: String,
    /// Joints.
    pub joints: usize,
    /// Whether every file of the run folder is whole.
    pub recording: RecordingReport,
    /// How each process ended, as the launcher saw it (`name -> exit status`); empty
    /// when the monitor ran without the launcher.
    #[serde(default)]
    pub processes: BTreeMap<String, String>,
    /// Every operator request seen (the first 200), with its sender.
    #[serde(default)]
    pub operator_requests: Vec<OperatorNote>,
    /// Operator requests seen in all.
    #[serde(default)]
    pub operator_requests_total: u64,
    /// Operator requests seen but not listed (after the first 200).
    #[serde(default)]
    pub operator_requests_dropped: u64,
    /// Added by a remote monitor (`rtbot monitor --remote`): what it saw of the network.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<RemoteReport>,
    /// Added by the launcher with a remote hardware side: the network's share of the
    /// round trip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub network: Option<NetworkReport>,
}

/// `report.json` -> `remote`: a monitor on another machine than the loop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RemoteReport {
    /// The Zenoh endpoint it watched through.
    pub endpoint: String,
    /// Pings to the loop's bridge and back, in this monitor's clock (ns).
    pub network_round_trip: LatencySummary,
    /// Pings without an answer.
    pub pings_lost: u64,
    /// Samples its bridge refused on arrival.
    pub samples_refused_on_arrival: u64,
    /// What can and cannot be measured across the two clocks.
    pub clocks: String,
}

/// `report.json` -> `network`: the round trip with a remote hardware side, split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkReport {
    /// A state's publish to the arrival at the hardware's bridge of the command
    /// answering it, in the hardware's clock (ns).
    pub hardware_round_trip: LatencySummary,
    /// The state's arrival at the controller's bridge to the command's departure from
    /// it, in the controller's clock (ns).
    pub controller_turnaround: LatencySummary,
    /// The difference of their medians: the links and both bridges' Zenoh stacks (ns).
    pub network_share_p50_ns: u64,
    /// Which clock each figure is in.
    pub clocks: String,
}

impl LatencyReport {
    /// Every latency of the run.
    pub fn of(agg: &Aggregator) -> Self {
        let s = |k| agg.summary(k);
        LatencyReport {
            wake: s(LatencyKind::Wake),
            compute: s(LatencyKind::Compute),
            command_delivery: s(LatencyKind::CommandDelivery),
            round_trip: s(LatencyKind::RoundTrip),
            state_age: s(LatencyKind::StateAge),
        }
    }
}

impl TrackingReport {
    /// The tip against its reference while running.
    pub fn of(agg: &Aggregator) -> Self {
        TrackingReport {
            ee_error_max_m: agg.tracking().max(),
            ee_error_rms_m: agg.tracking().rms(),
            orientation_error_max_rad: agg.orientation().max(),
            orientation_error_rms_rad: agg.orientation().rms(),
            joint_error_max_rad: agg.joint_error().max(),
            joint_move_error_max_rad: agg.joint_move_error().max(),
            joint_move_error_rms_rad: agg.joint_move_error().rms(),
            joint_move_samples: agg.joint_move_error().n,
            samples: agg.tracking().n,
            unknown_ticks: agg.tracking_unknown_ticks(),
        }
    }
}

impl SafetyReport {
    /// The safety counters of the run (bad senders are added by the monitor).
    pub fn of(agg: &Aggregator) -> Self {
        let mut by_reason = BTreeMap::new();
        for (i, n) in agg.rejected_by_code().iter().enumerate() {
            by_reason.insert(Reject::CODE_NAMES[i].to_string(), *n);
        }
        SafetyReport {
            safe_stop_events: agg.safe_stop_events(),
            rejected_commands: agg.hardware_rejected_commands(),
            rejected_samples: agg.rejected_samples(),
            monitor_missed: agg.monitor_missed(),
            missed_before_attach: agg.missed_before_attach(),
            rejected_states: agg.controller_rejected_states(),
            stale_states: agg.controller_stale_states(),
            missed_commands: agg.hardware_missed_commands(),
            rejected_by_reason: by_reason,
            bad_senders: Vec::new(),
        }
    }
}

impl MachineReport {
    /// The machine, and what each process got.
    pub fn of(agg: &Aggregator, meta: &RunMeta) -> Self {
        MachineReport {
            cpu: meta.machine.cpu.clone(),
            cores: meta.machine.cores,
            kernel: meta.machine.kernel.clone(),
            controller: agg.controller_process().map(ProcessReport::from),
            hardware: agg.hardware_process().map(ProcessReport::from),
            monitor: (meta.monitor_process.pid != 0).then(|| ProcessReport::from(meta.monitor_process)),
        }
    }
}

/// Why the run is incomplete: no FINAL telemetry, or a FINAL that says a signal
/// (SIGINT, SIGTERM) stopped the controller before its planned end. `None` for a run that
/// ended as planned (its duration, or an operator's stop).
fn incomplete_reason(agg: &Aggregator, meta: &RunMeta) -> Option<String> {
    match agg.final_telemetry() {
        None => Some(match &meta.stop_reason {
            Some(r) => format!("no FINAL telemetry from the controller: {r}"),
            None => "no FINAL telemetry from the controller".to_string(),
        }),
        Some(f) if f.stop_cause == stop_cause::SIGNAL => Some(format!(
            "interrupted: the controller was stopped by a signal (SIGINT or SIGTERM) after {:.3} s of {} s",
            f.t_s, f.planned_duration_s
        )),
        Some(_) => None,
    }
}

impl Report {
    /// Build the report of what `agg` has seen.
    pub fn build(agg: &Aggregator, meta: &RunMeta) -> Report {
        let observed_rate_hz = agg.last_telemetry().map(|t| t.rate_hz).filter(|r| r.is_finite() && *r > 0.0);
        let rate_hz = meta.rate_hz.or(observed_rate_hz).unwrap_or(meta.scenario_rate_hz);
        let duration_s = if agg.first_telemetry_ns.is_some() {
            agg.telemetry_span_s() + if rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 }
        } else {
            0.0
        };
        let ticks = agg.ticks();
        let misses = agg.deadline_misses();
        let incomplete_reason = incomplete_reason(agg, meta);
        let incomplete = incomplete_reason.is_some();
        let expect = agg.check().expect();
        let rules = meta.rules.unwrap_or_else(|| VerdictRules::deadline_only(meta.max_miss_fraction));
        let judgement = crate::verdict::judge(agg, &rules, rate_hz, meta.stop_reason.as_deref());
        Report {
            rate_hz,
            duration_s,
            planned_duration_s: agg.planned_duration_s(),
            stop_cause: agg.final_telemetry().map(|f| stop_cause::name(f.stop_cause).to_string()),
            ticks,
            waiting_ticks: agg.waiting_ticks(),
            deadline_misses: misses,
            overruns: agg.overruns(),
            verdict: judgement.verdict,
            verdict_reasons: judgement.reasons,
            deadline_verdict: judgement.deadline_verdict,
            verdict_rule: rules.describe(),
            max_miss_fraction: rules.max_miss_fraction,
            latency: LatencyReport::of(agg),
            tracking: TrackingReport::of(agg),
            contact_force: ContactForceReport {
                mean_n: agg.contact_force().mean(),
                std_n: agg.contact_force().std(),
                samples: agg.contact_force().n,
            },
            safety: SafetyReport::of(agg),
            machine: MachineReport::of(agg, meta),
            deadline_miss_ticks: agg.deadline_miss_ticks().to_vec(),
            deadline_miss_ticks_truncated: agg.deadline_misses_seen() > DEADLINE_MISS_KEEP as u64
                || misses > agg.deadline_miss_ticks().len() as u64,
            deadline_misses_seen: agg.deadline_misses_seen(),
            incomplete,
            incomplete_reason,
            scenario: ScenarioReport { name: meta.scenario_name.clone(), path: meta.scenario_path.clone() },
            prefix: meta.prefix.clone(),
            clock: meta.clock.clone(),
            streams: StreamsReport {
                telemetry: agg.stream(StreamKind::Telemetry),
                state: agg.stream(StreamKind::State),
                command: agg.stream(StreamKind::Command),
            },
            flags: *agg.flags(),
            rejected_examples: agg.reject_notes().to_vec(),
            monitor_elapsed_s: meta.monitor_elapsed_s,
            observed_rate_hz,
            contract_version: contract::wire::CONTRACT_VERSION,
            model_hash: format!("{:#018x}", expect.model_hash),
            joints: expect.n_joints as usize,
            recording: RecordingReport { complete: true, problems: Vec::new() },
            processes: BTreeMap::new(),
            operator_requests: Vec::new(),
            operator_requests_total: 0,
            operator_requests_dropped: 0,
            remote: None,
            network: None,
        }
    }

    /// The summary of one latency.
    pub fn latency(&self, k: LatencyKind) -> &LatencySummary {
        match k {
            LatencyKind::Wake => &self.latency.wake,
            LatencyKind::Compute => &self.latency.compute,
            LatencyKind::CommandDelivery => &self.latency.command_delivery,
            LatencyKind::RoundTrip => &self.latency.round_trip,
            LatencyKind::StateAge => &self.latency.state_age,
        }
    }

    /// What the ownership counters say against a run in which every publisher is the
    /// stack's own, restarts included (`rtbot chaos`): samples of a second publisher
    /// refused, samples refused as not the owner, publishers ignored. Empty when none.
    pub fn ownership_problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let st = &self.streams;
        for (name, c) in [("telemetry", &st.telemetry), ("state", &st.state), ("command", &st.command)] {
            if c.second_publisher > 0 {
                out.push(format!("{} {name} samples of a second publisher refused", c.second_publisher));
            }
        }
        for reason in ["not_owner", "ignored_sender"] {
            let n = self.safety.rejected_by_reason.get(reason).copied().unwrap_or(0);
            if n > 0 {
                out.push(format!("{n} samples rejected as `{reason}`"));
            }
        }
        out
    }

    /// The verdict, its reasons, the deadline figures.
    fn verdict_section(&self, m: &mut String) {
        let _ = writeln!(m, "**Verdict: {}**\n", self.verdict.as_str().to_uppercase());
        for r in &self.verdict_reasons {
            let _ = writeln!(m, "- {r}");
        }
        if !self.verdict_reasons.is_empty() {
            let _ = writeln!(m);
        }
        let _ = writeln!(
            m,
            "Deadlines: {} - {} misses in {} ticks ({} of them waiting for the hardware's first state) ({:.4} %), allowed fraction {}.{}\n",
            self.deadline_verdict.as_str(),
            self.deadline_misses,
            self.ticks,
            self.waiting_ticks,
            if self.ticks > 0 { 100.0 * self.deadline_misses as f64 / self.ticks as f64 } else { 0.0 },
            self.max_miss_fraction,
            match &self.incomplete_reason {
                Some(r) => format!(" Incomplete: {r}."),
                None => String::new(),
            }
        );
        let _ = writeln!(m, "Rule: {}.\n", self.verdict_rule);
    }

    /// The human-readable report (Markdown).
    pub fn markdown(&self) -> String {
        let mut m = String::new();
        let _ = writeln!(m, "# Run report: {} ({})\n", self.scenario.name, self.prefix);
        self.verdict_section(&mut m);
        let _ = writeln!(
            m,
            "Rate {} Hz, duration {:.3} s, overruns (skipped releases) {}, clock {}.\n",
            self.rate_hz,
            self.duration_s,
            self.overruns,
            self.clock.as_deref().unwrap_or("(not given)")
        );
        self.latency_section(&mut m);
        self.misses_section(&mut m);
        self.task_section(&mut m);
        self.safety_section(&mut m);
        self.machine_section(&mut m);
        self.network_sections(&mut m);
        m
    }

    /// `remote` (a remote monitor) and `network` (a remote hardware side), when present.
    fn network_sections(&self, m: &mut String) {
        let us = |ns: u64| ns as f64 / 1e3;
        if let Some(r) = &self.remote {
            let rt = &r.network_round_trip;
            let _ = writeln!(
                m,
                "\n## Remote\n\nWatched over Zenoh from {}. Network round trip (pings to the loop's bridge, {} of them, {} lost): p50 {:.1} us, p99 {:.1} us, max {:.1} us.\n\n{}",
                r.endpoint,
                rt.count,
                r.pings_lost,
                us(rt.p50_ns),
                us(rt.p99_ns),
                us(rt.max_ns),
                r.clocks
            );
        }
        if let Some(n) = &self.network {
            let _ = writeln!(
                m,
                "\n## Network (remote hardware side)\n\nRound trip at the hardware (state publish to command arrival, its clock): p50 {:.1} us, p99 {:.1} us; the controller's machine (state arrival to command departure): p50 {:.1} us; the network's share at p50: {:.1} us.",
                us(n.hardware_round_trip.p50_ns),
                us(n.hardware_round_trip.p99_ns),
                us(n.controller_turnaround.p50_ns),
                us(n.network_share_p50_ns)
            );
        }
    }

    /// The latency table and what each latency is.
    fn latency_section(&self, m: &mut String) {
        let us = |ns: u64| format!("{:.1}", ns as f64 / 1e3);
        let _ = writeln!(m, "## Latency (us)\n");
        let _ = writeln!(m, "| latency | count | p50 | p90 | p99 | p99.9 | p99.99 | max |");
        let _ = writeln!(m, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for k in LatencyKind::ALL {
            let l = self.latency(k);
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                k.name(),
                l.count,
                us(l.p50_ns),
                us(l.p90_ns),
                us(l.p99_ns),
                us(l.p999_ns),
                us(l.p9999_ns),
                us(l.max_ns)
            );
        }
        let _ = writeln!(m);
        for k in LatencyKind::ALL {
            let _ = writeln!(m, "- `{}`: {} (`{}.hgrm`, `{}.hlog`)", k.name(), k.description(), k.name(), k.name());
        }
    }

    /// The deadline misses, the first 50 with their ticks.
    fn misses_section(&self, m: &mut String) {
        let us = |ns: u64| format!("{:.1}", ns as f64 / 1e3);
        let _ = writeln!(m, "\n## Deadline misses\n");
        if self.deadline_miss_ticks.is_empty() {
            let _ = writeln!(m, "{} misses.", self.deadline_misses);
        } else {
            let _ = writeln!(m, "| tick | t (s) | time since start (s) | publish after release (us) |");
            let _ = writeln!(m, "|---:|---:|---:|---:|");
            for d in self.deadline_miss_ticks.iter().take(50) {
                let _ =
                    writeln!(m, "| {} | {:.4} | {:.4} | {} |", d.tick, d.t_s, d.time_s, us(d.publish_after_release_ns));
            }
            if self.deadline_miss_ticks.len() > 50 || self.deadline_miss_ticks_truncated {
                let _ = writeln!(
                    m,
                    "\n({} misses in all; the first {} are in report.json.)",
                    self.deadline_misses,
                    self.deadline_miss_ticks.len()
                );
            }
        }
    }

    /// Tracking and contact force.
    fn task_section(&self, m: &mut String) {
        let _ = writeln!(m, "\n## Task\n");
        let _ = writeln!(
            m,
            "- tracking error, tip against its reference at the instant it was measured (RUNNING ticks: {}, unknown on {} more): max {:.4} mm, RMS {:.4} mm; orientation max {:.4} deg; joints max {:.4} deg",
            self.tracking.samples,
            self.tracking.unknown_ticks,
            self.tracking.ee_error_max_m * 1e3,
            self.tracking.ee_error_rms_m * 1e3,
            self.tracking.orientation_error_max_rad.to_degrees(),
            self.tracking.joint_error_max_rad.to_degrees()
        );
        if self.tracking.joint_move_samples > 0 {
            let _ = writeln!(
                m,
                "- joint-space moves (RUNNING ticks: {}): joint error max {:.4} deg, RMS {:.4} deg",
                self.tracking.joint_move_samples,
                self.tracking.joint_move_error_max_rad.to_degrees(),
                self.tracking.joint_move_error_rms_rad.to_degrees()
            );
        }
        let _ = writeln!(
            m,
            "- contact force (states in contact: {}): mean {:.3} N, std {:.3} N",
            self.contact_force.samples, self.contact_force.mean_n, self.contact_force.std_n
        );
    }

    /// The safety counters and the publishers of bad samples.
    fn safety_section(&self, m: &mut String) {
        let s = &self.safety;
        let _ = writeln!(m, "\n## Safety and data integrity\n");
        let _ = writeln!(m, "| counter | value |\n|---|---:|");
        for (k, v) in [
            ("safe stop events", s.safe_stop_events),
            ("commands rejected by the hardware", s.rejected_commands),
            ("states rejected by the controller", s.rejected_states),
            ("samples rejected by the monitor", s.rejected_samples),
            ("samples missed by the monitor (gaps)", s.monitor_missed),
            ("samples published before the monitor attached", s.missed_before_attach),
            ("controller ticks without a fresh state", s.stale_states),
            ("hardware periods without a fresh command", s.missed_commands),
        ] {
            let _ = writeln!(m, "| {k} | {v} |");
        }
        for (k, v) in &s.rejected_by_reason {
            if *v > 0 {
                let _ = writeln!(m, "| monitor rejects: {k} | {v} |");
            }
        }
        if !s.bad_senders.is_empty() {
            let _ = writeln!(m, "\n### Publishers of bad samples\n");
            for b in &s.bad_senders {
                let _ = writeln!(m, "- {}", b.line());
            }
        }
    }

    /// The machine and what each process got.
    fn machine_section(&self, m: &mut String) {
        let mc = &self.machine;
        let _ = writeln!(m, "\n## Machine\n");
        let _ = writeln!(m, "{} ({} cores), kernel {}\n", mc.cpu, mc.cores, mc.kernel);
        let _ = writeln!(m, "| process | pid | core | policy | priority | memory locked | dma latency held |");
        let _ = writeln!(m, "|---|---:|---:|---|---:|---|---|");
        for (name, p) in [("controller", &mc.controller), ("hardware", &mc.hardware), ("monitor", &mc.monitor)] {
            match p {
                Some(p) => {
                    let _ = writeln!(
                        m,
                        "| {name} | {} | {} | {} | {} | {} | {} |",
                        p.pid,
                        p.core.map_or("-".to_string(), |c| c.to_string()),
                        p.policy,
                        p.priority,
                        p.memory_locked,
                        p.dma_latency_held
                    );
                }
                None => {
                    let _ = writeln!(m, "| {name} | (never heard from) | | | | | |");
                }
            }
        }
    }
}

/// `report.json` in `dir`.
pub fn report_path(dir: &Path) -> PathBuf {
    dir.join("report.json")
}

/// Path of the partial report the running monitor keeps up to date.
pub fn partial_report_path(dir: &Path) -> PathBuf {
    dir.join("report.partial.json")
}

/// Write `report.partial.json`: the report so far, marked incomplete with `reason`.
/// Replaced atomically (written beside it, then renamed), so a crash at any instant
/// leaves either the previous or the new version, both valid JSON. The final
/// [`write_report`] does not touch it; the monitor removes it after the final report.
///
/// `buf` is the caller's, kept from call to call: the report is serialized into it
/// without a new allocation once it has grown to the report's size (a fresh string of
/// 100 kB or more every second made the monitor's resident memory creep up in steps in
/// a 1-hour soak, through the allocator's adaptive mmap threshold).
pub fn write_partial_report(dir: &Path, report: &Report, buf: &mut Vec<u8>) -> Result<(), MonitorError> {
    buf.clear();
    serde_json::to_writer_pretty(&mut *buf, report)?;
    let p = partial_report_path(dir);
    // On disk before the rename, so that a machine crash leaves a complete file.
    rtsys::files::write_atomic(&p, buf, true).map_err(|e| MonitorError::io(&p, e))
}

/// Serialize `report` with each of its bounded lists at its bound, into `buf`, and
/// write nothing: run once at start-up, it makes `buf` reach the size the partial
/// report needs at worst, so that its serialization never reallocates while the lists
/// fill up during a long run (the deadline-miss list takes about 10 minutes at 1 kHz on
/// this machine). Returns the worst-case
/// size (bytes).
pub fn prewarm_partial_report(mut report: Report, buf: &mut Vec<u8>) -> Result<usize, MonitorError> {
    // The widest values each field can print: 24 characters for an f64, 20 for a u64,
    // and for text a control character, which JSON escapes to 6 bytes (a peer chooses
    // its node name, up to iceoryx2's 128 bytes).
    let (wide_f64, text) = (-2.2250738585072014e-308, |n: usize| "\u{1}".repeat(n));
    let miss = DeadlineMiss { tick: u64::MAX, t_s: wide_f64, time_s: wide_f64, publish_after_release_ns: u64::MAX };
    report.deadline_miss_ticks = vec![miss; DEADLINE_MISS_KEEP];
    let note = RejectNote {
        stream: "telemetry".into(),
        reason: "ignored_sender".into(),
        message: text(256),
        sequence: u64::MAX,
    };
    report.rejected_examples = vec![note; REJECT_NOTES_KEEP];
    let sender = contract::senders::SenderReport {
        service: text(128),
        publisher_id: "f".repeat(32),
        node: Some(text(128)),
        pid: Some(i32::MIN),
        accepted: u64::MAX,
        rejected: u64::MAX,
        ignored: u64::MAX,
        not_owner: u64::MAX,
        is_ignored: true,
        times_ignored: u32::MAX,
        first_reject: Some(text(256)),
    };
    report.safety.bad_senders = vec![sender; 3 * contract::senders::SENDER_SLOTS];
    report.verdict_reasons = vec![text(400); 16];
    let op =
        OperatorNote { time_s: wide_f64, request: text(8), node: Some(text(128)), pid: Some(i32::MIN), valid: true };
    report.operator_requests = vec![op; OPERATOR_NOTES_KEEP];
    (report.operator_requests_total, report.operator_requests_dropped) = (u64::MAX, u64::MAX);
    buf.clear();
    serde_json::to_writer_pretty(&mut *buf, &report)?;
    let worst = buf.len();
    // Twice that: room for what is at its narrowest here (the counters, the run's
    // metadata and the peers' process entries).
    buf.reserve(worst);
    buf.resize(2 * worst, 0);
    std::hint::black_box(&mut *buf);
    buf.clear();
    Ok(worst)
}

/// Refuse a run folder that already holds a report.
pub fn ensure_no_report(dir: &Path) -> Result<(), MonitorError> {
    let p = report_path(dir);
    if p.exists() { Err(MonitorError::ReportExists(p)) } else { Ok(()) }
}

/// Create a file that must not exist yet.
pub fn create_new(path: &Path) -> Result<std::fs::File, MonitorError> {
    std::fs::OpenOptions::new().write(true).create_new(true).open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            if path.file_name().is_some_and(|n| n == "report.json") {
                MonitorError::ReportExists(path.to_path_buf())
            } else {
                MonitorError::FileExists(path.to_path_buf())
            }
        } else {
            MonitorError::io(path, e)
        }
    })
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), MonitorError> {
    rtsys::files::write_atomic(path, bytes, false).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            if path.file_name().is_some_and(|n| n == "report.json") {
                MonitorError::ReportExists(path.to_path_buf())
            } else {
                MonitorError::FileExists(path.to_path_buf())
            }
        } else {
            MonitorError::io(path, e)
        }
    })
}

/// Write the final files into `dir`, each atomically (complete or absent): one
/// `<latency>.hgrm` per latency (values in us) and `report.md`, then `report.json`,
/// which lists in `recording.problems` every file that could not be written (these and
/// the recordings that stopped). Refuses a folder that already has a `report.json`
/// before writing anything. Returns the files written; `Err` only when `report.json`
/// itself could not be written.
pub fn write_report(dir: &Path, report: &Report, agg: &Aggregator) -> Result<Vec<PathBuf>, MonitorError> {
    ensure_no_report(dir)?;
    let mut report = report.clone();
    let mut written = Vec::new();
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for k in LatencyKind::ALL {
        let mut buf = Vec::new();
        let _ = crate::hdr::write_percentile_distribution(agg.histogram(k), 1e3, 5, &mut buf);
        files.push((dir.join(format!("{}.hgrm", k.name())), buf));
    }
    files.push((dir.join("report.md"), report.markdown().into_bytes()));
    for (p, bytes) in files {
        match write_file(&p, &bytes) {
            Ok(()) => written.push(p),
            Err(e) => report.recording.problems.push(format!("{e}")),
        }
    }
    report.recording.complete = report.recording.problems.is_empty();
    let p = report_path(dir);
    write_file(&p, serde_json::to_string_pretty(&report)?.as_bytes())?;
    written.push(p);
    Ok(written)
}

/// The `report.json` of `dir`.
pub fn read(dir: &Path) -> Result<Report, MonitorError> {
    let p = report_path(dir);
    let text = std::fs::read_to_string(&p).map_err(|e| MonitorError::io(&p, e))?;
    Ok(serde_json::from_str(&text)?)
}

/// Change the `report.json` of `dir` with `change`, then write it and `report.md` again
/// (atomically). Returns the changed report.
pub fn rewrite(dir: &Path, change: impl FnOnce(&mut Report)) -> Result<Report, MonitorError> {
    let p = report_path(dir);
    let mut report = read(dir)?;
    change(&mut report);
    let md = dir.join("report.md");
    rtsys::files::write_atomic(&md, report.markdown().as_bytes(), true).map_err(|e| MonitorError::io(&md, e))?;
    rtsys::files::write_atomic(&p, serde_json::to_string_pretty(&report)?.as_bytes(), true)
        .map_err(|e| MonitorError::io(&p, e))?;
    Ok(report)
}

/// The launcher's findings folded into the report of `dir`: how each process ended
/// (`processes`), what went wrong (`reasons`, each a verdict reason: any makes the
/// verdict fail) and files that are missing (`problems`, into `recording`). `report.json`
/// and `report.md` are rewritten atomically. Returns the amended report.
pub fn amend(
    dir: &Path,
    reasons: &[String],
    processes: &[(String, String)],
    problems: &[String],
) -> Result<Report, MonitorError> {
    rewrite(dir, |report| {
        report.processes = processes.iter().cloned().collect();
        report.recording.problems.extend_from_slice(problems);
        report.recording.complete = report.recording.problems.is_empty();
        for r in reasons {
            if !report.verdict_reasons.contains(r) {
                report.verdict_reasons.push(r.clone());
            }
        }
        if !report.verdict_reasons.is_empty() {
            report.verdict = Verdict::Fail;
        }
    })
}
