//! The four stages, one after the other, each writing its `.hgrm` files.

use super::stats::write_hgrm;
use super::{Args, FloorRate, Plan, Stage, compute, floor, ipc, system};
use anyhow::{Context, Result};
use rtsys::setup::RtRequest;
use std::path::Path;

/// What the stages measured (a stage not asked for left its part empty).
pub struct Results {
    pub floors: Vec<FloorRate>,
    /// Busy-poll, event-woken, Unix socket.
    pub ipc: [Option<ipc::PingPong>; 3],
    pub compute: Option<compute::Compute>,
    pub runs: Vec<system::SystemRun>,
    pub dma_held: bool,
}

/// Run the stages asked for. `/dev/cpu_dma_latency` is held at 0 during the floor, IPC
/// and compute stages, as the controller holds it during its runs.
pub fn measure(args: &Args, plan: &Plan, dir: &Path) -> Result<Results> {
    let on = |s: Stage| args.stages.contains(&s);
    let dma = rtsys::setup::apply(&RtRequest { hold_dma_latency: true, ..Default::default() });
    let dma_held = dma.dma_latency.is_some();
    if !dma_held {
        eprintln!("rtbot bench: /dev/cpu_dma_latency not held: {}", dma.refused.join("; "));
    }
    let floors = if on(Stage::Floor) { measure_floor(args, plan, dir)? } else { Vec::new() };
    let ipc = if on(Stage::Ipc) { measure_ipc(plan, dir)? } else { [None, None, None] };
    let compute = if on(Stage::Compute) { Some(measure_compute(plan, dir)?) } else { None };
    drop(dma);
    let runs = if on(Stage::System) { measure_system(args, plan, dir)? } else { Vec::new() };
    Ok(Results { floors, ipc, compute, runs, dma_held })
}

/// Stage 1: the OS floor at each rate.
fn measure_floor(args: &Args, plan: &Plan, dir: &Path) -> Result<Vec<FloorRate>> {
    let mut floors = Vec::new();
    for &rate in &args.rates {
        let f = floor::measure(args.floor_tool, rate, plan.duration_s, plan.ctl_cpu(), dir)?;
        if let Some(n) = &f.note {
            eprintln!("rtbot bench: floor {rate} Hz by the timer loop: {n}");
        }
        write_hgrm(dir, &format!("floor-wake-{rate}hz.hgrm"), &f.hist)?;
        floors.push(FloorRate { rate_hz: rate, f });
    }
    Ok(floors)
}

/// Stage 2: the IPC floor (busy-poll, event-woken, Unix socket).
fn measure_ipc(plan: &Plan, dir: &Path) -> Result<[Option<ipc::PingPong>; 3]> {
    let n = plan.round_trips;
    let mut out: [Option<ipc::PingPong>; 3] = [None, None, None];
    let modes = [
        (ipc::PongMode::Poll, n * 5, "ipc-poll-round-trip"),
        (ipc::PongMode::Event, n, "ipc-event-round-trip"),
        (ipc::PongMode::Uds, n, "uds-round-trip"),
    ];
    for (slot, (mode, count, name)) in out.iter_mut().zip(modes) {
        let r = ipc::measure(mode, count, (plan.ctl_cpu(), plan.hw_cpu()), dir)?;
        write_hgrm(dir, &format!("{name}.hgrm"), &r.round_trip)?;
        *slot = Some(r);
    }
    Ok(out)
}

/// Stage 3, compute: pinned to the controller's core, on a thread of its own
/// (children spawned later must not inherit the pinning).
fn measure_compute(plan: &Plan, dir: &Path) -> Result<compute::Compute> {
    let (a, s, ticks, core) = (plan.arm.clone(), plan.snake.clone(), plan.compute_ticks, plan.ctl_cpu());
    let c = std::thread::Builder::new()
        .name("bench-compute".into())
        .spawn(move || {
            let _g = rtsys::setup::apply(&RtRequest { core, ..Default::default() });
            compute::measure(&a, &s, ticks)
        })?
        .join()
        .map_err(|_| anyhow::anyhow!("the compute thread panicked"))??;
    write_hgrm(dir, "arm-tick.hgrm", &c.arm_tick)?;
    write_hgrm(dir, "snake-tick.hgrm", &c.snake_tick)?;
    write_hgrm(dir, "arm-sim-step.hgrm", &c.arm_sim_step)?;
    Ok(c)
}

/// Stage 4, the system: `rtbot run` at each rate and clock mode.
fn measure_system(args: &Args, plan: &Plan, dir: &Path) -> Result<Vec<system::SystemRun>> {
    let base = dir.join("system");
    std::fs::create_dir_all(&base).with_context(|| format!("creating {}", base.display()))?;
    let mut runs = Vec::new();
    for &rate in &args.rates {
        for clock in ["controller", "hardware"] {
            let r = system::run_once(&args.scenario, rate, clock, plan.duration_s, args.cpus.as_deref(), &base)?;
            if let Some(e) = &r.error {
                eprintln!("rtbot bench: {rate} Hz {clock} clock: {e}");
            }
            runs.push(r);
        }
    }
    Ok(runs)
}
