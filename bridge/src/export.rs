//! The exports (iceoryx2 to Zenoh) of a running bridge.
//!
//! - **Commands and states** (each sample followed by its event, `command-ready`,
//!   `state-ready`): a task on Zenoh's transmit runtime, woken by the readiness of the
//!   iceoryx2 listener's file descriptor (tokio's `AsyncFd`). The put then wakes no other
//!   thread: Zenoh's transmit task runs on the same worker as soon as the export's task
//!   yields, which it does after every put, and on one worker (the default of a remote
//!   arm's bridges) so do QUIC's drivers ([`crate::runtime`]). A task never waits in a
//!   put: both streams go with congestion control *drop*, and Zenoh drops at once rather
//!   than wait for a free batch (`wait_before_drop` 0, [`crate::netconf`]): that batch
//!   could only come back from the transmit task this worker is running.
//! - **Commands and states for observers only** (a bridge of the whole loop,
//!   `Options::observers_only`: they wait for room in a queue, congestion control
//!   *block*, which must not happen inside Zenoh's runtime): a thread woken by the event.
//! - **Telemetry and operator requests** (no event; telemetry may wait for room in a
//!   queue, congestion control *block*): a thread of their own, polled every millisecond.
//!
//! Each sample's bytes are put unchanged on the Zenoh key of the service's name.

use crate::bridge::{BridgeError, Ctx};
use crate::services::{Service, Wire, bytes_of, from_bytes};
use crate::stats::Stats;
use contract::ports::{Ipc, SvcThreadsafe, drain, take_events, wait_event};
use contract::wire::CommandSample;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::FileDescriptorBased;
use rtsys::clock::now_ns;
use std::os::fd::{AsRawFd, RawFd};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;
use tokio::io::Interest;
use tokio::io::unix::AsyncFd;
use zenoh::Wait;

/// How often a waiting export looks at the stop flag (and drains, should an edge of the
/// listener's readiness have been missed).
const CHECK_EVERY: Duration = Duration::from_millis(10);

/// The export of one service: its iceoryx2 subscriber and its Zenoh publisher.
pub(crate) struct Export<T: Wire> {
    s: Service,
    ctx: Ctx,
    ipc: Ipc<SvcThreadsafe>,
    sub: Subscriber<SvcThreadsafe, T, ()>,
    publisher: zenoh::pubsub::Publisher<'static>,
    /// How often a waiting task looks at the stop flag and drains ([`CHECK_EVERY`]).
    check_every: Duration,
    /// Times the export woke (an event, or its check interval).
    wakes: Arc<AtomicU64>,
}

/// A raw descriptor for `AsyncFd`; it stays owned by the listener it came from.
struct ListenerFd(RawFd);

impl AsRawFd for ListenerFd {
    fn as_raw_fd(&self) -> RawFd {
        self.0
    }
}

/// A listener and its registration with the runtime's reactor. Fields drop in order:
/// the registration before the descriptor is closed.
struct Woken {
    fd: AsyncFd<ListenerFd>,
    listener: Listener<SvcThreadsafe>,
}

impl<T: Wire> Export<T> {
    pub(crate) fn new(s: Service, ctx: Ctx, publisher: zenoh::pubsub::Publisher<'static>) -> Result<Self, BridgeError> {
        let ipc = Ipc::new_threadsafe(&ctx.prefix, &format!("bridge-out-{}", s.name()))?;
        let sub = ipc.subscriber::<T>(&s.key(&ctx.prefix), 1024)?;
        Ok(Export { s, ctx, ipc, sub, publisher, check_every: CHECK_EVERY, wakes: Arc::default() })
    }

    /// The exported service.
    pub(crate) fn service(&self) -> Service {
        self.s
    }

    /// Put one sample on Zenoh, counted: `forwarded` when Zenoh took it (its congestion
    /// control may still drop it on the way; the receiver counts those as gaps).
    fn forward(&self, t: &T) {
        let flow = self.ctx.stats.out(self.s);
        flow.received.fetch_add(1, Ordering::Relaxed);
        if self.publisher.put(bytes_of(t).to_vec()).wait().is_err() {
            flow.send_errors.fetch_add(1, Ordering::Relaxed);
            return;
        }
        flow.forwarded.fetch_add(1, Ordering::Relaxed);
        if self.s == Service::Command
            && let Some(c) = from_bytes::<CommandSample>(bytes_of(t))
            && let Some(arrived) = self.ctx.stats.arrival_of(c.answers_state_sequence)
        {
            Stats::record(&self.ctx.stats.controller_turnaround, now_ns().saturating_sub(arrived));
        }
    }

    /// Put every pending sample on Zenoh (a thread's export).
    fn forward_pending(&self) {
        drain(&self.sub, |t: &T| self.forward(t));
    }

