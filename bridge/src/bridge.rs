//! A running bridge around one Zenoh session: one Zenoh callback per imported service and
//! one export per exported one ([`crate::export`]), each with its own iceoryx2 node.
//!
//! - **Export** (iceoryx2 to Zenoh): each sample's bytes are put, unchanged, on the Zenoh
//!   key of the same name (express; commands and states dropped rather than queued behind
//!   a congested link, since a late command is worth nothing; telemetry and operator
//!   requests never dropped, unless [`Options::never_block`], nor commands and states
//!   meant only for observers, [`Options::observers_only`]; commands and states at
//!   Zenoh's real-time priority). Commands and states are exported by a task on Zenoh's
//!   transmit runtime woken by the service's event (`command-ready`, `state-ready`), or
//!   by a thread woken by it when they may wait; telemetry and operator requests by a
//!   thread polling every millisecond.
//! - **Import** (Zenoh to iceoryx2), in Zenoh's receiving task (no hand-over to another
//!   thread): each arriving payload must have the sample's exact size and pass the
//!   header check (magic, contract version, kind, model hash, joint count); commands,
//!   states and telemetry must come from the stream's one live sender
//!   ([`crate::owner`]: one controller, one hardware side, and a remote monitor's report
//!   from the one controller). A refused sample is counted by reason and logged, never
//!   published. An accepted one is published into this machine's iceoryx2, and the
//!   matching event is notified, so local processes cannot tell it from a local sample.

use crate::export::Export;
use crate::netconf::{ConfigError, NetConfig};
use crate::owner::Owner;
use crate::report::BridgeReport;
use crate::services::{Directions, Service, Wire, bytes_of, from_bytes};
use crate::stats::Stats;
use contract::names::Prefix;
use contract::ports::{Ipc, PortError, SvcThreadsafe, publish_in_place};
use contract::wire::{CommandSample, Expect, OperatorSample, StateSample, TelemetrySample};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use rtsys::clock::now_ns;
use std::future::Future;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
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
    /// Every export drops a sample rather than wait for room in a queue (telemetry and
    /// operator requests too): for a bridge on one Zenoh worker ([`crate::runtime`]),
    /// where a router forwarding a waiting sample would hold up every other stream.
    pub never_block: bool,
    /// The whole loop runs on this machine: the exported commands and states are for
    /// observers only (remote monitors), so they wait for room like telemetry instead of
    /// being dropped, from a thread of their own woken by their event (a wait inside
    /// Zenoh's transmit runtime would hold up its one worker). Ignored with `never_block`.
    pub observers_only: bool,
}

/// A running bridge. Dropping it without [`Bridge::stop`] stops it too.
pub struct Bridge {
    session: zenoh::Session,
    opts: Options,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    /// The exports running as tasks on Zenoh's runtime, by service.
    tasks: Vec<(Service, tokio::task::JoinHandle<()>)>,
    stats: Arc<Stats>,
    subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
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
        let mut b = Bridge {
            session,
            opts,
            stop,
            threads: Vec::new(),
            tasks: Vec::new(),
            stats,
            subscribers: Vec::new(),
            _queryables: Vec::new(),
        };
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

