//! The controller process: a thin real-time shell around [`crate::step::Controller`],
//! as a lifecycle ([`ControllerNode`]: configure, activate, tick, deactivate).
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
//! One tick, one file per step: [`intake`] (newest valid state, operator requests),
//! [`crate::step`] (the algorithm), [`outbox`] (command, then telemetry), [`stats`]
//! (histograms and counters); [`report`] writes `controller.json` at the end.
//!
//! After start-up the tick makes no system call other than the clock, the sleep and
//! iceoryx2's notify/wait, never locks and never prints. iceoryx2 0.10 allocates one
//! small block per loan; the process's pool allocator (rtsys::pool) serves it without
//! touching the system allocator.

mod args;
mod intake;
mod outbox;
mod report;
mod stats;
mod tracking;

pub use args::ControllerArgs;
pub use contract::scenario::ClockMode;

use crate::setup::{Lifted, SetupError, prepare_with};
use crate::step::{Controller, Measured, Output};
use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, Svc, wait_event};
use contract::scenario::{ControlMode, Scenario};
use contract::wire::{
    self, CommandSample, Expect, OperatorSample, ProcessInfo, Ranges, StateSample, TelemetryFlags, TelemetrySample,
    stop_cause,
};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use intake::{FreshState, OperatorIntake, StateIntake};
use outbox::{Measurement, Outbox, TickRecord};
use robot::preflight::PreflightReport;
use rtsys::clock::{Schedule, now_ns, wait_until_ns};
use rtsys::setup::{RtGranted, RtRequest};
use rtsys::signals;
use stats::{Counters, Histograms};
use std::process::ExitCode;
use std::time::Duration;
use tracking::{RefPoint, RefRing};

/// The longest wait for the hardware's first state that does not shorten the run (s):
/// a later first state leaves the run less than its duration, which the verdict says.
pub const FIRST_STATE_WAIT_S: f64 = 20.0;

/// Run the controller process: configure, activate, tick until the end, deactivate.
pub fn run(args: ControllerArgs) -> Result<ExitCode> {
    let scenario = Scenario::load(&args.scenario).context("cannot load the scenario")?;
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
        signals::install();
        let mut node = match ControllerNode::<N>::configure(self.args, &self.scenario, model)? {
            Configured::Ready(node) => node,
            Configured::Refused(code) => return Ok(code),
        };
        node.activate();
        while node.tick() == Tick::Continue {}
        node.deactivate()
    }
}

/// What [`ControllerNode::configure`] gives.
pub enum Configured<const N: usize> {
    /// Ready to activate.
    Ready(Box<ControllerNode<N>>),
    /// The scenario was refused before anything moved (the message is printed): exit 2.
    Refused(ExitCode),
}

/// Whether the loop goes on after a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tick {
    /// Run the next tick.
    Continue,
    /// The run is over (duration, signal or operator).
    Stop,
}

/// The loop's fixed timing.
struct Timing {
    rate_hz: f64,
    period_ns: u64,
    deadline_ns: u64,
    spin_ns: u64,
    /// A state older than this is stale: periods of the scenario's own rate (ns).
    state_timeout_ns: u64,
    duration_s: f64,
    clock: ClockMode,
    warm_up: bool,
    fifo_priority: i32,
}

/// The subscribing ports.
struct Inbox {
    state: Subscriber<Svc, StateSample, ()>,
    operator: Subscriber<Svc, OperatorSample, ()>,
    state_ready: Listener<Svc>,
}

/// The controller process as a lifecycle: [`ControllerNode::configure`] (scenario,
/// preflight, ports), [`ControllerNode::activate`] (real-time set-up, the clock
/// starts), [`ControllerNode::tick`] once per period, [`ControllerNode::deactivate`]
/// (closing samples, summary, `controller.json`).
pub struct ControllerNode<const N: usize> {
    args: ControllerArgs,
    timing: Timing,
    ctl: Controller<N>,
    preflight: PreflightReport<N>,
    ipc: Ipc,
    prefix: Prefix,
    inbox: Inbox,
    outbox: Outbox<N>,
    states: StateIntake<N>,
    operator: OperatorIntake,
    hist: Histograms,
    counters: Counters,
    sched: Schedule,
    start_ns: u64,
    end_ns: u64,
    /// When the hardware's first fresh state was taken (ns).
    first_state_ns: Option<u64>,
    refs: RefRing<N>,
    last_measured: Option<Measured<N>>,
    pending_flags: TelemetryFlags,
    stop_by_operator: bool,
    /// Why the run ended ([`stop_cause`]).
    stop_cause: u32,
    granted: Option<RtGranted>,
}

