//! The generic hardware process around any [`Hardware`], as a lifecycle
//! ([`HardwareNode`]: configure, activate, tick, deactivate).
//!
//! Controller clock (default): the runner sleeps until shortly before the next command
//! is due and polls for it (the command event is the fallback); each valid command
//! advances the hardware by one period and a state is published (and the state event
//! notified). If no command comes within 1.5 periods the hardware still advances with
//! the last command (a real drive does not stop time) and the period counts as missed.
//! Hardware clock: the runner keeps its own absolute schedule and applies the newest
//! command each period. In both, when no fresh command arrives for the watchdog, it
//! enters a safe stop (brakes), flags it, and leaves it only on a command with
//! `RESUME` ([`crate::supervision`]). Every command is validated ([`crate::gate`]); a
//! rejected one is counted and never applied. At its end (SIGINT, SIGTERM, the
//! launcher's death signal, `--duration`, its controller gone for good) it holds
//! (brakes), enters the safe stop and publishes one last state with `SAFE_STOP`.

mod args;
mod counters;
mod pacing;
mod report;

pub use args::HardwareArgs;

use crate::command::{CommandMode, JointCommand};
use crate::gate::{CommandGate, RELEASE_MAX_AGE_NS};
use crate::interface::{Hardware, HardwareFactory};
use crate::supervision::Supervision;
use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, Svc, publish_in_place};
use contract::scenario::{ClockMode, Scenario};
use contract::wire::{self, CommandSample, Expect, Header, ProcessInfo, Ranges, StateSample, Status, kind};
use counters::Counters;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use rtsys::clock::{Schedule, now_ns};
use rtsys::setup::{RtGranted, RtRequest};
use rtsys::signals;
use std::process::ExitCode;

/// Load the scenario, build the hardware with `factory`, and serve it until SIGINT,
/// SIGTERM or `--duration`.
pub fn run_hardware<F: HardwareFactory>(args: HardwareArgs, factory: F) -> Result<ExitCode> {
    let scenario = Scenario::load(&args.scenario).context("cannot load the scenario")?;
    let chain = scenario.robot.chain.clone();
    robot::dispatch(chain, Visit { args, scenario, factory }).map_err(anyhow::Error::from)?
}

struct Visit<F> {
    args: HardwareArgs,
    scenario: Scenario,
    factory: F,
}

impl<F: HardwareFactory> robot::DofVisitor for Visit<F> {
    type Output = Result<ExitCode>;
    fn visit<const N: usize>(self, model: robot::Model<N>) -> Result<ExitCode> {
        signals::install();
        let mut node = match configure_with(self.args, &self.scenario, &self.factory, model) {
            // One hardware side per robot: a live one on this prefix is named, and refused;
            // so is a state service another program made with room for a second one.
            Err(e) if e.downcast_ref::<contract::ports::PortError>().is_some_and(|p| p.is_ownership_refusal()) => {
                eprintln!("hardware: {e}");
                return Ok(ExitCode::from(2));
            }
            other => other?,
        };
        node.activate()?;
        while node.tick() == Tick::Continue {}
        node.deactivate()
    }
}

/// The hardware side `factory` builds for `model`, at the scenario's start configuration
/// (the start IK the controller solves too), with the validation the model gives (its
/// identity, and the value ranges with a margin over its limits), configured.
fn configure_with<const N: usize, F: HardwareFactory>(
    args: HardwareArgs,
    scenario: &Scenario,
    factory: &F,
    model: robot::Model<N>,
) -> Result<HardwareNode<N, impl Hardware<N>>> {
    let q0 = robot::ik::start::start_configuration(&model, &scenario.start())
        .map_err(|e| anyhow::anyhow!("{}, [start]: {e}", scenario.path.display()))?;
    let expect = Expect::for_model(&model);
    let margin = if args.ignore_joint_limits { 10.0 } else { 0.2 };
    let ranges = Ranges::from_model(&model, margin, 3.0);
    let hw = factory.build(model, scenario, q0);
    HardwareNode::configure(args, scenario, hw, expect, ranges)
}

