//! `rtbot bench`: the tick-latency benchmark suite. The loop measured against the
//! machine's own floor, in one session, side by side.
//!
//! Stages, one after the other:
//! 1. **OS floor** ([`floor`]): the wake-up latency of a plain periodic SCHED_FIFO
//!    thread (priority 80, pinned to the controller's core) at each rate, by
//!    `cyclictest -m -p 80 -i <period_us> -t 1 -D <s> -q -h 20000 -a <cpu>` when
//!    rt-tests is installed, else by the project's own timer loop.
//! 2. **IPC floor** ([`ipc`]): round trips between this process and `rtbot bench-pong`
//!    with the contract's samples (a `CommandSample` out, a `StateSample` back): iceoryx2
//!    busy-polling, iceoryx2 event-woken (as the controller and the simulator talk), and
//!    a Unix-domain stream socket with the same payload sizes.
//! 3. **Compute** ([`compute`]): `Controller::step` of the arm (default scenario) and of
//!    the 10-joint snake (`config/scenarios/snake-bench.toml`), and the simulator step.
//! 4. **System** ([`system`]): `rtbot run` at each rate with the controller's clock and
//!    with the hardware's, reading each run's `report.json`.
//!
//! `/dev/cpu_dma_latency` is held at 0 during stages 1 to 3 (as the controller holds it
//! during its runs).
//!
//! # `bench.json`
//!
//! Every figure is `{count, p50_ns, p90_ns, p99_ns, p999_ns, p9999_ns, max_ns}` (ns,
//! integers; all 0 when a stage did not run).
//!
//! | key | meaning |
//! |---|---|
//! | `floor.wake` | list, one per rate: `{rate_hz, period_ns, tool ("cyclictest" or "timer-loop"), command, note, late_count, late_fraction, latency: figure}`; `late_*`: wake-ups at least one period late |
//! | `floor.ipc_poll_round_trip` | iceoryx2 round trip, both sides busy-polling (figure) |
//! | `floor.ipc_event_round_trip` | iceoryx2 round trip, both sides woken by events (figure) |
//! | `floor.uds_round_trip` | Unix-domain socket round trip, blocking reads (figure) |
//! | `compute.arm_tick`, `compute.snake_tick`, `compute.arm_sim_step` | figures |
//! | `system` | list, one per rate and clock: `{rate_hz, clock, ticks, deadline_misses, miss_fraction, overruns, exit_code, run_dir, error, wake, command_delivery, round_trip, compute}` (the last four figures, from the run's report.json) |
//! | `ratios.wake_vs_floor` | list `{rate_hz, clock, p50, p90, p99, p999, p9999, max}`: system wake / floor wake at the same rate (null without a floor) |
//! | `ratios.command_delivery_vs_half_event_round_trip` | list `{rate_hz, clock, p50}`: command delivery p50 / (event round trip p50 / 2) |
//! | `ratios.uds_over_ipc_poll_p50`, `ratios.uds_over_ipc_event_p50` | UDS round trip p50 / iceoryx2 round trip p50 (how many times faster iceoryx2 is) |
//! | `ratios.miss_fraction_vs_floor_late_fraction` | list `{rate_hz, clock, miss_fraction, floor_late_fraction}` |
//! | `criteria` | list `{name, held (bool or null: not measured), detail}`: the "what the suite must show" |
//! | `extra` | figures besides the required ones: `ipc_poll_one_way`, `ipc_event_one_way`, `uds_one_way` (publish to the peer's receipt), `clock_read` (two clock reads; included once in every compute value) |
//! | `meta` | machine, options, cores, what each stage got |
//!
//! Files: `bench.json`, `bench.md`, one `.hgrm` per figure of stages 1 to 3
//! (`floor-wake-<rate>hz.hgrm`, `ipc-poll-round-trip.hgrm`, ..., values in us, as the
//! monitor writes them), the raw cyclictest output, and `system/<rate>hz-<clock>/`, the
//! run folders (each with its own report and `.hgrm` files).