impl Inbox {
    /// Subscribe to the states (buffer of 8) and the operator, and listen for the state event.
    fn open(ipc: &Ipc, prefix: &Prefix) -> Result<Inbox> {
        Ok(Inbox {
            state: ipc.state_subscriber(8)?,
            operator: ipc.operator_subscriber()?,
            state_ready: ipc.listener(&prefix.state_event())?,
        })
    }
}

/// The publisher `opened`, or `None` (the message, naming the owner, printed) when a live
/// controller already owns the service (the command service, or the telemetry service in
/// a race between two controllers starting at once), or another program made it with
/// room for a second publisher.
fn owned_or_refused<P>(opened: Result<P, contract::ports::PortError>) -> Result<Option<P>> {
    match opened {
        Err(e) if e.is_ownership_refusal() => {
            eprintln!("controller: {e}");
            Ok(None)
        }
        other => Ok(Some(other?)),
    }
}

/// What the outbox takes from configure: the options, the scenario (gains), the loop's
/// timing, the model identity the commands carry and the control mode.
struct OutboxSettings<'a> {
    args: &'a ControllerArgs,
    scenario: &'a Scenario,
    timing: &'a Timing,
    expect: Expect,
    mode: ControlMode,
}

/// Open the command event, and fill the outbox around the already opened `command` and
/// `telemetry` ports (sequence numbers from 0, a fresh sender id).
fn open_outbox<const N: usize>(
    ipc: &Ipc,
    prefix: &Prefix,
    (command, telemetry): (Publisher<Svc, CommandSample, ()>, Publisher<Svc, TelemetrySample, ()>),
    s: &OutboxSettings<'_>,
) -> Result<Outbox<N>> {
    let OutboxSettings { args, scenario, timing, expect, .. } = *s;
    let c = &scenario.controller;
    Ok(Outbox {
        command,
        telemetry,
        command_ready: ipc.notifier(&prefix.command_event())?,
        expect,
        published_hash: if args.test_wrong_model_hash { expect.model_hash ^ 0xdead_beef } else { expect.model_hash },
        sender: wire::new_sender_id(),
        seq_cmd: 0,
        seq_tel: 0,
        kp: std::array::from_fn(|i| c.kp[i]),
        kd: std::array::from_fn(|i| c.kd[i]),
        control_mode: s.mode,
        deadline_ns: timing.deadline_ns,
        rate_hz: timing.rate_hz,
        planned_duration_s: timing.duration_s,
        info: ProcessInfo::default(),
        remote_hw: args.remote_hardware,
        last_answered: None,
    })
}

/// The longest a state is carried forward (s), as long as the hardware extrapolates an
/// impedance command's motion.
pub const PREDICT_MAX_S: f64 = 0.1;

impl<const N: usize> ControllerNode<N> {
    /// Check the options and the scenario (preflight before anything moves), build the
    /// controller and open the ports.
    pub fn configure(args: ControllerArgs, scenario: &Scenario, model: robot::Model<N>) -> Result<Configured<N>> {
        let timing = timing(&args, scenario)?;
        let prefix = Prefix::new(&args.prefix)?;
        if args.remote_hardware && args.clock != ClockMode::Hardware {
            eprintln!("controller: --remote-hardware needs --clock hardware (a remote hardware side owns time)");
            return Ok(Configured::Refused(ExitCode::from(2)));
        }
        let expect = Expect::for_model(&model);
        let limits_model = if args.ignore_joint_limits { model.without_position_limits() } else { model.clone() };
        let ranges = Ranges::from_model(&limits_model, 0.2, 3.0);
        let lifted = Lifted { joint_limits: args.ignore_joint_limits, effort_limits: args.ignore_effort_limits };
        let prepared = match prepare_with(model, scenario, lifted) {
            Ok(p) => p,
            // A refused start or trajectory: the launcher's message (its `check`), exit 2.
            Err(e @ (SetupError::Preflight(_) | SetupError::Start { .. })) => {
                eprintln!("controller: {e}; refusing to move");
                return Ok(Configured::Refused(ExitCode::from(2)));
            }
            Err(e) => return Err(e.into()),
        };
        let ipc = Ipc::new(&prefix, "controller")?;
        // One commander per robot: a live controller on this prefix is named, and refused.
        // Telemetry is the controller's too: one per prefix (the command service refused
        // a second controller already; this catches a race between two starting).
        let Some(command) = owned_or_refused(ipc.command_publisher())? else {
            return Ok(Configured::Refused(ExitCode::from(2)));
        };
        let Some(telemetry) = owned_or_refused(ipc.telemetry_publisher())? else {
            return Ok(Configured::Refused(ExitCode::from(2)));
        };
        let inbox = Inbox::open(&ipc, &prefix)?;
        let settings = OutboxSettings { args: &args, scenario, timing: &timing, expect, mode: prepared.mode };
        let outbox = open_outbox(&ipc, &prefix, (command, telemetry), &settings)?;
        let states = StateIntake::new(expect, ranges, timing.state_timeout_ns, timing.period_ns, args.remote_hardware);
        let period_ns = timing.period_ns;
        Ok(Configured::Ready(Box::new(ControllerNode {
            args,
            sched: Schedule::new(0, timing.period_ns),
            timing,
            ctl: prepared.controller,
            preflight: prepared.preflight,
            ipc,
            prefix,
            inbox,
            outbox,
            states,
            operator: OperatorIntake::default(),
            hist: Histograms::new().context("histogram")?,
            counters: Counters::default(),
            start_ns: 0,
            end_ns: 0,
            first_state_ns: None,
            refs: RefRing::new(period_ns / 2),
            last_measured: None,
            pending_flags: TelemetryFlags::empty(),
            stop_by_operator: false,
            stop_cause: stop_cause::NONE,
            granted: None,
        })))
    }