/// Whether the loop goes on after a tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tick {
    /// Run the next tick.
    Continue,
    /// Stop: a signal or `--duration`.
    Stop,
}

/// The loop's fixed timing.
pub(crate) struct Timing {
    pub period_ns: u64,
    pub period_s: f64,
    pub poll_ns: u64,
    pub clock: ClockMode,
}

/// The ports of the hardware side.
struct Ports {
    commands: Subscriber<Svc, CommandSample, ()>,
    states: Publisher<Svc, StateSample, ()>,
    command_ready: Listener<Svc>,
    state_ready: Notifier<Svc>,
}

/// The newest command in force and what states echo of the last applied one.
#[derive(Clone, Copy, Debug, Default)]
struct LastCommand<const N: usize> {
    /// The newest fresh command (applied, or received during a safe stop).
    cmd: Option<JointCommand<N>>,
    /// When it was received (ns; 0 for none).
    received_ns: u64,
    /// The last applied command's publish time, tick and sequence.
    applied_publish_ns: u64,
    applied_tick: u64,
    applied_sequence: u64,
}

/// A hardware side served behind the contract's ports; see the module docs.
pub struct HardwareNode<const N: usize, H: Hardware<N>> {
    args: HardwareArgs,
    hw: H,
    timing: Timing,
    ipc: Ipc,
    prefix: Prefix,
    ports: Ports,
    gate: CommandGate<N>,
    sup: Supervision,
    counters: Counters,
    expect: Expect,
    published_hash: u64,
    sender: u64,
    info: ProcessInfo,
    start_line: String,
    last: LastCommand<N>,
    end_ns: Option<u64>,
    last_step_ns: u64,
    /// Physics time, in the CLOCK_MONOTONIC domain of the releases: it follows the
    /// controller's releases (controller clock) or this process's own (hardware clock),
    /// so skipped ticks and late commands never make simulated time drift from real time.
    sim_clock_ns: u64,
    seq: u64,
    sched: Schedule,
    rejected_since_state: bool,
    granted: Option<RtGranted>,
    fifo_priority: i32,
    /// End after a safe stop with no controller back for this long (ns).
    exit_after_lost_ns: Option<u64>,
}

impl<const N: usize, H: Hardware<N>> HardwareNode<N, H> {
    /// Check the options, open the ports (the state service first: a second hardware
    /// side on a prefix is refused here, [`contract::ports::PortError::Owned`]), then
    /// configure the hardware.
    pub fn configure(
        args: HardwareArgs,
        scenario: &Scenario,
        mut hw: H,
        expect: Expect,
        ranges: Ranges<N>,
    ) -> Result<Self> {
        let rate_hz = args.rate.unwrap_or(scenario.rate_hz);
        contract::scenario::check_rate(rate_hz)?;
        let period_ns = (1e9 / rate_hz).round() as u64;
        let timing = Timing {
            period_ns,
            period_s: period_ns as f64 * 1e-9,
            poll_ns: (args.poll_us * 1000).min(period_ns / 4),
            clock: args.clock,
        };
        let prefix = Prefix::new(&args.prefix)?;
        let ipc = Ipc::new(&prefix, "hardware")?;
        // The state service first: a prefix that has its hardware side already refuses
        // this one ([`contract::ports::PortError::Owned`]) before the driver touches
        // the arm.
        let states = ipc.state_publisher()?;
        let ports = Ports {
            commands: ipc.command_subscriber(16)?,
            states,
            command_ready: ipc.listener(&prefix.command_event())?,
            state_ready: ipc.notifier(&prefix.state_event())?,
        };
        hw.configure().map_err(|e| anyhow::anyhow!(e))?;
        // The watchdog is a time: `watchdog_periods` periods of the scenario's own rate
        // (20 ms for 20 periods at 1 kHz), also when `--rate` runs the loop faster.
        let h = &scenario.hardware;
        let watchdog_ns = h.watchdog_periods * (1e9 / scenario.rate_hz).round() as u64;
        let wall = scenario.wall.describe();
        let start_line = format!(
            "{}: {} joints, {rate_hz} Hz, {} clock, prefix {}, {} substeps, watchdog {} periods, wall {wall}",
            hw.name(),
            N,
            args.clock.name(),
            prefix.as_str(),
            h.substeps,
            h.watchdog_periods,
        );
        Ok(HardwareNode {
            published_hash: if args.test_wrong_model_hash {
                expect.model_hash ^ 0xdead_beef
            } else {
                expect.model_hash
            },
            gate: CommandGate::new(expect, ranges, period_ns, watchdog_ns).with_max_age(match args.clock {
                ClockMode::Hardware => watchdog_ns,
                ClockMode::Controller => RELEASE_MAX_AGE_NS,
            }),
            sup: Supervision::new(watchdog_ns),
            counters: Counters::default(),
            expect,
            sender: wire::new_sender_id(),
            info: ProcessInfo::default(),
            start_line,
            last: LastCommand::default(),
            end_ns: None,
            last_step_ns: 0,
            sim_clock_ns: 0,
            seq: 0,
            sched: Schedule::new(0, period_ns),
            rejected_since_state: false,
            granted: None,
            fifo_priority: h.fifo_priority,
            exit_after_lost_ns: h.exit_after_controller_lost_s.map(|s| (s * 1e9) as u64),
            args,
            hw,
            timing,
            ipc,
            prefix,
            ports,
        })
    }

