//! The live server's front door: one relay per WebSocket client between that client
//! and the SDK's server (which listens on a loopback port of its own). The relay reads
//! the SDK's messages for its client at once and keeps at most [`BACKLOG`] message-data
//! frames (the samples) waiting for a client that reads slowly: when full it drops the
//! oldest waiting sample and counts it. Every other frame (the HTTP upgrade, channel
//! advertisements, status, the protocol's control frames) passes unchanged and is never
//! dropped; a client whose queue of those grows past [`CONTROL_BYTES`] is closed.
//!
//! So the SDK's own per-client outbox (which drops its oldest without counting) stays
//! empty, and the monitor knows per client exactly how many samples it was offered,
//! wrote, dropped and still held at the end ([`ClientCount`]). Bytes pass unchanged;
//! only whole server-to-client frames of Foxglove's `MessageData` (binary, opcode 1)
//! are ever left out, which the protocol allows (a live view is lossy).

use std::collections::VecDeque;
use std::io::{self, BufReader, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// Samples (message-data frames) a relay holds for its client before it drops the
/// oldest: about 1 MB at this project's message sizes.
pub const BACKLOG: usize = 1024;
/// Bytes of samples a relay holds for its client before it drops the oldest, whatever
/// their number (a bound on memory for large messages).
pub const SAMPLE_BYTES: usize = 8 << 20;
/// Bytes of other frames a relay holds for its client before it closes that client.
pub const CONTROL_BYTES: usize = 8 << 20;
/// The largest frame a relay accepts from the SDK (bytes).
const MAX_FRAME: u64 = 64 << 20;
/// The longest HTTP upgrade response a relay accepts (bytes).
const MAX_HEADER: usize = 64 << 10;

/// One client's counts, from its relay.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ClientCount {
    /// The client's address.
    pub peer: Option<SocketAddr>,
    /// Samples the SDK sent for this client.
    pub offered: u64,
    /// Samples written to the client's socket.
    pub written: u64,
    /// Samples dropped because [`BACKLOG`] were waiting (the oldest first).
    pub dropped: u64,
    /// Samples still waiting when the client left or the run ended.
    pub unsent: u64,
    /// Whether the relay closed the client (its control frames exceeded [`CONTROL_BYTES`]).
    pub closed_for_backlog: bool,
}

/// One frame of the SDK's stream to a client.
struct Frame {
    bytes: Vec<u8>,
    /// A Foxglove `MessageData` frame: may be dropped.
    sample: bool,
}

/// What waits for one client, and its counts.
#[derive(Default)]
struct Queue {
    frames: VecDeque<Frame>,
    samples: usize,
    sample_bytes: usize,
    control_bytes: usize,
    /// The SDK's side ended (or the relay was stopped).
    done: bool,
    count: ClientCount,
}

