//! `rtbot run`'s options, and every check the processes would make, made before
//! anything starts or any folder is made: a refusal has the process's own message,
//! exit code 2, and nothing is written. `rtbot plan`, `bench` and `chaos` make the same
//! checks with the functions here ([`scenario`], [`cpus`], [`out_folder`],
//! [`preflight`], [`rate`], [`duration`], [`prefix_free`]).

use super::python;
use contract::scenario::{ClockMode, Scenario, check_duration, check_rate};
use hardware_sim::registry::{self, HardwareKind};
use monitor::ViewMode;
use std::path::{Path, PathBuf};

/// Options of `rtbot run`.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// Scenario file (a relative path is looked up in the current folder, then in the
    /// source tree this binary was built from).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Tick rate (Hz), 100 to 10000; default from the scenario.
    #[arg(long, allow_negative_numbers = true)]
    pub rate: Option<f64>,
    /// Run length (s); default from the scenario.
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Who owns the clock: `controller` (the controller releases ticks) or `hardware`
    /// (the hardware runs its own period).
    #[arg(long, default_value_t = ClockMode::Controller)]
    pub clock: ClockMode,
    /// Run prefix for the services (default: unique per run).
    #[arg(long)]
    pub prefix: Option<String>,
    /// The hardware side (`hardware_sim::registry`).
    #[arg(long, default_value = "sim", value_parser = clap::builder::PossibleValuesParser::new(registry::names()))]
    pub hardware: String,
    /// Run the scenario even if it passes a joint limit.
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Run the scenario even if its feed-forward torque passes an effort or torque-rate
    /// limit (the hardware still refuses such commands).
    #[arg(long)]
    pub ignore_effort_limits: bool,
    /// Run folder (default `runs/<timestamp>-run/`; never an existing, non-empty one).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The monitor's live view: auto (terminal UI when stdout is a terminal), tui, line, none.
    #[arg(long, value_enum, default_value_t = ViewMode::Auto)]
    pub view: ViewMode,
    /// Largest fraction of ticks that may miss their deadline for the run to pass
    /// (default: the scenario's `[verdict] max_miss_fraction`, else 0.005).
    #[arg(long, value_parser = parse_fraction, allow_negative_numbers = true)]
    pub max_miss_fraction: Option<f64>,
    /// Do not ask for SCHED_FIFO, mlockall or cpu_dma_latency (nor the monitor's mlockall).
    #[arg(long)]
    pub no_rt: bool,
    /// Cores for the controller and the hardware side (default: the last two cores; both
    /// may be one). The monitor is pinned to the first core they leave free, if any.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub cpus: Option<Vec<usize>>,
    /// Do not draw the run's figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Largest size of samples.csv and of states.csv (MB; about 2.4 and 1.2 GB per hour
    /// at 1 kHz for the 3-joint arm).
    #[arg(long, default_value_t = 2000.0, allow_negative_numbers = true)]
    pub max_csv_mb: f64,
    /// Do not record run.mcap (the run for Foxglove, Rerun and the `mcap` tools).
    #[arg(long)]
    pub no_mcap: bool,
    /// Serve the run live over the Foxglove WebSocket protocol from the monitor, on ADDR
    /// (default 127.0.0.1:8765: loopback unless another address is given).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = monitor::mcap::DEFAULT_LIVE_ADDR)]
    pub foxglove: Option<String>,
    /// The live view's rate per stream (Hz, up to 10000); run.mcap keeps every sample.
    #[arg(long, value_name = "HZ", default_value_t = monitor::mcap::live::DEFAULT_LIVE_HZ, allow_negative_numbers = true)]
    pub foxglove_hz: f64,
    /// The hardware side is on another machine: reach it through the `rtbot bridge` at
    /// this endpoint (`quic/<host>:<port>`) instead of starting one here; hardware clock.
    #[arg(long, value_name = "ENDPOINT")]
    pub remote_hardware: Option<String>,
    /// With --remote-hardware: folder with `ca.pem`, `<name>.pem`, `<name>.key`.
    #[arg(long, default_value = "certs")]
    pub tls_dir: PathBuf,
    /// With --remote-hardware: this machine's name, its certificate's common name (default: the host name).
    #[arg(long)]
    pub name: Option<String>,
    /// With --remote-hardware: the bridge runs Zenoh on one worker (`rtbot bridge
    /// --zenoh-one-worker`), its default for this role (docs/distributed.md).
    #[arg(long, requires = "remote_hardware")]
    pub zenoh_one_worker: bool,
    /// With --remote-hardware: the bridge runs Zenoh on Zenoh's own runtimes (`rtbot
    /// bridge --zenoh-runtimes`; a slower state -> command round trip).
    #[arg(long, conflicts_with = "zenoh_one_worker", requires = "remote_hardware")]
    pub zenoh_runtimes: bool,
}