    /// `.../bridge/<name>/ping` answers at once (in Zenoh's task: a ping is asked with
    /// congestion control *drop*, so its answer never waits for a full queue);
    /// `.../bridge/<name>/stats` answers this bridge's counters as JSON, from a thread of
    /// its own (the answer may wait for room in a queue, which must never hold up one of
    /// Zenoh's workers: [`crate::runtime`]).
    fn serve_queries(&mut self) -> Result<(), BridgeError> {
        let ping = self
            .session
            .declare_queryable(self.key("ping"))
            .callback(|q| {
                let _ = q.reply(q.key_expr().clone(), Vec::<u8>::new()).wait();
            })
            .wait()
            .map_err(zerr("declaring the ping queryable"))?;
        let st =
            self.session.declare_queryable(self.key("stats")).wait().map_err(zerr("declaring the stats queryable"))?;
        let (stats, dirs, name, stop) =
            (self.stats.clone(), self.opts.directions.clone(), self.opts.name.clone(), self.stop.clone());
        self.spawn("bridge-stats".into(), move || {
            while !stop.load(Ordering::Relaxed) {
                let Ok(Some(q)) = st.recv_timeout(Duration::from_millis(100)) else { continue };
                let r = BridgeReport { name: name.clone(), ..stats.report(&dirs) };
                let _ = q.reply(q.key_expr().clone(), serde_json::to_string(&r).unwrap_or_default()).wait();
            }
            Ok(())
        })?;
        self._queryables = vec![ping];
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

    /// What an import or export shares with the bridge.
    fn ctx(&self, exports_state: bool) -> Ctx {
        Ctx {
            prefix: self.opts.prefix.clone(),
            expect: self.opts.expect,
            stats: self.stats.clone(),
            stop: self.stop.clone(),
            exports_state,
        }
    }

    fn import(&mut self, s: Service) -> Result<(), BridgeError> {
        let ctx = self.ctx(self.opts.directions.export.contains(&Service::State));
        let sub = match s {
            Service::Command => self.subscribe(Importer::<CommandSample>::new(s, ctx)?),
            Service::State => self.subscribe(Importer::<StateSample>::new(s, ctx)?),
            Service::Telemetry => self.subscribe(Importer::<TelemetrySample>::new(s, ctx)?),
            Service::Operator => self.subscribe(Importer::<OperatorSample>::new(s, ctx)?),
        }?;
        self.subscribers.push(sub);
        Ok(())
    }

    fn subscribe<T: Wire>(&self, imp: Importer<T>) -> Result<zenoh::pubsub::Subscriber<()>, BridgeError> {
        let key = imp.s.key(&self.opts.prefix);
        let imp = Mutex::new(imp);
        self.session
            .declare_subscriber(&key)
            .callback(move |sample| {
                if let Ok(mut i) = imp.lock() {
                    i.accept(&sample.payload().to_bytes());
                }
            })
            .wait()
            .map_err(zerr(format!("subscribing to {key}")))
    }

    fn export(&mut self, s: Service) -> Result<(), BridgeError> {
        let key = s.key(&self.opts.prefix);
        let realtime = matches!(s, Service::Command | Service::State);
        let drop = (realtime && !self.opts.observers_only) || self.opts.never_block;
        let publisher = self
            .session
            .declare_publisher(key.clone())
            // Commands and states on their way to a controller or a hardware side are
            // dropped rather than queued behind a congested link (late, they are worth
            // nothing); telemetry and operator requests, and commands and states meant
            // only for observers, wait for room instead, so that a remote monitor misses
            // nothing (unless `never_block`).
            .congestion_control(if drop { CongestionControl::Drop } else { CongestionControl::Block })
            .priority(if realtime { Priority::RealTime } else { Priority::Data })
            .express(true)
            .wait()
            .map_err(zerr(format!("declaring the publisher of {key}")))?;
        let ctx = self.ctx(false);
        match s {
            Service::Command => self.start_export(Export::<CommandSample>::new(s, ctx, publisher)?, drop),
            Service::State => self.start_export(Export::<StateSample>::new(s, ctx, publisher)?, drop),
            Service::Telemetry => self.start_export(Export::<TelemetrySample>::new(s, ctx, publisher)?, drop),
            Service::Operator => self.start_export(Export::<OperatorSample>::new(s, ctx, publisher)?, drop),
        }
    }

    /// A service with an event: a task on Zenoh's runtime when its puts never wait
    /// (`drop`), else a thread woken by the event; a service without one: a thread polling
    /// every millisecond ([`crate::export`]).
    fn start_export<T: Wire>(&mut self, e: Export<T>, drop: bool) -> Result<(), BridgeError> {
        let s = e.service();
        let name = format!("bridge-out-{}", s.name());
        match s.event(&self.opts.prefix) {
            Some(event) if drop => {
                self.tasks.push((s, e.spawn_evented(&event)?));
                Ok(())
            }
            event => self.spawn(name, move || e.run_on_thread(event.as_deref())),
        }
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
        for sub in self.subscribers.drain(..) {
            let _ = sub.undeclare().wait();
        }
        for h in self.threads.drain(..) {
            let _ = h.join();
        }
        for (s, t) in self.tasks.drain(..) {
            end_task(s, t);
        }
        let _ = self.session.close().wait();
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        if !self.threads.is_empty() || !self.tasks.is_empty() || !self.subscribers.is_empty() {
            self.halt();
        }
    }
}

/// Wait up to 1 s for an export's task to see the stop flag (it looks every 10 ms), and
/// say so if it panicked or would not end (then it is aborted).
fn end_task(s: Service, mut t: tokio::task::JoinHandle<()>) {
    let until = std::time::Instant::now() + Duration::from_secs(1);
    while !t.is_finished() && std::time::Instant::now() < until {
        std::thread::sleep(Duration::from_millis(1));
    }
    if !t.is_finished() {
        eprintln!("bridge: the {} export did not stop within 1 s: aborted", s.name());
        t.abort();
        return;
    }
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    if let std::task::Poll::Ready(Err(e)) = std::pin::Pin::new(&mut t).poll(&mut cx) {
        eprintln!("bridge: the {} export ended with an error: {e}", s.name());
    }
}

/// Round trip of one ping to the nearest other bridge of `prefix` (ns), if one answers
/// within `timeout`.
pub fn ping(session: &zenoh::Session, prefix: &str, me: &str, timeout: Duration) -> Option<u64> {
    let t0 = now_ns();
    let replies = session
        .get(format!("rtbot/{prefix}/bridge/*/ping"))
        .congestion_control(CongestionControl::Drop)
        .timeout(timeout)
        .wait()
        .ok()?;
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

pub(crate) struct Ctx {
    pub(crate) prefix: Prefix,
    pub(crate) expect: Expect,
    pub(crate) stats: Arc<Stats>,
    pub(crate) stop: Arc<AtomicBool>,
    /// This bridge also exports states: commands arriving here answer states published in
    /// this machine's clock.
    pub(crate) exports_state: bool,
}

/// Print a refusal in full for the first few, then once per second with the count.
fn log_refusal(s: Service, count: u64, last_print: &AtomicU64, what: std::fmt::Arguments<'_>) {
    let now = now_ns();
    if count <= PRINT_FIRST || now.saturating_sub(last_print.load(Ordering::Relaxed)) >= 1_000_000_000 {
        last_print.store(now, Ordering::Relaxed);
        eprintln!("bridge: refused {} sample #{count} from the network: {what}", s.name());
    }
}

/// The import of one service: runs in Zenoh's receiving task (a callback), so an
/// arriving sample is checked and published into iceoryx2 without another thread's
/// wake-up. Its ports are the thread-safe variant ([`SvcThreadsafe`]), behind the
/// callback's mutex.
struct Importer<T: Wire> {
    s: Service,
    ctx: Ctx,
    _ipc: Ipc<SvcThreadsafe>,
    publisher: Publisher<SvcThreadsafe, T, ()>,
    notifier: Option<Notifier<SvcThreadsafe>>,
    owner: Owner,
    last_print: AtomicU64,
}

impl<T: Wire> Importer<T> {
    fn new(s: Service, ctx: Ctx) -> Result<Self, BridgeError> {
        let ipc = Ipc::new_threadsafe(&ctx.prefix, &format!("bridge-in-{}", s.name()))?;
        let publisher = ipc.publisher::<T>(&s.key(&ctx.prefix))?;
        let notifier = s.event(&ctx.prefix).map(|e| ipc.notifier(&e)).transpose()?;
        Ok(Importer { s, ctx, _ipc: ipc, publisher, notifier, owner: Owner::default(), last_print: AtomicU64::new(0) })
    }

    fn refused(&self, n: &AtomicU64, what: std::fmt::Arguments<'_>) {
        let c = n.fetch_add(1, Ordering::Relaxed) + 1;
        log_refusal(self.s, self.ctx.stats.inn(self.s).refused().max(c), &self.last_print, what);
    }

    /// Check one arriving payload and publish it, or count and log its refusal.
    fn accept(&mut self, bytes: &[u8]) {
        let now = now_ns();
        let s = self.s;
        let flow = self.ctx.stats.inn(s);
        flow.received.fetch_add(1, Ordering::Relaxed);
        let Some(t) = from_bytes::<T>(bytes) else {
            let what = format_args!("{} bytes, a {} sample has {}", bytes.len(), s.name(), s.sample_size());
            return self.refused(&flow.refused_size, what);
        };
        if let Err(r) = t.header().check(T::KIND, &self.ctx.expect) {
            return self.refused(&flow.refused_header[r.code()], format_args!("{r}"));
        }
        if s.has_one_sender()
            && let Err(o) = self.owner.admit(t.header().sender_id, now)
        {
            let sender = t.header().sender_id;
            return self.refused(
                &flow.refused_not_owner,
                format_args!("sender {sender:016x} while sender {o:016x} owns the stream"),
            );
        }
        // Noted before it is published: the command answering a state can leave this
        // machine before this task runs again.
        note_import(s, &t, now, &self.ctx);
        if publish_in_place(&self.publisher, |p: &mut T| *p = t).is_err() {
            flow.send_errors.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if let Some(n) = &self.notifier {
            let _ = n.notify();
        }
        flow.forwarded.fetch_add(1, Ordering::Relaxed);
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use contract::wire::{Header, kind};

    const EXPECT: Expect = Expect { model_hash: 0x5eed, n_joints: 3 };

    fn importer<T: Wire>(s: Service, tag: &str) -> Importer<T> {
        let prefix = Prefix::new(&format!("brimp{tag}{}", std::process::id())).unwrap();
        let ctx = Ctx {
            prefix,
            expect: EXPECT,
            stats: Arc::new(Stats::default()),
            stop: Arc::new(AtomicBool::new(false)),
            exports_state: false,
        };
        Importer::new(s, ctx).expect("the import's ports")
    }

    fn telemetry(sender: u64, seq: u64) -> TelemetrySample {
        let mut t = TelemetrySample { header: Header::new(kind::TELEMETRY, &EXPECT, sender), ..Default::default() };
        t.header.sequence = seq;
        t
    }

    #[test]
    fn telemetry_from_a_second_sender_is_refused_while_the_first_lives() {
        let mut imp = importer::<TelemetrySample>(Service::Telemetry, "tel");
        for seq in 1..=5 {
            imp.accept(bytes_of(&telemetry(0xA, seq)));
            imp.accept(bytes_of(&telemetry(0xB, seq)));
        }
        let flow = imp.ctx.stats.inn(Service::Telemetry);
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        assert_eq!(get(&flow.forwarded), 5, "only the first controller's telemetry reaches this machine");
        assert_eq!(get(&flow.refused_not_owner), 5);
    }

    #[test]
    fn operator_requests_come_from_any_sender() {
        let mut imp = importer::<OperatorSample>(Service::Operator, "op");
        for sender in [0xA, 0xB, 0xC] {
            let o = OperatorSample { header: Header::new(kind::OPERATOR, &EXPECT, sender), ..Default::default() };
            imp.accept(bytes_of(&o));
        }
        let flow = imp.ctx.stats.inn(Service::Operator);
        assert_eq!(flow.forwarded.load(Ordering::Relaxed), 3);
    }
}
