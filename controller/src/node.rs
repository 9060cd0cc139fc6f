//! The controller process: a thin real-time shell around [`crate::step::Controller`].
//!
//! Clock modes:
//! - `controller` (default): releases on an absolute CLOCK_MONOTONIC schedule
//!   (`clock_nanosleep(TIMER_ABSTIME)` to `spin_us` before the release, then a spin),
//!   takes the newest state without blocking, publishes the command and wakes the
//!   hardware with an event. Overruns: a release late by less than a period runs at
//!   once; releases more than a period in the past are skipped and counted.
//! - `hardware`: the hardware owns the clock; the controller blocks on the state
//!   event and answers each state.
//!
//! After start-up the tick makes no system call other than the clock, the sleep and
//! iceoryx2's notify/wait, never locks and never prints. iceoryx2 0.10 allocates one
//! small block per loan; the process's pool allocator (rtsys::pool) serves it without
//! touching the system allocator.

use crate::setup::{SetupError, prepare};
use crate::step::{Measured, Output};
use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, Svc, drain_from, publish_in_place, wait_event};
use contract::scenario::{ControlMode, Scenario};
use contract::senders::SenderLedger;
use contract::wire::{
    self, CommandSample, Expect, Header, OperatorSample, ProcessInfo, Ranges, Reject, SequenceTracker, StateSample,
    TelemetrySample, command_flags, kind, mode, operator_request, status, telemetry_flags,
};
use glam::DVec3;
use hdrhistogram::Histogram;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use robot::JVec;
use rtsys::clock::{Schedule, now_ns, wait_until_ns};
use rtsys::setup::RtRequest;
use rtsys::signals;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

pub use contract::scenario::ClockMode;

/// Options of the controller process.
#[derive(clap::Args, Clone, Debug)]
pub struct ControllerArgs {
    /// Scenario file.
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix: services are `rtbot/<prefix>/...`.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Tick rate (Hz), 100 to 10000; default from the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Run length (s); default from the scenario.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Who owns the clock.
    #[arg(long, value_enum, default_value_t = ClockMode::Controller)]
    pub clock: ClockMode,
    /// Run the scenario even if it passes a joint limit (the seed's own line).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Core to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not ask for SCHED_FIFO, mlockall or cpu_dma_latency.
    #[arg(long)]
    pub no_rt: bool,
    /// Override the scenario's spin before each release (us).
    #[arg(long)]
    pub spin_us: Option<u64>,
    /// Do not warm the caches with a dry-run step during the spin before each release.
    #[arg(long)]
    pub no_warm_up: bool,
    /// Write controller.json (histograms and counters) into this folder at the end.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// The hardware side is on another machine, over `rtbot bridge` (needs `--clock
    /// hardware`): its timestamps are in its own clock and are never compared with this
    /// one's (freshness and timings from each state's arrival here; commands only in
    /// answer to a fresh state, released at its publish time).
    #[arg(long)]
    pub remote_hardware: bool,
    /// Test hook: publish a wrong model hash (to test that peers refuse it).
    #[arg(long, hide = true)]
    pub test_wrong_model_hash: bool,
}

/// Ticks of end-effector references kept to match states with their instant.
const REF_RING: usize = 64;

/// Per-tick latency histograms (preallocated; recording never allocates).
struct Histograms {
    wake: Histogram<u64>,
    compute: Histogram<u64>,
    state_age: Histogram<u64>,
    round_trip: Histogram<u64>,
}

impl Histograms {
    fn new() -> Result<Self> {
        let h = || Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3).context("histogram");
        Ok(Histograms { wake: h()?, compute: h()?, state_age: h()?, round_trip: h()? })
    }
}

fn summary(h: &Histogram<u64>) -> serde_json::Value {
    serde_json::json!({
        "count": h.len(),
        "p50_ns": h.value_at_quantile(0.5),
        "p90_ns": h.value_at_quantile(0.9),
        "p99_ns": h.value_at_quantile(0.99),
        "p999_ns": h.value_at_quantile(0.999),
        "p9999_ns": h.value_at_quantile(0.9999),
        "max_ns": h.max(),
    })
}

