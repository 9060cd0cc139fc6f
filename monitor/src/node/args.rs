//! The monitor's command-line options.

use crate::view::ViewMode;
use std::path::PathBuf;

/// Options of the monitor (`rtbot monitor`, or the `monitor` binary).
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct MonitorArgs {
    /// Scenario file: the robot model used to validate samples, the default rate (a
    /// relative path is looked up in the current folder, then in the source tree this
    /// binary was built from: `contract::scenario::locate`).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Run prefix: the services `rtbot/<prefix>/...` to subscribe to.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Run folder for the report and recordings; default: a new `runs/<YYYYmmdd-HHMMSS>-run/`.
    /// A folder that already holds a report.json is refused.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Stop after this many seconds (default: at the controller's FINAL telemetry or a signal).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Tick rate for the report (Hz); default: the controller's telemetry, else the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Clock mode of the run (`controller` or `hardware`); only recorded in the report.
    #[arg(long)]
    pub clock: Option<String>,
    /// Live view: `auto` (screen on a terminal, else a line per second), `tui`, `line`, `none`.
    #[arg(long, value_enum, default_value_t = ViewMode::Auto)]
    pub view: ViewMode,
    /// Largest fraction of ticks that may miss their deadline for the run to pass (one
    /// of the verdict's rules). Default: the scenario's `[verdict] max_miss_fraction`,
    /// else 0.005, which tolerates the multi-ms stalls a shared VM has in every
    /// configuration (its own cyclictest floor misses a period 0.1-0.2 % of the time);
    /// 0 is the hard check.
    #[arg(long, value_parser = parse_fraction)]
    pub max_miss_fraction: Option<f64>,
    /// Faults are injected on purpose (`rtbot chaos`): lost hardware, safe stops,
    /// rejected commands, tracking and force are reported, not judged.
    #[arg(long, hide = true)]
    pub faults_expected: bool,
    /// Exit with code 3 when the verdict fails.
    #[arg(long)]
    pub exit_code_from_verdict: bool,
    /// Pin the monitor to this core (default: not pinned). It always runs at normal priority.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// The run was started with the joint position limits lifted (as the controller's and
    /// simulator's option of the same name): accept positions beyond them (samples are
    /// still checked for finiteness, speed and torque).
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Do not record samples.csv and states.csv.
    #[arg(long)]
    pub no_samples: bool,
    /// Do not record run.mcap (the recording for Foxglove, Rerun and the `mcap` tools).
    #[arg(long)]
    pub no_mcap: bool,
    /// Serve the run live over the Foxglove WebSocket protocol on ADDR (default
    /// 127.0.0.1:8765, loopback only unless another address is given).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = crate::mcap::DEFAULT_LIVE_ADDR)]
    pub foxglove: Option<String>,
    /// The live view's rate per stream (Hz, up to 10000): at most this many samples a
    /// second of each stream go to the live server, plus every one that changes its log
    /// channels (a deadline miss, a safe stop...); run.mcap keeps every sample.
    #[arg(long, value_name = "HZ", default_value_t = crate::mcap::live::DEFAULT_LIVE_HZ)]
    pub foxglove_hz: f64,
    /// Largest size of samples.csv and of states.csv (MB; about 2.4 and 1.2 GB per hour
    /// at 1 kHz for the 3-joint arm): a file that reaches it stops there, and the report
    /// says so.
    #[arg(long, default_value_t = 2000.0)]
    pub max_csv_mb: f64,
    /// Sleep between drains (ms, 1..=100).
    #[arg(long, default_value_t = 10)]
    pub poll_ms: u64,
    /// Do not lock the monitor's memory. By default it calls mlockall (current and
    /// future pages) before it subscribes, so that every page it maps is resident from
    /// the start: its drain loop takes no page faults on the peers' shared memory, and
    /// its resident size does not creep up in a soak as histogram buckets and sample
    /// slots are first touched (docs/reliability.md has what remains). Only with CAP_IPC_LOCK (root) or an
    /// unlimited RLIMIT_MEMLOCK (a finite limit could make a later mapping fail);
    /// otherwise, or on a refusal, it says so and runs unlocked.
    #[arg(long)]
    pub no_lock_memory: bool,
    /// The samples come from machines with other clocks (over `rtbot bridge`): publish
    /// times ahead of this machine's clock are not refused as from the future.
    #[arg(long)]
    pub other_clocks: bool,
}

impl Default for MonitorArgs {
    fn default() -> Self {
        MonitorArgs {
            scenario: PathBuf::from("config/scenarios/default.toml"),
            prefix: "default".into(),
            run_dir: None,
            duration: None,
            rate: None,
            clock: None,
            view: ViewMode::Auto,
            max_miss_fraction: None,
            faults_expected: false,
            exit_code_from_verdict: false,
            cpu: None,
            ignore_joint_limits: false,
            no_samples: false,
            no_mcap: false,
            foxglove: None,
            foxglove_hz: crate::mcap::live::DEFAULT_LIVE_HZ,
            max_csv_mb: 2000.0,
            poll_ms: 10,
            no_lock_memory: false,
            other_clocks: false,
        }
    }
}

pub(crate) fn parse_fraction(s: &str) -> Result<f64, String> {
    let f: f64 = s.parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if f.is_finite() && (0.0..=1.0).contains(&f) { Ok(f) } else { Err(format!("must be in [0, 1], got {f}")) }
}