mod compute;
mod floor;
mod ipc;
mod stats;
mod system;

pub use floor::FloorTool;
pub use ipc::{PongArgs, pong};

use anyhow::{Context, Result};
use contract::scenario::Scenario;
use monitor::LatencySummary;
use rtbot::launch::check::{self, Refused};
use rtsys::setup::RtRequest;
use serde_json::{Value, json};
use stats::{figure, ratio, us, write_hgrm};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// The stages of the suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// OS floor (cyclictest or the timer loop).
    Floor,
    /// IPC floor (iceoryx2 and Unix-socket ping-pong).
    Ipc,
    /// Tick and simulator compute.
    Compute,
    /// The three processes (`rtbot run`).
    System,
}

/// Options of `rtbot bench`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// A few seconds per measurement (CI and smoke runs): 2 s per rate and run, 1e5
    /// compute ticks, 2000 round trips.
    #[arg(long)]
    pub quick: bool,
    /// Length of each floor measurement and of each system run (s) [default: 15, or 2
    /// with --quick].
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Tick rates (Hz), 100 to 10000.
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,5000,10000")]
    pub rates: Vec<u32>,
    /// Cores: the controller's (the floor thread and the ping side run there too), then
    /// the hardware's (the pong side) [default: the last two, as `rtbot run`].
    #[arg(long, value_delimiter = ',')]
    pub cpus: Option<Vec<usize>>,
    /// Output folder (default runs/<timestamp>-bench/); must be new or empty.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Scenario of the system runs and of the arm compute.
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Scenario of the snake tick (a 10-joint robot).
    #[arg(long, default_value = "config/scenarios/snake-bench.toml")]
    pub snake_scenario: PathBuf,
    /// Who measures the OS floor.
    #[arg(long, value_enum, default_value_t = FloorTool::Auto)]
    pub floor_tool: FloorTool,
    /// Stages to run.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "floor,ipc,compute,system")]
    pub stages: Vec<Stage>,
    /// Controller ticks timed in the compute stage [default: 1000000, or 100000 with --quick].
    #[arg(long)]
    pub compute_ticks: Option<u64>,
    /// Round trips per event-woken and socket measurement (busy-polling runs 5 times as
    /// many) [default: 20000, or 2000 with --quick].
    #[arg(long)]
    pub round_trips: Option<u64>,
}

/// The options, checked.
struct Checked {
    duration: f64,
    compute_ticks: u64,
    round_trips: u64,
    cpus: Vec<usize>,
    arm: Scenario,
    snake: Scenario,
}

/// Everything the suite or the processes of its system runs would refuse, before
/// anything is measured or written (exit code 2, no folder made), with their messages.
fn check(args: &Args) -> Result<Checked, Refused> {
    if args.rates.is_empty() {
        return Err(Refused("--rates: give at least one rate".into()));
    }
    for &r in &args.rates {
        check::rate(r as f64)?;
    }
    let duration = check::duration(args.duration.unwrap_or(if args.quick { 2.0 } else { 15.0 }))?;
    let positive = |v: Option<u64>, name: &str, quick: u64, full: u64| match v {
        Some(0) => Err(Refused(format!("--{name} must be at least 1, got 0"))),
        v => Ok(v.unwrap_or(if args.quick { quick } else { full })),
    };
    let compute_ticks = positive(args.compute_ticks, "compute-ticks", 100_000, 1_000_000)?;
    let round_trips = positive(args.round_trips, "round-trips", 2_000, 20_000)?;
    let cpus = check::cpus(args.cpus.as_deref())?;
    let (arm, _) = check::scenario(&args.scenario)?;
    let (snake, _) = check::scenario(&args.snake_scenario)?;
    if args.stages.contains(&Stage::System) {
        check::preflight(&arm, controller::setup::Lifted::default())?;
    }
    if let Some(out) = &args.out {
        check::fresh_folder(out)?;
    }
    Ok(Checked { duration, compute_ticks, round_trips, cpus, arm, snake })
}

