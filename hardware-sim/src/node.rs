//! The hardware-simulator process.
//!
//! Controller clock (default): the simulator sleeps on the command event; each valid
//! command advances the physics by one period and a state is published (and the
//! state event notified). If no command comes within 1.5 periods the physics still
//! advances with the last command (a real drive does not stop time) and the period
//! counts as missed. Hardware clock: the simulator runs its own absolute schedule and
//! applies the newest command each period. In both, when no fresh command arrives
//! for `watchdog_periods`, it enters a safe stop (brakes), flags it, and leaves it only
//! on a command with `RESUME`. Every command is validated (header, model hash, NaN,
//! ranges, torque rate) and a rejected one is counted and never applied.

use crate::hardware::Hardware;
use crate::plant::{Plant, PlantConfig};
use crate::position::{PositionServo, ServoConfig};
use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, drain_from, publish_in_place, take_events, wait_event};
use contract::scenario::Scenario;
use contract::senders::SenderLedger;
use contract::wire::{
    self, CommandSample, Expect, Header, ProcessInfo, Ranges, Reject, command_flags, kind, mode, status,
};
use rtsys::clock::{Schedule, now_ns, wait_until_ns};
use rtsys::setup::RtRequest;
use rtsys::signals;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

pub use contract::scenario::ClockMode;

/// Options of the hardware-simulator process.
#[derive(clap::Args, Clone, Debug)]
pub struct HardwareArgs {
    /// Scenario file.
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Period rate (Hz); default from the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Who owns the clock.
    #[arg(long, value_enum, default_value_t = ClockMode::Controller)]
    pub clock: ClockMode,
    /// Stop after this long (s); default: until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Core to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not ask for SCHED_FIFO or mlockall.
    #[arg(long)]
    pub no_rt: bool,
    /// Controller clock: poll for the command this long before it is due (us), instead
    /// of sleeping on the event; 0 always waits on the event. Capped at a quarter period.
    #[arg(long, default_value_t = 100)]
    pub poll_us: u64,
    /// Write hardware.json (counters) into this folder at the end.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Accept joint positions beyond the limits (for runs with the limits lifted).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Test hook: publish a wrong model hash (to test that peers refuse it).
    #[arg(long, hide = true)]
    pub test_wrong_model_hash: bool,
}

/// Builds the hardware for a model; the runner does everything else.
pub trait HardwareFactory {
    /// Build it at the start configuration `q0` (rad).
    fn build<const N: usize>(
        &self,
        model: robot::Model<N>,
        scenario: &Scenario,
        q0: robot::JVec<N>,
    ) -> impl Hardware<N>;
}

/// The built-in simulator.
pub struct SimFactory;

impl HardwareFactory for SimFactory {
    fn build<const N: usize>(
        &self,
        model: robot::Model<N>,
        scenario: &Scenario,
        q0: robot::JVec<N>,
    ) -> impl Hardware<N> {
        let cfg = PlantConfig { hw: scenario.hardware.clone(), wall: scenario.wall, brake_time_constant_s: 0.005 };
        Plant::new(model, cfg, q0)
    }
}

/// The position-controlled arm.
pub struct PositionFactory;

impl HardwareFactory for PositionFactory {
    fn build<const N: usize>(
        &self,
        model: robot::Model<N>,
        scenario: &Scenario,
        q0: robot::JVec<N>,
    ) -> impl Hardware<N> {
        let cfg = ServoConfig {
            time_constant_s: 0.02,
            accel_limit_rad_s2: 20.0,
            substeps: scenario.hardware.substeps,
            wall: scenario.wall,
        };
        PositionServo::new(model, cfg, q0)
    }
}

/// Run the hardware-simulator process.
pub fn run(args: HardwareArgs) -> Result<ExitCode> {
    run_hardware(args, SimFactory)
}

/// Run any hardware behind the contract's ports: load the scenario, build the
/// hardware with `factory`, and serve it.
pub fn run_hardware<F: HardwareFactory>(args: HardwareArgs, factory: F) -> Result<ExitCode> {
    let scenario =
        Scenario::load(&args.scenario).with_context(|| format!("loading scenario {}", args.scenario.display()))?;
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
        run_n::<N, F>(self.args, self.scenario, model, self.factory)
    }
}

#[derive(Default)]
struct Counters {
    periods: u64,
    commands: u64,
    rejected: u64,
    rejected_by_code: [u64; Reject::CODES],
    missed: u64,
    first_reject: Option<Reject>,
}

impl Counters {
    /// Count a rejected command by reason, keeping the first reason.
    fn reject(&mut self, r: Reject) {
        self.rejected += 1;
        self.rejected_by_code[r.code()] += 1;
        self.first_reject.get_or_insert(r);
    }
}

