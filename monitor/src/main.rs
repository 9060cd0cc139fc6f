//! `monitor`: the rtbot monitor process (also `rtbot monitor`).

use clap::Parser;

#[derive(Parser)]
#[command(name = "monitor", version, about = "rtbot monitor: live view and run report of a real-time run")]
struct Cli {
    #[command(flatten)]
    args: monitor::MonitorArgs,
}

fn main() -> std::process::ExitCode {
    match monitor::run(Cli::parse().args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("monitor: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