struct FloorRate {
    rate_hz: u32,
    f: floor::Floor,
}

/// Run the suite.
pub fn run(args: Args) -> Result<ExitCode> {
    let t_start = Instant::now();
    let c = match check(&args) {
        Ok(c) => c,
        Err(r) => {
            eprintln!("rtbot bench: {r}");
            return Ok(ExitCode::from(2));
        }
    };
    let Checked { duration, compute_ticks, round_trips, cpus, arm, snake } = c;
    let ctl_cpu = cpus.first().copied();
    let hw_cpu = cpus.get(1).copied();
    let dir = rtsys::rundir::create_run_dir(args.out.as_deref(), "bench")?;
    let on = |s: Stage| args.stages.contains(&s);
    println!(
        "rtbot bench: rates {:?} Hz, {duration} s per floor rate and per system run, cores {:?}, folder {}",
        args.rates,
        cpus,
        dir.display()
    );

    // Hold /dev/cpu_dma_latency at 0 during the floor, IPC and compute stages, as the
    // controller does during its runs.
    let dma = rtsys::setup::apply(&RtRequest { hold_dma_latency: true, ..Default::default() });
    let dma_held = dma.dma_latency.is_some();
    if !dma_held {
        eprintln!("rtbot bench: /dev/cpu_dma_latency not held: {}", dma.refused.join("; "));
    }

    // 1. OS floor.
    let mut floors = Vec::new();
    if on(Stage::Floor) {
        for &rate in &args.rates {
            let f = floor::measure(args.floor_tool, rate, duration, ctl_cpu, &dir)?;
            if let Some(n) = &f.note {
                eprintln!("rtbot bench: floor {rate} Hz by the timer loop: {n}");
            }
            write_hgrm(&dir, &format!("floor-wake-{rate}hz.hgrm"), &f.hist)?;
            floors.push(FloorRate { rate_hz: rate, f });
        }
    }

    // 2. IPC floor.
    let mut ipc_res: [Option<ipc::PingPong>; 3] = [None, None, None];
    if on(Stage::Ipc) {
        for (i, (mode, n)) in [
            (ipc::PongMode::Poll, round_trips * 5),
            (ipc::PongMode::Event, round_trips),
            (ipc::PongMode::Uds, round_trips),
        ]
        .into_iter()
        .enumerate()
        {
            let r = ipc::measure(mode, n, (ctl_cpu, hw_cpu), &dir)?;
            let name = ["ipc-poll-round-trip", "ipc-event-round-trip", "uds-round-trip"][i];
            write_hgrm(&dir, &format!("{name}.hgrm"), &r.round_trip)?;
            ipc_res[i] = Some(r);
        }
    }

    // 3. Compute, pinned to the controller's core (on a thread: children spawned later
    // must not inherit the pinning).
    let comp = if on(Stage::Compute) {
        let (a, s) = (arm.clone(), snake.clone());
        let c = std::thread::Builder::new()
            .name("bench-compute".into())
            .spawn(move || {
                let _g = rtsys::setup::apply(&RtRequest { core: ctl_cpu, ..Default::default() });
                compute::measure(&a, &s, compute_ticks)
            })?
            .join()
            .map_err(|_| anyhow::anyhow!("the compute thread panicked"))??;
        write_hgrm(&dir, "arm-tick.hgrm", &c.arm_tick)?;
        write_hgrm(&dir, "snake-tick.hgrm", &c.snake_tick)?;
        write_hgrm(&dir, "arm-sim-step.hgrm", &c.arm_sim_step)?;
        Some(c)
    } else {
        None
    };
    drop(dma);

    // 4. System.
    let mut runs = Vec::new();
    if on(Stage::System) {
        let base = dir.join("system");
        std::fs::create_dir_all(&base).with_context(|| format!("creating {}", base.display()))?;
        for &rate in &args.rates {
            for clock in ["controller", "hardware"] {
                let r = system::run_once(&args.scenario, rate, clock, duration, args.cpus.as_deref(), &base)?;
                if let Some(e) = &r.error {
                    eprintln!("rtbot bench: {rate} Hz {clock} clock: {e}");
                }
                runs.push(r);
            }
        }
    }

    // Figures, ratios, criteria.
    let zero = LatencySummary::default();
    let ipc_fig = |i: usize| ipc_res[i].as_ref().map_or(zero, |r| figure(&r.round_trip));
    let ipc_one = |i: usize| ipc_res[i].as_ref().map_or(zero, |r| figure(&r.one_way));
    let (poll, event, uds) = (ipc_fig(0), ipc_fig(1), ipc_fig(2));
    let comp_fig =
        |f: fn(&compute::Compute) -> &hdrhistogram::Histogram<u64>| comp.as_ref().map_or(zero, |c| figure(f(c)));
    let arm_tick = comp_fig(|c| &c.arm_tick);
    let snake_tick = comp_fig(|c| &c.snake_tick);
    let sim_step = comp_fig(|c| &c.arm_sim_step);
    let clock_read = comp_fig(|c| &c.clock_read);
    let floor_of = |rate: u32| floors.iter().find(|f| f.rate_hz == rate);
    let late_fraction = |f: &FloorRate| if f.f.hist.is_empty() { 0.0 } else { f.f.late as f64 / f.f.hist.len() as f64 };
    let miss_fraction =
        |r: &system::SystemRun| if r.ticks > 0 { r.deadline_misses as f64 / r.ticks as f64 } else { 0.0 };
    let half_event = event.p50_ns as f64 / 2.0;

    let wake_ratios: Vec<Value> = runs
        .iter()
        .map(|r| {
            let fl = floor_of(r.rate_hz).map(|f| figure(&f.f.hist));
            let q = |a: u64, b: Option<u64>| b.and_then(|b| ratio(a, b as f64));
            json!({
                "rate_hz": r.rate_hz, "clock": r.clock,
                "p50": q(r.wake.p50_ns, fl.map(|f| f.p50_ns)),
                "p90": q(r.wake.p90_ns, fl.map(|f| f.p90_ns)),
                "p99": q(r.wake.p99_ns, fl.map(|f| f.p99_ns)),
                "p999": q(r.wake.p999_ns, fl.map(|f| f.p999_ns)),
                "p9999": q(r.wake.p9999_ns, fl.map(|f| f.p9999_ns)),
                "max": q(r.wake.max_ns, fl.map(|f| f.max_ns)),
            })
        })
        .collect();
    let delivery_ratios: Vec<Value> = runs
        .iter()
        .map(|r| json!({"rate_hz": r.rate_hz, "clock": r.clock, "p50": ratio(r.command_delivery.p50_ns, half_event)}))
        .collect();
    let miss_ratios: Vec<Value> = runs
        .iter()
        .map(|r| {
            json!({"rate_hz": r.rate_hz, "clock": r.clock, "miss_fraction": miss_fraction(r),
                   "floor_late_fraction": floor_of(r.rate_hz).map(late_fraction)})
        })
        .collect();
    let uds_over_poll = if poll.count > 0 && uds.count > 0 { ratio(uds.p50_ns, poll.p50_ns as f64) } else { None };
    let uds_over_event = if event.count > 0 && uds.count > 0 { ratio(uds.p50_ns, event.p50_ns as f64) } else { None };

    // The criteria.
    let mut criteria: Vec<(String, Option<bool>, String)> = Vec::new();
    {
        let ctl_runs: Vec<&system::SystemRun> =
            runs.iter().filter(|r| r.clock == "controller" && r.wake.count > 0).collect();
        let mut held = None;
        let mut detail = String::new();
        for r in &ctl_runs {
            if let Some(f) = floor_of(r.rate_hz) {
                let fl = figure(&f.f.hist);
                let ok = r.wake.p99_ns <= fl.p99_ns && r.wake.p999_ns <= fl.p999_ns;
                held = Some(held.unwrap_or(true) && ok);
                let _ = write!(
                    detail,
                    "{} Hz: p99 {} vs {} us, p99.9 {} vs {} us ({}); ",
                    r.rate_hz,
                    us(r.wake.p99_ns),
                    us(fl.p99_ns),
                    us(r.wake.p999_ns),
                    us(fl.p999_ns),
                    if ok { "ok" } else { "worse" }
                );
            }
        }
        criteria.push((
            format!("controller wake-up p99 and p99.9 no worse than {} at the same rate", tool_name(&floors)),
            held,
            detail.trim_end_matches("; ").to_string(),
        ));
        let mut held = None;
        let mut detail = String::new();
        if event.count > 0 {
            for r in ctl_runs.iter().filter(|r| r.command_delivery.count > 0) {
                let x = r.command_delivery.p50_ns as f64 / half_event.max(1.0);
                held = Some(held.unwrap_or(true) && x <= 1.5);
                let _ = write!(
                    detail,
                    "{} Hz: {} us vs {} us ({x:.2}x); ",
                    r.rate_hz,
                    us(r.command_delivery.p50_ns),
                    us(half_event as u64)
                );
            }
        }
        criteria.push((
            "command delivery p50 within 1.5x of the iceoryx2 event round trip p50 / 2 (controller clock)".into(),
            held,
            detail.trim_end_matches("; ").to_string(),
        ));
        criteria.push((
            "iceoryx2 event-woken round trip at least 5x faster than the Unix socket at p50".into(),
            uds_over_event.map(|x| x >= 5.0),
            uds_over_event.map_or(String::new(), |x| {
                format!("UDS {} us / iceoryx2 event {} us = {x:.2}x", us(uds.p50_ns), us(event.p50_ns))
            }),
        ));
        criteria.push((
            "iceoryx2 busy-polling round trip at least 5x faster than the Unix socket at p50".into(),
            uds_over_poll.map(|x| x >= 5.0),
            uds_over_poll.map_or(String::new(), |x| {
                format!("UDS {} us / iceoryx2 poll {} us = {x:.2}x", us(uds.p50_ns), us(poll.p50_ns))
            }),
        ));
        let r1k = runs.iter().find(|r| r.rate_hz == 1000 && r.clock == "controller" && r.ticks > 0);
        let f1k = floor_of(1000);
        criteria.push((
            format!(
                "deadline-miss fraction at 1 kHz no higher than the fraction of {} wake-ups later than one period",
                tool_name(&floors)
            ),
            match (r1k, f1k) {
                (Some(r), Some(f)) => Some(miss_fraction(r) <= late_fraction(f)),
                _ => None,
            },
            match (r1k, f1k) {
                (Some(r), Some(f)) => format!(
                    "{} misses in {} ticks ({:.4} %) vs {} late of {} ({:.4} %)",
                    r.deadline_misses,
                    r.ticks,
                    100.0 * miss_fraction(r),
                    f.f.late,
                    f.f.hist.len(),
                    100.0 * late_fraction(f)
                ),
                _ => "needs 1000 in --rates and the floor and system stages".into(),
            },
        ));
        criteria.push((
            "arm tick compute median below 300 ns".into(),
            (arm_tick.count > 0).then_some(arm_tick.p50_ns < 300),
            format!("{} ns (includes one clock read, about {} ns)", arm_tick.p50_ns, clock_read.p50_ns),
        ));
        criteria.push((
            "10-joint snake tick compute median below 1 us".into(),
            (snake_tick.count > 0).then_some(snake_tick.p50_ns < 1000),
            format!("{} ns", snake_tick.p50_ns),
        ));
    }

    let (cpu_model, cores, kernel) = rtsys::setup::machine_description();
    let started = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) - t_start.elapsed().as_secs();
    let doc = json!({
        "floor": {
            "wake": floors.iter().map(|f| json!({
                "rate_hz": f.rate_hz,
                "period_ns": (1e9 / f.rate_hz as f64).round() as u64,
                "tool": f.f.tool,
                "command": f.f.command,
                "note": f.f.note,
                "late_count": f.f.late,
                "late_fraction": late_fraction(f),
                "latency": figure(&f.f.hist),
            })).collect::<Vec<_>>(),
            "ipc_poll_round_trip": poll,
            "ipc_event_round_trip": event,
            "uds_round_trip": uds,
        },
        "compute": { "arm_tick": arm_tick, "snake_tick": snake_tick, "arm_sim_step": sim_step },
        "system": runs.iter().map(|r| json!({
            "rate_hz": r.rate_hz,
            "clock": r.clock,
            "ticks": r.ticks,
            "deadline_misses": r.deadline_misses,
            "miss_fraction": miss_fraction(r),
            "overruns": r.overruns,
            "exit_code": r.exit_code,
            "run_dir": r.dir.display().to_string(),
            "error": r.error,
            "wake": r.wake,
            "command_delivery": r.command_delivery,
            "round_trip": r.round_trip,
            "compute": r.compute,
        })).collect::<Vec<_>>(),
        "ratios": {
            "wake_vs_floor": wake_ratios,
            "command_delivery_vs_half_event_round_trip": delivery_ratios,
            "uds_over_ipc_poll_p50": uds_over_poll,
            "uds_over_ipc_event_p50": uds_over_event,
            "miss_fraction_vs_floor_late_fraction": miss_ratios,
        },
        "criteria": criteria.iter().map(|(n, h, d)| json!({"name": n, "held": h, "detail": d})).collect::<Vec<_>>(),
        "extra": {
            "ipc_poll_one_way": ipc_one(0),
            "ipc_event_one_way": ipc_one(1),
            "uds_one_way": ipc_one(2),
            "clock_read": clock_read,
        },
        "meta": {
            "cpu": cpu_model, "cores": cores, "kernel": kernel,
            "sched_rt_runtime_us": read_trim("/proc/sys/kernel/sched_rt_runtime_us"),
            "started_unix_s": started,
            "elapsed_s": t_start.elapsed().as_secs_f64(),
            "quick": args.quick,
            "duration_s": duration,
            "rates_hz": args.rates,
            "cpus": cpus,
            "stages": args.stages.iter().map(|s| format!("{s:?}").to_lowercase()).collect::<Vec<_>>(),
            "compute_ticks": compute_ticks,
            "round_trips": {"poll": round_trips * 5, "event": round_trips, "uds": round_trips},
            "ipc_lost": ipc_res.iter().map(|r| r.as_ref().map_or(0, |r| r.lost)).collect::<Vec<_>>(),
            "ipc_ping_granted": ipc_res.iter().map(|r| r.as_ref().map(|r| r.granted.clone())).collect::<Vec<_>>(),
            "dma_latency_held": dma_held,
            "scenario": args.scenario.display().to_string(),
            "snake_scenario": args.snake_scenario.display().to_string(),
            "floor_tool_requested": format!("{:?}", args.floor_tool).to_lowercase(),
        },
    });

    // The table.
    let mut rows: Vec<Row> = Vec::new();
    for f in &floors {
        rows.push(Row {
            name: format!("floor wake {} Hz ({})", f.rate_hz, f.f.tool),
            fig: figure(&f.f.hist),
            misses: format!("{} late ({:.3} %)", f.f.late, 100.0 * late_fraction(f)),
            ratio: String::new(),
        });
    }
    if on(Stage::Ipc) {
        let x = |v: Option<f64>| v.map_or(String::new(), |v| format!("UDS / this = {v:.1}x"));
        rows.push(Row {
            name: "iceoryx2 round trip, busy-poll".into(),
            fig: poll,
            misses: String::new(),
            ratio: x(uds_over_poll),
        });
        rows.push(Row {
            name: "iceoryx2 round trip, event-woken".into(),
            fig: event,
            misses: String::new(),
            ratio: x(uds_over_event),
        });
        rows.push(Row { name: "Unix-socket round trip".into(), fig: uds, misses: String::new(), ratio: String::new() });
    }
    if comp.is_some() {
        rows.push(Row { name: "arm tick compute".into(), fig: arm_tick, misses: String::new(), ratio: String::new() });
        rows.push(Row {
            name: "snake tick compute (10 joints)".into(),
            fig: snake_tick,
            misses: String::new(),
            ratio: String::new(),
        });
        rows.push(Row {
            name: "arm simulator step".into(),
            fig: sim_step,
            misses: String::new(),
            ratio: String::new(),
        });
    }
    for r in &runs {
        let fl = floor_of(r.rate_hz).map(|f| figure(&f.f.hist));
        let wake_ratio = match fl {
            Some(f) => format!(
                "p99 {} / p99.9 {} of floor",
                fmt_x(ratio(r.wake.p99_ns, f.p99_ns as f64)),
                fmt_x(ratio(r.wake.p999_ns, f.p999_ns as f64))
            ),
            None => String::new(),
        };
        let tag = format!("{} Hz {}", r.rate_hz, r.clock);
        rows.push(Row {
            name: format!("system {tag}: wake"),
            fig: r.wake,
            misses: format!("{} / {} ({:.3} %)", r.deadline_misses, r.ticks, 100.0 * miss_fraction(r)),
            ratio: wake_ratio,
        });
        rows.push(Row {
            name: format!("system {tag}: command delivery"),
            fig: r.command_delivery,
            misses: String::new(),
            ratio: if event.count > 0 {
                format!("p50 {} of event RTT/2", fmt_x(ratio(r.command_delivery.p50_ns, half_event)))
            } else {
                String::new()
            },
        });
        rows.push(Row {
            name: format!("system {tag}: round trip"),
            fig: r.round_trip,
            misses: String::new(),
            ratio: String::new(),
        });
    }
    let table = text_table(&rows);
    println!("\n{table}");
    let crit_text = criteria_text(&criteria);
    println!("{crit_text}");

    std::fs::write(dir.join("bench.json"), serde_json::to_string_pretty(&doc)?).context("writing bench.json")?;
    std::fs::write(dir.join("bench.md"), markdown(&rows, &criteria, &doc, &dir)).context("writing bench.md")?;
    println!(
        "rtbot bench: {:.0} s; bench.json, bench.md and the .hgrm files in {}",
        t_start.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn read_trim(p: &str) -> Option<String> {
    std::fs::read_to_string(p).ok().map(|s| s.trim().to_string())
}

fn tool_name(floors: &[FloorRate]) -> &'static str {
    floors.first().map_or("the floor", |f| f.f.tool)
}