    /// Real-time set-up (pinning, SCHED_FIFO, mlockall, cpu_dma_latency), reported in
    /// one line; then the clock starts two periods from now.
    pub fn activate(&mut self) {
        let req = RtRequest::for_process(self.args.cpu, self.args.no_rt, self.timing.fifo_priority, true);
        let granted = rtsys::setup::apply(&req);
        println!(
            "controller: {} joints, law {}, {} Hz, {} clock, prefix {}, {}",
            N,
            self.ctl.law_name(),
            self.timing.rate_hz,
            self.timing.clock.name(),
            self.prefix.as_str(),
            granted
        );
        self.outbox.info = ProcessInfo::from_granted(&granted);
        self.granted = Some(granted);
        rtsys::setup::prefault_stack(256 * 1024);
        rtsys::pool::arm();
        self.start_ns = now_ns() + 2 * self.timing.period_ns;
        self.end_ns = self.start_ns + (self.timing.duration_s * 1e9) as u64;
        self.sched = Schedule::new(self.start_ns, self.timing.period_ns);
    }

    /// One tick: wait for the release, take what came in, step, publish the command,
    /// then measure and publish telemetry. `Stop` when the run is over.
    #[inline]
    pub fn tick(&mut self) -> Tick {
        let (release, wake) = self.wait_for_release();
        if let Some(cause) = self.stop_cause_at(wake) {
            self.stop_cause = cause;
            return Tick::Stop;
        }
        let tick = self.sched.next_tick();
        let (inbox, counters) = (&self.inbox, &mut self.counters);
        self.stop_by_operator |=
            self.operator.drain(&inbox.operator, &self.outbox.expect, &mut self.ctl, counters, wake);
        // States are judged at the time they are taken: after a stall since the wake-up
        // (an operator connecting, the VM), a state published meanwhile is not from
        // the future.
        let taken = now_ns();
        let state_flags = self.states.drain(&inbox.state, counters, taken) | std::mem::take(&mut self.pending_flags);
        let fresh = self.states.fresh(taken);
        self.count_freshness(fresh.is_some(), wake);
        // Hardware clock: the hardware's publish time is this tick's release.
        let release = match (self.timing.clock, &fresh) {
            (ClockMode::Hardware, Some(f)) => f.local_ns.min(wake),
            (ClockMode::Hardware, None) => wake,
            (ClockMode::Controller, _) => release,
        };
        let law_state = fresh.as_ref().map(|f| self.law_state(f, release));
        // The reference's instant: the release (controller clock: the grid the states
        // are stamped on and the instant `prepare` computed ahead for), or the wake-up
        // (hardware clock; and after a stall of more than a period before the wake-up,
        // so that the step sees the gap on this tick and its reference is for now).
        let on_grid = self.timing.clock == ClockMode::Controller && wake <= release + self.timing.period_ns;
        let t_ref_ns = if on_grid { release } else { wake };
        let t_s = self.since_start_s(t_ref_ns);
        let step_start = now_ns();
        let out = self.ctl.step(t_s, law_state.as_ref());
        let compute_done = now_ns();
        self.hist.step.saturating_record(compute_done.saturating_sub(step_start).max(1));
        // A remote hardware side gets commands only in answer to a fresh state.
        let published = if self.outbox.remote_hw && fresh.is_none() {
            now_ns()
        } else {
            let answered = fresh.as_ref().zip(law_state.as_ref());
            self.outbox.send_command(&out, tick, release, answered, self.states.position_hardware())
        };
        let predicted = fresh.as_ref().zip(law_state.as_ref()).is_some_and(|(f, l)| f.measured != *l);
        let m = self.measure(&out, t_ref_ns, fresh.as_ref(), predicted);
        self.last_measured = fresh.map(|f| f.measured);
        let record = self.account(&out, &m, tick, state_flags, (release, wake, compute_done, published), fresh);
        self.outbox.send_telemetry(&out, &record, &self.counters);
        Tick::Continue
    }

