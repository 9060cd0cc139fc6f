//! `rtbot`: the command-line front end of the control stack.
//!
//! With no command it runs the default real-time scenario (`rtbot run`). The three
//! processes are also subcommands of this one binary (`rtbot controller`,
//! `rtbot hardware-sim`, `rtbot monitor`), so the launcher never depends on other
//! binaries having been built.

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use hardware_sim::registry::{self, Launch};
use std::process::ExitCode;

mod cmd;
mod figures;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

#[derive(Parser)]
#[command(name = "rtbot", version, about = "Soft-real-time robot control stack: run, plan, evaluate, benchmark")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Launch hardware, monitor and controller for one soft-real-time run (the default).
    Run(cmd::run::Args),
    /// The controller process (normally started by `run`).
    Controller(controller::ControllerArgs),
    /// The monitor process (normally started by `run`); `--remote ENDPOINT` watches another machine's loop.
    Monitor(cmd::remote::MonitorCmd),
    /// Send a request to a running controller: resume, hold or stop.
    Operator(cmd::operator::Args),
    /// Evaluate kinematics and dynamics for JSON lines on stdin.
    Eval(cmd::eval::Args),
    /// Compute a scenario offline: preflight, IK, inverse dynamics, CSV and figures.
    Plan(cmd::plan::Args),
    /// Draw the arm's workspace, or answer whether a point is reachable.
    Workspace(cmd::workspace::Args),
    /// Snake gaits, inverse velocity kinematics and locomotion, with figures.
    Snake(cmd::snake::Args),
    /// Redraw the figures of a real-time run folder from its samples.csv.
    Figures(figures::Args),
    /// Tick-latency benchmark suite: OS floor, IPC floor, compute and the system, side by side.
    Bench(cmd::bench::Args),
    /// The peer process of `bench`'s IPC ping-pong (started by `bench`).
    #[command(hide = true)]
    BenchPong(cmd::bench::PongArgs),
    /// Fault injection: kill, restart and freeze the processes of a run at seeded instants, check safety.
    Chaos(cmd::chaos::Args),
    /// Forward a prefix's streams to other machines over Zenoh (TLS, access control); `bridge certs` makes certificates.
    Bridge(cmd::bridge::Args),
    /// Export the robot for other tools: `export mjcf ROBOT_FILE` writes the MuJoCo model.
    Export(cmd::export::Args),
    /// What the stack makes of a robot file: `robot info FILE [--tip LINK]`.
    Robot(cmd::robot::Args),
    /// Install what a hardware kind written in Python needs (`setup mujoco`: a venv the launcher finds by itself).
    Setup(SetupArgs),
}

/// Options of `rtbot setup`.
#[derive(clap::Args)]
struct SetupArgs {
    /// The hardware kind (`hardware_sim::registry`).
    #[arg(value_parser = clap::builder::PossibleValuesParser::new(registry::names()))]
    kind: String,
}

/// The command line: the commands above, plus one subcommand per in-process hardware
/// kind of the registry (`rtbot hardware-sim`, `rtbot position-driver`).
fn command_line() -> clap::Command {
    registry::KINDS.iter().fold(Cli::command(), |cmd, k| match k.launch {
        Launch::Subcommand { name, .. } => cmd
            .subcommand(<hardware::HardwareArgs as clap::Args>::augment_args(clap::Command::new(name).about(k.about))),
        Launch::Python { .. } => cmd,
    })
}

/// Errors are printed once, their causes joined (`a: b: c`), and exit 1.
fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rtbot: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<ExitCode> {
    let matches = command_line().get_matches();
    if let Some((name, sub)) = matches.subcommand()
        && let Some(kind) = registry::by_subcommand(name)
        && let Launch::Subcommand { run, .. } = kind.launch
    {
        return run(hardware::HardwareArgs::from_arg_matches(sub).unwrap_or_else(|e| e.exit()));
    }
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    match cli.command {
        None => cmd::run::run(cmd::run::Args::default()),
        Some(Command::Run(a)) => cmd::run::run(a),
        Some(Command::Controller(a)) => controller::run(a),
        Some(Command::Monitor(a)) => cmd::remote::monitor(a),
        Some(Command::Operator(a)) => cmd::operator::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Eval(a)) => cmd::eval::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Plan(a)) => cmd::plan::run(a),
        Some(Command::Workspace(a)) => cmd::workspace::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Snake(a)) => cmd::snake::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Figures(a)) => figures::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Bench(a)) => cmd::bench::run(a),
        Some(Command::BenchPong(a)) => cmd::bench::pong(a),
        Some(Command::Chaos(a)) => cmd::chaos::run(a),
        Some(Command::Bridge(a)) => cmd::bridge::run(a),
        Some(Command::Export(a)) => cmd::export::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Robot(a)) => cmd::robot::run(a).map(|()| ExitCode::SUCCESS),
        Some(Command::Setup(a)) => {
            let kind = registry::find(&a.kind).expect("clap checked the name");
            rtbot::launch::python::setup(kind).map(|()| ExitCode::SUCCESS)
        }
    }
}
