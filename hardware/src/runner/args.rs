//! The options of every hardware side the runner serves.

use contract::scenario::ClockMode;
use std::path::PathBuf;

/// Options of a hardware process (`rtbot hardware-sim`, `rtbot position-driver`, a
/// Rust driver's own binary).
#[derive(clap::Args, Clone, Debug)]
pub struct HardwareArgs {
    /// Scenario file (a relative path is looked up in the current folder, then in the
    /// source tree this binary was built from: `contract::scenario::locate`).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Period rate (Hz); default from the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Who owns the clock: `controller` (the controller releases ticks) or `hardware`
    /// (the hardware runs its own period).
    #[arg(long, default_value_t = ClockMode::Controller)]
    pub clock: ClockMode,
    /// Stop after this long (s); default: until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Core to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not ask for SCHED_FIFO or mlockall.
    #[arg(long)]
    pub no_rt: bool,
    /// Controller clock: poll for the command this long before it is due (us), instead
    /// of sleeping on the event; 0 always waits on the event. Capped at a quarter period.
    #[arg(long, default_value_t = 100)]
    pub poll_us: u64,
    /// Write hardware.json (counters) into this folder at the end.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Accept joint positions beyond the limits (for runs with the limits lifted).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Test hook: publish a wrong model hash (to test that peers refuse it).
    #[arg(long, hide = true)]
    pub test_wrong_model_hash: bool,
}
