//! A running bridge: one thread per forwarded service, each with its own iceoryx2 node,
//! around one Zenoh session.
//!
//! - **Export** (iceoryx2 to Zenoh): a subscriber of `rtbot/<prefix>/<service>` woken by
//!   the service's event (`command-ready`, `state-ready`) or polled every millisecond
//!   (telemetry, operator); each sample's bytes are put, unchanged, on the Zenoh key of the
//!   same name (express; commands and states dropped rather than queued behind a
//!   congested link, since a late command is worth nothing; telemetry and operator
//!   requests never dropped; commands and states at Zenoh's real-time priority).
//! - **Import** (Zenoh to iceoryx2): each arriving payload must have the sample's exact
//!   size and pass the header check (magic, contract version, kind, model hash, joint
//!   count); commands and states must come from the stream's one live sender
//!   ([`crate::owner`]). A refused sample is counted by reason and logged, never
//!   published. An accepted one is published into this machine's iceoryx2, and the
//!   matching event is notified, so local processes cannot tell it from a local sample.

use crate::netconf::{ConfigError, NetConfig};
use crate::owner::Owner;
use crate::report::BridgeReport;
use crate::services::{Directions, Service, Wire, bytes_of, from_bytes};
use crate::stats::Stats;
use contract::names::Prefix;
use contract::ports::{Ipc, PortError, drain, publish_in_place, wait_event};
use contract::wire::{CommandSample, Expect, OperatorSample, StateSample, TelemetrySample};
use rtsys::clock::now_ns;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;
use zenoh::Wait;
use zenoh::qos::{CongestionControl, Priority};

/// A failure to start a bridge.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// Bad configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Zenoh could not open the session or declare a port.
    #[error("zenoh: {what}: {message}")]
    Zenoh {
        /// What was being done.
        what: String,
        /// Zenoh's message.
        message: String,
    },
    /// iceoryx2 refused a port.
    #[error(transparent)]
    Port(#[from] PortError),
    /// A thread could not be started.
    #[error("cannot start a bridge thread: {0}")]
    Thread(String),
}