impl Default for RunArgs {
    fn default() -> Self {
        RunArgs {
            scenario: PathBuf::from("config/scenarios/default.toml"),
            rate: None,
            duration: None,
            clock: ClockMode::Controller,
            prefix: None,
            hardware: "sim".into(),
            ignore_joint_limits: false,
            ignore_effort_limits: false,
            out: None,
            view: ViewMode::Auto,
            max_miss_fraction: None,
            no_rt: false,
            cpus: None,
            no_figures: false,
            max_csv_mb: 2000.0,
            no_mcap: false,
            foxglove: None,
            foxglove_hz: monitor::mcap::live::DEFAULT_LIVE_HZ,
            remote_hardware: None,
            zenoh_one_worker: false,
            zenoh_runtimes: false,
            tls_dir: PathBuf::from("certs"),
            name: None,
        }
    }
}

/// A fraction in [0, 1].
pub fn parse_fraction(s: &str) -> Result<f64, String> {
    let f: f64 = s.parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if f.is_finite() && (0.0..=1.0).contains(&f) { Ok(f) } else { Err(format!("must be in [0, 1], got {f}")) }
}

/// The options, checked.
pub struct Checked {
    /// The scenario.
    pub scenario: Scenario,
    /// Its file, as found.
    pub scenario_path: PathBuf,
    /// Tick rate (Hz).
    pub rate_hz: f64,
    /// Run length (s).
    pub duration_s: f64,
    /// The run prefix.
    pub prefix: String,
    /// The hardware side.
    pub kind: &'static HardwareKind,
    /// Cores for the controller and the hardware (may be empty).
    pub cpus: Vec<usize>,
}

/// Why `rtbot run` refuses to start (exit code 2; nothing was written).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Refused(pub String);

fn refuse(e: impl std::fmt::Display) -> Refused {
    Refused(e.to_string())
}

/// The scenario file `path` (located as the processes locate it), loaded and checked
/// as they load it; the message names the file, line and field.
pub fn scenario(path: &Path) -> Result<(Scenario, PathBuf), Refused> {
    let located = contract::scenario::locate(path);
    let sc = Scenario::load(&located).map_err(refuse)?;
    check_rate(sc.rate_hz).map_err(refuse)?;
    Ok((sc, located))
}

/// A tick rate given on a command line (Hz), with the processes' message.
pub fn rate(rate_hz: f64) -> Result<f64, Refused> {
    check_rate(rate_hz).map_err(refuse)
}

/// A run length given on a command line (s), with the processes' message.
pub fn duration(duration_s: f64) -> Result<f64, Refused> {
    check_duration(duration_s).map_err(refuse)
}

/// Check everything the processes would refuse, in the order they would.
pub fn check(args: &RunArgs) -> Result<Checked, Refused> {
    let (scenario, scenario_path) = self::scenario(&args.scenario)?;
    let rate_hz = rate(args.rate.unwrap_or(scenario.rate_hz))?;
    let duration_s = duration(args.duration.unwrap_or(scenario.duration_s))?;
    let prefix = args.prefix.clone().unwrap_or_else(|| format!("run{}", std::process::id()));
    contract::names::Prefix::new(&prefix).map_err(refuse)?;
    let cpus = cpus(args.cpus.as_deref())?;
    if !(args.max_csv_mb.is_finite() && args.max_csv_mb > 0.0) {
        return Err(Refused(format!("--max-csv-mb must be a positive number of MB, got {}", args.max_csv_mb)));
    }
    monitor::mcap::live::check_rate(args.foxglove_hz).map_err(Refused)?;
    view(args.view)?;
    let kind =
        registry::find(&args.hardware).ok_or_else(|| Refused(format!("unknown --hardware {}", args.hardware)))?;
    python::check(kind).map_err(refuse)?;
    out_folder(args.out.as_deref())?;
    if let Some(addr) = &args.foxglove {
        foxglove(addr)?;
    }
    if let Some(endpoint) = &args.remote_hardware {
        let name = args.name.clone().unwrap_or_else(super::hostname);
        remote(("--remote-hardware", endpoint), &args.tls_dir, &name)?;
    }
    let lifted =
        controller::setup::Lifted { joint_limits: args.ignore_joint_limits, effort_limits: args.ignore_effort_limits };
    preflight(&scenario, lifted)?;
    prefix_free(&prefix)?;
    Ok(Checked { scenario, scenario_path, rate_hz, duration_s, prefix, kind, cpus })
}

/// `--view tui` needs a terminal on stdout (the monitor draws on it).
pub fn view(view: ViewMode) -> Result<(), Refused> {
    use std::io::IsTerminal;
    if view == ViewMode::Tui && !std::io::stdout().is_terminal() {
        return Err(Refused(
            "--view tui: stdout is not a terminal, so the live view has nowhere to draw; use --view line (one status line per second) or --view auto".into(),
        ));
    }
    Ok(())
}

/// `--cpus`: cores of this machine, at most two; default the last two.
pub fn cpus(given: Option<&[usize]>) -> Result<Vec<usize>, Refused> {
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    let Some(c) = given else { return Ok(if n >= 2 { vec![n - 1, n - 2] } else { vec![] }) };
    if c.len() > 2 {
        return Err(Refused(format!("--cpus takes at most two cores (controller, hardware), got {}", c.len())));
    }
    if let Some(bad) = c.iter().find(|&&k| k >= n) {
        return Err(Refused(format!("--cpus {bad}: this machine has {n} cores (0..={})", n - 1)));
    }
    Ok(c.to_vec())
}

