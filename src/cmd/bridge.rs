//! `rtbot bridge`: forward a prefix's streams between this machine's iceoryx2 and Zenoh
//! (the `bridge` crate; `docs/distributed.md`), and `rtbot bridge certs` to make
//! certificates. With `--hardware` it also starts a hardware side here, in the hardware
//! clock mode: the arm's computer in one command.

use crate::cmd::remote::{expect_of, hostname};
use anyhow::{Context, Result};
use bridge::certs::Machine;
use bridge::{Access, Directions, NetConfig, Role, Service, TlsFiles};
use contract::names::Prefix;
use hardware_sim::registry;
use rtsys::child::{ChildProc, Output};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Options of `rtbot bridge`.
#[derive(clap::Args, Clone, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    pub sub: Option<Sub>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// `rtbot bridge certs`.
#[derive(clap::Subcommand, Clone, Debug)]
pub enum Sub {
    /// Make a CA (kept if the folder has one) and a certificate per machine: NAME or NAME=SAN,SAN (DNS names, IPs).
    Certs {
        /// Output folder (`ca.pem`, `ca.key`, `<name>.pem`, `<name>.key`).
        #[arg(long, default_value = "certs")]
        out: PathBuf,
        /// The machines.
        #[arg(required = true)]
        machines: Vec<String>,
    },
    /// The floor of a link: a plain UDP ping-pong of a state-sized payload (`--serve ADDR:PORT` echoes; `--to ADDR:PORT` measures).
    Floor {
        /// Echo datagrams received on this address until SIGINT/SIGTERM.
        #[arg(long)]
        serve: Option<String>,
        /// Ping this echo server.
        #[arg(long)]
        to: Option<String>,
        /// Pings, one per `--period-us`.
        #[arg(long, default_value_t = 10_000)]
        count: u64,
        /// Time between pings (us): 1000 is the loop's 1 kHz.
        #[arg(long, default_value_t = 1000)]
        period_us: u64,
        /// Payload (bytes): a state sample.
        #[arg(long, default_value_t = 512)]
        payload: usize,
    },
}