fn zerr(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> BridgeError {
    let what = what.into();
    move |e| BridgeError::Zenoh { what, message: e.to_string() }
}

/// What a bridge forwards, for whom, and how it connects.
#[derive(Clone, Debug)]
pub struct Options {
    /// The run prefix.
    pub prefix: Prefix,
    /// This machine's name (its certificate's common name), for logs and the stats key.
    pub name: String,
    /// What goes which way.
    pub directions: Directions,
    /// The header every arriving sample must have (model hash, joint count).
    pub expect: Expect,
    /// Endpoints and credentials.
    pub net: NetConfig,
    /// Ping the prefix's other bridges this often (ms; 0: never), for the network round trip.
    pub ping_every_ms: u64,
}

/// A running bridge. Dropping it without [`Bridge::stop`] stops it too.
pub struct Bridge {
    session: zenoh::Session,
    opts: Options,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    stats: Arc<Stats>,
    _queryables: Vec<zenoh::query::Queryable<()>>,
}

/// Samples refused on arrival printed in full per service, before only counts.
const PRINT_FIRST: u64 = 8;

impl Bridge {
    /// Open the Zenoh session and start forwarding.
    pub fn start(opts: Options) -> Result<Bridge, BridgeError> {
        let config = opts.net.to_zenoh()?;
        let session = zenoh::open(config).wait().map_err(zerr("opening the session"))?;
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Stats::default());
        let mut b = Bridge { session, opts, stop, threads: Vec::new(), stats, _queryables: Vec::new() };
        b.serve_queries()?;
        for s in b.opts.directions.import.clone() {
            b.import(s)?;
        }
        for s in b.opts.directions.export.clone() {
            b.export(s)?;
        }
        if b.opts.ping_every_ms > 0 {
            b.pinger()?;
        }
        Ok(b)
    }

    fn key(&self, tail: &str) -> String {
        format!("rtbot/{}/bridge/{}/{tail}", self.opts.prefix.as_str(), self.opts.name)
    }

    /// `.../bridge/<name>/ping` answers at once; `.../bridge/<name>/stats` answers this
    /// bridge's counters as JSON.
    fn serve_queries(&mut self) -> Result<(), BridgeError> {
        let ping = self
            .session
            .declare_queryable(self.key("ping"))
            .callback(|q| {
                let _ = q.reply(q.key_expr().clone(), Vec::<u8>::new()).wait();
            })
            .wait()
            .map_err(zerr("declaring the ping queryable"))?;
        let (stats, dirs, name) = (self.stats.clone(), self.opts.directions.clone(), self.opts.name.clone());
        let st = self
            .session
            .declare_queryable(self.key("stats"))
            .callback(move |q| {
                let r = BridgeReport { name: name.clone(), ..stats.report(&dirs) };
                let _ = q.reply(q.key_expr().clone(), serde_json::to_string(&r).unwrap_or_default()).wait();
            })
            .wait()
            .map_err(zerr("declaring the stats queryable"))?;
        self._queryables = vec![ping, st];
        Ok(())
    }

    fn spawn(
        &mut self,
        name: String,
        f: impl FnOnce() -> Result<(), BridgeError> + Send + 'static,
    ) -> Result<(), BridgeError> {
        let label = name.clone();
        let h = std::thread::Builder::new()
            .name(name)
            .spawn(move || {
                if let Err(e) = f() {
                    eprintln!("bridge: {label} stopped: {e}");
                }
            })
            .map_err(|e| BridgeError::Thread(e.to_string()))?;
        self.threads.push(h);
        Ok(())
    }

    fn import(&mut self, s: Service) -> Result<(), BridgeError> {
        let key = s.key(&self.opts.prefix);
        let sub = self.session.declare_subscriber(&key).wait().map_err(zerr(format!("subscribing to {key}")))?;
        let ctx = Ctx {
            prefix: self.opts.prefix.clone(),
            expect: self.opts.expect,
            stats: self.stats.clone(),
            stop: self.stop.clone(),
            exports_state: self.opts.directions.export.contains(&Service::State),
        };
        let f = move || match s {
            Service::Command => import_loop::<CommandSample>(s, ctx, sub),
            Service::State => import_loop::<StateSample>(s, ctx, sub),
            Service::Telemetry => import_loop::<TelemetrySample>(s, ctx, sub),
            Service::Operator => import_loop::<OperatorSample>(s, ctx, sub),
        };
        self.spawn(format!("bridge-in-{}", s.name()), f)
    }

    fn export(&mut self, s: Service) -> Result<(), BridgeError> {
        let key = s.key(&self.opts.prefix);
        let realtime = matches!(s, Service::Command | Service::State);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            // Commands and states are dropped rather than queued behind a congested link
            // (late, they are worth nothing); telemetry and operator requests block the
            // bridge's thread instead, so that a remote monitor misses nothing.
            .congestion_control(if realtime { CongestionControl::Drop } else { CongestionControl::Block })
            .priority(if realtime { Priority::RealTime } else { Priority::Data })
            .express(true)
            .wait()
            .map_err(zerr(format!("declaring the publisher of {key}")))?;
        let ctx = Ctx {
            prefix: self.opts.prefix.clone(),
            expect: self.opts.expect,
            stats: self.stats.clone(),
            stop: self.stop.clone(),
            exports_state: false,
        };
        let f = move || match s {
            Service::Command => export_loop::<CommandSample>(s, ctx, publisher),
            Service::State => export_loop::<StateSample>(s, ctx, publisher),
            Service::Telemetry => export_loop::<TelemetrySample>(s, ctx, publisher),
            Service::Operator => export_loop::<OperatorSample>(s, ctx, publisher),
        };
        self.spawn(format!("bridge-out-{}", s.name()), f)
    }

    fn pinger(&mut self) -> Result<(), BridgeError> {
        let (session, stats, stop) = (self.session.clone(), self.stats.clone(), self.stop.clone());
        let every = Duration::from_millis(self.opts.ping_every_ms);
        let (prefix, me) = (self.opts.prefix.as_str().to_string(), self.opts.name.clone());
        self.spawn("bridge-ping".into(), move || {
            while !stop.load(Ordering::Relaxed) {
                match ping(&session, &prefix, &me, Duration::from_secs(1)) {
                    Some(rtt) => Stats::record(&stats.network_round_trip, rtt),
                    None => {
                        stats.pings_lost.fetch_add(1, Ordering::Relaxed);
                    }
                }
                std::thread::sleep(every);
            }
            Ok(())
        })
    }

    /// This bridge's counters and histograms.
    pub fn stats(&self) -> BridgeReport {
        let names = |l: &[Service]| l.iter().map(|s| s.name().to_string()).collect();
        BridgeReport {
            name: self.opts.name.clone(),
            prefix: self.opts.prefix.as_str().to_string(),
            export_services: names(&self.opts.directions.export),
            import_services: names(&self.opts.directions.import),
            ..self.stats.report(&self.opts.directions)
        }
    }

    /// Samples refused on arrival so far.
    pub fn refused(&self) -> u64 {
        self.stats.refused()
    }

    /// Samples forwarded into iceoryx2 so far, per imported service.
    pub fn imported(&self, s: Service) -> u64 {
        self.stats.inn(s).forwarded.load(Ordering::Relaxed)
    }

    /// The stats of the prefix's other bridges (`rtbot/<prefix>/bridge/*/stats`).
    pub fn peer_stats(&self, timeout: Duration) -> Vec<BridgeReport> {
        let key = format!("rtbot/{}/bridge/*/stats", self.opts.prefix.as_str());
        let Ok(replies) = self.session.get(&key).timeout(timeout).wait() else { return vec![] };
        let mut out = Vec::new();
        while let Ok(r) = replies.recv() {
            if let Ok(s) = r.into_result()
                && let Ok(v) = serde_json::from_slice::<BridgeReport>(&s.payload().to_bytes())
                && v.name != self.opts.name
            {
                out.push(v);
            }
        }
        out
    }

    /// The Zenoh session (for a caller that publishes or subscribes itself).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// Stop every thread and close the session; returns the final stats.
    pub fn stop(mut self) -> BridgeReport {
        self.halt();
        self.stats()
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for h in self.threads.drain(..) {
            let _ = h.join();
        }
        let _ = self.session.close().wait();
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if !self.threads.is_empty() {
            self.halt();
        }
    }
}

