//! `rtbot run` (and `rtbot` with no command): launch the hardware side, the monitor and
//! the controller as child processes for one soft-real-time run, then report.
//!
//! The children are this same binary (`rtbot hardware-sim|controller|monitor`), so the
//! launcher never depends on other binaries having been built. Start order: monitor
//! (so that it misses nothing), hardware, controller. The controller ends the run after
//! `--duration`; the monitor then writes the report and the launcher stops the
//! hardware. Ctrl-C is forwarded to all three. Exit code: 0 when the deadline verdict
//! passes, 3 when it fails, 2 when the preflight check refuses the scenario, 1 on errors.

use anyhow::{Context, Result};
use contract::scenario::Scenario;
use hardware_sim::registry::{self, Launch};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

/// Options of `rtbot run`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Scenario file.
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Tick rate (Hz), 100 to 10000; default from the scenario.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Run length (s); default from the scenario.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Who owns the clock.
    #[arg(long, value_enum, default_value_t = controller::node::ClockMode::Controller)]
    pub clock: controller::node::ClockMode,
    /// Run prefix for the services (default: unique per run).
    #[arg(long)]
    pub prefix: Option<String>,
    /// The hardware side (`hardware_sim::registry`).
    #[arg(long, default_value = "sim", value_parser = clap::builder::PossibleValuesParser::new(registry::names()))]
    pub hardware: String,
    /// Run the scenario even if it passes a joint limit.
    #[arg(long)]
    pub ignore_joint_limits: bool,
    /// Run folder (default `runs/<timestamp>-run/`; never an existing, non-empty one).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The monitor's live view: auto (terminal UI when stdout is a terminal), tui, line, none.
    #[arg(long, default_value = "auto")]
    pub view: String,
    /// Largest fraction of ticks that may miss their deadline for the run to pass.
    #[arg(long)]
    pub max_miss_fraction: Option<f64>,
    /// Do not ask for SCHED_FIFO, mlockall or cpu_dma_latency (nor the monitor's mlockall).
    #[arg(long)]
    pub no_rt: bool,
    /// Cores for the controller and the hardware side (default: the last two cores).
    #[arg(long, value_delimiter = ',')]
    pub cpus: Option<Vec<usize>>,
    /// Do not draw the run's figures.
    #[arg(long)]
    pub no_figures: bool,
    /// The hardware side is on another machine: reach it through the `rtbot bridge` at
    /// this endpoint (`tls/<host>:<port>`) instead of starting one here; hardware clock.
    #[arg(long, value_name = "ENDPOINT")]
    pub remote_hardware: Option<String>,
    /// With --remote-hardware: folder with `ca.pem`, `<name>.pem`, `<name>.key`.
    #[arg(long, default_value = "certs")]
    pub tls_dir: PathBuf,
    /// With --remote-hardware: this machine's name, its certificate's common name (default: the host name).
    #[arg(long)]
    pub name: Option<String>,
}

impl Default for Args {
    fn default() -> Self {
        Args {
            scenario: PathBuf::from("config/scenarios/default.toml"),
            rate: None,
            duration: None,
            clock: controller::node::ClockMode::Controller,
            prefix: None,
            hardware: "sim".into(),
            ignore_joint_limits: false,
            out: None,
            view: "auto".into(),
            max_miss_fraction: None,
            no_rt: false,
            cpus: None,
            no_figures: false,
            remote_hardware: None,
            tls_dir: PathBuf::from("certs"),
            name: None,
        }
    }
}

struct Proc {
    name: &'static str,
    child: Child,
    log: PathBuf,
}

fn spawn(name: &'static str, exe: &Path, args: &[String], log: PathBuf, inherit: bool) -> Result<Proc> {
    let mut cmd = Command::new(exe);
    cmd.arg(name);
    spawn_cmd(name, cmd, args, log, inherit)
}

fn spawn_cmd(name: &'static str, mut cmd: Command, args: &[String], log: PathBuf, inherit: bool) -> Result<Proc> {
    cmd.args(args).stdin(Stdio::null());
    if inherit {
        cmd.stdout(Stdio::inherit()).stderr(Stdio::inherit());
    } else {
        let f = std::fs::File::create(&log).with_context(|| format!("creating {}", log.display()))?;
        cmd.stdout(f.try_clone()?).stderr(f);
    }
    let child = cmd.spawn().with_context(|| format!("starting {name}"))?;
    Ok(Proc { name, child, log })
}

fn signal(p: &Proc, sig: i32) {
    // SAFETY: plain kill(2) on our own child.
    unsafe { libc::kill(p.child.id() as i32, sig) };
}