    /// Count a tick without a fresh state as waiting (before the hardware's first state)
    /// or stale (after it). The run's duration counts from the hardware's first state,
    /// so that a hardware side that takes long to start (a Python driver importing
    /// MuJoCo) does not eat into it; one that never starts ends the run at the duration.
    #[inline]
    fn count_freshness(&mut self, fresh: bool, wake: u64) {
        match (fresh, self.first_state_ns) {
            (false, None) => self.counters.waiting_ticks += 1,
            (false, Some(_)) => self.counters.stale_ticks += 1,
            (true, None) => {
                self.first_state_ns = Some(wake);
                let duration_ns = (self.timing.duration_s * 1e9) as u64;
                // At most FIRST_STATE_WAIT_S late: the launcher's monitor waits 30 s more.
                let latest = self.start_ns.saturating_add((FIRST_STATE_WAIT_S * 1e9) as u64);
                self.end_ns = self.end_ns.max(wake.min(latest).saturating_add(duration_ns));
            }
            (true, Some(_)) => {}
        }
    }

    /// The controller's time (s) at `ns` (CLOCK_MONOTONIC): since the clock's start. One
    /// expression for `prepare` and the step, whose instants must compare equal.
    #[inline]
    fn since_start_s(&self, ns: u64) -> f64 {
        ns.saturating_sub(self.start_ns) as f64 * 1e-9
    }

    /// Why the run ends at `wake`, if it does: a signal, the duration, an operator.
    #[inline]
    fn stop_cause_at(&self, wake: u64) -> Option<u32> {
        if signals::stop_requested() {
            Some(stop_cause::SIGNAL)
        } else if self.stop_by_operator {
            Some(stop_cause::OPERATOR)
        } else if wake >= self.end_ns {
            Some(stop_cause::DURATION)
        } else {
            None
        }
    }

    /// Controller clock: sleep to the spin margin, compute the reference half of the
    /// release's step ahead ([`Controller::prepare`], which also warms the caches for
    /// the rest: this VM flushes L1 on every exit), then spin to the release. Hardware
    /// clock: block on the state event (or its timeout: hardware lost). Returns
    /// `(release, wake)` (ns; release 0 in hardware clock).
    #[inline]
    fn wait_for_release(&mut self) -> (u64, u64) {
        match self.timing.clock {
            ClockMode::Controller => {
                let release = self.sched.next_release_ns();
                let spin = self.timing.spin_ns;
                if self.timing.warm_up && spin > 0 && now_ns() + spin < release {
                    rtsys::clock::sleep_until_ns(release - spin);
                    self.pending_flags |= self.states.drain(&self.inbox.state, &mut self.counters, now_ns());
                    let t = self.since_start_s(release);
                    let t0 = now_ns();
                    self.ctl.prepare(t, self.last_measured.as_ref());
                    self.hist.prepare.saturating_record(now_ns().saturating_sub(t0).max(1));
                }
                (release, wait_until_ns(release, spin))
            }
            ClockMode::Hardware => {
                let timeout = Duration::from_nanos(self.timing.state_timeout_ns.max(1_000_000));
                wait_event(&self.inbox.state_ready, timeout);
                (0, now_ns())
            }
        }
    }