struct Ports {
    command: Publisher<Svc, CommandSample, ()>,
    telemetry: Publisher<Svc, TelemetrySample, ()>,
    state: Subscriber<Svc, StateSample, ()>,
    operator: Subscriber<Svc, OperatorSample, ()>,
    command_ready: Notifier<Svc>,
    state_ready: iceoryx2::port::listener::Listener<Svc>,
}

/// Counters of the loop.
#[derive(Default, Debug)]
struct Counters {
    ticks: u64,
    deadline_misses: u64,
    rejected_states: u64,
    rejected_operator: u64,
    rejected_by_code: [u64; Reject::CODES],
    stale_ticks: u64,
    limit_clamped_ticks: u64,
    first_reject: Option<Reject>,
    running_ticks: u64,
    tracking_max_m: f64,
    tracking_sq_sum: f64,
    force_sum_n: f64,
    force_sq_sum: f64,
}

/// Run the controller process.
pub fn run(args: ControllerArgs) -> Result<ExitCode> {
    let scenario =
        Scenario::load(&args.scenario).with_context(|| format!("loading scenario {}", args.scenario.display()))?;
    let chain = scenario.robot.chain.clone();
    robot::dispatch(chain, Visit { args, scenario }).map_err(anyhow::Error::from)?
}

struct Visit {
    args: ControllerArgs,
    scenario: Scenario,
}

impl robot::DofVisitor for Visit {
    type Output = Result<ExitCode>;
    fn visit<const N: usize>(self, model: robot::Model<N>) -> Result<ExitCode> {
        run_n::<N>(self.args, self.scenario, model)
    }
}

