//! `run.mcap` and the live Foxglove view, with the official Foxglove SDK (`foxglove`
//! 0.30): the same channels written to the file and served over the Foxglove WebSocket
//! protocol (`--foxglove [ADDR]`). `docs/foxglove.md` lists the channels and schemas.
//!
//! Off the drain path: [`McapSink`] only copies each accepted sample into a bounded
//! queue ([`QUEUE_EVENTS`]); a thread of its own encodes, stamps and writes. A sample
//! that finds the queue full is dropped from the recording and counted (the report
//! then says so); the drain never waits for the file or a client.
//!
//! - [`clock`]: CLOCK_MONOTONIC publish times to wall-clock log times.
//! - [`messages`]: the JSON channels and their schemas.
//! - [`frames`]: FK of every link as `FrameTransforms`, the URDF.
//! - [`scene`]: the arm line and the contact-force arrow.
//! - [`writer`]: the recorder of the thread.
//! - [`live`]: which samples the live server gets (`--foxglove-hz`, 100 Hz per stream).
//! - [`relay`]: the live server's front door, which bounds and counts per client what
//!   a slow client is not sent.

pub mod clock;
pub mod frames;
pub mod from_csv;
pub mod live;
pub mod messages;
pub mod relay;
pub mod scene;
pub mod writer;

use crate::sinks::Sink;
pub use clock::ClockMap;
use contract::wire::{CommandSample, OperatorSample, StateSample, TelemetrySample};
/// The Foxglove SDK this module writes with (its message types decode what it wrote).
pub use foxglove;
use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{RawChannel, WebSocketServerHandle};
use rtsys::clock::now_ns;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;
pub use writer::{Event, Recorder, Setup};

/// The recording's file name in the run folder.
pub const FILE_NAME: &str = "run.mcap";
/// Default address of the live server (`--foxglove` without a value).
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";
/// Samples the queue to the recorder holds (about 3.4 MB; 1.3 s of a 1 kHz run).
pub const QUEUE_EVENTS: usize = 4096;
/// Messages the SDK's server keeps per client (its outbox, between it and the client's
/// [`relay`], which reads it at once; the relay's own bound is [`relay::BACKLOG`]).
pub const LIVE_BACKLOG: usize = 1024;

enum Msg {
    Event(Box<Event>),
    Close,
}

/// What the recorder thread did, at its end.
#[derive(Clone, Debug, Default)]
pub struct Summary {
    /// Samples handled.
    pub events: u64,
    /// Time spent encoding and writing them (ns, the thread's wall clock).
    pub busy_ns: u64,
    /// Messages written per topic.
    pub counts: std::collections::BTreeMap<&'static str, u64>,
    /// Samples the live server got, and those kept from it ([`live::Decimator`]).
    pub live_passed: u64,
    /// See `live_passed`.
    pub live_skipped: u64,
    /// The live view's rate per stream (Hz).
    pub live_hz: f64,
    /// Per live client, what its relay was offered, wrote and dropped.
    pub live_clients: Vec<relay::ClientCount>,
    /// Live clients refused because the SDK's server could not be reached.
    pub live_refused: u64,
}

/// The live view: its own recorder (a context without a file), its server behind the
/// relay, its share.
struct Live {
    rec: Recorder,
    server: WebSocketServerHandle,
    relay: relay::Relay,
    share: live::Decimator,
}

/// The sink of the monitor that feeds the recorder thread.
pub struct McapSink {
    label: PathBuf,
    tx: Option<SyncSender<Msg>>,
    thread: Option<JoinHandle<Result<Summary, String>>>,
    error: Arc<Mutex<Option<String>>>,
    dropped: u64,
}

/// Split `host:port` (`[v6]:port` too).
pub fn parse_addr(addr: &str) -> Result<(String, u16), String> {
    let (host, port) = addr.rsplit_once(':').ok_or_else(|| format!("`{addr}` is not HOST:PORT"))?;
    let port: u16 = port.parse().map_err(|e| format!("port `{port}` of `{addr}`: {e}"))?;
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(format!("`{addr}` has no host"));
    }
    Ok((host.to_string(), port))
}

