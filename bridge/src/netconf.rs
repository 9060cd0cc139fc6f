//! The Zenoh configuration of a bridge: endpoints, mutual TLS, access control.
//!
//! A bridge that listens runs as a Zenoh **router** and is the policy enforcement point:
//! it refuses TLS peers without a certificate signed by the configured CA, and its
//! access-control rules let only the listed certificate common names publish commands,
//! states or operator requests. A bridge that only connects runs as a Zenoh **client** of
//! such a router. Multicast and gossip scouting are off: peers are only the configured
//! endpoints.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};

/// A bad endpoint, TLS file or name list.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// An endpoint that is not `quic/<host>:<port>`.
    #[error(
        "endpoint `{0}` is not `quic/<host>:<port>` (the bridge speaks QUIC, TLS 1.3 with mutual certificates, only; Zenoh 1.10's `tls/` link is unsound: docs/distributed.md)"
    )]
    Endpoint(String),
    /// Neither a listen nor a connect endpoint.
    #[error("give at least one --listen or --connect endpoint")]
    NoEndpoint,
    /// A TLS file that cannot be read.
    #[error("TLS file {path}: {message}")]
    TlsFile {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// Zenoh refused the configuration.
    #[error("the Zenoh configuration was refused: {0}")]
    Zenoh(String),
}

/// The PEM files of one machine: the CA every peer trusts, and this machine's certificate
/// and key (its common name is who it is to the access control).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TlsFiles {
    /// CA certificate (PEM).
    pub ca: PathBuf,
    /// This machine's certificate (PEM), signed by the CA.
    pub cert: PathBuf,
    /// Its private key (PEM).
    pub key: PathBuf,
}

impl TlsFiles {
    /// `<dir>/ca.pem`, `<dir>/<name>.pem`, `<dir>/<name>.key` (what [`crate::certs`] writes).
    pub fn in_dir(dir: &Path, name: &str) -> TlsFiles {
        TlsFiles { ca: dir.join("ca.pem"), cert: dir.join(format!("{name}.pem")), key: dir.join(format!("{name}.key")) }
    }

    fn check(&self) -> Result<(), ConfigError> {
        for p in [&self.ca, &self.cert, &self.key] {
            let text = std::fs::read_to_string(p)
                .map_err(|e| ConfigError::TlsFile { path: p.clone(), message: e.to_string() })?;
            if !text.contains("-----BEGIN ") {
                return Err(ConfigError::TlsFile { path: p.clone(), message: "not a PEM file".into() });
            }
        }
        Ok(())
    }
}

/// Who may publish what, by certificate common name (enforced where the bridge listens).
/// Every peer with a valid certificate may subscribe (observe).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Access {
    /// May publish commands and telemetry (controllers).
    pub commanders: Vec<String>,
    /// May publish states (hardware sides).
    pub hardware: Vec<String>,
    /// May publish operator requests.
    pub operators: Vec<String>,
}

/// Endpoints and credentials.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NetConfig {
    /// Endpoints to listen on (`quic/<addr>:<port>`): this bridge is then a router.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Certificates.
    pub tls: TlsFiles,
    /// Access-control rules (used where the bridge listens).
    pub access: Access,
}

/// How long a silent peer's session lives (ms), with four keep-alives in it.
pub const LEASE_MS: u64 = 2000;

fn check_endpoint(e: &str) -> Result<(), ConfigError> {
    let rest = e.strip_prefix("quic/").ok_or_else(|| ConfigError::Endpoint(e.into()))?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| ConfigError::Endpoint(e.into()))?;
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Err(ConfigError::Endpoint(e.into()));
    }
    Ok(())
}

