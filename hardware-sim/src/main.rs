//! `hardware-sim`: the simulated hardware process (also `rtbot hardware-sim`).

use clap::Parser;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

#[derive(Parser)]
#[command(name = "hardware-sim", about = "The rtbot simulated hardware process")]
struct Cli {
    #[command(flatten)]
    args: hardware_sim::HardwareArgs,
}

fn main() -> std::process::ExitCode {
    match hardware_sim::run(Cli::parse().args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hardware-sim: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
