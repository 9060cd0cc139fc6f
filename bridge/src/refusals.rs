//! Refusals, counted and logged: peers Zenoh refused (a TLS handshake that failed, a
//! message its access control denied) and samples the bridge refused on arrival.
//!
//! Zenoh 1.10 reports its refusals only through `tracing` (the TLS and QUIC listeners:
//! "invalid peer certificate ..." at warn, "Can not accept TLS connection" at debug; the
//! access control at trace level, "... is unauthorized to ..."); [`install`] sets a
//! `tracing` layer that listens to exactly these targets, counts the refusals and prints
//! them (the first ones in full, then a count per second), and passes Zenoh's other
//! warnings and errors to stderr. `RTBOT_ZENOH_LOG` (a `tracing` target list such as
//! `zenoh_transport=debug`) shows more of Zenoh, to diagnose a link.

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use tracing::field::{Field, Visit};
use tracing_subscriber::filter::{LevelFilter, Targets};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

/// TLS connections refused (no certificate, or one not signed by the configured CA).
pub static TLS_REFUSED: AtomicU64 = AtomicU64::new(0);
/// Messages denied by the access-control rules.
pub static ACCESS_DENIED: AtomicU64 = AtomicU64::new(0);

/// The TLS listeners: TLS over TCP, and QUIC (TLS 1.3 inside, the same certificates).
const TLS_TARGETS: [&str; 3] = ["zenoh_link_tls", "zenoh_link_quic", "zenoh_link_commons::quic"];
const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";
/// Refusals printed in full before only counts are printed.
const PRINT_FIRST: u64 = 8;

static LAST: Mutex<(u64, u64)> = Mutex::new((0, 0));

/// What a log line of Zenoh's says, if it is a refusal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// A TLS handshake refused.
    Tls,
    /// A message denied by access control.
    Access,
}

/// Classify a Zenoh log event by its target and message.
pub fn classify(target: &str, message: &str) -> Option<Refusal> {
    let tls_refusal = message.starts_with("Can not accept TLS connection")
        || message.contains("invalid peer certificate")
        || message.contains("peer sent no certificates");
    if is_tls_listener(target) && tls_refusal {
        Some(Refusal::Tls)
    } else if target.starts_with(ACL_TARGET) && message.contains(" is unauthorized to ") {
        Some(Refusal::Access)
    } else {
        None
    }
}

fn is_tls_listener(target: &str) -> bool {
    TLS_TARGETS.iter().any(|t| target.starts_with(t))
}

struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

struct Counter {
    role: String,
}

impl<S: tracing::Subscriber> Layer<S> for Counter {
    fn on_event(&self, event: &tracing::Event<'_>, _ctx: Context<'_, S>) {
        let target = event.metadata().target();
        let mut m = Message(String::new());
        event.record(&mut m);
        let Some(kind) = classify(target, &m.0) else {
            // The listeners' other warnings (not passed to the shown layer, which would
            // print a refusal a second time, with Zenoh's misleading file-limit hint).
            if is_tls_listener(target) && *event.metadata().level() <= tracing::Level::WARN {
                eprintln!("bridge ({}): {target}: {}", self.role, m.0);
            }
            return;
        };
        let n = match kind {
            Refusal::Tls => TLS_REFUSED.fetch_add(1, Ordering::Relaxed) + 1,
            Refusal::Access => ACCESS_DENIED.fetch_add(1, Ordering::Relaxed) + 1,
        };
        let what = match kind {
            Refusal::Tls => "refused a TLS connection",
            Refusal::Access => "access control denied",
        };
        if n <= PRINT_FIRST {
            eprintln!("bridge ({}): {what} (#{n}): {}", self.role, m.0);
        } else {
            let now = rtsys::clock::now_ns();
            let mut last = LAST.lock().unwrap_or_else(|e| e.into_inner());
            if now.saturating_sub(last.0) >= 1_000_000_000 {
                *last = (now, n);
                eprintln!(
                    "bridge ({}): {} TLS connections refused, {} messages denied by access control so far",
                    self.role,
                    TLS_REFUSED.load(Ordering::Relaxed),
                    ACCESS_DENIED.load(Ordering::Relaxed)
                );
            }
        }
    }
}

/// Install the counting layer (and Zenoh's warnings to stderr) as this process's
/// `tracing` subscriber. A second call, or another subscriber already set, is harmless.
pub fn install(role: &str) {
    let counted = TLS_TARGETS
        .iter()
        .fold(Targets::new(), |t, target| t.with_target(*target, LevelFilter::DEBUG))
        .with_target(ACL_TARGET, LevelFilter::TRACE);
    // `RTBOT_ZENOH_LOG` (a `tracing` target list, e.g. `zenoh_transport=debug`) shows
    // more of Zenoh than its warnings, to diagnose a link.
    let shown = std::env::var("RTBOT_ZENOH_LOG").ok().and_then(|v| extra_targets(&v)).unwrap_or_else(|| {
        TLS_TARGETS
            .iter()
            .fold(Targets::new().with_default(LevelFilter::WARN), |t, target| t.with_target(*target, LevelFilter::OFF))
    });
    let _ = tracing_subscriber::registry()
        .with(Counter { role: role.to_string() }.with_filter(counted))
        .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr).with_filter(shown))
        .try_init();
}

/// `RTBOT_ZENOH_LOG`'s target list; Zenoh's other warnings stay shown unless the list
/// sets a default level itself. A list that does not parse is reported and ignored.
fn extra_targets(v: &str) -> Option<Targets> {
    match v.parse::<Targets>() {
        Ok(t) if t.default_level().is_none() => Some(t.with_default(LevelFilter::WARN)),
        Ok(t) => Some(t),
        Err(e) => {
            eprintln!("bridge: RTBOT_ZENOH_LOG `{v}` is not a target list ({e}); ignored");
            None
        }
    }
}

/// `(tls_refused, access_denied)` so far in this process.
pub fn counts() -> (u64, u64) {
    (TLS_REFUSED.load(Ordering::Relaxed), ACCESS_DENIED.load(Ordering::Relaxed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_refusal_lines_are_recognised_and_others_are_not() {
        assert_eq!(
            classify(
                "zenoh_link_tls::unicast",
                "Can not accept TLS connection: invalid peer certificate: UnknownIssuer"
            ),
            Some(Refusal::Tls)
        );
        assert_eq!(
            classify(ACL_TARGET, "3f2a on tls peers is unauthorized to Put on rtbot/arm1/operator"),
            Some(Refusal::Access)
        );
        assert_eq!(classify(ACL_TARGET, "3f2a on tls peers is authorized to Put on rtbot/arm1/state"), None);
        // What zenoh 1.10.2's TLS listener logs (at warn) for a certificate of another CA.
        assert_eq!(
            classify(
                "zenoh_link_tls::unicast",
                "invalid peer certificate: BadSignature. Hint: increase the system open file limit."
            ),
            Some(Refusal::Tls)
        );
        assert_eq!(classify("zenoh_link_tls::unicast", "Accepted TLS connection on ..."), None);
        // What zenoh 1.10.2's QUIC listener logs (at warn) for a certificate of another CA.
        assert_eq!(
            classify(
                "zenoh_link_commons::quic::unicast",
                "QUIC acceptor failed: TransportError(Error { code: Code::crypto(33), frame: None, reason: \"invalid peer certificate: BadSignature\" })"
            ),
            Some(Refusal::Tls)
        );
        assert_eq!(classify("zenoh_link_commons::quic::unicast", "QUIC acceptor failed: timeout"), None);
        assert_eq!(classify("zenoh::other", "x is unauthorized to y"), None);
    }
}
