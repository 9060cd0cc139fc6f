//! `controller`: the fixed-rate controller process (also `rtbot controller`).

use clap::Parser;

#[global_allocator]
static ALLOC: rtsys::pool::PoolAllocator = rtsys::pool::PoolAllocator;

#[derive(Parser)]
#[command(name = "controller", about = "The rtbot fixed-rate controller process")]
struct Cli {
    #[command(flatten)]
    args: controller::ControllerArgs,
}

fn main() -> std::process::ExitCode {
    match controller::run(Cli::parse().args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("controller: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