fn run_n<const N: usize>(args: ControllerArgs, scenario: Scenario, model: robot::Model<N>) -> Result<ExitCode> {
    signals::install();
    let rate = args.rate.unwrap_or(scenario.rate_hz);
    contract::scenario::check_rate(rate)?;
    let duration = args.duration.unwrap_or(scenario.duration_s);
    let period_ns = (1e9 / rate).round() as u64;
    let prefix = Prefix::new(&args.prefix)?;
    let remote_hw = args.remote_hardware;
    if remote_hw && args.clock != ClockMode::Hardware {
        eprintln!("controller: --remote-hardware needs --clock hardware (a remote hardware side owns time)");
        return Ok(ExitCode::from(2));
    }
    let mut expect = Expect::for_model(&model);
    let ranges = if args.ignore_joint_limits {
        Ranges::from_model(&model.without_position_limits(), 0.2, 3.0)
    } else {
        Ranges::from_model(&model, 0.2, 3.0)
    };

    // Preflight before anything moves.
    let prepared = match prepare(model, &scenario, args.ignore_joint_limits) {
        Ok(p) => p,
        Err(e @ SetupError::Preflight(_)) => {
            eprintln!("controller: {e}");
            eprintln!("controller: refusing to move; pass --ignore-joint-limits to run it with the limits lifted");
            return Ok(ExitCode::from(2));
        }
        Err(e) => return Err(e.into()),
    };
    let mut ctl = prepared.controller;
    let cmd_mode = match prepared.mode {
        ControlMode::Torque => mode::TORQUE,
        ControlMode::Impedance => mode::IMPEDANCE,
    };
    let kp: [f64; N] = std::array::from_fn(|i| scenario.controller.kp[i]);
    let kd: [f64; N] = std::array::from_fn(|i| scenario.controller.kd[i]);

    let ipc = Ipc::new(&prefix, "controller")?;
    let ports = Ports {
        command: ipc.command_publisher()?,
        telemetry: ipc.telemetry_publisher()?,
        state: ipc.state_subscriber(8)?,
        operator: ipc.operator_subscriber()?,
        command_ready: ipc.notifier(&prefix.command_event())?,
        state_ready: ipc.listener(&prefix.state_event())?,
    };
    let sender = wire::new_sender_id();
    let published_hash = if args.test_wrong_model_hash { expect.model_hash ^ 0xdead_beef } else { expect.model_hash };

    // Real-time set-up, then say plainly what we got.
    let req = RtRequest::for_process(args.cpu, args.no_rt, scenario.controller.fifo_priority, true);
    let granted = rtsys::setup::apply(&req);
    println!(
        "controller: {} joints, {rate} Hz, {} clock, prefix {}, {}",
        N,
        args.clock.name(),
        prefix.as_str(),
        granted
    );
    let info = ProcessInfo::from_granted(&granted);
    let mut hist = Histograms::new()?;
    let mut counters = Counters::default();
    // Spin at most a quarter period: at 10 kHz a 100 us spin would be the whole period,
    // the loop would never sleep, and the kernel's RT throttling would stall it.
    let spin_ns = (args.spin_us.unwrap_or(scenario.controller.spin_us) * 1000).min(period_ns / 4);
    let deadline_ns = (scenario.controller.deadline_periods * period_ns as f64) as u64;
    // A time, like the hardware's watchdog: periods of the scenario's own rate.
    let state_timeout_ns = scenario.controller.state_timeout_periods * (1e9 / scenario.rate_hz).round() as u64;
    rtsys::setup::prefault_stack(256 * 1024);
    rtsys::pool::arm();

    let mut loop_state = LoopState::<N> {
        seq_cmd: 0,
        seq_tel: 0,
        newest: None,
        tracker: SequenceTracker::default(),
        last_delivery_ns: 0,
        state_senders: SenderLedger::default(),
        operator_senders: SenderLedger::default(),
        newest_arrival_ns: 0,
        remote_hw,
    };
    let start_ns = now_ns() + 2 * period_ns;
    let end_ns = start_ns + (duration * 1e9) as u64;
    let mut sched = Schedule::new(start_ns, period_ns);
    let mut stop_requested_by_operator = false;
    let mut ref_ring = [(u64::MAX, DVec3::ZERO); REF_RING];
    let warm_up = !args.no_warm_up;
    let mut last_measured: Option<Measured<N>> = None;
    let mut pending_flags = 0u32;

    loop {
        let (mut release, wake) = match args.clock {
            ClockMode::Controller => {
                let release = sched.next_release_ns();
                if warm_up && spin_ns > 0 && now_ns() + spin_ns < release {
                    // Sleep to the spin margin, then run the step once on the last state
                    // and undo it, so that the real step finds its code and data in the
                    // caches (this VM flushes L1 on every exit), then spin to the release.
                    rtsys::clock::sleep_until_ns(release - spin_ns);
                    pending_flags |= loop_state.take_newest(&ports.state, &expect, &ranges, &mut counters, now_ns());
                    ctl.warm_up((release.saturating_sub(start_ns)) as f64 * 1e-9, last_measured.as_ref());
                }
                (release, wait_until_ns(release, spin_ns))
            }
            ClockMode::Hardware => {
                // Woken by the hardware's state event (or by the timeout: hardware lost).
                wait_event(&ports.state_ready, Duration::from_nanos(state_timeout_ns.max(1_000_000)));
                (0, now_ns())
            }
        };
        if signals::stop_requested() || wake >= end_ns || stop_requested_by_operator {
            break;
        }
        let tick = sched.next_tick();
        // Operator requests (rare; no allocation).
        let op_senders = &mut loop_state.operator_senders;
        drain_from(&ports.operator, |origin, o| {
            let verdict = op_senders.judge(origin, wake, || {
                o.header.check(kind::OPERATOR, &expect)?;
                match o.request {
                    operator_request::RESUME | operator_request::HOLD | operator_request::STOP => Ok(()),
                    other => Err(Reject::UnknownCode(other)),
                }
            });
            match verdict {
                Ok(()) => match o.request {
                    operator_request::RESUME => ctl.request_resume(),
                    operator_request::HOLD => ctl.request_hold(),
                    _ => stop_requested_by_operator = true,
                },
                Err(_) => counters.rejected_operator += 1,
            }
        });
        let t_s = (wake.saturating_sub(start_ns)) as f64 * 1e-9;
        // Newest valid state.
        let state_flags = loop_state.take_newest(&ports.state, &expect, &ranges, &mut counters, wake)
            | std::mem::take(&mut pending_flags);
        let state_tick = loop_state.newest.as_ref().map_or(0, |s| s.header.tick);
        let (measured, state_pub, state_seq) = match &loop_state.newest {
            // Fresh: published at most `state_timeout` ago, and not from the future (remote
            // hardware, whose clock is another: arrived here at most `state_timeout` ago).
            Some(s)
                if if remote_hw {
                    wake.saturating_sub(loop_state.newest_arrival_ns) <= state_timeout_ns
                } else {
                    wake.saturating_sub(s.header.publish_time_ns) <= state_timeout_ns
                        && s.header.publish_time_ns <= wake.saturating_add(period_ns)
                } =>
            {
                let m = Measured {
                    q: JVec::<N>::from_fn(|i, _| s.q[i]),
                    qd: JVec::<N>::from_fn(|i, _| s.qd[i]),
                    force: DVec3::new(s.wrench[0], s.wrench[1], s.wrench[2]),
                    safe_stop: s.status & status::SAFE_STOP != 0,
                };
                (Some(m), s.header.publish_time_ns, s.header.sequence)
            }
            _ => (None, 0, 0),
        };
        if measured.is_none() {
            counters.stale_ticks += 1;
        }
        // The state's time in this process's clock: its publish time, or (remote hardware)
        // its arrival here.
        let state_t = if remote_hw && state_pub > 0 { loop_state.newest_arrival_ns } else { state_pub };
        if args.clock == ClockMode::Hardware {
            // The hardware's publish time is this tick's release.
            release = if state_t > 0 { state_t.min(wake) } else { wake };
        }
        let mut out: Output<N> = ctl.step(t_s, measured.as_ref());
        let compute_done = now_ns();
        let hw_safe_stop = measured.as_ref().is_some_and(|m| m.safe_stop);
        // Position-controlled hardware announces it; it then gets position commands (the
        // feed-forward torque is still computed and reported, not applied).
        let hw_position = loop_state.newest.as_ref().is_some_and(|s| s.control_mode == mode::POSITION);
        let seq = {
            loop_state.seq_cmd += 1;
            loop_state.seq_cmd
        };
        let mut stamped = now_ns();
        // A remote hardware side gets commands only in answer to a fresh state.
        let answer = !(remote_hw && state_pub == 0);
        if answer {
            let _ = publish_in_place(&ports.command, |c| {
                c.header = Header::new(kind::COMMAND, &expect, sender);
                c.header.model_hash = published_hash;
                c.header.sequence = seq;
                c.header.tick = tick;
                c.mode = if out.hold {
                    mode::HOLD
                } else if hw_position {
                    mode::POSITION
                } else {
                    cmd_mode
                };
                c.flags = if out.resume { command_flags::RESUME } else { 0 };
                // Remote hardware: released at the answered state's publish time, in the clock
                // of the hardware that checks it; the deadline stays in this clock.
                c.release_time_ns = if remote_hw { state_pub } else { release };
                c.deadline_ns = release + deadline_ns;
                c.answers_state_sequence = state_seq;
                c.answers_state_publish_ns = state_pub;
                for i in 0..N {
                    c.q_d[i] = out.q_d[i];
                    c.qd_d[i] = out.qd_d[i];
                    c.qdd_d[i] = out.qdd_d[i];
                    c.tau_ff[i] = out.tau_ff[i];
                    c.tau_fb[i] = if hw_position { 0.0 } else { out.tau_fb[i] };
                    c.kp[i] = kp[i];
                    c.kd[i] = kd[i];
                }
                c.wrench_ff = out.wrench.to_array();
                let t = now_ns();
                c.header.publish_time_ns = t;
                stamped = t;
            });
            let _ = ports.command_ready.notify();
        }
        // The command's publish time (as the contract defines it) decides the deadline.
        let published = stamped;
        // After the command is out: the measured end-effector position, and the tracking
        // error against the reference of the instant the state was measured at (a state
        // answering tick k shows the arm at the release of tick k + 1).
        ref_ring[(tick % REF_RING as u64) as usize] = (tick, out.ee_ref);
        if let Some(m) = &measured {
            out.ee = ctl.end_effector(&m.q);
            out.tracking_error_m = 0.0;
            let at = state_tick.wrapping_add(1);
            let (t_at, r_at) = ref_ring[(at % REF_RING as u64) as usize];
            if !out.hold && t_at == at {
                out.tracking_error_m = (r_at - out.ee).length();
            }
        }
        last_measured = measured;
        let missed = published > release + deadline_ns;
        counters.ticks += 1;
        if missed {
            counters.deadline_misses += 1;
        }
        if out.limit_clamped {
            counters.limit_clamped_ticks += 1;
        }
        if out.phase == wire::phase::RUNNING
            && let Some(m) = &measured
        {
            counters.running_ticks += 1;
            counters.tracking_max_m = counters.tracking_max_m.max(out.tracking_error_m);
            counters.tracking_sq_sum += out.tracking_error_m * out.tracking_error_m;
            counters.force_sum_n += m.force.x;
            counters.force_sq_sum += m.force.x * m.force.x;
        }
        let wake_latency = wake.saturating_sub(release);
        let compute = compute_done.saturating_sub(wake);
        let state_age = if state_t > 0 { wake.saturating_sub(state_t) } else { 0 };
        let round_trip = if state_t > 0 { published.saturating_sub(state_t) } else { 0 };
        hist.wake.saturating_record(wake_latency.max(1));
        hist.compute.saturating_record(compute.max(1));
        if state_pub > 0 {
            hist.state_age.saturating_record(state_age.max(1));
            hist.round_trip.saturating_record(round_trip.max(1));
        }
        // Advance the schedule (controller clock), counting skipped releases.
        let skipped = if args.clock == ClockMode::Controller { sched.advance(now_ns()) } else { sched.advance(0) };
        let mut flags = state_flags;
        if missed {
            flags |= telemetry_flags::DEADLINE_MISS;
        }
        if skipped > 0 {
            flags |= telemetry_flags::OVERRUN;
        }
        if measured.is_none() {
            flags |= telemetry_flags::HARDWARE_LOST;
        }
        if hw_safe_stop {
            flags |= telemetry_flags::HARDWARE_SAFE_STOP;
        }
        if out.limit_clamped {
            flags |= telemetry_flags::LIMIT_CLAMPED;
        }
        let tel_seq = {
            loop_state.seq_tel += 1;
            loop_state.seq_tel
        };
        let delivery = loop_state.last_delivery_ns;
        let q_meas: [f64; N] = match &measured {
            Some(m) => std::array::from_fn(|i| m.q[i]),
            None => [0.0; N],
        };
        let force = measured.as_ref().map_or(DVec3::ZERO, |m| m.force);
        let _ = publish_in_place(&ports.telemetry, |t| {
            t.header = Header::new(kind::TELEMETRY, &expect, sender);
            t.header.sequence = tel_seq;
            t.header.tick = tick;
            t.flags = flags;
            t.phase = out.phase;
            t.rate_hz = rate;
            t.t_s = out.t_traj_s;
            t.release_ns = release;
            t.wake_ns = wake;
            t.publish_ns = published;
            t.wake_latency_ns = wake_latency;
            t.compute_ns = compute;
            t.state_age_ns = state_age;
            t.round_trip_ns = round_trip;
            t.command_delivery_ns = delivery;
            t.overruns_total = sched.overruns();
            t.deadline_misses_total = counters.deadline_misses;
            t.rejected_states_total = counters.rejected_states;
            t.stale_states_total = counters.stale_ticks;
            t.q[..N].copy_from_slice(&q_meas);
            for i in 0..N {
                t.q_d[i] = out.q_d[i];
                t.tau[i] = out.tau_ff[i] + out.tau_fb[i];
            }
            t.ee_ref = out.ee_ref.to_array();
            t.ee = out.ee.to_array();
            t.force = force.to_array();
            t.tracking_error_m = out.tracking_error_m;
            t.process = info;
            t.header.publish_time_ns = now_ns();
        });
    }

    // Final samples: hold, and tell the monitor the run is over.
    loop_state.seq_cmd += 1;
    let _ = publish_in_place(&ports.command, |c| {
        c.header = Header::new(kind::COMMAND, &expect, sender);
        c.header.model_hash = published_hash;
        c.header.sequence = loop_state.seq_cmd;
        c.header.tick = sched.next_tick();
        c.mode = mode::HOLD;
        c.flags = command_flags::FINAL;
        let t = now_ns();
        c.release_time_ns = t;
        c.deadline_ns = t + deadline_ns;
        if remote_hw && let Some(s) = &loop_state.newest {
            // Remote hardware: the final hold answers the newest state, in its clock.
            c.release_time_ns = s.header.publish_time_ns;
            c.answers_state_sequence = s.header.sequence;
            c.answers_state_publish_ns = s.header.publish_time_ns;
        }
        c.header.publish_time_ns = t;
    });
    let _ = ports.command_ready.notify();
    loop_state.seq_tel += 1;
    let _ = publish_in_place(&ports.telemetry, |t| {
        t.header = Header::new(kind::TELEMETRY, &expect, sender);
        t.header.sequence = loop_state.seq_tel;
        t.header.tick = sched.next_tick();
        t.flags = telemetry_flags::FINAL;
        t.phase = wire::phase::FINISHED;
        t.rate_hz = rate;
        t.overruns_total = sched.overruns();
        t.deadline_misses_total = counters.deadline_misses;
        t.rejected_states_total = counters.rejected_states;
        t.stale_states_total = counters.stale_ticks;
        t.process = info;
        t.header.publish_time_ns = now_ns();
    });
    expect.model_hash = published_hash;
    let _ = expect;
    let n_run = counters.running_ticks.max(1) as f64;
    let force_mean = counters.force_sum_n / n_run;
    let force_std = (counters.force_sq_sum / n_run - force_mean * force_mean).max(0.0).sqrt();
    println!(
        "controller: tracking error max {:.1} um rms {:.1} um, contact force {:.2} +/- {:.2} N over {} running ticks",
        counters.tracking_max_m * 1e6,
        (counters.tracking_sq_sum / n_run).sqrt() * 1e6,
        force_mean,
        force_std,
        counters.running_ticks
    );
    println!(
        "controller: {} ticks, {} deadline misses, {} overruns, {} stale-state ticks, {} rejected states{}; wake p50 {:.1} us p99 {:.1} us max {:.1} us; compute p50 {:.2} us",
        counters.ticks,
        counters.deadline_misses,
        sched.overruns(),
        counters.stale_ticks,
        counters.rejected_states,
        counters.first_reject.as_ref().map(|r| format!(" (first: {r})")).unwrap_or_default(),
        hist.wake.value_at_quantile(0.5) as f64 / 1e3,
        hist.wake.value_at_quantile(0.99) as f64 / 1e3,
        hist.wake.max() as f64 / 1e3,
        hist.compute.value_at_quantile(0.5) as f64 / 1e3,
    );
    // Named off the loop: the publishers of bad states or operator requests still connected.
    let mut bad_senders = ipc.bad_sender_reports::<StateSample>(&prefix.state(), &loop_state.state_senders);
    bad_senders.extend(ipc.bad_sender_reports::<OperatorSample>(&prefix.operator(), &loop_state.operator_senders));
    for b in &bad_senders {
        println!("controller: bad samples from {}", b.line());
    }
    if let Some(dir) = &args.run_dir {
        let rejected: serde_json::Map<String, serde_json::Value> =
            Reject::by_reason(&counters.rejected_by_code).map(|(n, c)| (n.to_string(), serde_json::json!(c))).collect();
        let doc = serde_json::json!({
            "rate_hz": rate,
            "clock": args.clock.name(),
            "ticks": counters.ticks,
            "deadline_misses": counters.deadline_misses,
            "overruns": sched.overruns(),
            "stale_state_ticks": counters.stale_ticks,
            "rejected_states": counters.rejected_states,
            "rejected_states_by_reason": rejected,
            "rejected_operator_requests": counters.rejected_operator,
            "bad_senders": bad_senders,
            "limit_clamped_ticks": counters.limit_clamped_ticks,
            "latency": {
                "wake": summary(&hist.wake),
                "compute": summary(&hist.compute),
                "state_age": summary(&hist.state_age),
                "round_trip": summary(&hist.round_trip),
            },
            "process": {
                "pid": info.pid, "core": info.core, "policy": if info.sched_policy == 1 { "SCHED_FIFO" } else { "SCHED_OTHER" },
                "priority": info.sched_priority, "memory_locked": info.memory_locked == 1, "dma_latency_held": info.dma_latency_held == 1,
                "granted": granted.to_string(),
            },
            "preflight": {
                "min_manipulability": prepared.preflight.min_manipulability,
                "q_min_deg": prepared.preflight.q_min.iter().map(|x| x.to_degrees()).collect::<Vec<_>>(),
                "q_max_deg": prepared.preflight.q_max.iter().map(|x| x.to_degrees()).collect::<Vec<_>>(),
            },
        });
        std::fs::create_dir_all(dir).ok();
        let path = dir.join("controller.json");
        std::fs::write(&path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    drop(granted);
    Ok(ExitCode::SUCCESS)
}

struct LoopState<const N: usize> {
    seq_cmd: u64,
    seq_tel: u64,
    newest: Option<StateSample>,
    tracker: SequenceTracker,
    last_delivery_ns: u64,
    /// Publishers of states and of operator requests; a run of bad samples gets one ignored.
    state_senders: SenderLedger,
    operator_senders: SenderLedger,
    /// When the newest valid state was taken, in this process's clock.
    newest_arrival_ns: u64,
    /// The hardware is remote: its clock is another (`--remote-hardware`).
    remote_hw: bool,
}

impl<const N: usize> LoopState<N> {
    /// Drain the state subscriber, keep the newest valid sample, count the rest.
    /// Returns telemetry flags.
    #[inline]
    fn take_newest(
        &mut self,
        sub: &Subscriber<Svc, StateSample, ()>,
        expect: &Expect,
        ranges: &Ranges<N>,
        counters: &mut Counters,
        now_ns: u64,
    ) -> u32 {
        let mut flags = 0;
        let senders = &mut self.state_senders;
        drain_from(sub, |origin, s| match senders.judge(origin, now_ns, || s.validate(expect, ranges)) {
            Ok(()) => {
                self.tracker.observe(&s.header);
                self.newest_arrival_ns = now_ns;
                // Receipt minus publish is a delivery time only within one clock.
                if !self.remote_hw && s.command_sequence > 0 && s.command_receive_ns >= s.command_publish_ns {
                    self.last_delivery_ns = s.command_receive_ns - s.command_publish_ns;
                }
                self.newest = Some(*s);
            }
            Err(r) => {
                counters.rejected_states += 1;
                counters.rejected_by_code[r.code()] += 1;
                if counters.first_reject.is_none() {
                    counters.first_reject = Some(r);
                }
                flags |= telemetry_flags::STATE_REJECTED;
            }
        });
        flags
    }
}