    /// Put every pending sample on Zenoh, yielding after each so that Zenoh's transmit
    /// task, on this worker, sends it and frees its batch (a task's export).
    async fn forward_pending_yielding(&self) {
        loop {
            let t = match self.sub.receive() {
                Ok(Some(sample)) => *sample.payload(),
                _ => return,
            };
            self.forward(&t);
            tokio::task::yield_now().await;
        }
    }

    /// On a thread of its own until the bridge stops: woken by `event` (or every
    /// [`CHECK_EVERY`]) when the service has one and its puts may wait for room, else
    /// polling every millisecond.
    pub(crate) fn run_on_thread(self, event: Option<&str>) -> Result<(), BridgeError> {
        let listener = event.map(|e| self.ipc.listener(e)).transpose()?;
        while !self.ctx.stop.load(Ordering::Relaxed) {
            match &listener {
                Some(l) => {
                    wait_event(l, self.check_every);
                }
                None => std::thread::sleep(Duration::from_millis(1)),
            }
            self.wakes.fetch_add(1, Ordering::Relaxed);
            self.forward_pending();
        }
        Ok(())
    }

    /// A service with an event: a task on Zenoh's transmit runtime, woken by the event.
    pub(crate) fn spawn_evented(self, event: &str) -> Result<tokio::task::JoinHandle<()>, BridgeError> {
        let listener = self.ipc.listener(event)?;
        let rt: &tokio::runtime::Handle = &zenoh_runtime::ZRuntime::TX;
        let _in_runtime = rt.enter();
        // SAFETY: the descriptor is the listener's, open for as long as the listener
        // lives; `Woken` drops the registration before the listener, and only the
        // listener itself reads it or closes it.
        let fd = unsafe {
            let raw = listener.file_descriptor().native_handle();
            AsyncFd::register_with_interest(ListenerFd(raw), Interest::READABLE)
        }
        .map_err(|e| BridgeError::Zenoh {
            what: format!("registering the {event} listener with Zenoh's runtime"),
            message: e.to_string(),
        })?;
        Ok(rt.spawn(self.run_evented(Woken { fd, listener })))
    }

