//! `bridge.json`: what one bridge counted and measured, typed for its writers and readers
//! (`rtbot bridge --run-dir`, the remote monitor, the stats query of a peer bridge).

use contract::latency::LatencySummary;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Counters of one service in one direction.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlowReport {
    /// Samples taken in (from iceoryx2 for an export, from Zenoh for an import).
    pub received: u64,
    /// Samples passed on: for an export, handed to Zenoh (its congestion control may
    /// still drop one on the way; the receiver counts those as sequence gaps); for an
    /// import, published into iceoryx2.
    pub forwarded: u64,
    /// Refused on arrival, by header reason (`magic`, `version`, `model_hash`, ...).
    pub refused_header: BTreeMap<String, u64>,
    /// Refused on arrival: not the size of the service's sample.
    pub refused_size: u64,
    /// Refused on arrival: another sender than the stream's live owner.
    pub refused_not_owner: u64,
    /// Zenoh or iceoryx2 refused to send.
    pub send_errors: u64,
}

/// What was refused, all services.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RefusalsReport {
    /// TLS handshakes that failed (no or a foreign certificate).
    pub tls_connections_refused: u64,
    /// Messages the access control denied.
    pub access_denied_messages: u64,
    /// Samples refused on arrival (size, header, owner).
    pub samples_refused_on_arrival: u64,
}

/// The bridge's latency histograms, summarized (each in the clock of its own machine).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BridgeLatency {
    /// On the hardware's machine: a state's publish to the arrival of the command
    /// answering it (ns).
    pub hardware_round_trip: LatencySummary,
    /// On the controller's machine: a state's arrival to the departure of the command
    /// answering it (ns).
    pub controller_turnaround: LatencySummary,
    /// Ping to the nearest other bridge of the prefix and back (ns).
    pub network_round_trip: LatencySummary,
}

/// One bridge's counters and latencies (`bridge.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BridgeReport {
    /// The bridge's name (its Zenoh key `rtbot/<prefix>/bridge/<name>`).
    #[serde(default)]
    pub name: String,
    /// The run prefix it forwards.
    #[serde(default)]
    pub prefix: String,
    /// Services sent from iceoryx2 to Zenoh.
    #[serde(default)]
    pub export_services: Vec<String>,
    /// Services taken from Zenoh into iceoryx2.
    #[serde(default)]
    pub import_services: Vec<String>,
    /// Per exported service.
    pub export: BTreeMap<String, FlowReport>,
    /// Per imported service.
    pub import: BTreeMap<String, FlowReport>,
    /// Refusals.
    pub refusals: RefusalsReport,
    /// Latencies.
    pub latency: BridgeLatency,
    /// Pings without an answer within their timeout.
    pub pings_lost: u64,
    /// The prefix's other bridges, as they answered at the end (only in `bridge.json`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub peers: Vec<BridgeReport>,
}

impl BridgeReport {
    /// Every import, of this bridge and of the peers it asked at the end, that refused
    /// samples of a second sender while the stream's owner was alive: one sentence each
    /// (a verdict reason: a second controller or hardware side was seen), none when no
    /// bridge refused any.
    pub fn second_sender_reasons(&self) -> Vec<String> {
        let mut out = Vec::new();
        for r in std::iter::once(self).chain(&self.peers) {
            for (service, flow) in r.import.iter().filter(|(_, f)| f.refused_not_owner > 0) {
                let who = if service == "state" { "hardware side" } else { "controller" };
                out.push(format!(
                    "a second {who} sent {} {service} samples over the network while the first was alive (refused by the bridge `{}`)",
                    flow.refused_not_owner, r.name
                ));
            }
        }
        out
    }

    /// The hardware's round trip measured by whichever bridge of the run saw one
    /// (this one or a peer), if any did.
    pub fn hardware_round_trip(&self) -> Option<LatencySummary> {
        std::iter::once(self).chain(&self.peers).map(|r| r.latency.hardware_round_trip).find(|h| h.count > 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_sender_refused_by_this_bridge_or_a_peer_is_a_reason() {
        let flow = |n| FlowReport { refused_not_owner: n, ..Default::default() };
        let peer = BridgeReport {
            name: "arm".into(),
            import: [("command".to_string(), flow(7)), ("operator".to_string(), flow(0))].into(),
            ..Default::default()
        };
        let mut own = BridgeReport { name: "ctl".into(), peers: vec![peer], ..Default::default() };
        own.import.insert("state".into(), flow(0));
        let r = own.second_sender_reasons();
        assert_eq!(r.len(), 1, "{r:?}");
        assert!(r[0].contains("a second controller sent 7 command samples") && r[0].contains("`arm`"), "{}", r[0]);
        own.import.insert("state".into(), flow(2));
        assert!(own.second_sender_reasons()[0].starts_with("a second hardware side sent 2 state samples"));
    }
}