    /// Enable the hardware, then the real-time set-up (pinning, SCHED_FIFO, mlockall),
    /// reported in one line; the clock starts.
    pub fn activate(&mut self) -> Result<()> {
        self.hw.activate().map_err(|e| anyhow::anyhow!(e))?;
        let req = RtRequest::for_process(self.args.cpu, self.args.no_rt, self.fifo_priority, false);
        let granted = rtsys::setup::apply(&req);
        println!("{}, {granted}", self.start_line);
        self.info = ProcessInfo::from_granted(&granted);
        self.granted = Some(granted);
        rtsys::setup::prefault_stack(256 * 1024);
        rtsys::pool::arm();
        let start = now_ns();
        self.end_ns = self.args.duration.map(|d| start + (d * 1e9) as u64);
        self.last_step_ns = start;
        self.sim_clock_ns = start;
        self.sched = Schedule::new(start + self.timing.period_ns, self.timing.period_ns);
        Ok(())
    }

    /// One period: wait for the command (or the own schedule), take the newest valid
    /// one, check the watchdog, advance the hardware, publish a state.
    #[inline]
    pub fn tick(&mut self) -> Tick {
        if signals::stop_requested() || self.end_ns.is_some_and(|e| now_ns() >= e) || self.controller_gone() {
            return Tick::Stop;
        }
        self.pace();
        let now = now_ns();
        let (counters, flag) = (&mut self.counters, &mut self.rejected_since_state);
        let newest = self.gate.drain(&self.ports.commands, now, |r| {
            counters.reject(r);
            *flag = true;
        });
        if let Some(cmd) = &newest {
            self.catch_up(cmd, now);
        }
        let fresh = newest.is_some_and(|cmd| self.apply(cmd, now));
        if let (true, ClockMode::Controller, Some(cmd)) = (fresh, self.timing.clock, &self.last.cmd) {
            self.sim_clock_ns = pacing::on_grid(self.sim_clock_ns, cmd.release_time_ns, self.timing.period_ns);
        }
        let final_hold = self.last.cmd.is_some_and(|c| c.final_sample && c.mode == CommandMode::Hold);
        let just_stopped = self.sup.check_watchdog(now, self.last.received_ns, final_hold);
        if just_stopped {
            self.hw.hold();
        }
        if let Some(target) = self.step_target(fresh, just_stopped, now) {
            // After the controller's closing hold no command is due: nothing is missed.
            self.advance(target, fresh || final_hold, now);
            self.publish_state();
        }
        Tick::Continue
    }