fn wait_timeout(p: &mut Proc, timeout: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    loop {
        if let Ok(Some(s)) = p.child.try_wait() {
            return Some(s);
        }
        if t0.elapsed() >= timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn first_line(path: &Path, timeout: Duration) -> Option<String> {
    let t0 = Instant::now();
    while t0.elapsed() < timeout {
        if let Ok(f) = std::fs::File::open(path)
            && let Some(Ok(l)) = BufReader::new(f).lines().next()
        {
            return Some(l);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

/// Run the launcher.
pub fn run(args: Args) -> Result<ExitCode> {
    let scenario =
        Scenario::load(&args.scenario).with_context(|| format!("loading scenario {}", args.scenario.display()))?;
    // Fail fast, before anything starts: the same preflight the controller runs.
    if let Err(msg) = preflight(&scenario, args.ignore_joint_limits) {
        eprintln!("rtbot run: {msg}");
        eprintln!("rtbot run: refusing to move; pass --ignore-joint-limits to run it with the limits lifted");
        return Ok(ExitCode::from(2));
    }
    let run_dir = rtsys::rundir::create_run_dir(args.out.as_deref(), "run")?;
    let prefix = args.prefix.clone().unwrap_or_else(|| format!("run{}", std::process::id()));
    contract::names::Prefix::new(&prefix)?;
    let exe = std::env::current_exe().context("finding this executable")?;
    let rate = args.rate.unwrap_or(scenario.rate_hz);
    let duration = args.duration.unwrap_or(scenario.duration_s);
    let clock = match args.clock {
        // A remote hardware side owns time.
        _ if args.remote_hardware.is_some() => "hardware",
        controller::node::ClockMode::Controller => "controller",
        controller::node::ClockMode::Hardware => "hardware",
    };
    let ncpu = std::thread::available_parallelism().map_or(1, |n| n.get());
    let cpus = args.cpus.clone().unwrap_or_else(|| if ncpu >= 2 { vec![ncpu - 1, ncpu - 2] } else { vec![] });
    let common = |extra: &[String]| -> Vec<String> {
        let mut v = vec![
            "--scenario".into(),
            args.scenario.display().to_string(),
            "--prefix".into(),
            prefix.clone(),
            "--rate".into(),
            rate.to_string(),
            "--run-dir".into(),
            run_dir.display().to_string(),
        ];
        v.extend_from_slice(extra);
        v
    };
    println!(
        "rtbot run: scenario {} ({}), {rate} Hz, {duration} s, {clock} clock, prefix {prefix}, folder {}",
        scenario.name,
        args.scenario.display(),
        run_dir.display()
    );

    let mut mon_args = common(&[
        "--clock".into(),
        clock.into(),
        "--view".into(),
        args.view.clone(),
        "--exit-code-from-verdict".into(),
    ]);
    mon_args.extend(["--duration".into(), (duration + 30.0).to_string()]);
    if let Some(f) = args.max_miss_fraction {
        mon_args.extend(["--max-miss-fraction".into(), f.to_string()]);
    }
    if args.ignore_joint_limits {
        mon_args.push("--ignore-joint-limits".into());
    }
    if args.no_rt {
        mon_args.push("--no-lock-memory".into());
    }
    if args.remote_hardware.is_some() {
        mon_args.push("--other-clocks".into());
    }
    let mut monitor = spawn("monitor", &exe, &mon_args, run_dir.join("monitor.log"), true)?;

    let mut hw_args = common(&["--clock".into(), clock.into()]);
    if let Some(&c) = cpus.get(1) {
        hw_args.extend(["--cpu".into(), c.to_string()]);
    }
    if args.no_rt {
        hw_args.push("--no-rt".into());
    }
    if args.ignore_joint_limits {
        hw_args.push("--ignore-joint-limits".into());
    }
    let kind = registry::find(&args.hardware).with_context(|| format!("unknown hardware kind `{}`", args.hardware))?;
    let mut hardware = match (&args.remote_hardware, kind.launch) {
        (Some(endpoint), _) => spawn_bridge(&exe, endpoint, &args, &prefix, &run_dir)?,
        (None, Launch::Subcommand { name, .. }) => spawn(name, &exe, &hw_args, run_dir.join("hardware.log"), false)?,
        (None, Launch::Python { script, .. }) => {
            let script = repo_file(script)?;
            let python = std::env::var_os("RTBOT_PYTHON").unwrap_or_else(|| "python3".into());
            let mut cmd = Command::new(&python);
            cmd.arg(&script).env("RTBOT_BIN", &exe);
            spawn_cmd(kind.name, cmd, &hw_args, run_dir.join("hardware.log"), false)?
        }
    };
    if let Some(l) = first_line(&hardware.log, Duration::from_secs(5)) {
        println!("{l}");
    }

    let mut ctl_args = common(&["--clock".into(), clock.into(), "--duration".into(), duration.to_string()]);
    if let Some(&c) = cpus.first() {
        ctl_args.extend(["--cpu".into(), c.to_string()]);
    }
    if args.no_rt {
        ctl_args.push("--no-rt".into());
    }
    if args.ignore_joint_limits {
        ctl_args.push("--ignore-joint-limits".into());
    }
    if args.remote_hardware.is_some() {
        ctl_args.push("--remote-hardware".into());
    }
    let mut ctl = spawn("controller", &exe, &ctl_args, run_dir.join("controller.log"), false)?;
    if let Some(l) = first_line(&ctl.log, Duration::from_secs(5)) {
        println!("{l}");
    }

    // Forward Ctrl-C; otherwise wait for the controller to finish the run.
    rtsys::signals::install();
    let ctl_status = loop {
        if rtsys::signals::stop_requested() {
            for p in [&ctl, &monitor, &hardware] {
                signal(p, libc::SIGINT);
            }
        }
        if let Ok(Some(s)) = ctl.child.try_wait() {
            break s;
        }
        if let Ok(Some(s)) = hardware.child.try_wait() {
            eprintln!("rtbot run: the hardware side exited early ({s}); stopping the run");
            signal(&ctl, libc::SIGINT);
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mon_status = match wait_timeout(&mut monitor, Duration::from_secs(15)) {
        Some(s) => Some(s),
        None => {
            signal(&monitor, libc::SIGINT);
            wait_timeout(&mut monitor, Duration::from_secs(10))
        }
    };
    signal(&hardware, libc::SIGINT);
    if wait_timeout(&mut hardware, Duration::from_secs(5)).is_none() {
        signal(&hardware, libc::SIGKILL);
        let _ = hardware.child.wait();
    }
    for p in [&ctl, &hardware] {
        if let Ok(text) = std::fs::read_to_string(&p.log) {
            for l in text.lines().skip(1) {
                println!("{l}");
            }
        }
    }
    if !ctl_status.success() {
        let code = ctl_status.code().unwrap_or(1);
        eprintln!("rtbot run: the controller failed ({ctl_status}); see {}", ctl.log.display());
        return Ok(ExitCode::from(if code == 2 { 2 } else { 1 }));
    }
    if !args.no_figures {
        match crate::figures::run_figures(&run_dir) {
            Ok(files) => println!("rtbot run: {} figures", files.len()),
            Err(e) => eprintln!("rtbot run: figures not drawn: {e:#}"),
        }
    }
    let report = run_dir.join("report.json");
    if args.remote_hardware.is_some()
        && let Err(e) = crate::cmd::remote::network_share(&run_dir)
    {
        eprintln!("rtbot run: the network's share of the round trip not added to the report: {e:#}");
    }
    let text = std::fs::read_to_string(&report).with_context(|| format!("reading {}", report.display()))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", report.display()))?;
    let verdict = doc["verdict"].as_str().unwrap_or("fail");
    println!("rtbot run: verdict {verdict}; report in {}", run_dir.display());
    let _ = (monitor.name, mon_status);
    if verdict == "pass" { Ok(ExitCode::SUCCESS) } else { Ok(ExitCode::from(3)) }
}

/// The bridge to a remote hardware side, in the place of the hardware side.
fn spawn_bridge(exe: &Path, endpoint: &str, args: &Args, prefix: &str, run_dir: &Path) -> Result<Proc> {
    let mut a: Vec<String> =
        ["--role", "controller", "--connect", endpoint, "--prefix", prefix].map(String::from).to_vec();
    a.extend(["--scenario".into(), args.scenario.display().to_string(), "--tls-dir".into()]);
    a.push(args.tls_dir.display().to_string());
    if let Some(n) = &args.name {
        a.extend(["--name".into(), n.clone()]);
    }
    a.extend(["--run-dir".into(), run_dir.display().to_string()]);
    spawn("bridge", exe, &a, run_dir.join("bridge.log"), false)
}

/// A file of the repository (a driver script): under the current folder, else under
/// the source tree this binary was built from.
pub(crate) fn repo_file(rel: &str) -> Result<PathBuf> {
    let rel = Path::new(rel);
    for p in [rel.to_path_buf(), Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)] {
        if p.is_file() {
            return Ok(p);
        }
    }
    anyhow::bail!("{} not found (run from the repository)", rel.display())
}

fn preflight(scenario: &Scenario, ignore: bool) -> std::result::Result<(), String> {
    struct V<'a>(&'a Scenario, bool);
    impl robot::DofVisitor for V<'_> {
        type Output = std::result::Result<(), String>;
        fn visit<const N: usize>(self, model: robot::Model<N>) -> Self::Output {
            controller::setup::prepare(model, self.0, self.1).map(|_| ()).map_err(|e| e.to_string())
        }
    }
    robot::dispatch(scenario.robot.chain.clone(), V(scenario, ignore)).map_err(|e| e.to_string())?
}