fn fmt_x(v: Option<f64>) -> String {
    v.map_or("-".into(), |v| format!("{v:.2}x"))
}

struct Row {
    name: String,
    fig: LatencySummary,
    misses: String,
    ratio: String,
}

const HEAD: [&str; 10] =
    ["measurement", "count", "p50", "p90", "p99", "p99.9", "p99.99", "max", "misses / late", "ratio"];

fn cells(r: &Row) -> [String; 10] {
    let f = &r.fig;
    [
        r.name.clone(),
        f.count.to_string(),
        us(f.p50_ns),
        us(f.p90_ns),
        us(f.p99_ns),
        us(f.p999_ns),
        us(f.p9999_ns),
        us(f.max_ns),
        r.misses.clone(),
        r.ratio.clone(),
    ]
}

fn text_table(rows: &[Row]) -> String {
    let all: Vec<[String; 10]> = rows.iter().map(cells).collect();
    let mut w: [usize; 10] = HEAD.map(str::len);
    for c in &all {
        for (i, s) in c.iter().enumerate() {
            w[i] = w[i].max(s.chars().count());
        }
    }
    let line = |c: &[String; 10]| -> String {
        let mut s = String::new();
        for (i, v) in c.iter().enumerate() {
            if i == 0 || i >= 8 {
                let _ = write!(s, "{v:<width$}  ", width = w[i]);
            } else {
                let _ = write!(s, "{v:>width$}  ", width = w[i]);
            }
        }
        s.trim_end().to_string()
    };
    let mut out = String::from(
        "Latencies in us (count: values recorded; misses: deadline misses / ticks; late: wake-ups >= 1 period late)\n",
    );
    out += &line(&HEAD.map(String::from));
    out.push('\n');
    out += &"-".repeat(w.iter().sum::<usize>() + 2 * 9);
    out.push('\n');
    for c in &all {
        out += &line(c);
        out.push('\n');
    }
    out
}

