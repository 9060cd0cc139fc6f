//! `rtbot`: the command-line front end of the control stack.
//!
//! With no command it runs the default real-time scenario (`rtbot run`). The three
//! processes are also subcommands of this one binary (`rtbot controller`,
//! `rtbot hardware-sim`, `rtbot monitor`), so the launcher never depends on other
//! binaries having been built.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cmd;

#[derive(Parser)]
#[command(name = "rtbot", version, about = "Soft-real-time robot control stack: run, plan, evaluate, benchmark")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Evaluate kinematics and dynamics for JSON lines on stdin.
    Eval(cmd::eval::Args),
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Eval(a)) => cmd::eval::run(a),
        None => {
            eprintln!("rtbot: the real-time launcher is not built yet; see `rtbot --help`");
            Ok(())
        }
    }
}
