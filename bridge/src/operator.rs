//! A remote operator request: put one operator sample on `rtbot/<prefix>/operator` over
//! Zenoh (no iceoryx2 on this machine), then watch the controller's telemetry for what it
//! did, since a put that the access control denies looks, to the sender, like one that
//! went through.

use crate::bridge::BridgeError;
use crate::netconf::NetConfig;
use crate::services::{Wire, bytes_of, from_bytes};
use contract::names::Prefix;
use contract::wire::{Expect, OperatorSample, TelemetryFlags, TelemetrySample};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

/// What was seen after the request went out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outcome {
    /// A subscriber of the operator key existed (a bridge that imports operator requests).
    pub matched: bool,
    /// Telemetry samples of the prefix received while watching.
    pub telemetry: u64,
    /// The controller's phase in the newest telemetry (`contract::wire::phase`).
    pub phase: Option<u32>,
    /// The controller's FINAL telemetry was seen (the run ended).
    pub final_seen: bool,
}

/// Send `sample` to the loop of `prefix` through the bridge at `net`'s endpoint, and watch
/// telemetry for `watch` afterwards, until `done` says the outcome confirms the request.
pub fn send(
    net: &NetConfig,
    prefix: &Prefix,
    expect: &Expect,
    sample: &OperatorSample,
    watch: Duration,
    done: impl Fn(&Outcome) -> bool,
) -> Result<Outcome, BridgeError> {
    let zerr = |what: &str| {
        let what = what.to_string();
        move |e: zenoh::Error| BridgeError::Zenoh { what, message: e.to_string() }
    };
    let session = zenoh::open(net.to_zenoh()?).wait().map_err(zerr("opening the session"))?;
    let tel = session.declare_subscriber(prefix.telemetry()).wait().map_err(zerr("subscribing to telemetry"))?;
    let publisher = session
        .declare_publisher(prefix.operator())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::InteractiveHigh)
        .wait()
        .map_err(zerr("declaring the operator publisher"))?;
    let mut out = Outcome::default();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(3) {
        if publisher.matching_status().wait().is_ok_and(|m| m.matching()) {
            out.matched = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    publisher.put(bytes_of(sample).to_vec()).wait().map_err(zerr("sending the request"))?;
    let t1 = Instant::now();
    while t1.elapsed() < watch {
        if let Ok(Some(s)) = tel.recv_timeout(Duration::from_millis(50))
            && let Some(t) = from_bytes::<TelemetrySample>(&s.payload().to_bytes())
            && t.header().check(TelemetrySample::KIND, expect).is_ok()
        {
            out.telemetry += 1;
            out.phase = Some(t.phase);
            out.final_seen |= t.flags.contains(TelemetryFlags::FINAL);
            if done(&out) {
                break;
            }
        }
    }
    let _ = session.close().wait();
    Ok(out)
}