    /// What the law answers for the fresh state `f` at the tick's `release` (ns). In the
    /// controller clock of a local hardware side, a state older than a period at the
    /// release (the hardware side or the machine stalled; the hardware waits up to 1.5
    /// periods for a late command, so a late wake-up alone does not age it; or the
    /// scenario's `transport_delay_periods` is 2 or more) is carried forward to the
    /// release, by at most [`PREDICT_MAX_S`]: the hardware ran its own gap with the
    /// command in force, so the arm is there. In the hardware clock the hardware applies
    /// the answer from the state's own instant: the state as it is.
    #[inline]
    fn law_state(&self, f: &FreshState<N>, release: u64) -> Measured<N> {
        if self.timing.clock != ClockMode::Controller || self.outbox.remote_hw {
            return f.measured;
        }
        let age_s = (release.saturating_sub(f.measured_at_ns) as f64 * 1e-9).min(PREDICT_MAX_S);
        f.measured.predicted(age_s, self.timing.period_ns as f64 * 1e-9)
    }

    /// After the command is out: keep this tick's reference (for its instant `t_ref_ns`,
    /// ns), then the measured tip pose and the tracking errors against the
    /// reference at the instant the state describes ([`tracking`]); `predicted`: the law
    /// answered the state carried forward, so its tip is not the measured one.
    #[inline]
    fn measure(
        &mut self,
        out: &Output<N>,
        t_ref_ns: u64,
        fresh: Option<&FreshState<N>>,
        predicted: bool,
    ) -> Measurement<N> {
        self.refs.push(RefPoint { t_ns: t_ref_ns, pos: out.ee_ref, rot: out.ee_ref_rot, q_d: out.q_d, held: out.hold });
        let Some(f) = fresh else { return Measurement::none() };
        let (pos, rot) = match out.ee {
            Some(ee) if !predicted => ee,
            _ => self.ctl.end_effector(&f.measured.q),
        };
        let errors = self.refs.at(f.measured_at_ns).map(|r| tracking::errors(&r, pos, rot, &f.measured.q));
        Measurement { fresh: Some(*f), ee: pos, ee_rot: rot, errors }
    }

    /// Count the tick, record its latencies, advance the schedule; returns what the
    /// telemetry sample carries. `times` are `(release, wake, compute_done, published)` (ns).
    #[inline]
    fn account(
        &mut self,
        out: &Output<N>,
        m: &Measurement<N>,
        tick: u64,
        state_flags: TelemetryFlags,
        times: (u64, u64, u64, u64),
        fresh: Option<FreshState<N>>,
    ) -> TickRecord<N> {
        let (release, wake, compute_done, published) = times;
        let c = &mut self.counters;
        let missed = published > release + self.timing.deadline_ns;
        c.ticks += 1;
        c.deadline_misses += u64::from(missed);
        c.limit_clamped_ticks += u64::from(out.limit_clamped);
        if out.phase == wire::phase::RUNNING {
            match (&m.errors, &fresh) {
                (Some(e), Some(f)) => c.running_tick(e.position_m, f.measured.force.length()),
                _ => c.tracking_unknown_ticks += 1,
            }
        }
        let state_pub = fresh.map_or(0, |f| f.local_ns);
        let wake_latency_ns = wake.saturating_sub(release);
        let compute_ns = compute_done.saturating_sub(wake);
        let state_age_ns = if state_pub > 0 { wake.saturating_sub(state_pub) } else { 0 };
        let round_trip_ns = if state_pub > 0 { published.saturating_sub(state_pub) } else { 0 };
        self.hist.wake.saturating_record(wake_latency_ns.max(1));
        self.hist.compute.saturating_record(compute_ns.max(1));
        if state_pub > 0 {
            self.hist.state_age.saturating_record(state_age_ns.max(1));
            self.hist.round_trip.saturating_record(round_trip_ns.max(1));
        }
        // Advance the schedule (controller clock), counting skipped releases.
        let now = if self.timing.clock == ClockMode::Controller { now_ns() } else { 0 };
        let skipped = self.sched.advance(now);
        let mut flags = state_flags;
        flags.set(TelemetryFlags::DEADLINE_MISS, missed);
        flags.set(TelemetryFlags::OVERRUN, skipped > 0);
        flags.set(TelemetryFlags::HARDWARE_LOST, fresh.is_none());
        flags.set(TelemetryFlags::HARDWARE_SAFE_STOP, fresh.is_some_and(|f| f.measured.safe_stop));
        flags.set(TelemetryFlags::LIMIT_CLAMPED, out.limit_clamped);
        flags.set(TelemetryFlags::JOINT_MOVE, out.joint_move);
        flags.set(TelemetryFlags::TRACKING_UNKNOWN, m.errors.is_none());
        TickRecord {
            tick,
            flags,
            t_s: self.since_start_s(wake),
            release_ns: release,
            wake_ns: wake,
            published_ns: published,
            wake_latency_ns,
            compute_ns,
            state_age_ns,
            round_trip_ns,
            command_delivery_ns: self.states.last_delivery_ns,
            overruns_total: self.sched.overruns(),
            measurement: *m,
        }
    }

