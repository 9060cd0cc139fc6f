//! The controller process's command-line options.

use contract::scenario::ClockMode;
use std::path::PathBuf;

/// Options of the controller process.
#[derive(clap::Args, Clone, Debug)]
pub struct ControllerArgs {
    /// Scenario file (a relative path is looked up in the current folder, then in the
    /// source tree this binary was built from: `contract::scenario::locate`).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix: services are `rtbot/<prefix>/...`.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Tick rate (Hz), 100 to 10000; default from the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Run length (s); default from the scenario.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Who owns the clock: `controller` (the controller releases ticks) or `hardware`
    /// (the hardware runs its own period).
    #[arg(long, default_value_t = ClockMode::Controller)]
    pub clock: ClockMode,
    /// Run the scenario even if it passes a joint limit (the seed's own line).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Run the scenario even if its feed-forward torque passes an effort or torque-rate
    /// limit (the hardware still refuses such commands).
    #[arg(long)]
    pub ignore_effort_limits: bool,
    /// Core to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Do not ask for SCHED_FIFO, mlockall or cpu_dma_latency.
    #[arg(long)]
    pub no_rt: bool,
    /// Override the scenario's spin before each release (us).
    #[arg(long)]
    pub spin_us: Option<u64>,
    /// Do not prepare the reference half of the next step (and warm the caches) during
    /// the spin before each release: every step whole, after the state.
    #[arg(long)]
    pub no_warm_up: bool,
    /// Write controller.json (histograms and counters) into this folder at the end.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// The hardware side is on another machine, over `rtbot bridge` (needs `--clock
    /// hardware`): its timestamps are in its own clock and are never compared with this
    /// one's (freshness and timings from each state's arrival here; commands only in
    /// answer to a fresh state, released at its publish time).
    #[arg(long)]
    pub remote_hardware: bool,
    /// Test hook: publish a wrong model hash (to test that peers refuse it).
    #[arg(long, hide = true)]
    pub test_wrong_model_hash: bool,
}