/// The access-control section: default deny; every TLS peer may declare subscribers and
/// queryables, receive samples and ask the bridges' ping and stats; only the listed
/// common names may put commands/telemetry, states, operator requests.
pub fn access_json(a: &Access) -> Value {
    let rule = |id: &str, flows: &[&str], messages: &[&str], keys: &[&str]| json!({"id": id, "permission": "allow", "flows": flows, "messages": messages, "key_exprs": keys});
    let rules = vec![
        rule(
            "observe",
            &["ingress", "egress"],
            &[
                "declare_subscriber",
                "declare_queryable",
                "liveliness_token",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            &["rtbot/**"],
        ),
        rule("deliver", &["egress"], &["put"], &["rtbot/**"]),
        // Zenoh evaluates (and logs) every message kind when it caches a key's
        // permissions: the bridges' own keys and the listed publishers' keys allow put and
        // delete alike, so that only real refusals are counted.
        rule("bridge-queries", &["ingress", "egress"], &["query", "reply", "put", "delete"], &["rtbot/*/bridge/**"]),
        rule("put-command", &["ingress"], &["put", "delete"], &["rtbot/*/command", "rtbot/*/telemetry"]),
        rule("put-state", &["ingress"], &["put", "delete"], &["rtbot/*/state"]),
        rule("put-operator", &["ingress"], &["put", "delete"], &["rtbot/*/operator"]),
    ];
    let mut subjects = vec![json!({"id": "tls-peers", "link_protocols": ["quic"]})];
    let mut policies = vec![json!({"rules": ["observe", "deliver", "bridge-queries"], "subjects": ["tls-peers"]})];
    for (id, names, rule_id) in [
        ("commanders", &a.commanders, "put-command"),
        ("hardware", &a.hardware, "put-state"),
        ("operators", &a.operators, "put-operator"),
    ] {
        if !names.is_empty() {
            subjects.push(json!({"id": id, "cert_common_names": names}));
            policies.push(json!({"rules": [rule_id], "subjects": [id]}));
        }
    }
    json!({"enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies})
}

impl NetConfig {
    /// The Zenoh configuration as JSON (also what `rtbot bridge --print-config` shows,
    /// for a stand-alone `zenohd` router of a lab).
    pub fn to_json(&self) -> Result<Value, ConfigError> {
        if self.listen.is_empty() && self.connect.is_empty() {
            return Err(ConfigError::NoEndpoint);
        }
        for e in self.listen.iter().chain(&self.connect) {
            check_endpoint(e)?;
        }
        let p = |p: &PathBuf| p.display().to_string();
        let router = !self.listen.is_empty();
        let mut v = json!({
            "mode": if router { "router" } else { "client" },
            "listen": {"endpoints": self.listen},
            "connect": {
                "endpoints": self.connect,
                // Wait up to 10 s at start for the peer, then fail clearly; after a loss,
                // retry every 100-500 ms.
                "timeout_ms": 10000,
                "exit_on_failure": true,
                "retry": {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2},
            },
            "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
            // A peer that stops answering (killed, or its machine gone) is given up after
            // 2 s, not Zenoh's default 10 s, so the link is made again at once after a
            // restart: QUIC, over UDP, sees no connection reset.
            // Zenoh's normal transport, not its low-latency one: that one writes every
            // message in full under the link's lock, so congestion control (drop) and
            // priorities do nothing, and a stalled observer would hold back the states
            // the controller waits for (docs/distributed.md).
            // A put with congestion control drop finds no free batch only when the link
            // cannot keep up: it is dropped at once (Zenoh's default waits up to 1 ms), so
            // that it never holds up the worker whose transmit task would free the batch
            // (`crate::export`).
            "transport": {"link": {"tx": {"lease": LEASE_MS, "keep_alive": 4,
                "queue": {"congestion_control": {"drop": {"wait_before_drop": 0}}}}, "tls": {
                "root_ca_certificate": p(&self.tls.ca),
                "listen_certificate": p(&self.tls.cert),
                "listen_private_key": p(&self.tls.key),
                "connect_certificate": p(&self.tls.cert),
                "connect_private_key": p(&self.tls.key),
                "enable_mtls": true,
                "verify_name_on_connect": true,
            }}},
        });
        if router {
            v["access_control"] = access_json(&self.access);
        }
        Ok(v)
    }

    /// What [`NetConfig::to_zenoh`] refuses, without making a configuration: the
    /// endpoints' form (`quic/<host>:<port>`) and the TLS files (readable PEM files).
    pub fn check(&self) -> Result<(), ConfigError> {
        self.to_json()?;
        self.tls.check()
    }

    /// The Zenoh configuration, with the endpoints and the TLS files checked first.
    pub fn to_zenoh(&self) -> Result<zenoh::Config, ConfigError> {
        self.check()?;
        let v = self.to_json()?;
        zenoh::Config::from_json5(&v.to_string()).map_err(|e| ConfigError::Zenoh(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn net(listen: &[&str], connect: &[&str]) -> NetConfig {
        NetConfig {
            listen: listen.iter().map(|s| s.to_string()).collect(),
            connect: connect.iter().map(|s| s.to_string()).collect(),
            tls: TlsFiles::in_dir(Path::new("/nonexistent"), "x"),
            access: Access { commanders: vec!["ctl".into()], hardware: vec![], operators: vec!["op".into()] },
        }
    }

    #[test]
    fn endpoints_must_be_quic_and_a_listener_is_a_router_with_access_control() {
        // TLS over TCP is refused: Zenoh 1.10's link is unsound (eclipse-zenoh/zenoh#2557).
        assert!(matches!(net(&["tls/10.0.0.1:7447"], &[]).to_json(), Err(ConfigError::Endpoint(_))));
        assert!(matches!(net(&["tcp/10.0.0.1:7447"], &[]).to_json(), Err(ConfigError::Endpoint(_))));
        assert!(matches!(net(&["quic/1.2.3.4"], &[]).to_json(), Err(ConfigError::Endpoint(_))));
        assert!(matches!(net(&["quic/:7447"], &[]).to_json(), Err(ConfigError::Endpoint(_))));
        assert!(matches!(net(&[], &[]).to_json(), Err(ConfigError::NoEndpoint)));
        let r = net(&["quic/10.0.0.1:7447"], &[]).to_json().unwrap();
        assert_eq!(r["mode"], "router");
        assert_eq!(r["access_control"]["default_permission"], "deny");
        let subjects: Vec<&str> =
            r["access_control"]["subjects"].as_array().unwrap().iter().map(|s| s["id"].as_str().unwrap()).collect();
        // No subject for the empty hardware list: nobody may put states here.
        assert_eq!(subjects, ["tls-peers", "commanders", "operators"]);
        let c = net(&[], &["quic/10.0.0.1:7447"]).to_json().unwrap();
        assert_eq!(c["mode"], "client");
        assert!(c.get("access_control").is_none());
        assert_eq!(c["transport"]["link"]["tls"]["enable_mtls"], true);
    }

    #[test]
    fn zenoh_accepts_the_generated_configuration() {
        let v = net(&[], &["quic/127.0.0.1:7447"]).to_json().unwrap();
        zenoh::Config::from_json5(&v.to_string()).expect("zenoh 1.10 parses the client configuration");
        let v = net(&["quic/127.0.0.1:7447"], &["quic/127.0.0.2:7447"]).to_json().unwrap();
        assert_eq!(v["transport"]["link"]["tx"]["lease"], LEASE_MS);
        assert_eq!(v["transport"]["link"]["tx"]["queue"]["congestion_control"]["drop"]["wait_before_drop"], 0);
        assert!(v["transport"].get("unicast").is_none(), "the normal transport: drop and priorities apply");
        let subjects = &v["access_control"]["subjects"][0];
        assert_eq!(subjects["link_protocols"], serde_json::json!(["quic"]));
        let c = zenoh::Config::from_json5(&v.to_string()).expect("zenoh 1.10 parses a QUIC configuration");
        let wait = c.get_json("transport/link/tx/queue/congestion_control/drop/wait_before_drop").unwrap();
        assert_eq!(wait, "0", "a drop is at once");
    }
}