fn run_n<const N: usize, F: HardwareFactory>(
    args: HardwareArgs,
    scenario: Scenario,
    model: robot::Model<N>,
    factory: F,
) -> Result<ExitCode> {
    signals::install();
    let rate = args.rate.unwrap_or(scenario.rate_hz);
    contract::scenario::check_rate(rate)?;
    let period_ns = (1e9 / rate).round() as u64;
    let period_s = period_ns as f64 * 1e-9;
    let prefix = Prefix::new(&args.prefix)?;
    let expect = Expect::for_model(&model);
    let margin = if args.ignore_joint_limits { 10.0 } else { 0.2 };
    let ranges = Ranges::from_model(&model, margin, 3.0);
    let q0 = scenario
        .start_configuration(&model)
        .map_err(|r| anyhow::anyhow!("the scenario's start point is not reachable (IK residual {r:.3e} m)"))?;
    let mut plant = factory.build(model, &scenario, q0);
    let hw_name = plant.name();
    plant.configure().map_err(|e| anyhow::anyhow!(e))?;
    plant.activate().map_err(|e| anyhow::anyhow!(e))?;
    // Lifecycle owned here: waiting for the first command, safe stop, watchdog.
    let mut waiting = true;
    let mut safe_stop = false;
    let mut watchdog_tripped = false;
    let mut safe_stop_events = 0u64;
    let mut fault: Option<String> = None;

    let ipc = Ipc::new(&prefix, "hardware")?;
    let commands = ipc.command_subscriber(16)?;
    let states = ipc.state_publisher()?;
    let command_ready = ipc.listener(&prefix.command_event())?;
    let state_ready = ipc.notifier(&prefix.state_event())?;
    let sender = wire::new_sender_id();
    let published_hash = if args.test_wrong_model_hash { expect.model_hash ^ 0xdead_beef } else { expect.model_hash };

    let req = RtRequest::for_process(args.cpu, args.no_rt, scenario.hardware.fifo_priority, false);
    let granted = rtsys::setup::apply(&req);
    println!(
        "{hw_name}: {} joints, {rate} Hz, {} clock, prefix {}, {} substeps, watchdog {} periods, wall {}, {}",
        N,
        args.clock.name(),
        prefix.as_str(),
        scenario.hardware.substeps,
        scenario.hardware.watchdog_periods,
        if scenario.wall.enabled { format!("at x = {} m", scenario.wall.x_m) } else { "off".into() },
        granted
    );
    let info = ProcessInfo::from_granted(&granted);
    rtsys::setup::prefault_stack(256 * 1024);
    rtsys::pool::arm();

    let mut c = Counters::default();
    // The watchdog is a time: `watchdog_periods` periods of the scenario's own rate (20 ms
    // for 20 periods at 1 kHz), also when `--rate` runs the loop faster.
    let watchdog_ns = scenario.hardware.watchdog_periods * (1e9 / scenario.rate_hz).round() as u64;
    let poll_ns = (args.poll_us * 1000).min(period_ns / 4);
    // A command's validity: released at most 1 s ago; in hardware-clock mode (released at
    // the publish time of the state it answers, in this clock) at most a watchdog time
    // ago: an older one would be applied after the watchdog should have stopped the arm
    // (a link that delivers late, a bridge across machines).
    let max_command_age_ns = if args.clock == ClockMode::Hardware { watchdog_ns } else { 1_000_000_000 };
    let start = now_ns();
    let end = args.duration.map(|d| start + (d * 1e9) as u64);
    let mut last_cmd_recv = 0u64;
    let mut last_cmd: Option<CommandSample> = None;
    let mut last_cmd_pub = 0u64;
    let mut last_cmd_tick = 0u64;
    let mut last_applied_seq = 0u64;
    let mut last_step = start;
    // Physics time, in the CLOCK_MONOTONIC domain of the releases: it follows the
    // controller's releases (controller clock) or this process's own (hardware clock),
    // so skipped ticks and late commands never make simulated time drift from real time.
    let mut sim_clock = start;
    let mut seq = 0u64;
    let mut sched = Schedule::new(start + period_ns, period_ns);
    let mut rejected_since_state = false;
    let mut senders = SenderLedger::default();

    loop {
        if signals::stop_requested() || end.is_some_and(|e| now_ns() >= e) {
            break;
        }
        match args.clock {
            ClockMode::Controller => match last_cmd.filter(|_| poll_ns > 0) {
                // The next command is due at the next release: sleep until shortly before
                // it, then poll the subscriber (about 1 us from publish to receipt instead
                // of an event wake-up of 10-90 us), falling back to the event after half a
                // period.
                Some(last) if now_ns() > last.release_time_ns.saturating_add(2 * period_ns) => {
                    // Overdue: the controller is late or gone. Check every half period so
                    // that the watchdog trips on time. A high-resolution sleep, not the
                    // listener's timed wait: its timeout is a socket timeout, rounded up
                    // to kernel ticks (a 0.5 ms wait took 8 ms here, and a chaos run saw
                    // safe stops 25-26 ms after the last command instead of 20-22).
                    let _ = last;
                    rtsys::clock::sleep_until_ns(now_ns().saturating_add(period_ns / 2));
                    take_events(&command_ready);
                }
                Some(last) => {
                    let due = last.release_time_ns.saturating_add(period_ns).min(now_ns().saturating_add(period_ns));
                    let now = now_ns();
                    if now + poll_ns < due {
                        rtsys::clock::sleep_until_ns(due - poll_ns);
                    }
                    let give_up = due.saturating_add(period_ns / 2);
                    while !commands.has_samples().unwrap_or(true) && now_ns() < give_up {}
                    if !commands.has_samples().unwrap_or(true) {
                        wait_event(&command_ready, Duration::from_nanos(period_ns));
                    }
                    take_events(&command_ready);
                }
                None => {
                    wait_event(&command_ready, Duration::from_nanos(period_ns * 3 / 2));
                }
            },
            ClockMode::Hardware => {
                wait_until_ns(sched.next_release_ns(), 50_000.min(period_ns / 4));
            }
        }
        let now = now_ns();
        // Newest valid command; every invalid one is counted and dropped.
        let mut newest: Option<CommandSample> = None;
        // A release more than two periods ahead of `now` is read against the clock once
        // more: this loop may have been preempted between taking `now` and draining (a
        // 1-hour soak had 4 such false rejects without this).
        let release_ok = |r: u64| {
            r.saturating_add(max_command_age_ns) >= now
                && (r <= now.saturating_add(2 * period_ns) || r <= now_ns().saturating_add(2 * period_ns))
        };
        drain_from(&commands, |origin, cmd| {
            // A publisher of too many bad commands in a row is ignored (`contract::senders`).
            let verdict = senders.judge(origin, now, || {
                cmd.validate(&expect, &ranges)?;
                if release_ok(cmd.release_time_ns) {
                    Ok(())
                } else {
                    Err(Reject::OutOfRange {
                        field: "release_time_ns",
                        index: 0,
                        value: cmd.release_time_ns as f64,
                        limit: now as f64,
                    })
                }
            });
            match verdict {
                Ok(()) => newest = Some(*cmd),
                Err(r) => {
                    c.reject(r);
                    rejected_since_state = true;
                }
            }
        });
        let mut fresh = false;
        if let Some(cmd) = newest {
            let resume = cmd.flags & command_flags::RESUME != 0;
            if safe_stop && resume {
                // Leave the safe stop only on request, and only out of a fault if the
                // hardware recovers.
                if fault.is_none() || plant.recover().is_ok() {
                    safe_stop = false;
                    watchdog_tripped = false;
                    fault = None;
                }
            }
            // In safe stop without RESUME nothing is applied; the command still shows the
            // controller is alive (and carries the next release time).
            let result = if safe_stop { Ok(false) } else { plant.write(&cmd, period_s).map(|()| true) };
            match result {
                Ok(applied) => {
                    fresh = true;
                    last_cmd_recv = now;
                    last_cmd = Some(cmd);
                    if applied {
                        c.commands += 1;
                        last_cmd_pub = cmd.header.publish_time_ns;
                        last_cmd_tick = cmd.header.tick;
                        last_applied_seq = cmd.header.sequence;
                        waiting = false;
                    }
                }
                Err(r) => {
                    c.reject(r);
                    rejected_since_state = true;
                }
            }
        }
        // Watchdog: no fresh command for too long while active puts the arm in safe stop.
        let active = !waiting && !safe_stop;
        let final_hold = last_cmd.is_some_and(|c| c.flags & command_flags::FINAL != 0 && c.mode == mode::HOLD);
        let mut just_stopped = false;
        if active && !final_hold && last_cmd_recv > 0 && now.saturating_sub(last_cmd_recv) > watchdog_ns {
            just_stopped = true;
            safe_stop = true;
            watchdog_tripped = true;
            safe_stop_events += 1;
            plant.hold();
        }
        let target = match args.clock {
            ClockMode::Controller if fresh => last_cmd
                .map_or(now, |c| c.release_time_ns.saturating_add(period_ns))
                .min(now.saturating_add(period_ns))
                .max(sim_clock),
            // Without commands, keep time moving; a fresh safe stop is published at once.
            ClockMode::Controller if just_stopped || now.saturating_sub(last_step) >= period_ns * 3 / 2 => now,
            ClockMode::Controller => continue,
            ClockMode::Hardware => sched.next_release_ns(),
        };
        let mut steps = (target.saturating_sub(sim_clock)) / period_ns;
        if steps > 100 {
            // A long gap (start-up, a stall): do not replay it, jump.
            sim_clock = target - 100 * period_ns;
            steps = 100;
        }
        if !fresh && !waiting && !safe_stop {
            c.missed += steps.max(1);
        }
        for _ in 0..steps {
            if let Err(e) = plant.step(period_s) {
                // The hardware failed: safe stop, flagged, until it recovers on a resume.
                if fault.is_none() {
                    eprintln!("{hw_name}: {e}; safe stop");
                }
                fault = Some(e.to_string());
                if !safe_stop {
                    safe_stop = true;
                    safe_stop_events += 1;
                }
                plant.hold();
            }
        }
        sim_clock += steps * period_ns;
        c.periods += steps;
        last_step = now;
        if args.clock == ClockMode::Hardware {
            sched.advance(now_ns());
        }
        let reading = plant.read();
        let mut st = 0;
        if safe_stop {
            st |= status::SAFE_STOP;
        }
        if watchdog_tripped {
            st |= status::WATCHDOG;
        }
        if reading.contact {
            st |= status::CONTACT;
        }
        if reading.saturated {
            st |= status::SATURATED;
        }
        if waiting {
            st |= status::WAITING;
        }
        if fault.is_some() {
            st |= status::FAULT;
        }
        if std::mem::take(&mut rejected_since_state) {
            st |= status::COMMAND_REJECTED;
        }
        seq += 1;
        let hw_time = (reading.time_s * 1e9) as u64;
        let control_mode = plant.control_mode();
        let _ = publish_in_place(&states, |s| {
            s.header = Header::new(kind::STATE, &expect, sender);
            s.header.model_hash = published_hash;
            s.header.sequence = seq;
            s.header.tick = last_cmd_tick;
            s.status = st;
            s.control_mode = control_mode;
            s.hardware_time_ns = hw_time;
            s.command_sequence = last_applied_seq;
            s.command_publish_ns = last_cmd_pub;
            s.command_receive_ns = last_cmd_recv;
            s.rejected_commands = c.rejected;
            s.safe_stop_events = safe_stop_events;
            s.missed_commands = c.missed;
            for i in 0..N {
                s.q[i] = reading.q[i];
                s.qd[i] = reading.qd[i];
                s.tau_applied[i] = reading.tau_applied[i];
            }
            s.wrench = reading.wrench;
            s.ee_position = reading.ee_position.to_array();
            s.process = info;
            s.header.publish_time_ns = now_ns();
        });
        let _ = state_ready.notify();
    }
    plant.deactivate();
    println!(
        "{hw_name}: {} periods, {} commands applied, {} rejected{}, {} periods without a fresh command, {} safe stops",
        c.periods,
        c.commands,
        c.rejected,
        c.first_reject.as_ref().map(|r| format!(" (first: {r})")).unwrap_or_default(),
        c.missed,
        safe_stop_events
    );
    // Named off the loop: the publishers of bad commands that are still connected.
    let bad_senders = ipc.bad_sender_reports::<CommandSample>(&prefix.command(), &senders);
    for b in &bad_senders {
        println!("{hw_name}: bad commands from {}", b.line());
    }
    if let Some(dir) = &args.run_dir {
        let rejected: serde_json::Map<String, serde_json::Value> =
            Reject::by_reason(&c.rejected_by_code).map(|(n, c)| (n.to_string(), serde_json::json!(c))).collect();
        let doc = serde_json::json!({
            "periods": c.periods,
            "commands_applied": c.commands,
            "rejected_commands": c.rejected,
            "rejected_by_reason": rejected,
            "missed_periods": c.missed,
            "safe_stop_events": safe_stop_events,
            "bad_senders": bad_senders,
            "hardware": hw_name,
            "process": {"pid": info.pid, "core": info.core, "policy": if info.sched_policy == 1 { "SCHED_FIFO" } else { "SCHED_OTHER" },
                        "priority": info.sched_priority, "memory_locked": info.memory_locked == 1, "granted": granted.to_string()},
        });
        std::fs::create_dir_all(dir).ok();
        let path = dir.join("hardware.json");
        std::fs::write(&path, serde_json::to_string_pretty(&doc)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}