fn criteria_text(c: &[(String, Option<bool>, String)]) -> String {
    let mut s = String::from("What the suite must show:\n");
    for (name, held, detail) in c {
        let mark = match held {
            Some(true) => "HELD",
            Some(false) => "NOT HELD",
            None => "not measured",
        };
        let _ =
            writeln!(s, "  [{mark}] {name}{}", if detail.is_empty() { String::new() } else { format!(": {detail}") });
    }
    s
}

fn markdown(rows: &[Row], criteria: &[(String, Option<bool>, String)], doc: &Value, dir: &Path) -> String {
    let mut m = String::new();
    let meta = &doc["meta"];
    let _ = writeln!(m, "# rtbot bench\n");
    let _ = writeln!(
        m,
        "{} ({} cores), kernel {}; cores {} (controller/floor/ping, hardware/pong); {} s per floor rate and system run; \
         /dev/cpu_dma_latency held at 0 during stages 1-3: {}; sched_rt_runtime_us {}.\n",
        meta["cpu"].as_str().unwrap_or(""),
        meta["cores"],
        meta["kernel"].as_str().unwrap_or(""),
        meta["cpus"],
        meta["duration_s"],
        meta["dma_latency_held"],
        meta["sched_rt_runtime_us"].as_str().unwrap_or("?"),
    );
    let _ = writeln!(m, "## Results (us)\n");
    let _ = writeln!(m, "| {} |", HEAD.join(" | "));
    let _ = writeln!(m, "|---|---:|---:|---:|---:|---:|---:|---:|---|---|");
    for r in rows {
        let _ = writeln!(m, "| {} |", cells(r).join(" | "));
    }
    let _ = writeln!(m, "\n## What the suite must show\n");
    for (name, held, detail) in criteria {
        let mark = match held {
            Some(true) => "held",
            Some(false) => "**not held**",
            None => "not measured",
        };
        let _ =
            writeln!(m, "- {name}: {mark}{}", if detail.is_empty() { String::new() } else { format!(" ({detail})") });
    }
    let _ = writeln!(m, "\n## Definitions\n");
    for line in [
        "- floor wake: wake-up minus scheduled release of a plain periodic SCHED_FIFO 80 thread pinned to the controller's core (cyclictest bins are whole us; recorded at the bin's midpoint, overflows beyond 20 ms at the reported maximum).",
        "- iceoryx2 round trip: publish of a CommandSample to the receipt of the StateSample answering it, between this process (controller's core) and `rtbot bench-pong` (hardware's core); busy-poll at SCHED_OTHER, event-woken at SCHED_FIFO 80/70 (as the controller and the simulator). Unix socket: the same payloads over a stream socket with blocking reads, SCHED_FIFO 80/70.",
        "- compute: one `Controller::step` (measure_ee off, as in the loop) or one `Plant::step` (all substeps of a 1 ms period), timed with two clock reads.",
        "- system wake: the controller's wake-up latency (controller clock: wake minus release; hardware clock: wake minus the state's publish time, an event wake-up, not a timer one). Command delivery: command publish to the hardware's receipt. Round trip: state publish to the publish of the command answering it. From each run's report.json.",
    ] {
        let _ = writeln!(m, "{line}");
    }
    let _ = writeln!(
        m,
        "\nFiles in `{}`: bench.json, the `.hgrm` percentile distributions, `system/<rate>hz-<clock>/` run folders.",
        dir.display()
    );
    m
}
