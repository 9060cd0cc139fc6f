//! `position-driver`: a position-controlled arm behind the contract (also
//! `rtbot position-driver`). A new Rust driver is the `Hardware` trait plus this.

use clap::Parser;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

#[derive(Parser)]
#[command(name = "position-driver", about = "A position-controlled arm (first-order servo) behind the rtbot contract")]
struct Cli {
    #[command(flatten)]
    args: hardware_sim::HardwareArgs,
}

fn main() -> std::process::ExitCode {
    match hardware_sim::run_hardware(Cli::parse().args, hardware_sim::PositionFactory) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("position-driver: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