    /// In a safe stop, with no controller heard for the scenario's
    /// `exit_after_controller_lost_s`: it is gone for good; the hardware side ends.
    fn controller_gone(&self) -> bool {
        let (Some(limit), true) = (self.exit_after_lost_ns, self.sup.safe_stop) else { return false };
        let gone = now_ns().saturating_sub(self.last.received_ns) > limit && self.last.received_ns > 0;
        if gone {
            println!(
                "{}: no controller for {} s, in a safe stop; ending (the scenario's hardware.exit_after_controller_lost_s)",
                self.hw.name(),
                limit as f64 / 1e9
            );
        }
        gone
    }

    /// Apply a fresh valid command (in safe stop: only a resume is looked at; the command
    /// still shows that the controller is alive). Returns whether it counts as fresh.
    #[inline]
    fn apply(&mut self, cmd: JointCommand<N>, now: u64) -> bool {
        if cmd.resume {
            let hw = &mut self.hw;
            self.sup.resume(|| hw.recover().is_ok());
        }
        let result =
            if self.sup.safe_stop { Ok(false) } else { self.hw.write(&cmd, self.timing.period_s).map(|()| true) };
        match result {
            Ok(applied) => {
                self.last.received_ns = now;
                self.last.cmd = Some(cmd);
                if applied {
                    self.counters.commands += 1;
                    self.last.applied_publish_ns = cmd.publish_ns;
                    self.last.applied_tick = cmd.tick;
                    self.last.applied_sequence = cmd.sequence;
                    self.sup.waiting = false;
                }
                true
            }
            Err(r) => {
                self.counters.reject(r);
                self.rejected_since_state = true;
                false
            }
        }
    }

    /// The time to advance the hardware to, or `None` to wait on (controller clock, no
    /// fresh command, less than 1.5 periods since the last step).
    #[inline]
    fn step_target(&self, fresh: bool, just_stopped: bool, now: u64) -> Option<u64> {
        let period = self.timing.period_ns;
        match self.timing.clock {
            ClockMode::Controller if fresh => Some(
                self.last
                    .cmd
                    .map_or(now, |c| c.release_time_ns.saturating_add(period))
                    .min(now.saturating_add(period))
                    .max(self.sim_clock_ns),
            ),
            // Without commands, keep time moving; a fresh safe stop is published at once.
            ClockMode::Controller if just_stopped || now.saturating_sub(self.last_step_ns) >= period * 3 / 2 => {
                Some(now)
            }
            ClockMode::Controller => None,
            ClockMode::Hardware => Some(self.sched.next_release_ns()),
        }
    }

    /// After a gap in this process's own running (a stall: several periods passed since
    /// the last step and a command newer than the one in force came), the periods before
    /// the new command's release run with the command in force, as hardware that kept
    /// running would have done; the new command takes over from its release. Controller
    /// clock only: in the hardware clock the controller answers states, so no command
    /// is newer than the gap.
    #[inline]
    fn catch_up(&mut self, cmd: &JointCommand<N>, now: u64) {
        let period = self.timing.period_ns;
        if self.timing.clock != ClockMode::Controller || self.last.cmd.is_none() || self.sup.safe_stop {
            return;
        }
        let release = cmd.release_time_ns.min(now);
        let mut gap = release.saturating_sub(self.sim_clock_ns) / period;
        if gap < 2 {
            return;
        }
        // As in `advance`: at most the last 100 periods are run, an older part is skipped.
        if gap > 100 {
            self.sim_clock_ns = release - 100 * period;
            gap = 100;
        }
        self.step_periods(gap);
        self.sim_clock_ns += gap * period;
    }

    /// `steps` periods of the hardware with the command in force; a failing step is a
    /// safe stop (brakes).
    #[inline]
    fn step_periods(&mut self, steps: u64) {
        for _ in 0..steps {
            if let Err(e) = self.hw.step(self.timing.period_s) {
                if self.sup.failed() {
                    eprintln!("{}: {e}; safe stop", self.hw.name());
                }
                self.hw.hold();
            }
        }
        self.counters.periods += steps;
    }

