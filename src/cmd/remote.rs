//! What the commands that reach another machine share (`--remote`, `--tls-dir`, `--name`),
//! and `rtbot monitor --remote`: an embedded bridge imports the remote loop's streams into
//! this machine's iceoryx2 under the same prefix, and the normal monitor runs on them.

use anyhow::{Context, Result};
use bridge::report::BridgeReport;
use bridge::{Access, NetConfig, Role, TlsFiles};
use contract::names::Prefix;
use contract::scenario::Scenario;
use contract::wire::Expect;
use monitor::report::{NetworkReport, RemoteReport};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// How to reach another machine's bridge.
#[derive(clap::Args, Clone, Debug, Default, PartialEq)]
pub struct RemoteArgs {
    /// Reach the loop on another machine: the endpoint of its `rtbot bridge`, `quic/<host>:<port>`.
    #[arg(long, value_name = "ENDPOINT")]
    pub remote: Option<String>,
    /// Folder with `ca.pem`, `<name>.pem`, `<name>.key` (`rtbot bridge certs`).
    #[arg(long, default_value = "certs")]
    pub tls_dir: PathBuf,
    /// This machine's name: its certificate's common name (default: the host name).
    #[arg(long)]
    pub name: Option<String>,
}

pub use rtbot::launch::hostname;

impl RemoteArgs {
    /// The machine name.
    pub fn name(&self) -> String {
        self.name.clone().unwrap_or_else(hostname)
    }

    /// A client configuration connecting to `--remote`.
    pub fn net(&self, endpoint: &str) -> NetConfig {
        NetConfig {
            listen: vec![],
            connect: vec![endpoint.to_string()],
            tls: TlsFiles::in_dir(&self.tls_dir, &self.name()),
            access: Access::default(),
        }
    }
}

/// The header a scenario's robot gives every sample (model hash, joint count).
pub fn expect_of(scenario: &Path) -> Result<Expect> {
    let sc = Scenario::load(scenario).context("cannot load the scenario")?;
    struct V;
    impl robot::DofVisitor for V {
        type Output = Expect;
        fn visit<const N: usize>(self, model: robot::Model<N>) -> Expect {
            Expect::for_model(&model)
        }
    }
    Ok(robot::dispatch(sc.robot.chain.clone(), V)?)
}

/// `rtbot monitor`, with `--remote`.
#[derive(clap::Args, Clone, Debug)]
pub struct MonitorCmd {
    #[command(flatten)]
    pub monitor: monitor::MonitorArgs,
    #[command(flatten)]
    pub remote: RemoteArgs,
}

/// What a remote monitor can measure, written into its report.
const CLOCKS: &str = "The loop's clocks are not this machine's. Every latency of the report comes from the samples' own timestamps, each taken and subtracted within one process's clock (the controller's wake, compute, state age and round trip; the hardware's command delivery when the hardware runs beside the controller), so they are as valid here as on the loop's machine. Not measurable here without synchronized clocks: the one-way delay from the loop to this monitor. network_round_trip is what this monitor sees instead: pings to the loop's bridge over the same Zenoh session, in this machine's clock.";

/// Run the monitor; with `--remote`, on the streams of another machine.
pub fn monitor(cmd: MonitorCmd) -> Result<ExitCode> {
    let Some(endpoint) = cmd.remote.remote.clone() else { return monitor::run(cmd.monitor) };
    let mut args = cmd.monitor;
    let run_dir = match &args.run_dir {
        Some(d) => d.clone(),
        None => rtsys::rundir::new_run_dir(Path::new("runs"), "run")?,
    };
    args.run_dir = Some(run_dir.clone());
    args.other_clocks = true;
    bridge::refusals::install("monitor");
    let opts = bridge::Options {
        prefix: Prefix::new(&args.prefix)?,
        name: cmd.remote.name(),
        directions: Role::Observe.directions(),
        expect: expect_of(&args.scenario)?,
        net: cmd.remote.net(&endpoint),
        ping_every_ms: 100,
        never_block: false,
        observers_only: false,
    };
    let b = bridge::Bridge::start(opts).with_context(|| format!("connecting to {endpoint}"))?;
    println!("monitor: prefix {} of {endpoint}, over Zenoh (TLS, as {})", args.prefix, cmd.remote.name());
    let code = monitor::run(args);
    let stats = b.stop();
    annotate(&run_dir, &endpoint, &stats)?;
    // A second remote controller's telemetry, refused by this monitor's bridge, fails the verdict.
    crate::cmd::bridge::second_senders_into_verdict(&run_dir, &stats)?;
    code
}

/// Add the bridge's figures to the run folder: `bridge.json`, and a `remote` section in
/// `report.json` and `report.md`.
fn annotate(dir: &Path, endpoint: &str, stats: &BridgeReport) -> Result<()> {
    std::fs::write(dir.join("bridge.json"), serde_json::to_string_pretty(stats)?)?;
    if !dir.join("report.json").exists() {
        return Ok(());
    }
    monitor::report::rewrite(dir, |doc| {
        doc.remote = Some(RemoteReport {
            endpoint: endpoint.to_string(),
            network_round_trip: stats.latency.network_round_trip,
            pings_lost: stats.pings_lost,
            samples_refused_on_arrival: stats.refusals.samples_refused_on_arrival,
            clocks: CLOCKS.to_string(),
        })
    })?;
    Ok(())
}

const NETWORK_CLOCKS: &str = "hardware_round_trip: a state's publish to the arrival at the hardware's bridge of the command answering it, in the hardware's clock; controller_turnaround: the state's arrival at this machine's bridge to the command's departure from it, in this machine's clock; network_share_p50_ns: the difference of their medians (the links and the two bridges' Zenoh stacks). The controller's own timings (wake, state_age, round_trip) are from each state's arrival here; command_delivery (publish here, receipt there) is across clocks and not meaningful.";

/// With a remote hardware side: add the network's share of the round trip to the run's
/// `report.json` and `report.md`, from the two bridges' figures in `bridge.json`: the
/// hardware's bridge measures state publish to command arrival (its clock), this
/// machine's bridge state arrival to command departure (this clock); the difference of
/// their medians is the network's share (both bridges' hops included).
pub fn network_share(dir: &Path) -> Result<()> {
    let p = dir.join("bridge.json");
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    let own: BridgeReport = serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))?;
    let turnaround = own.latency.controller_turnaround;
    let hw = own.hardware_round_trip().context("the hardware's bridge did not answer with its round trip")?;
    monitor::report::rewrite(dir, |doc| {
        doc.network = Some(NetworkReport {
            hardware_round_trip: hw,
            controller_turnaround: turnaround,
            network_share_p50_ns: hw.p50_ns.saturating_sub(turnaround.p50_ns),
            clocks: NETWORK_CLOCKS.to_string(),
        })
    })?;
    Ok(())
}
