//! `rtbot operator`: send a request to a running controller (resume after a safe stop or
//! an operator hold, hold, stop the run) over the run's `operator` service.

use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::wire::{Expect, Header, OperatorSample, kind, new_sender_id, operator_request, phase};
use std::path::PathBuf;
use std::time::Duration;

/// What to ask.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Request {
    /// Go on: leave an operator hold, and ask the hardware to leave its safe stop.
    Resume,
    /// Hold where the arm is; the trajectory pauses.
    Hold,
    /// End the run (the controller stops as at the end of its duration).
    Stop,
}

/// Options of `rtbot operator`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// The request.
    #[arg(value_enum)]
    pub request: Request,
    /// Run prefix of the controller to talk to.
    #[arg(long, default_value = "default")]
    pub prefix: String,
    /// Scenario file (for the model hash the controller checks).
    #[arg(long, default_value = "config/scenarios/default.toml")]
    pub scenario: PathBuf,
    #[command(flatten)]
    pub remote: crate::cmd::remote::RemoteArgs,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if let Some(endpoint) = args.remote.remote.clone() {
        let expect = crate::cmd::remote::expect_of(&args.scenario)?;
        return remote(&args, &endpoint, &Prefix::new(&args.prefix)?, &expect);
    }
    let code = code(args.request);
    send(&args.scenario, &args.prefix, code)?;
    println!("rtbot operator: {:?} sent to prefix {}", args.request, args.prefix);
    Ok(())
}

/// Send one operator request (`operator_request::*`) to the controller of `prefix`.
pub fn send(scenario: &std::path::Path, prefix: &str, code: u32) -> Result<()> {
    let scenario = Scenario::load(scenario).context("cannot load the scenario")?;
    struct V;
    impl robot::DofVisitor for V {
        type Output = Expect;
        fn visit<const N: usize>(self, model: robot::Model<N>) -> Expect {
            Expect::for_model(&model)
        }
    }
    let expect = robot::dispatch(scenario.robot.chain.clone(), V)?;
    let prefix = Prefix::new(prefix)?;
    let ipc = Ipc::new(&prefix, "operator")?;
    let publisher = ipc.operator_publisher()?;
    // Let the controller's subscriber connect to this new publisher first.
    std::thread::sleep(Duration::from_millis(100));
    let sender = new_sender_id();
    let sent = publish_in_place(&publisher, |o: &mut OperatorSample| {
        o.header = Header::new(kind::OPERATOR, &expect, sender);
        o.header.sequence = 1;
        o.header.publish_time_ns = rtsys::clock::now_ns();
        o.request = code;
    })
    .map_err(|e| anyhow::anyhow!("sending the request: {e:?}"))?;
    // Keep the publisher until the controller has surely drained it.
    std::thread::sleep(Duration::from_millis(100));
    if sent == 0 {
        anyhow::bail!("no controller listens on prefix `{}`", prefix.as_str());
    }
    Ok(())
}

fn code(r: Request) -> u32 {
    match r {
        Request::Resume => operator_request::RESUME,
        Request::Hold => operator_request::HOLD,
        Request::Stop => operator_request::STOP,
    }
}

/// `--remote`: send the request over Zenoh to the bridge at `endpoint`, then confirm it
/// from the controller's telemetry (a request the access control denies is dropped
/// silently on the way): hold is confirmed by the holding phase, stop by the run's end,
/// resume by the phase seen (it changes nothing on a loop that is not held).
fn remote(args: &Args, endpoint: &str, prefix: &Prefix, expect: &Expect) -> Result<()> {
    let mut o = OperatorSample { header: Header::new(kind::OPERATOR, expect, new_sender_id()), ..Default::default() };
    o.header.sequence = 1;
    o.header.publish_time_ns = rtsys::clock::now_ns();
    o.request = code(args.request);
    let req = args.request;
    let confirmed = move |out: &bridge::operator::Outcome| match req {
        Request::Hold => out.phase == Some(phase::HOLDING),
        Request::Stop => out.final_seen,
        Request::Resume => out.phase.is_some_and(|p| p != phase::HOLDING),
    };
    let net = args.remote.net(endpoint);
    let out = bridge::operator::send(&net, prefix, expect, &o, Duration::from_secs(3), confirmed)
        .with_context(|| format!("reaching {endpoint}"))?;
    if !out.matched {
        anyhow::bail!("no bridge at {endpoint} imports operator requests of prefix `{}`", prefix.as_str());
    }
    if !confirmed(&out) {
        anyhow::bail!(
            "{:?} sent to prefix {} at {endpoint}, but not confirmed: {} (refused by the access control, or the controller did not act)",
            req,
            prefix.as_str(),
            match out.phase {
                Some(p) => format!("the controller's phase is still {p}"),
                None => "no telemetry came back".into(),
            }
        );
    }
    println!(
        "rtbot operator: {req:?} sent to prefix {} at {endpoint}, confirmed by the controller's telemetry",
        prefix.as_str()
    );
    Ok(())
}