/// Sends the robot description to a client that subscribes to it (it was published
/// once, at the start, before that client connected).
struct LateJoiner(Option<(Arc<RawChannel>, Arc<Vec<u8>>)>);

impl ServerListener for LateJoiner {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        if let Some((ch, d)) = &self.0
            && channel.topic() == messages::TOPIC_ROBOT_DESCRIPTION
        {
            ch.log_to_sink(d, client.sink_id());
        }
    }
}

/// The SDK's server on a loopback port of its own, and the relay on `addr` in front.
fn start_server(rec: &Recorder, addr: &str) -> Result<(WebSocketServerHandle, relay::Relay), String> {
    let (host, port) = parse_addr(addr)?;
    let server = foxglove::WebSocketServer::new()
        .context(rec.context())
        .name("rtbot monitor")
        .bind("127.0.0.1", 0)
        .message_backlog_size(LIVE_BACKLOG)
        .listener(Arc::new(LateJoiner(rec.description())))
        .start_blocking()
        .map_err(|e| format!("cannot start the Foxglove server: {e}"))?;
    let upstream = std::net::SocketAddr::from(([127, 0, 0, 1], server.port()));
    match relay::Relay::start((host.as_str(), port), upstream) {
        Ok(r) => Ok((server, r)),
        Err(e) => {
            server.stop().wait_blocking();
            Err(format!("cannot serve Foxglove on {addr}: {e}"))
        }
    }
}

impl McapSink {
    /// Start the recorder: `file` (a new file, none for a live-only view) and, with
    /// `live`, the WebSocket server on that address with its rate per stream (Hz).
    pub fn start(file: Option<&Path>, live: Option<(&str, f64)>, setup: Setup) -> Result<McapSink, String> {
        let view = match live {
            Some((a, hz)) => {
                live::check_rate(hz)?;
                let rec = Recorder::open(None, setup.clone())?;
                let (server, relay) = start_server(&rec, a)?;
                Some(Live { rec, server, relay, share: live::Decimator::new(hz) })
            }
            None => None,
        };
        let rec = file.map(|f| Recorder::open(Some(f), setup)).transpose()?;
        let (tx, rx) = sync_channel::<Msg>(QUEUE_EVENTS);
        let error = Arc::new(Mutex::new(None));
        let err = error.clone();
        let thread = std::thread::Builder::new()
            .name("mcap".into())
            .spawn(move || record(rx, rec, view, err))
            .map_err(|e| format!("cannot start the recorder thread: {e}"))?;
        let label = match (file, live) {
            (Some(p), _) => p.to_path_buf(),
            (None, Some((a, _))) => PathBuf::from(format!("ws://{a}")),
            (None, None) => PathBuf::from("(nothing)"),
        };
        Ok(McapSink { label, tx: Some(tx), thread: Some(thread), error, dropped: 0 })
    }

    /// Samples dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    fn send(&mut self, ev: Event) -> io::Result<()> {
        let Some(tx) = &self.tx else { return Ok(()) };
        match tx.try_send(Msg::Event(Box::new(ev))) {
            Ok(()) => Ok(()),
            Err(TrySendError::Full(_)) => {
                self.dropped += 1;
                Ok(())
            }
            Err(TrySendError::Disconnected(_)) => Err(io::Error::other("its recorder thread stopped")),
        }
    }

    fn finish(&mut self) -> Result<Summary, String> {
        if let Some(tx) = self.tx.take() {
            let _ = tx.send(Msg::Close);
        }
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| "its recorder thread panicked".to_string())?,
            None => Ok(Summary::default()),
        }
    }
}