/// The run folder: `--out` ([`fresh_folder`]) or, without it, one under `runs/` in the
/// current folder, which must be a folder this process may write in, or one it can make.
pub fn out_folder(out: Option<&Path>) -> Result<(), Refused> {
    let Some(out) = out else {
        let runs = Path::new("runs");
        let label = "runs (the default folder of run folders; --out gives another)";
        return match std::fs::metadata(runs) {
            Ok(m) if m.is_dir() => writable(runs).map_err(|e| Refused(format!("{label}: {e}"))),
            Ok(_) => Err(Refused(format!("{label}: exists and is not a folder"))),
            Err(_) => creatable(runs, label),
        };
    };
    fresh_folder(out)
}

/// `--out` must be new or an empty folder (an earlier run is never overwritten), and one
/// the file system lets us make or write in.
pub fn fresh_folder(out: &Path) -> Result<(), Refused> {
    if !out.exists() {
        return creatable(out, &format!("--out {}", out.display()));
    }
    if !out.is_dir() {
        return Err(refuse(rtsys::rundir::RunDirError::NotAFolder(out.to_path_buf())));
    }
    match std::fs::read_dir(out).map(|mut d| d.next().is_some()) {
        Ok(false) => writable(out).map_err(|e| Refused(format!("--out {}: {e}", out.display()))),
        Ok(true) => Err(refuse(rtsys::rundir::RunDirError::NotEmpty(out.to_path_buf()))),
        Err(e) => Err(Refused(format!("--out {}: {e}", out.display()))),
    }
}

/// A folder `out` (named `label` in the refusal) that does not exist can be made: its
/// nearest existing ancestor is a folder we may write in.
fn creatable(out: &Path, label: &str) -> Result<(), Refused> {
    let cannot = |why: String| Refused(format!("{label}: cannot be made: {why}"));
    for anc in out.ancestors().skip(1) {
        let anc = if anc.as_os_str().is_empty() { Path::new(".") } else { anc };
        match std::fs::metadata(anc) {
            Ok(m) if m.is_dir() => return writable(anc).map_err(|e| cannot(format!("{}: {e}", anc.display()))),
            Ok(_) => return Err(cannot(format!("{} is not a folder", anc.display()))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(cannot(format!("{}: {e}", anc.display()))),
        }
    }
    Ok(())
}

/// Whether this process may make entries in the folder `dir`.
fn writable(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    // SAFETY: `c` is a NUL-terminated path that outlives the call.
    if unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) } == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// `--foxglove ADDR`: an address the monitor can serve on (`HOST:PORT`, free now: it is
/// bound and released).
pub fn foxglove(addr: &str) -> Result<(), Refused> {
    let (host, port) = monitor::mcap::parse_addr(addr).map_err(|e| Refused(format!("--foxglove {addr}: {e}")))?;
    std::net::TcpListener::bind((host.as_str(), port))
        .map(drop)
        .map_err(|e| Refused(format!("--foxglove {addr}: cannot serve there: {e}")))
}

/// An endpoint of another machine's bridge (`option` and its value, `quic/<host>:<port>`)
/// and this machine's TLS files in `tls_dir` for the certificate name `name`: what the
/// bridge would refuse.
pub fn remote((option, endpoint): (&str, &str), tls_dir: &Path, name: &str) -> Result<(), Refused> {
    let net = bridge::NetConfig {
        listen: vec![],
        connect: vec![endpoint.to_string()],
        tls: bridge::TlsFiles::in_dir(tls_dir, name),
        access: bridge::Access::default(),
    };
    net.check().map_err(|e| match e {
        bridge::netconf::ConfigError::TlsFile { .. } => Refused(format!("--tls-dir {}: {e}", tls_dir.display())),
        _ => Refused(format!("{option} {endpoint}: {e}")),
    })
}

/// No live controller or hardware side owns the services of `prefix` (the processes
/// would refuse to start beside them): the refusal names the owner.
pub fn prefix_free(prefix: &str) -> Result<(), Refused> {
    let p = contract::names::Prefix::new(prefix).map_err(refuse)?;
    let ipc = contract::ports::Ipc::new(&p, "launch-check").map_err(refuse)?;
    ipc.check_unowned().map_err(|e| Refused(format!("--prefix {prefix}: {e}")))
}

/// The controller's own preflight (and the start configuration the hardware needs).
pub fn preflight(scenario: &Scenario, lifted: controller::setup::Lifted) -> Result<(), Refused> {
    struct V<'a>(&'a Scenario, controller::setup::Lifted);
    impl robot::DofVisitor for V<'_> {
        type Output = Result<(), String>;
        fn visit<const N: usize>(self, model: robot::Model<N>) -> Self::Output {
            controller::setup::prepare_with(model, self.0, self.1).map(|_| ()).map_err(|e| e.to_string())
        }
    }
    let r = robot::dispatch(scenario.robot.chain.clone(), V(scenario, lifted)).map_err(refuse)?;
    r.map_err(|e| Refused(format!("{e}; refusing to move")))
}