/// Options of a running bridge.
#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// Run prefix: forwards `rtbot/<prefix>/<service>`.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// What this machine is, for the default lists: loop (export command,state,telemetry; import operator), hardware, controller, observe, operate.
    #[arg(long, value_enum, default_value_t = Role::Loop)]
    pub role: Role,
    /// Services to export (iceoryx2 to Zenoh), comma-separated; default from the role.
    #[arg(long)]
    pub export: Option<String>,
    /// Services to import (Zenoh to iceoryx2), comma-separated; default from the role.
    #[arg(long)]
    pub import: Option<String>,
    /// Listen here (`quic/<addr>:<port>`, repeatable): this bridge is then a Zenoh router with access control.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Connect here (`quic/<host>:<port>`, repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Folder with `ca.pem`, `<name>.pem`, `<name>.key`.
    #[arg(long, default_value = "certs")]
    pub tls_dir: PathBuf,
    /// This machine's name: its certificate's common name (default: the host name).
    #[arg(long)]
    pub name: Option<String>,
    /// Common names that may publish commands and telemetry (controllers), comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub commanders: Vec<String>,
    /// Common names that may publish states (hardware sides), comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub hardware_peers: Vec<String>,
    /// Common names that may publish operator requests, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub operators: Vec<String>,
    /// Run Zenoh's tasks on one worker thread (`bridge::runtime`), and every export with
    /// congestion control drop: the default of the `hardware` and `controller` roles
    /// (docs/distributed.md). Not with the `loop` role, which serves remote monitors.
    #[arg(long)]
    pub zenoh_one_worker: bool,
    /// Run Zenoh on its own five runtimes (Zenoh's default), also with the `hardware` and
    /// `controller` roles: telemetry and operator requests then wait for room rather than
    /// being dropped; the state -> command round trip is slower (docs/distributed.md).
    #[arg(long, conflicts_with = "zenoh_one_worker")]
    pub zenoh_runtimes: bool,
    /// Scenario file (the model hash arriving samples must carry).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    /// Also start this hardware side here (hardware clock), and stop when it stops.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(registry::names()))]
    pub hardware: Option<String>,
    /// With --hardware: pass --no-rt to it.
    #[arg(long)]
    pub no_rt: bool,
    /// Stop after this long (s); default: until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Write bridge.json (counters, histograms, the other bridges' figures) here at the end.
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Print the Zenoh configuration (JSON; for a stand-alone zenohd router) and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// Run the command.
pub fn run(args: Args) -> Result<ExitCode> {
    match args.sub {
        Some(Sub::Certs { out, machines }) => {
            let ms = machines.iter().map(|m| Machine::parse(m)).collect::<Result<Vec<_>, _>>()?;
            for f in bridge::certs::generate(&out, "rtbot-ca", &ms)? {
                println!("{}", f.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Sub::Floor { serve, to, count, period_us, payload }) => floor(serve, to, count, period_us, payload),
        None => serve(args.run),
    }
}

/// `rtbot bridge floor`: UDP echo server or pinger; the pinger prints the round trip's
/// percentiles as JSON (`{count, lost, p50_ns, ...}`).
fn floor(serve: Option<String>, to: Option<String>, count: u64, period_us: u64, payload: usize) -> Result<ExitCode> {
    use std::net::UdpSocket;
    let mut buf = vec![0u8; payload.max(16)];
    if let Some(addr) = serve {
        let sock = UdpSocket::bind(&addr).with_context(|| format!("binding {addr}"))?;
        sock.set_read_timeout(Some(Duration::from_millis(100)))?;
        rtsys::signals::install();
        println!("bridge floor: echoing on {addr}");
        while !rtsys::signals::stop_requested() {
            if let Ok((n, from)) = sock.recv_from(&mut buf) {
                let _ = sock.send_to(&buf[..n], from);
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let addr = to.context("give --serve ADDR:PORT or --to ADDR:PORT")?;
    let sock = UdpSocket::bind("0.0.0.0:0")?;
    sock.connect(&addr).with_context(|| format!("connecting to {addr}"))?;
    sock.set_read_timeout(Some(Duration::from_millis(200)))?;
    let mut h = bridge::stats::histogram();
    let mut lost = 0u64;
    for i in 0..count {
        let t0 = rtsys::clock::now_ns();
        buf[..8].copy_from_slice(&i.to_le_bytes());
        sock.send(&buf)?;
        loop {
            match sock.recv(&mut buf) {
                Ok(n) if n >= 8 && buf[..8] == i.to_le_bytes() => {
                    h.saturating_record((rtsys::clock::now_ns() - t0).max(1));
                    break;
                }
                Ok(_) => continue,
                Err(_) => {
                    lost += 1;
                    break;
                }
            }
        }
        rtsys::clock::sleep_until_ns(t0 + period_us * 1000);
    }
    let mut v = serde_json::to_value(contract::latency::LatencySummary::of(&h))?;
    v["lost"] = lost.into();
    println!("{v}");
    Ok(ExitCode::SUCCESS)
}

fn directions(a: &RunArgs) -> Result<Directions> {
    let d = a.role.directions();
    let export = a.export.as_deref().map(Service::parse_list).transpose()?.unwrap_or(d.export);
    let import = a.import.as_deref().map(Service::parse_list).transpose()?.unwrap_or(d.import);
    Ok(Directions::new(export, import)?)
}

/// Whether Zenoh runs on one worker: `--zenoh-runtimes` says no, `--zenoh-one-worker`
/// (refused for the `loop` role) yes, else the role's default (one worker for the
/// `hardware` and `controller` roles).
fn wants_one_worker(a: &RunArgs) -> Result<bool> {
    anyhow::ensure!(
        !a.zenoh_one_worker || a.role.may_use_one_worker(),
        "--zenoh-one-worker: not with the `{}` role, whose remote monitors' telemetry waits for room inside Zenoh's tasks",
        a.role.name()
    );
    Ok(!a.zenoh_runtimes && a.role.may_use_one_worker())
}

/// [`wants_one_worker`], and Zenoh's runtimes set up for it. Returns it and how the start
/// line names Zenoh's runtimes (`ZENOH_RUNTIME`, when set, is what Zenoh uses; with
/// `--zenoh-runtimes` it is refused, since Zenoh's own runtimes were asked for).
fn one_worker(a: &RunArgs) -> Result<(bool, String)> {
    let one = wants_one_worker(a)?;
    let env = std::env::var("ZENOH_RUNTIME").ok();
    anyhow::ensure!(
        !(a.zenoh_runtimes && env.is_some()),
        "--zenoh-runtimes: ZENOH_RUNTIME is set ({}); unset it for Zenoh's own runtimes",
        env.unwrap_or_default()
    );
    let named = if one {
        // SAFETY: `rtbot bridge` has started no thread and made no Zenoh call yet.
        let v = unsafe { bridge::runtime::use_one_worker() };
        if v == bridge::runtime::ONE_WORKER {
            "Zenoh on one worker, every export drop".to_string()
        } else {
            format!("Zenoh on ZENOH_RUNTIME={v}, every export drop")
        }
    } else {
        match env {
            Some(v) => format!("Zenoh's runtimes as ZENOH_RUNTIME={v} sets them"),
            None => "Zenoh's runtimes".to_string(),
        }
    };
    Ok((one, named))
}

fn net_config(a: &RunArgs, name: &str) -> NetConfig {
    NetConfig {
        listen: a.listen.clone(),
        connect: a.connect.clone(),
        tls: TlsFiles::in_dir(&a.tls_dir, name),
        access: Access {
            commanders: a.commanders.clone(),
            hardware: a.hardware_peers.clone(),
            operators: a.operators.clone(),
        },
    }
}

fn serve(a: RunArgs) -> Result<ExitCode> {
    let (one_worker, runtimes) = one_worker(&a)?;
    let name = a.name.clone().unwrap_or_else(hostname);
    let net = net_config(&a, &name);
    if a.print_config {
        println!("{}", serde_json::to_string_pretty(&net.to_json()?)?);
        return Ok(ExitCode::SUCCESS);
    }
    let prefix = Prefix::new(&a.prefix)?;
    let directions = directions(&a)?;
    bridge::refusals::install(&name);
    rtsys::signals::install();
    let opts = bridge::Options {
        prefix: prefix.clone(),
        name: name.clone(),
        directions: directions.clone(),
        expect: expect_of(&a.scenario)?,
        net,
        ping_every_ms: 0,
        never_block: one_worker,
        observers_only: a.role == Role::Loop,
    };
    let b = match bridge::Bridge::start(opts) {
        Ok(b) => b,
        // An import's stream already has its controller or hardware side here: refused,
        // named, as a second local one is (exit 2).
        Err(bridge::BridgeError::Port(e)) if e.is_ownership_refusal() => {
            eprintln!("bridge: {e}");
            return Ok(ExitCode::from(2));
        }
        Err(e) => return Err(anyhow::Error::from(e).context("starting the bridge")),
    };
    let names = |l: &[Service]| l.iter().map(|s| s.name()).collect::<Vec<_>>().join(",");
    println!(
        "bridge: prefix {}, {} as {name}, {}{}; export [{}], import [{}]; {runtimes}",
        prefix.as_str(),
        a.role.name(),
        if a.listen.is_empty() { String::new() } else { format!("listening on {} ", a.listen.join(" ")) },
        if a.connect.is_empty() { String::new() } else { format!("connected to {}", a.connect.join(" ")) },
        names(&directions.export),
        names(&directions.import),
    );
    let mut hw = a.hardware.as_deref().map(|k| start_hardware(k, &a)).transpose()?;
    let end = a.duration.map(|d| std::time::Instant::now() + Duration::from_secs_f64(d));
    loop {
        if rtsys::signals::stop_requested() || end.is_some_and(|e| std::time::Instant::now() >= e) {
            break;
        }
        if let Some(c) = &mut hw
            && let Some(s) = c.try_status()
        {
            eprintln!("bridge: the hardware side exited ({s})");
            hw = None;
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    if let Some(mut c) = hw {
        c.signal(libc::SIGINT);
        c.wait_timeout(Duration::from_secs(10));
    }
    finish(b, a.run_dir.as_deref())
}

/// Stop the bridge, say what it refused, and with a run folder write `bridge.json` and
/// fold a second sender it or a peer refused into the run's verdict.
fn finish(b: bridge::Bridge, run_dir: Option<&Path>) -> Result<ExitCode> {
    let peers = b.peer_stats(Duration::from_millis(500));
    let stats = bridge::report::BridgeReport { peers, ..b.stop() };
    let r = &stats.refusals;
    println!(
        "bridge: {} samples refused on arrival, {} TLS connections refused, {} messages denied by access control",
        r.samples_refused_on_arrival, r.tls_connections_refused, r.access_denied_messages
    );
    for why in stats.second_sender_reasons() {
        println!("bridge: {why}");
    }
    if let Some(dir) = run_dir {
        std::fs::create_dir_all(dir).ok();
        let p = dir.join("bridge.json");
        std::fs::write(&p, serde_json::to_string_pretty(&stats)?)
            .with_context(|| format!("writing {}", p.display()))?;
        second_senders_into_verdict(dir, &stats)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// A second controller or hardware side that a bridge of the run refused (this one or a
/// peer it asked at the end, [`bridge::report::BridgeReport::second_sender_reasons`]):
/// a verdict reason in the run folder's `report.json`, when there is one (the
/// launcher's run with a remote hardware side, whose monitor has written it by the
/// time its bridge stops; a remote monitor's). The verdict then fails.
pub fn second_senders_into_verdict(dir: &Path, stats: &bridge::report::BridgeReport) -> Result<()> {
    let reasons = stats.second_sender_reasons();
    if reasons.is_empty() || !monitor::report::report_path(dir).is_file() {
        return Ok(());
    }
    monitor::report::rewrite(dir, |doc| {
        for r in reasons {
            if !doc.verdict_reasons.contains(&r) {
                doc.verdict_reasons.push(r);
            }
        }
        doc.verdict = monitor::Verdict::Fail;
    })?;
    Ok(())
}

/// The hardware side `kind`, in the hardware clock mode, started as the launcher starts
/// it (the venv of `rtbot setup`, a death signal: it ends with this bridge, even one
/// killed with SIGKILL, so no orphan drives the arm).
fn start_hardware(kind: &str, a: &RunArgs) -> Result<ChildProc> {
    let exe = std::env::current_exe().context("finding this executable")?;
    let k = registry::find(kind).with_context(|| format!("unknown hardware kind `{kind}`"))?;
    let mut extra: Vec<String> = vec!["--clock".into(), "hardware".into()];
    if a.no_rt {
        extra.push("--no-rt".into());
    }
    if let Some(d) = &a.run_dir {
        extra.extend(["--run-dir".into(), d.display().to_string()]);
    }
    let plan = rtbot::launch::Plan::new(exe, &a.scenario, &a.prefix, k);
    plan.spawn(rtbot::launch::Role::Hardware, &extra, &Output::Inherit).context("starting the hardware side")
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        run: RunArgs,
    }

    fn one(args: &[&str]) -> Result<bool> {
        let cli = Cli::try_parse_from(std::iter::once("bridge").chain(args.iter().copied()))?;
        wants_one_worker(&cli.run)
    }

    #[test]
    fn a_remote_arms_bridges_run_on_one_worker_unless_told_and_a_loop_bridge_never() {
        assert!(one(&["--role", "hardware"]).unwrap());
        assert!(one(&["--role", "controller"]).unwrap());
        assert!(one(&["--role", "hardware", "--zenoh-one-worker"]).unwrap());
        assert!(!one(&["--role", "hardware", "--zenoh-runtimes"]).unwrap());
        assert!(!one(&["--role", "controller", "--zenoh-runtimes"]).unwrap());
        assert!(!one(&[]).unwrap(), "the loop role keeps Zenoh's runtimes");
        assert!(!one(&["--role", "observe"]).unwrap());
        let e = one(&["--role", "loop", "--zenoh-one-worker"]).unwrap_err().to_string();
        assert!(e.contains("not with the `loop` role"), "{e}");
        assert!(one(&["--role", "hardware", "--zenoh-one-worker", "--zenoh-runtimes"]).is_err(), "the two conflict");
    }
}