/// The recorder thread: handle events (the file every one, the live view its share),
/// flush the file every [`writer::FLUSH_NS`], close.
fn record(
    rx: std::sync::mpsc::Receiver<Msg>,
    mut rec: Option<Recorder>,
    mut live: Option<Live>,
    error: Arc<Mutex<Option<String>>>,
) -> Result<Summary, String> {
    let mut sum = Summary::default();
    let mut next_flush = now_ns() + writer::FLUSH_NS;
    loop {
        let wait = Duration::from_nanos(next_flush.saturating_sub(now_ns()));
        match rx.recv_timeout(wait) {
            Ok(Msg::Event(ev)) => {
                let t0 = now_ns();
                if let Some(r) = &mut rec {
                    r.handle(&ev);
                }
                if let Some(l) = &mut live
                    && l.share.pass(&ev)
                {
                    l.rec.handle(&ev);
                }
                sum.busy_ns += now_ns() - t0;
                sum.events += 1;
            }
            Ok(Msg::Close) | Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => {}
        }
        if now_ns() >= next_flush {
            if let Some(r) = &mut rec
                && let Err(e) = r.flush()
            {
                *error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                r.drop_file();
            }
            next_flush = now_ns() + writer::FLUSH_NS;
        }
    }
    if let Some(l) = live {
        l.server.stop().wait_blocking();
        (sum.live_clients, sum.live_refused) = l.relay.stop();
        (sum.live_passed, sum.live_skipped, sum.live_hz) = (l.share.passed, l.share.skipped, l.share.rate_hz());
    }
    if let Some(r) = rec {
        sum.counts = r.counts.clone();
        r.close()?;
    }
    Ok(sum)
}

impl Sink for McapSink {
    fn path(&self) -> &Path {
        &self.label
    }
    fn telemetry(&mut self, s: &TelemetrySample) -> io::Result<()> {
        self.send(Event::Telemetry(*s))
    }
    fn state(&mut self, s: &StateSample, _t0_ns: u64) -> io::Result<()> {
        self.send(Event::State(*s))
    }
    fn command(&mut self, s: &CommandSample) -> io::Result<()> {
        self.send(Event::Command(*s))
    }
    fn operator(&mut self, s: &OperatorSample, who: &str, valid: bool) -> io::Result<()> {
        self.send(Event::Operator(*s, who.to_string(), valid))
    }
    fn flush(&mut self) -> io::Result<()> {
        match self.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(e) => Err(io::Error::other(e)),
            None => Ok(()),
        }
    }
    fn close(mut self: Box<Self>) -> io::Result<()> {
        let sum = self.finish().map_err(io::Error::other)?;
        let per = if sum.events > 0 { sum.busy_ns as f64 / sum.events as f64 * 1e-3 } else { 0.0 };
        // A live-only sink (`--no-mcap --foxglove`) has no file to speak of.
        if let Ok(meta) = std::fs::metadata(&self.label) {
            println!(
                "monitor: {}: {} samples recorded, {} messages, {:.1} MB, {per:.1} us per sample in its writer thread",
                self.label.display(),
                sum.events,
                sum.counts.values().sum::<u64>(),
                meta.len() as f64 / 1e6
            );
        }
        if sum.live_passed + sum.live_skipped > 0 {
            println!(
                "monitor: the live view got {} of {} samples (at most {} Hz per stream, and every event)",
                sum.live_passed,
                sum.live_passed + sum.live_skipped,
                sum.live_hz
            );
        }
        print_clients(&sum);
        if self.dropped > 0 {
            return Err(io::Error::other(format!(
                "{} samples found its queue ({QUEUE_EVENTS}) full and are not in it",
                self.dropped
            )));
        }
        Ok(())
    }
}

/// One line per live client: what its relay was offered, wrote and dropped.
fn print_clients(sum: &Summary) {
    for c in &sum.live_clients {
        let peer = c.peer.map_or_else(|| "?".to_string(), |p| p.to_string());
        println!(
            "monitor: live client {peer}: {} messages offered, {} written, {} dropped (its backlog of {} full, the oldest first), {} unsent at its end{}",
            c.offered,
            c.written,
            c.dropped,
            relay::BACKLOG,
            c.unsent,
            if c.closed_for_backlog { "; closed: its control messages exceeded 8 MiB" } else { "" }
        );
    }
    if sum.live_refused > 0 {
        println!("monitor: {} live clients refused: the SDK's server could not be reached", sum.live_refused);
    }
}

impl Drop for McapSink {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