    /// End of the run: the closing samples, the summary lines, the publishers of bad
    /// samples named, and `controller.json` (with `--run-dir`).
    pub fn deactivate(mut self) -> Result<ExitCode> {
        let t_s = self.since_start_s(now_ns());
        self.outbox.send_final(self.sched.next_tick(), t_s, self.stop_cause, self.sched.overruns(), &self.counters);
        self.print_summary();
        // Named off the loop: the publishers of bad states or operator requests still connected.
        let mut bad = self.ipc.bad_sender_reports::<StateSample>(&self.prefix.state(), &self.states.senders);
        bad.extend(self.ipc.bad_sender_reports::<OperatorSample>(&self.prefix.operator(), &self.operator.senders));
        for b in &bad {
            println!("controller: bad samples from {}", b.line());
        }
        if let Some(dir) = &self.args.run_dir {
            let cx = report::ReportContext {
                rate_hz: self.timing.rate_hz,
                law: self.ctl.law_name(),
                clock: self.timing.clock.name(),
                overruns: self.sched.overruns(),
                prepared_steps: self.ctl.prepared_steps(),
                bad_senders: &bad,
                info: self.outbox.info,
                granted: self.granted.as_ref().map(|g| g.to_string()).unwrap_or_default(),
                preflight: &self.preflight,
                kinds: std::array::from_fn(|i| self.ctl.model().joints[i].kind),
            };
            report::write(dir, &report::document(&cx, &self.counters, &self.hist));
        }
        Ok(ExitCode::SUCCESS)
    }

    fn print_summary(&self) {
        let c = &self.counters;
        let ((err_max, err_rms), (f_mean, f_std)) = c.task_summary();
        println!(
            "controller: tracking error max {:.1} um rms {:.1} um, contact force {:.2} +/- {:.2} N over {} running ticks",
            err_max * 1e6,
            err_rms * 1e6,
            f_mean,
            f_std,
            c.running_ticks
        );
        let us = |ns: u64| ns as f64 / 1e3;
        println!(
            "controller: {} ticks ({} waiting for the hardware's first state), {} deadline misses, {} overruns, {} stale-state ticks, {} rejected states{}; wake p50 {:.1} us p99 {:.1} us max {:.1} us; compute p50 {:.2} us (the step {:.2} us)",
            c.ticks,
            c.waiting_ticks,
            c.deadline_misses,
            self.sched.overruns(),
            c.stale_ticks,
            c.rejected_states,
            c.first_reject.as_ref().map(|r| format!(" (first: {r})")).unwrap_or_default(),
            us(self.hist.wake.value_at_quantile(0.5)),
            us(self.hist.wake.value_at_quantile(0.99)),
            us(self.hist.wake.max()),
            us(self.hist.compute.value_at_quantile(0.5)),
            us(self.hist.step.value_at_quantile(0.5)),
        );
    }
}

/// The loop's timing from the options and the scenario.
fn timing(args: &ControllerArgs, scenario: &Scenario) -> Result<Timing> {
    let rate_hz = args.rate.unwrap_or(scenario.rate_hz);
    contract::scenario::check_rate(rate_hz)?;
    let period_ns = (1e9 / rate_hz).round() as u64;
    let c = &scenario.controller;
    Ok(Timing {
        rate_hz,
        period_ns,
        deadline_ns: (c.deadline_periods * period_ns as f64) as u64,
        // Spin at most a quarter period: at 10 kHz a 100 us spin would be the whole
        // period, the loop would never sleep, and the kernel's RT throttling would stall it.
        spin_ns: (args.spin_us.unwrap_or(c.spin_us) * 1000).min(period_ns / 4),
        // A time, like the hardware's watchdog: periods of the scenario's own rate.
        state_timeout_ns: c.state_timeout_periods * (1e9 / scenario.rate_hz).round() as u64,
        duration_s: contract::scenario::check_duration(args.duration.unwrap_or(scenario.duration_s))?,
        clock: args.clock,
        warm_up: !args.no_warm_up,
        fifo_priority: c.fifo_priority,
    })
}