#[derive(Default)]
struct Shared {
    q: Mutex<Queue>,
    ready: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Queue> {
        self.q.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Queue {
    /// Queue `f`; a sample beyond [`BACKLOG`] (or [`SAMPLE_BYTES`]) drops the oldest
    /// waiting samples. False when the client must be closed (too many control bytes
    /// waiting).
    fn push(&mut self, f: Frame) -> bool {
        if f.sample {
            self.count.offered += 1;
            while self.samples > 0
                && (self.samples >= BACKLOG || self.sample_bytes + f.bytes.len() > SAMPLE_BYTES)
                && let Some(i) = self.frames.iter().position(|w| w.sample)
            {
                if let Some(old) = self.frames.remove(i) {
                    self.samples -= 1;
                    self.sample_bytes -= old.bytes.len();
                    self.count.dropped += 1;
                }
            }
            self.samples += 1;
            self.sample_bytes += f.bytes.len();
        } else {
            self.control_bytes += f.bytes.len();
            if self.control_bytes > CONTROL_BYTES {
                self.count.closed_for_backlog = true;
                return false;
            }
        }
        self.frames.push_back(f);
        true
    }

    fn pop(&mut self) -> Option<Frame> {
        let f = self.frames.pop_front()?;
        if f.sample {
            self.samples -= 1;
            self.sample_bytes -= f.bytes.len();
        } else {
            self.control_bytes -= f.bytes.len();
        }
        Some(f)
    }

    /// Give up on what waits: its samples are unsent; nothing more is queued.
    fn abandon(&mut self) {
        self.count.unsent += self.samples as u64;
        self.frames.clear();
        (self.samples, self.sample_bytes, self.control_bytes) = (0, 0, 0);
        self.done = true;
    }
}

/// The front door of the live server: accepts clients on the given address and relays
/// each to the SDK's server on `upstream`.
pub struct Relay {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
    links: Arc<Mutex<Links>>,
}

/// The clients: those connected, and the counts of those gone (in the order they
/// connected), and the clients refused because the SDK's server could not be reached.
#[derive(Default)]
struct Links {
    live: Vec<Link>,
    gone: Vec<(u64, ClientCount)>,
    next: u64,
    refused: u64,
}

/// One client's relay: its sockets (to shut them down), threads and queue.
struct Link {
    order: u64,
    sockets: Sockets,
    threads: Vec<JoinHandle<()>>,
    shared: Arc<Shared>,
}

/// The two sockets of a link: the client's and the SDK's.
struct Sockets {
    client: TcpStream,
    sdk: TcpStream,
}

impl Sockets {
    fn try_clone(&self) -> io::Result<Sockets> {
        Ok(Sockets { client: self.client.try_clone()?, sdk: self.sdk.try_clone()? })
    }

    fn shutdown(&self) {
        let _ = self.client.shutdown(Shutdown::Both);
        let _ = self.sdk.shutdown(Shutdown::Both);
    }
}

impl Relay {
    /// Listen on `addr` and relay every client to `upstream`.
    pub fn start(addr: (&str, u16), upstream: SocketAddr) -> io::Result<Relay> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let (stop, links) = (Arc::new(AtomicBool::new(false)), Arc::new(Mutex::new(Links::default())));
        let accept = {
            let (stop, links) = (Arc::clone(&stop), Arc::clone(&links));
            std::thread::Builder::new()
                .name("live-accept".into())
                .spawn(move || accept_loop(listener, upstream, &stop, &links))?
        };
        Ok(Relay { addr, stop, accept: Some(accept), links })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stop accepting; give the clients together up to 200 ms to take what waits for
    /// them, close them all, and return each client's counts (in the order they
    /// connected) and the clients refused because the SDK was unreachable.
    pub fn stop(mut self) -> (Vec<ClientCount>, u64) {
        self.halt();
        let mut links = std::mem::take(&mut *self.links.lock().unwrap_or_else(|p| p.into_inner()));
        for _ in 0..20 {
            if links.live.iter().all(|l| l.shared.lock().frames.is_empty()) {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for l in &links.live {
            l.sockets.shutdown();
        }
        let closed: Vec<(u64, ClientCount)> = links.live.drain(..).map(|l| (l.order, l.close())).collect();
        links.gone.extend(closed);
        links.gone.sort_by_key(|(order, _)| *order);
        (links.gone.into_iter().map(|(_, c)| c).collect(), links.refused)
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
    }
}

impl Drop for Relay {
    /// A relay dropped without [`Relay::stop`] (the monitor failed to start): stop
    /// accepting and close its clients.
    fn drop(&mut self) {
        self.halt();
        let links = std::mem::take(&mut *self.links.lock().unwrap_or_else(|p| p.into_inner()));
        for l in links.live {
            l.sockets.shutdown();
            let _ = l.close();
        }
    }
}

impl Link {
    /// Close (its sockets shut down: every thread of it ends), join, and count what
    /// still waits as unsent; its counts.
    fn close(self) -> ClientCount {
        self.sockets.shutdown();
        for t in self.threads {
            let _ = t.join();
        }
        let mut q = self.shared.lock();
        q.abandon();
        q.count.clone()
    }

    fn finished(&self) -> bool {
        self.threads.iter().all(JoinHandle::is_finished)
    }
}

fn accept_loop(listener: TcpListener, upstream: SocketAddr, stop: &AtomicBool, links: &Mutex<Links>) {
    while !stop.load(Ordering::Relaxed) {
        let accepted = listener.accept();
        let mut l = links.lock().unwrap_or_else(|p| p.into_inner());
        reap(&mut l);
        match accepted {
            Ok((client, peer)) => match open_link(client, peer, upstream, l.next) {
                Ok(link) => {
                    l.next += 1;
                    l.live.push(link);
                }
                Err(_) => l.refused += 1,
            },
            Err(_) => {
                drop(l);
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    }
}

/// Join the links whose client and SDK connection are gone; keep their counts.
fn reap(l: &mut Links) {
    let (gone, live): (Vec<Link>, Vec<Link>) = std::mem::take(&mut l.live).into_iter().partition(Link::finished);
    l.live = live;
    l.gone.extend(gone.into_iter().map(|k| (k.order, k.close())));
}

/// Connect `client` to the SDK's server and start its three threads: the client's
/// bytes up unchanged, the SDK's frames into the queue, the queue down to the client.
fn open_link(client: TcpStream, peer: SocketAddr, upstream: SocketAddr, order: u64) -> io::Result<Link> {
    client.set_nonblocking(false)?;
    let _ = client.set_nodelay(true);
    let sdk = TcpStream::connect_timeout(&upstream, Duration::from_secs(2))?;
    let _ = sdk.set_nodelay(true);
    let sockets = Sockets { client, sdk };
    let shared = Arc::new(Shared::default());
    shared.lock().count.peer = Some(peer);
    let spawn = |name: &str, f: Box<dyn FnOnce() + Send>| std::thread::Builder::new().name(name.into()).spawn(f);
    let (mut c_in, mut s_out) = (sockets.client.try_clone()?, sockets.sdk.try_clone()?);
    let up = spawn(
        "live-up",
        Box::new(move || {
            let _ = io::copy(&mut c_in, &mut s_out);
            let _ = s_out.shutdown(Shutdown::Write);
        }),
    )?;
    let (socks, sh) = (sockets.try_clone()?, Arc::clone(&shared));
    let read = spawn("live-read", Box::new(move || read_sdk(socks, &sh)))?;
    let (socks, sh) = (sockets.try_clone()?, Arc::clone(&shared));
    let write = spawn("live-write", Box::new(move || write_client(socks, &sh)))?;
    Ok(Link { order, sockets, threads: vec![up, read, write], shared })
}

/// Give up on a link: both sockets shut down (every thread of it ends), what waits is
/// unsent.
fn abort(s: &Sockets, shared: &Shared) {
    s.shutdown();
    shared.lock().abandon();
    shared.ready.notify_all();
}

/// The SDK's stream for one client: the upgrade response, then frame by frame, into
/// the queue. At its clean end the writer drains the queue; on anything else (a bad
/// frame, a client to close, a failed read) the link is given up.
fn read_sdk(s: Sockets, shared: &Shared) {
    let Ok(sdk) = s.sdk.try_clone() else { return abort(&s, shared) };
    let mut r = BufReader::with_capacity(64 << 10, sdk);
    let clean = match read_header(&mut r) {
        Ok(h) if h.starts_with(b"HTTP/1.1 101") => pump(&mut r, shared, Frame { bytes: h, sample: false }),
        Ok(h) => push(shared, Frame { bytes: h, sample: false }) && copy_raw(&mut r, shared),
        Err(_) => false,
    };
    if clean {
        shared.lock().done = true;
        shared.ready.notify_all();
    } else {
        abort(&s, shared);
    }
}

/// Queue `first`, then every frame until a clean end (true) or a failure (false).
fn pump(r: &mut impl Read, shared: &Shared, first: Frame) -> bool {
    let mut next = first;
    loop {
        if !push(shared, next) {
            return false;
        }
        match read_frame(r) {
            Ok(Some(f)) => next = f,
            Ok(None) => return true,
            Err(_) => return false,
        }
    }
}

/// An upgrade the SDK refused: its response's body passes unchanged, as it is.
fn copy_raw(r: &mut impl Read, shared: &Shared) -> bool {
    let mut buf = vec![0u8; 16 << 10];
    loop {
        match r.read(&mut buf) {
            Ok(0) => return true,
            Ok(n) if push(shared, Frame { bytes: buf[..n].to_vec(), sample: false }) => {}
            _ => return false,
        }
    }
}

fn push(shared: &Shared, f: Frame) -> bool {
    let ok = shared.lock().push(f);
    shared.ready.notify_one();
    ok
}

/// Write the queue to the client until the SDK's side is done and the queue empty
/// (then close the client), or the client's socket fails (then give the link up).
fn write_client(s: Sockets, shared: &Shared) {
    let Ok(mut client) = s.client.try_clone() else { return abort(&s, shared) };
    loop {
        let f = {
            let mut q = shared.lock();
            loop {
                if let Some(f) = q.pop() {
                    break f;
                }
                if q.done {
                    drop(q);
                    return s.shutdown();
                }
                q = shared.ready.wait(q).unwrap_or_else(|p| p.into_inner());
            }
        };
        if client.write_all(&f.bytes).is_err() {
            shared.lock().count.unsent += u64::from(f.sample);
            return abort(&s, shared);
        }
        if f.sample {
            shared.lock().count.written += 1;
        }
    }
}

/// The HTTP response to the client's upgrade request, up to and with its blank line.
fn read_header(r: &mut impl Read) -> io::Result<Vec<u8>> {
    let mut h = Vec::with_capacity(512);
    let mut b = [0u8; 1];
    while !h.ends_with(b"\r\n\r\n") {
        if h.len() >= MAX_HEADER {
            return Err(io::Error::other("an HTTP response longer than 64 KiB"));
        }
        r.read_exact(&mut b)?;
        h.push(b[0]);
    }
    Ok(h)
}

/// One WebSocket frame as it came (header and payload), and whether it is a whole
/// Foxglove `MessageData` (FIN, no reserved bits, binary, first payload byte 1). `None`
/// at a clean end.
fn read_frame(r: &mut impl Read) -> io::Result<Option<Frame>> {
    let mut h = [0u8; 2];
    match r.read_exact(&mut h) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    let (fin, rsv, opcode, masked) = (h[0] & 0x80 != 0, h[0] & 0x70, h[0] & 0x0f, h[1] & 0x80 != 0);
    let mut bytes = h.to_vec();
    let len = match h[1] & 0x7f {
        126 => u64::from(u16::from_be_bytes(read_n::<2>(r, &mut bytes)?)),
        127 => u64::from_be_bytes(read_n::<8>(r, &mut bytes)?),
        n => u64::from(n),
    };
    if len > MAX_FRAME {
        return Err(io::Error::other(format!("a frame of {len} bytes")));
    }
    let key = if masked { read_n::<4>(r, &mut bytes)? } else { [0; 4] };
    let start = bytes.len();
    bytes.resize(start + len as usize, 0);
    r.read_exact(&mut bytes[start..])?;
    let first = bytes.get(start).map(|b| b ^ key[0]);
    // Reserved bits set (a compressed frame, say) make it not a plain sample.
    Ok(Some(Frame { sample: fin && rsv == 0 && opcode == 2 && first == Some(1), bytes }))
}

fn read_n<const K: usize>(r: &mut impl Read, into: &mut Vec<u8>) -> io::Result<[u8; K]> {
    let mut b = [0u8; K];
    r.read_exact(&mut b)?;
    into.extend_from_slice(&b);
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(opcode: u8, fin: bool, payload: &[u8]) -> Vec<u8> {
        let mut f = vec![(if fin { 0x80 } else { 0 }) | opcode];
        match payload.len() {
            n if n < 126 => f.push(n as u8),
            n if n <= 0xffff => {
                f.push(126);
                f.extend_from_slice(&(n as u16).to_be_bytes());
            }
            n => {
                f.push(127);
                f.extend_from_slice(&(n as u64).to_be_bytes());
            }
        }
        f.extend_from_slice(payload);
        f
    }

    #[test]
    fn frames_are_read_whole_and_only_foxglove_message_data_may_be_dropped() {
        let big = vec![1u8; 70_000];
        let mid = vec![1u8; 300];
        let stream = [
            frame(2, true, &[1, 0, 0]),        // MessageData
            frame(1, true, b"{\"op\":\"x\"}"), // text: advertise, status
            frame(2, true, &[2, 9]),           // Time
            frame(2, false, &[1, 0]),          // the first part of a fragmented message
            frame(0, true, &[5]),              // its continuation
            frame(2, true, &mid),              // 16-bit length
            frame(2, true, &big),              // 64-bit length
        ]
        .concat();
        let mut r = &stream[..];
        let mut got = Vec::new();
        while let Some(f) = read_frame(&mut r).unwrap() {
            got.push((f.sample, f.bytes.len()));
        }
        let want = [(true, 5), (false, 12), (false, 4), (false, 4), (false, 3), (true, 304), (true, 70_010)];
        assert_eq!(got, want);
        assert!(read_frame(&mut &stream[..3]).is_err(), "a frame cut short is an error, not a clean end");
    }

    #[test]
    fn a_full_queue_drops_its_oldest_sample_and_counts_it_but_never_a_control_frame() {
        let mut q = Queue::default();
        let sample = |i: u32| Frame { bytes: i.to_le_bytes().to_vec(), sample: true };
        assert!(q.push(Frame { bytes: b"advertise".to_vec(), sample: false }));
        for i in 0..(BACKLOG as u32 + 10) {
            assert!(q.push(sample(i)));
        }
        assert_eq!((q.count.offered, q.count.dropped, q.samples), (BACKLOG as u64 + 10, 10, BACKLOG));
        assert_eq!(q.pop().unwrap().bytes, b"advertise", "the control frame is kept, first");
        assert_eq!(q.pop().unwrap().bytes, 10u32.to_le_bytes(), "samples 0..10 were dropped, the oldest first");
        let huge = Frame { bytes: vec![0; CONTROL_BYTES + 1], sample: false };
        assert!(!q.push(huge), "too many control bytes waiting: the client is closed");
        assert!(q.count.closed_for_backlog);
    }

    /// A stand-in for the SDK's server: to each connection, the upgrade response, then
    /// `n` samples of 1 kB and a text frame, then it closes.
    fn fake_sdk(n: usize) -> SocketAddr {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || {
            for c in l.incoming() {
                let Ok(mut c) = c else { return };
                std::thread::spawn(move || {
                    let mut req = [0u8; 1];
                    let _ = c.read(&mut req); // the client's first byte: it is there
                    let _ = c.write_all(b"HTTP/1.1 101 Switching Protocols\r\n\r\n");
                    let mut p = vec![0u8; 1000];
                    p[0] = 1;
                    for _ in 0..n {
                        if c.write_all(&frame(2, true, &p)).is_err() {
                            return;
                        }
                    }
                    let _ = c.write_all(&frame(1, true, b"{}"));
                });
            }
        });
        addr
    }

    #[test]
    fn every_client_is_counted_a_reader_gets_whole_frames_a_stalled_one_loses_its_oldest_one_that_left_is_reaped() {
        let n = 20_000; // 20 MB: more than the kernel's socket buffers take for the stalled client
        let relay = Relay::start(("127.0.0.1", 0), fake_sdk(n)).unwrap();
        let connect = || {
            let mut c = TcpStream::connect(relay.addr()).unwrap();
            c.write_all(b"G").unwrap();
            c
        };
        // A reader takes everything until the stand-in closes (the stand-in writes faster
        // than any client reads, so even a reader may lose its oldest).
        let mut reader = connect();
        let mut got = Vec::new();
        reader.read_to_end(&mut got).unwrap();
        assert!(got.starts_with(b"HTTP/1.1 101 Switching Protocols\r\n\r\n"));
        let mut rest = &got[36..];
        let (mut samples, mut last) = (0u64, None);
        while let Some(f) = read_frame(&mut rest).unwrap() {
            samples += u64::from(f.sample);
            assert!(f.bytes.len() == 1004 || !f.sample, "whole frames, unchanged");
            last = Some(f.bytes);
        }
        assert_eq!(last.as_deref(), Some(&frame(1, true, b"{}")[..]), "the control frame is never dropped");
        // One that leaves at once, and one that never reads.
        drop(connect());
        let t0 = std::time::Instant::now();
        while relay.links.lock().unwrap().gone.len() < 2 {
            assert!(t0.elapsed() < Duration::from_secs(10), "the links of the clients gone are reaped");
            std::thread::sleep(Duration::from_millis(10));
        }
        let stalled = connect();
        std::thread::sleep(Duration::from_millis(500));
        let (counts, refused) = relay.stop();
        drop(stalled);
        assert_eq!((counts.len(), refused), (3, 0), "{counts:?}");
        for c in &counts {
            assert_eq!(c.offered, c.written + c.dropped + c.unsent, "{c:?}");
        }
        assert_eq!((counts[0].offered, counts[0].written, counts[0].unsent), (n as u64, samples, 0), "{:?}", counts[0]);
        assert!(counts[2].dropped > 0 && counts[2].unsent <= BACKLOG as u64 + 1, "{:?}", counts[2]);
    }
}
