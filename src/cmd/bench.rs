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
//! | `system` | list, one per rate and clock: `{rate_hz, clock, ticks, deadline_misses, miss_fraction, overruns, exit_code, run_dir, error, verdict, verdict_reasons, wake, command_delivery, round_trip, compute}` (the run's verdict by the same rule as `rtbot run`, and the last four figures, from the run's report.json) |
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
mod stages;
mod stats;
mod summary;
mod system;

pub use floor::FloorTool;
pub use ipc::{PongArgs, pong};

use anyhow::{Context, Result};
use contract::scenario::Scenario;
use monitor::LatencySummary;
use rtbot::launch::check::{self, Refused};
use serde_json::Value;
use stats::us;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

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
    #[arg(long, value_delimiter = ',', default_value = "1000,2000,5000,10000", allow_negative_numbers = true)]
    pub rates: Vec<u32>,
    /// Cores: the controller's (the floor thread and the ping side run there too), then
    /// the hardware's (the pong side) [default: the last two, as `rtbot run`].
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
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
    #[arg(long, allow_negative_numbers = true)]
    pub compute_ticks: Option<u64>,
    /// Round trips per event-woken and socket measurement (busy-polling runs 5 times as
    /// many) [default: 20000, or 2000 with --quick].
    #[arg(long, allow_negative_numbers = true)]
    pub round_trips: Option<u64>,
}

struct FloorRate {
    rate_hz: u32,
    f: floor::Floor,
}

/// The options, checked, with their defaults resolved.
struct Plan {
    duration_s: f64,
    compute_ticks: u64,
    round_trips: u64,
    cpus: Vec<usize>,
    arm: Scenario,
    snake: Scenario,
}

impl Plan {
    /// Everything the suite or the processes of its system runs would refuse, before
    /// anything is measured or written (exit code 2, no folder made), with their messages.
    fn new(args: &Args) -> Result<Plan, Refused> {
        if args.rates.is_empty() {
            return Err(Refused("--rates: give at least one rate".into()));
        }
        for &r in &args.rates {
            check::rate(r as f64)?;
        }
        let duration_s = check::duration(args.duration.unwrap_or(if args.quick { 2.0 } else { 15.0 }))?;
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
        if args.stages.contains(&Stage::Compute) {
            compute::check(&arm, &snake).map_err(Refused)?;
        }
        if args.stages.contains(&Stage::Floor) {
            floor::check_tool(args.floor_tool).map_err(Refused)?;
        }
        check::out_folder(args.out.as_deref())?;
        Ok(Plan { duration_s, compute_ticks, round_trips, cpus, arm, snake })
    }

    fn ctl_cpu(&self) -> Option<usize> {
        self.cpus.first().copied()
    }

    fn hw_cpu(&self) -> Option<usize> {
        self.cpus.get(1).copied()
    }
}

/// Run the suite.
pub fn run(args: Args) -> Result<ExitCode> {
    let t_start = Instant::now();
    let plan = match Plan::new(&args) {
        Ok(p) => p,
        Err(r) => {
            eprintln!("rtbot bench: {r}");
            return Ok(ExitCode::from(2));
        }
    };
    let dir = rtsys::rundir::create_run_dir(args.out.as_deref(), "bench")?;
    println!(
        "rtbot bench: rates {:?} Hz, {} s per floor rate and per system run, cores {:?}, folder {}",
        args.rates,
        plan.duration_s,
        plan.cpus,
        dir.display()
    );
    let res = stages::measure(&args, &plan, &dir)?;
    let fig = summary::Figures::of(&res);
    let criteria = summary::criteria(&res, &fig);
    let doc = summary::document(&args, &plan, &res, &fig, &criteria, t_start);
    let rows = summary::rows(&args, &res, &fig);
    println!("\n{}", text_table(&rows));
    println!("{}", criteria_text(&criteria));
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

fn criteria_text(c: &[summary::Criterion]) -> String {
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

fn markdown(rows: &[Row], criteria: &[summary::Criterion], doc: &Value, dir: &Path) -> String {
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