/// Round trip of one ping to the nearest other bridge of `prefix` (ns), if one answers
/// within `timeout`.
pub fn ping(session: &zenoh::Session, prefix: &str, me: &str, timeout: Duration) -> Option<u64> {
    let t0 = now_ns();
    let replies = session.get(format!("rtbot/{prefix}/bridge/*/ping")).timeout(timeout).wait().ok()?;
    let mine = format!("rtbot/{prefix}/bridge/{me}/ping");
    while let Ok(r) = replies.recv() {
        if let Ok(s) = r.into_result()
            && s.key_expr().as_str() != mine
        {
            return Some(now_ns() - t0);
        }
    }
    None
}

struct Ctx {
    prefix: Prefix,
    expect: Expect,
    stats: Arc<Stats>,
    stop: Arc<AtomicBool>,
    /// This bridge also exports states: commands arriving here answer states published in
    /// this machine's clock.
    exports_state: bool,
}

/// Print a refusal in full for the first few, then once per second with the count.
fn log_refusal(s: Service, count: u64, last_print: &AtomicU64, what: std::fmt::Arguments<'_>) {
    let now = now_ns();
    if count <= PRINT_FIRST || now.saturating_sub(last_print.load(Ordering::Relaxed)) >= 1_000_000_000 {
        last_print.store(now, Ordering::Relaxed);
        eprintln!("bridge: refused {} sample #{count} from the network: {what}", s.name());
    }
}

