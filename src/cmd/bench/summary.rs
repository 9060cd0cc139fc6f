//! From the measurements to what the suite shows: the figures, the ratios against the
//! floors, the criteria, `bench.json` and the table's rows.

use super::stages::Results;
use super::stats::{figure, ratio, us};
use super::{Args, FloorRate, Plan, Row, Stage, compute, fmt_x, read_trim, system, tool_name};
use monitor::LatencySummary;
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// One criterion: its name, whether it held (`None`: not measured), the numbers.
pub type Criterion = (String, Option<bool>, String);

/// The figures of stages 2 and 3, and the ratios between them.
pub struct Figures {
    pub poll: LatencySummary,
    pub event: LatencySummary,
    pub uds: LatencySummary,
    pub arm_tick: LatencySummary,
    pub snake_tick: LatencySummary,
    pub sim_step: LatencySummary,
    pub clock_read: LatencySummary,
    /// Half the event-woken round trip's p50 (ns): one way, as a command travels.
    pub half_event: f64,
    pub uds_over_poll: Option<f64>,
    pub uds_over_event: Option<f64>,
}

impl Figures {
    /// The figures of `res` (all 0 where a stage did not run).
    pub fn of(res: &Results) -> Figures {
        let zero = LatencySummary::default();
        let ipc = |i: usize| res.ipc[i].as_ref().map_or(zero, |r| figure(&r.round_trip));
        let comp = |f: fn(&compute::Compute) -> &hdrhistogram::Histogram<u64>| {
            res.compute.as_ref().map_or(zero, |c| figure(f(c)))
        };
        let (poll, event, uds) = (ipc(0), ipc(1), ipc(2));
        let over =
            |a: LatencySummary| if a.count > 0 && uds.count > 0 { ratio(uds.p50_ns, a.p50_ns as f64) } else { None };
        Figures {
            poll,
            event,
            uds,
            arm_tick: comp(|c| &c.arm_tick),
            snake_tick: comp(|c| &c.snake_tick),
            sim_step: comp(|c| &c.arm_sim_step),
            clock_read: comp(|c| &c.clock_read),
            half_event: event.p50_ns as f64 / 2.0,
            uds_over_poll: over(poll),
            uds_over_event: over(event),
        }
    }
}

fn floor_of(res: &Results, rate: u32) -> Option<&FloorRate> {
    res.floors.iter().find(|f| f.rate_hz == rate)
}

fn late_fraction(f: &FloorRate) -> f64 {
    if f.f.hist.is_empty() { 0.0 } else { f.f.late as f64 / f.f.hist.len() as f64 }
}

fn miss_fraction(r: &system::SystemRun) -> f64 {
    if r.ticks > 0 { r.deadline_misses as f64 / r.ticks as f64 } else { 0.0 }
}

/// What the suite must show, each with whether it held.
pub fn criteria(res: &Results, fig: &Figures) -> Vec<Criterion> {
    let ctl_runs: Vec<&system::SystemRun> =
        res.runs.iter().filter(|r| r.clock == "controller" && r.wake.count > 0).collect();
    let versus = |x: Option<f64>, a: u64, b: u64, what: &str| {
        x.map_or(String::new(), |x| format!("UDS {} us / iceoryx2 {what} {} us = {x:.2}x", us(a), us(b)))
    };
    vec![
        wake_criterion(res, &ctl_runs),
        delivery_criterion(&ctl_runs, fig),
        (
            "iceoryx2 event-woken round trip at least 5x faster than the Unix socket at p50".into(),
            fig.uds_over_event.map(|x| x >= 5.0),
            versus(fig.uds_over_event, fig.uds.p50_ns, fig.event.p50_ns, "event"),
        ),
        (
            "iceoryx2 busy-polling round trip at least 5x faster than the Unix socket at p50".into(),
            fig.uds_over_poll.map(|x| x >= 5.0),
            versus(fig.uds_over_poll, fig.uds.p50_ns, fig.poll.p50_ns, "poll"),
        ),
        miss_criterion(res),
        (
            "arm tick compute median below 300 ns".into(),
            (fig.arm_tick.count > 0).then_some(fig.arm_tick.p50_ns < 300),
            format!("{} ns (includes one clock read, about {} ns)", fig.arm_tick.p50_ns, fig.clock_read.p50_ns),
        ),
        (
            "10-joint snake tick compute median below 1 us".into(),
            (fig.snake_tick.count > 0).then_some(fig.snake_tick.p50_ns < 1000),
            format!("{} ns", fig.snake_tick.p50_ns),
        ),
    ]
}

