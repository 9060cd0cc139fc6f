//! `rtbot operator`: send a request to a running controller (resume after a safe stop or
//! an operator hold, hold, stop the run) over the run's `operator` service.

use anyhow::{Context, Result};
use contract::names::Prefix;
use contract::ports::{Ipc, publish_in_place};
use contract::scenario::Scenario;
use contract::wire::{Expect, Header, OperatorSample, kind, new_sender_id, operator_request};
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
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let code = match args.request {
        Request::Resume => operator_request::RESUME,
        Request::Hold => operator_request::HOLD,
        Request::Stop => operator_request::STOP,
    };
    send(&args.scenario, &args.prefix, code)?;
    println!("rtbot operator: {:?} sent to prefix {}", args.request, args.prefix);
    Ok(())
}

/// Send one operator request (`operator_request::*`) to the controller of `prefix`.
pub fn send(scenario: &std::path::Path, prefix: &str, code: u32) -> Result<()> {
    let scenario = Scenario::load(scenario).with_context(|| format!("loading scenario {}", scenario.display()))?;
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