fn import_loop<T: Wire>(
    s: Service,
    ctx: Ctx,
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
) -> Result<(), BridgeError> {
    let ipc = Ipc::new(&ctx.prefix, &format!("bridge-in-{}", s.name()))?;
    let publisher = ipc.publisher::<T>(&s.key(&ctx.prefix))?;
    let notifier = s.event(&ctx.prefix).map(|e| ipc.notifier(&e)).transpose()?;
    let flow = ctx.stats.inn(s);
    let mut owner = Owner::default();
    let last_print = AtomicU64::new(0);
    let refused = |n: &AtomicU64, what: std::fmt::Arguments<'_>| {
        let c = n.fetch_add(1, Ordering::Relaxed) + 1;
        log_refusal(s, flow.refused().max(c), &last_print, what);
    };
    while !ctx.stop.load(Ordering::Relaxed) {
        let sample = match sub.recv_timeout(Duration::from_millis(100)) {
            Ok(Some(x)) => x,
            Ok(None) => continue,
            Err(_) => break,
        };
        let now = now_ns();
        flow.received.fetch_add(1, Ordering::Relaxed);
        let bytes = sample.payload().to_bytes();
        let Some(t) = from_bytes::<T>(&bytes) else {
            refused(
                &flow.refused_size,
                format_args!("{} bytes, a {} sample has {}", bytes.len(), s.name(), s.sample_size()),
            );
            continue;
        };
        if let Err(r) = t.header().check(T::KIND, &ctx.expect) {
            refused(&flow.refused_header[r.code()], format_args!("{r}"));
            continue;
        }
        if matches!(s, Service::Command | Service::State)
            && let Err(o) = owner.admit(t.header().sender_id, now)
        {
            refused(
                &flow.refused_not_owner,
                format_args!("sender {:016x} while sender {o:016x} owns the stream", t.header().sender_id),
            );
            continue;
        }
        if publish_in_place(&publisher, |p: &mut T| *p = t).is_err() {
            flow.send_errors.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        if let Some(n) = &notifier {
            let _ = n.notify();
        }
        flow.forwarded.fetch_add(1, Ordering::Relaxed);
        note_import(s, &t, now, &ctx);
    }
    Ok(())
}

/// Timings of an imported sample, in this machine's clock only.
fn note_import<T: Wire>(s: Service, t: &T, now: u64, ctx: &Ctx) {
    let b = bytes_of(t);
    match s {
        Service::State => ctx.stats.state_arrived(t.header().sequence, now),
        Service::Command if ctx.exports_state => {
            if let Some(c) = from_bytes::<CommandSample>(b)
                && c.answers_state_publish_ns > 0
                && c.answers_state_publish_ns <= now
            {
                Stats::record(&ctx.stats.hardware_round_trip, now - c.answers_state_publish_ns);
            }
        }
        _ => {}
    }
}

fn export_loop<T: Wire>(s: Service, ctx: Ctx, publisher: zenoh::pubsub::Publisher<'static>) -> Result<(), BridgeError> {
    let ipc = Ipc::new(&ctx.prefix, &format!("bridge-out-{}", s.name()))?;
    let sub = ipc.subscriber::<T>(&s.key(&ctx.prefix), 1024)?;
    let listener = s.event(&ctx.prefix).map(|e| ipc.listener(&e)).transpose()?;
    let flow = ctx.stats.out(s);
    while !ctx.stop.load(Ordering::Relaxed) {
        match &listener {
            Some(l) => {
                wait_event(l, Duration::from_millis(10));
            }
            None => std::thread::sleep(Duration::from_millis(1)),
        }
        drain(&sub, |t: &T| {
            flow.received.fetch_add(1, Ordering::Relaxed);
            if publisher.put(bytes_of(t).to_vec()).wait().is_err() {
                flow.send_errors.fetch_add(1, Ordering::Relaxed);
                return;
            }
            flow.forwarded.fetch_add(1, Ordering::Relaxed);
            if s == Service::Command
                && let Some(c) = from_bytes::<CommandSample>(bytes_of(t))
                && let Some(arrived) = ctx.stats.arrival_of(c.answers_state_sequence)
            {
                Stats::record(&ctx.stats.controller_turnaround, now_ns().saturating_sub(arrived));
            }
        });
    }
    Ok(())
}