fn wake_criterion(res: &Results, ctl_runs: &[&system::SystemRun]) -> Criterion {
    let (mut held, mut detail) = (None, String::new());
    for r in ctl_runs {
        if let Some(f) = floor_of(res, r.rate_hz) {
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
    (
        format!("controller wake-up p99 and p99.9 no worse than {} at the same rate", tool_name(&res.floors)),
        held,
        detail.trim_end_matches("; ").to_string(),
    )
}

fn delivery_criterion(ctl_runs: &[&system::SystemRun], fig: &Figures) -> Criterion {
    let (mut held, mut detail) = (None, String::new());
    if fig.event.count > 0 {
        for r in ctl_runs.iter().filter(|r| r.command_delivery.count > 0) {
            let x = r.command_delivery.p50_ns as f64 / fig.half_event.max(1.0);
            held = Some(held.unwrap_or(true) && x <= 1.5);
            let (a, b) = (us(r.command_delivery.p50_ns), us(fig.half_event as u64));
            let _ = write!(detail, "{} Hz: {a} us vs {b} us ({x:.2}x); ", r.rate_hz);
        }
    }
    (
        "command delivery p50 within 1.5x of the iceoryx2 event round trip p50 / 2 (controller clock)".into(),
        held,
        detail.trim_end_matches("; ").to_string(),
    )
}

fn miss_criterion(res: &Results) -> Criterion {
    let r1k = res.runs.iter().find(|r| r.rate_hz == 1000 && r.clock == "controller" && r.ticks > 0);
    let name = format!(
        "deadline-miss fraction at 1 kHz no higher than the fraction of {} wake-ups later than one period",
        tool_name(&res.floors)
    );
    match (r1k, floor_of(res, 1000)) {
        (Some(r), Some(f)) => (
            name,
            Some(miss_fraction(r) <= late_fraction(f)),
            format!(
                "{} misses in {} ticks ({:.4} %) vs {} late of {} ({:.4} %)",
                r.deadline_misses,
                r.ticks,
                100.0 * miss_fraction(r),
                f.f.late,
                f.f.hist.len(),
                100.0 * late_fraction(f)
            ),
        ),
        _ => (name, None, "needs 1000 in --rates and the floor and system stages".into()),
    }
}

/// `bench.json` (keys in the module docs of `bench`).
pub fn document(
    args: &Args,
    plan: &Plan,
    res: &Results,
    fig: &Figures,
    criteria: &[Criterion],
    t_start: Instant,
) -> Value {
    let ipc_one = |i: usize| res.ipc[i].as_ref().map_or(LatencySummary::default(), |r| figure(&r.one_way));
    json!({
        "floor": {
            "wake": res.floors.iter().map(|f| json!({
                "rate_hz": f.rate_hz,
                "period_ns": (1e9 / f.rate_hz as f64).round() as u64,
                "tool": f.f.tool,
                "command": f.f.command,
                "note": f.f.note,
                "late_count": f.f.late,
                "late_fraction": late_fraction(f),
                "latency": figure(&f.f.hist),
            })).collect::<Vec<_>>(),
            "ipc_poll_round_trip": fig.poll,
            "ipc_event_round_trip": fig.event,
            "uds_round_trip": fig.uds,
        },
        "compute": { "arm_tick": fig.arm_tick, "snake_tick": fig.snake_tick, "arm_sim_step": fig.sim_step },
        "system": res.runs.iter().map(system_json).collect::<Vec<_>>(),
        "ratios": ratios_json(res, fig),
        "criteria": criteria.iter().map(|(n, h, d)| json!({"name": n, "held": h, "detail": d})).collect::<Vec<_>>(),
        "extra": {
            "ipc_poll_one_way": ipc_one(0),
            "ipc_event_one_way": ipc_one(1),
            "uds_one_way": ipc_one(2),
            "clock_read": fig.clock_read,
        },
        "meta": meta_json(args, plan, res, t_start),
    })
}

fn system_json(r: &system::SystemRun) -> Value {
    json!({
        "rate_hz": r.rate_hz,
        "clock": r.clock,
        "ticks": r.ticks,
        "deadline_misses": r.deadline_misses,
        "miss_fraction": miss_fraction(r),
        "overruns": r.overruns,
        "exit_code": r.exit_code,
        "run_dir": r.dir.display().to_string(),
        "error": r.error,
        "verdict": r.verdict.as_str(),
        "verdict_reasons": r.verdict_reasons,
        "wake": r.wake,
        "command_delivery": r.command_delivery,
        "round_trip": r.round_trip,
        "compute": r.compute,
    })
}

fn ratios_json(res: &Results, fig: &Figures) -> Value {
    let wake: Vec<Value> = res
        .runs
        .iter()
        .map(|r| {
            let fl = floor_of(res, r.rate_hz).map(|f| figure(&f.f.hist));
            let q = |a: u64, b: fn(&LatencySummary) -> u64| fl.as_ref().and_then(|f| ratio(a, b(f) as f64));
            json!({
                "rate_hz": r.rate_hz, "clock": r.clock,
                "p50": q(r.wake.p50_ns, |f| f.p50_ns),
                "p90": q(r.wake.p90_ns, |f| f.p90_ns),
                "p99": q(r.wake.p99_ns, |f| f.p99_ns),
                "p999": q(r.wake.p999_ns, |f| f.p999_ns),
                "p9999": q(r.wake.p9999_ns, |f| f.p9999_ns),
                "max": q(r.wake.max_ns, |f| f.max_ns),
            })
        })
        .collect();
    let delivery: Vec<Value> = (res.runs.iter())
        .map(|r| json!({"rate_hz": r.rate_hz, "clock": r.clock, "p50": ratio(r.command_delivery.p50_ns, fig.half_event)}))
        .collect();
    let misses: Vec<Value> = (res.runs.iter())
        .map(|r| {
            json!({"rate_hz": r.rate_hz, "clock": r.clock, "miss_fraction": miss_fraction(r),
                   "floor_late_fraction": floor_of(res, r.rate_hz).map(late_fraction)})
        })
        .collect();
    json!({
        "wake_vs_floor": wake,
        "command_delivery_vs_half_event_round_trip": delivery,
        "uds_over_ipc_poll_p50": fig.uds_over_poll,
        "uds_over_ipc_event_p50": fig.uds_over_event,
        "miss_fraction_vs_floor_late_fraction": misses,
    })
}

fn meta_json(args: &Args, plan: &Plan, res: &Results, t_start: Instant) -> Value {
    let (cpu_model, cores, kernel) = rtsys::setup::machine_description();
    let started = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()) - t_start.elapsed().as_secs();
    let n = plan.round_trips;
    json!({
        "cpu": cpu_model, "cores": cores, "kernel": kernel,
        "sched_rt_runtime_us": read_trim("/proc/sys/kernel/sched_rt_runtime_us"),
        "started_unix_s": started,
        "elapsed_s": t_start.elapsed().as_secs_f64(),
        "quick": args.quick,
        "duration_s": plan.duration_s,
        "rates_hz": args.rates,
        "cpus": plan.cpus,
        "stages": args.stages.iter().map(|s| format!("{s:?}").to_lowercase()).collect::<Vec<_>>(),
        "compute_ticks": plan.compute_ticks,
        "round_trips": {"poll": n * 5, "event": n, "uds": n},
        "ipc_lost": res.ipc.iter().map(|r| r.as_ref().map_or(0, |r| r.lost)).collect::<Vec<_>>(),
        "ipc_ping_granted": res.ipc.iter().map(|r| r.as_ref().map(|r| r.granted.clone())).collect::<Vec<_>>(),
        "dma_latency_held": res.dma_held,
        "scenario": args.scenario.display().to_string(),
        "snake_scenario": args.snake_scenario.display().to_string(),
        "floor_tool_requested": format!("{:?}", args.floor_tool).to_lowercase(),
    })
}

fn row(name: impl Into<String>, fig: LatencySummary, misses: String, ratio: String) -> Row {
    Row { name: name.into(), fig, misses, ratio }
}

/// The table's rows, in the order of the stages.
pub fn rows(args: &Args, res: &Results, fig: &Figures) -> Vec<Row> {
    let mut rows: Vec<Row> = (res.floors.iter())
        .map(|f| {
            let late = format!("{} late ({:.3} %)", f.f.late, 100.0 * late_fraction(f));
            row(format!("floor wake {} Hz ({})", f.rate_hz, f.f.tool), figure(&f.f.hist), late, String::new())
        })
        .collect();
    if args.stages.contains(&Stage::Ipc) {
        let x = |v: Option<f64>| v.map_or(String::new(), |v| format!("UDS / this = {v:.1}x"));
        rows.push(row("iceoryx2 round trip, busy-poll", fig.poll, String::new(), x(fig.uds_over_poll)));
        rows.push(row("iceoryx2 round trip, event-woken", fig.event, String::new(), x(fig.uds_over_event)));
        rows.push(row("Unix-socket round trip", fig.uds, String::new(), String::new()));
    }
    if res.compute.is_some() {
        rows.push(row("arm tick compute", fig.arm_tick, String::new(), String::new()));
        rows.push(row("snake tick compute (10 joints)", fig.snake_tick, String::new(), String::new()));
        rows.push(row("arm simulator step", fig.sim_step, String::new(), String::new()));
    }
    for r in &res.runs {
        rows.extend(system_rows(res, fig, r));
    }
    rows
}

fn system_rows(res: &Results, fig: &Figures, r: &system::SystemRun) -> [Row; 3] {
    let wake_ratio = floor_of(res, r.rate_hz).map(|f| figure(&f.f.hist)).map_or(String::new(), |f| {
        format!(
            "p99 {} / p99.9 {} of floor",
            fmt_x(ratio(r.wake.p99_ns, f.p99_ns as f64)),
            fmt_x(ratio(r.wake.p999_ns, f.p999_ns as f64))
        )
    });
    let misses = format!(
        "{} / {} ({:.3} %), verdict {}{}",
        r.deadline_misses,
        r.ticks,
        100.0 * miss_fraction(r),
        r.verdict.as_str(),
        monitor::node::reasons_text(&r.verdict_reasons)
    );
    let delivery = if fig.event.count > 0 {
        format!("p50 {} of event RTT/2", fmt_x(ratio(r.command_delivery.p50_ns, fig.half_event)))
    } else {
        String::new()
    };
    let tag = format!("{} Hz {}", r.rate_hz, r.clock);
    [
        row(format!("system {tag}: wake"), r.wake, misses, wake_ratio),
        row(format!("system {tag}: command delivery"), r.command_delivery, String::new(), delivery),
        row(format!("system {tag}: round trip"), r.round_trip, String::new(), String::new()),
    ]
}