    async fn run_evented(self, w: Woken) {
        while !self.ctx.stop.load(Ordering::Relaxed) {
            // The readiness is cleared before the events are taken and the samples
            // drained: an event notified after that sets it again.
            match tokio::time::timeout(self.check_every, w.fd.readable()).await {
                Ok(Ok(mut ready)) => ready.clear_ready(),
                Ok(Err(e)) => {
                    eprintln!("bridge: the {} export stopped: its listener failed: {e}", self.s.name());
                    return;
                }
                Err(_) => {}
            }
            self.wakes.fetch_add(1, Ordering::Relaxed);
            take_events(&w.listener);
            self.forward_pending_yielding().await;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use contract::names::Prefix;
    use contract::ports::publish_in_place;
    use contract::wire::{Expect, Header, StateSample, kind};
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    use std::sync::mpsc;

    const EXPECT: Expect = Expect { model_hash: 0x5eed, n_joints: 3 };

    /// A Zenoh session that talks to nobody: no endpoint, no scouting. Its own
    /// subscribers still receive its puts.
    fn lonely_session() -> zenoh::Session {
        let mut c = zenoh::Config::default();
        for (k, v) in [("mode", r#""peer""#), ("listen/endpoints", "[]"), ("scouting/multicast/enabled", "false")] {
            c.insert_json5(k, v).expect("a valid Zenoh setting");
        }
        zenoh::open(c).wait().expect("a local Zenoh session")
    }

    fn state(seq: u64) -> StateSample {
        let mut s = StateSample { header: Header::new(kind::STATE, &EXPECT, 0xA), ..Default::default() };
        s.header.sequence = seq;
        s
    }

    /// How the export runs, to wait for its end.
    enum Ended {
        Task(tokio::task::JoinHandle<()>),
        Thread(std::thread::JoinHandle<()>),
    }

    impl Ended {
        fn within(&self, d: Duration) -> bool {
            let until = std::time::Instant::now() + d;
            loop {
                let done = match self {
                    Ended::Task(t) => t.is_finished(),
                    Ended::Thread(t) => t.is_finished(),
                };
                if done || std::time::Instant::now() > until {
                    return done;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
    }

    struct Rig {
        prefix: Prefix,
        session: zenoh::Session,
        arrived: mpsc::Receiver<Vec<u8>>,
        stop: Arc<AtomicBool>,
        stats: Arc<Stats>,
        ended: Ended,
        wakes: Arc<AtomicU64>,
        ipc: Ipc,
        _sub: zenoh::pubsub::Subscriber<()>,
    }

    /// A state export, woken by its event or every `check_every`, putting to a Zenoh
    /// subscriber of the same session: a task on Zenoh's runtime, or with `thread` a
    /// thread of its own ([`Export::run_on_thread`]).
    fn rig(tag: &str, check_every: Duration, thread: bool) -> Rig {
        let prefix = Prefix::new(&format!("brexp{tag}{}", std::process::id())).unwrap();
        let session = lonely_session();
        let key = Service::State.key(&prefix);
        let (tx, arrived) = mpsc::channel::<Vec<u8>>();
        let _sub = session
            .declare_subscriber(&key)
            .callback(move |s| {
                let _ = tx.send(s.payload().to_bytes().to_vec());
            })
            .wait()
            .unwrap();
        let publisher = session.declare_publisher(key.clone()).wait().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(Stats::default());
        let ctx = Ctx {
            prefix: prefix.clone(),
            expect: EXPECT,
            stats: stats.clone(),
            stop: stop.clone(),
            exports_state: false,
        };
        let export = Export::<StateSample> { check_every, ..Export::new(Service::State, ctx, publisher).unwrap() };
        let event = prefix.state_event();
        let wakes = export.wakes.clone();
        let ended = if thread {
            Ended::Thread(std::thread::spawn(move || export.run_on_thread(Some(&event)).unwrap()))
        } else {
            Ended::Task(export.spawn_evented(&event).unwrap())
        };
        let ipc = Ipc::new(&prefix, "test-hardware").unwrap();
        Rig { prefix, session, arrived, stop, stats, ended, wakes, ipc, _sub }
    }

    impl Rig {
        fn publish(&self, p: &iceoryx2::port::publisher::Publisher<contract::ports::Svc, StateSample, ()>, seq: u64) {
            publish_in_place(p, |s: &mut StateSample| *s = state(seq)).unwrap();
        }

        fn expect_arrival(&self, seq: u64) {
            let got = self
                .arrived
                .recv_timeout(Duration::from_secs(2))
                .unwrap_or_else(|_| panic!("state {seq} never reached Zenoh"));
            assert_eq!(got.len(), Service::State.sample_size());
            assert_eq!(from_bytes::<StateSample>(&got), Some(state(seq)), "state {seq} changed on its way");
        }

        fn expect_end(self, forwarded: u64) {
            assert!(self.ended.within(Duration::from_secs(2)), "the export ended");
            // Counted after the put (a local subscriber gets the sample inside the put).
            assert_eq!(self.stats.out(Service::State).forwarded.load(Ordering::Relaxed), forwarded);
            let _ = self.session.close().wait();
        }
    }

    /// Woken by the event alone (the periodic check an hour away): every state published
    /// into iceoryx2 reaches Zenoh in order, unchanged, and a stop is seen at the next event.
    #[test]
    fn an_evented_export_is_woken_by_each_event_and_puts_every_sample() {
        woken_by_each_event(rig("ev", Duration::from_secs(3600), false));
    }

    /// The same for the thread of an export whose puts may wait (observers only).
    #[test]
    fn a_woken_thread_export_is_woken_by_each_event_and_puts_every_sample() {
        woken_by_each_event(rig("th", Duration::from_secs(3600), true));
    }

    /// 50 states, each with its event, then a burst of 5 with one event: all arrive in
    /// order; the export woke about once per event (not a spin on a readiness never
    /// cleared), and it ends at the event after the stop.
    fn woken_by_each_event(r: Rig) {
        let p = r.ipc.publisher::<StateSample>(&Service::State.key(&r.prefix)).unwrap();
        let n = r.ipc.notifier(&r.prefix.state_event()).unwrap();
        for seq in 1..=50u64 {
            r.publish(&p, seq);
            n.notify().unwrap();
            r.expect_arrival(seq);
        }
        for seq in 51..=55u64 {
            r.publish(&p, seq);
        }
        n.notify().unwrap();
        for seq in 51..=55u64 {
            r.expect_arrival(seq);
        }
        let wakes = r.wakes.load(Ordering::Relaxed);
        assert!(wakes <= 60, "{wakes} wake-ups for 51 events: a spin");
        r.stop.store(true, Ordering::Relaxed);
        n.notify().unwrap();
        r.expect_end(55);
    }

    /// Without an event, the periodic drain still forwards a sample, and the task sees a
    /// stop within its check interval.
    #[test]
    fn an_evented_export_drains_without_an_event_and_stops_unwoken() {
        let r = rig("poll", CHECK_EVERY, false);
        let p = r.ipc.publisher::<StateSample>(&Service::State.key(&r.prefix)).unwrap();
        r.publish(&p, 7);
        r.expect_arrival(7);
        r.stop.store(true, Ordering::Relaxed);
        r.expect_end(1);
    }
}