    /// Step the hardware to `target` (ns), at most 100 periods at once (a long gap, a
    /// stall: jump, do not replay it). `commanded`: a fresh command came, or none is due.
    #[inline]
    fn advance(&mut self, target: u64, commanded: bool, now: u64) {
        let period = self.timing.period_ns;
        let mut steps = target.saturating_sub(self.sim_clock_ns) / period;
        if steps > 100 {
            self.sim_clock_ns = target - 100 * period;
            steps = 100;
        }
        if !commanded && !self.sup.waiting && !self.sup.safe_stop {
            self.counters.missed += steps.max(1);
        }
        self.step_periods(steps);
        self.sim_clock_ns += steps * period;
        self.last_step_ns = now;
        if self.timing.clock == ClockMode::Hardware {
            self.sched.advance(now_ns());
        }
    }

    /// Publish the newest reading with the status and the echo of the last applied
    /// command, and notify the state event.
    #[inline]
    fn publish_state(&mut self) {
        let r = self.hw.read();
        let mut st = self.sup.status_bits();
        st.set(Status::CONTACT, r.contact);
        st.set(Status::SATURATED, r.saturated);
        st.set(Status::COMMAND_REJECTED, std::mem::take(&mut self.rejected_since_state));
        self.seq += 1;
        let (expect, hash, sender, seq, last, info) =
            (&self.expect, self.published_hash, self.sender, self.seq, self.last, self.info);
        let (c, safe_stops, interface) = (&self.counters, self.sup.safe_stop_events, self.hw.interface());
        let measured_at = self.sim_clock_ns.saturating_sub((r.age_s.max(0.0) * 1e9) as u64);
        let _ = publish_in_place(&self.ports.states, |s| {
            s.header = Header::new(kind::STATE, expect, sender);
            s.header.model_hash = hash;
            s.header.sequence = seq;
            s.header.tick = last.applied_tick;
            s.status = st;
            s.control_mode = interface.wire();
            s.hardware_time_ns = (r.time_s * 1e9) as u64;
            s.measured_at_ns = measured_at;
            s.command_sequence = last.applied_sequence;
            s.command_publish_ns = last.applied_publish_ns;
            s.command_receive_ns = last.received_ns;
            s.rejected_commands = c.rejected;
            s.ignored_commands = c.ignored;
            s.safe_stop_events = safe_stops;
            s.missed_commands = c.missed;
            for i in 0..N {
                s.q[i] = r.q[i];
                s.qd[i] = r.qd[i];
                s.tau_applied[i] = r.tau_applied[i];
            }
            s.wrench = r.wrench;
            s.ee_position = r.ee_position.to_array();
            s.process = info;
            s.header.publish_time_ns = now_ns();
        });
        let _ = self.ports.state_ready.notify();
    }

    /// End: brakes on and the closing safe stop, announced in one last state (a
    /// controller still running, or one the launcher's death signal stopped at the same
    /// moment, sees `SAFE_STOP` rather than a silent arm); then the summary line, the
    /// publishers of bad commands named, and `hardware.json` (with `--run-dir`).
    pub fn deactivate(mut self) -> Result<ExitCode> {
        self.hw.hold();
        self.sup.closing_stop();
        self.publish_state();
        self.hw.deactivate();
        let name = self.hw.name();
        let c = &self.counters;
        println!(
            "{name}: {} periods, {} commands applied, {} rejected{}, {} periods without a fresh command, {} safe stops",
            c.periods,
            c.commands,
            c.rejected,
            c.first_reject.as_ref().map(|r| format!(" (first: {r})")).unwrap_or_default(),
            c.missed,
            self.sup.safe_stop_events
        );
        // Named off the loop: the publishers of bad commands that are still connected.
        let bad = self.ipc.bad_sender_reports::<CommandSample>(&self.prefix.command(), &self.gate.senders);
        for b in &bad {
            println!("{name}: bad commands from {}", b.line());
        }
        if let Some(dir) = &self.args.run_dir {
            let granted = self.granted.as_ref().map(|g| g.to_string()).unwrap_or_default();
            let doc = report::document(name, c, self.sup.safe_stop_events, &bad, &self.info, &granted);
            report::write(dir, &doc);
        }
        Ok(ExitCode::SUCCESS)
    }
}
