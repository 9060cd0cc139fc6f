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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

/// Samples (message-data frames) a relay holds for its client before it drops the
/// oldest: about 1 MB at this project's message sizes.
pub const BACKLOG: usize = 1024;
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
    /// Queue `f`; a sample beyond [`BACKLOG`] drops the oldest waiting sample. False
    /// when the client must be closed (too many control bytes waiting).
    fn push(&mut self, f: Frame) -> bool {
        if f.sample {
            self.count.offered += 1;
            if self.samples >= BACKLOG
                && let Some(i) = self.frames.iter().position(|w| w.sample)
            {
                self.frames.remove(i);
                self.samples -= 1;
                self.count.dropped += 1;
            }
            self.samples += 1;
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
        } else {
            self.control_bytes -= f.bytes.len();
        }
        Some(f)
    }
}

/// The front door of the live server: accepts clients on the given address and relays
/// each to the SDK's server on `upstream`.
pub struct Relay {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    accept: Option<JoinHandle<()>>,
    links: Arc<Mutex<Vec<Link>>>,
    /// Clients refused because the SDK's server could not be reached.
    refused: Arc<AtomicU64>,
}

/// One client's relay: its sockets (to shut them down at the end), threads and queue.
struct Link {
    sockets: [TcpStream; 2],
    threads: Vec<JoinHandle<()>>,
    shared: Arc<Shared>,
}

impl Relay {
    /// Listen on `addr` and relay every client to `upstream`.
    pub fn start(addr: (&str, u16), upstream: SocketAddr) -> io::Result<Relay> {
        let listener = TcpListener::bind(addr)?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let (stop, links, refused) = (Arc::new(AtomicBool::new(false)), Arc::default(), Arc::default());
        let accept = {
            let (stop, links, refused): (Arc<AtomicBool>, Arc<Mutex<Vec<Link>>>, Arc<AtomicU64>) =
                (Arc::clone(&stop), Arc::clone(&links), Arc::clone(&refused));
            std::thread::Builder::new()
                .name("live-accept".into())
                .spawn(move || accept_loop(listener, upstream, &stop, &links, &refused))?
        };
        Ok(Relay { addr, stop, accept: Some(accept), links, refused })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Stop accepting, close every client, and return each client's counts (in the
    /// order they connected) and the clients refused because the SDK was unreachable.
    pub fn stop(mut self) -> (Vec<ClientCount>, u64) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(a) = self.accept.take() {
            let _ = a.join();
        }
        let links = std::mem::take(&mut *self.links.lock().unwrap_or_else(|p| p.into_inner()));
        let counts = links.into_iter().map(Link::close).collect();
        (counts, self.refused.load(Ordering::Relaxed))
    }
}

impl Link {
    /// Give a reading client up to 200 ms to take what waits for it, then close it.
    fn close(self) -> ClientCount {
        for _ in 0..20 {
            if self.shared.lock().frames.is_empty() {
                break;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        for s in &self.sockets {
            let _ = s.shutdown(Shutdown::Both);
        }
        {
            let mut q = self.shared.lock();
            q.done = true;
            self.shared.ready.notify_all();
            drop(q);
        }
        for t in self.threads {
            let _ = t.join();
        }
        let mut q = self.shared.lock();
        q.count.unsent += q.samples as u64;
        q.count.clone()
    }
}

fn accept_loop(
    listener: TcpListener,
    upstream: SocketAddr,
    stop: &AtomicBool,
    links: &Mutex<Vec<Link>>,
    refused: &AtomicU64,
) {
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((client, peer)) => match open_link(client, peer, upstream) {
                Ok(l) => links.lock().unwrap_or_else(|p| p.into_inner()).push(l),
                Err(_) => {
                    refused.fetch_add(1, Ordering::Relaxed);
                }
            },
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(20)),
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    }
}

/// Connect `client` to the SDK's server and start its three threads: the client's
/// bytes up unchanged, the SDK's frames into the queue, the queue down to the client.
fn open_link(client: TcpStream, peer: SocketAddr, upstream: SocketAddr) -> io::Result<Link> {
    client.set_nonblocking(false)?;
    let _ = client.set_nodelay(true);
    let sdk = TcpStream::connect_timeout(&upstream, Duration::from_secs(2))?;
    let _ = sdk.set_nodelay(true);
    let shared = Arc::new(Shared::default());
    shared.lock().count.peer = Some(peer);
    let spawn = |name: &str, f: Box<dyn FnOnce() + Send>| std::thread::Builder::new().name(name.into()).spawn(f);
    let (mut c_in, mut s_out) = (client.try_clone()?, sdk.try_clone()?);
    let up = spawn(
        "live-up",
        Box::new(move || {
            let _ = io::copy(&mut c_in, &mut s_out);
            let _ = s_out.shutdown(Shutdown::Write);
        }),
    )?;
    let (s_in, sh) = (sdk.try_clone()?, Arc::clone(&shared));
    let read = spawn("live-read", Box::new(move || read_sdk(s_in, &sh)))?;
    let (c_out, sh) = (client.try_clone()?, Arc::clone(&shared));
    let write = spawn("live-write", Box::new(move || write_client(c_out, &sh)))?;
    Ok(Link { sockets: [client, sdk], threads: vec![up, read, write], shared })
}

/// The SDK's stream for one client: the upgrade response, then frame by frame, into
/// the queue, until it ends or the client must be closed.
fn read_sdk(sdk: TcpStream, shared: &Shared) {
    let mut r = BufReader::with_capacity(64 << 10, sdk);
    let mut next = match read_header(&mut r) {
        Ok(h) => Some(Frame { bytes: h, sample: false }),
        Err(_) => None,
    };
    while let Some(f) = next {
        let mut q = shared.lock();
        let ok = q.push(f);
        shared.ready.notify_one();
        if !ok {
            break;
        }
        drop(q);
        next = read_frame(&mut r).ok().flatten();
    }
    shared.lock().done = true;
    shared.ready.notify_all();
}

/// Write the queue to the client until the SDK's side is done and the queue empty, or
/// the client's socket fails.
fn write_client(mut client: TcpStream, shared: &Shared) {
    loop {
        let f = {
            let mut q = shared.lock();
            loop {
                if let Some(f) = q.pop() {
                    break f;
                }
                if q.done {
                    let _ = client.shutdown(Shutdown::Both);
                    return;
                }
                q = shared.ready.wait(q).unwrap_or_else(|p| p.into_inner());
            }
        };
        if client.write_all(&f.bytes).is_err() {
            let mut q = shared.lock();
            q.count.unsent += u64::from(f.sample);
            q.done = true;
            return;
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
/// Foxglove `MessageData` (FIN, binary, first payload byte 1). `None` at a clean end.
fn read_frame(r: &mut impl Read) -> io::Result<Option<Frame>> {
    let mut h = [0u8; 2];
    match r.read_exact(&mut h) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    let (fin, opcode, masked) = (h[0] & 0x80 != 0, h[0] & 0x0f, h[1] & 0x80 != 0);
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
    Ok(Some(Frame { sample: fin && opcode == 2 && first == Some(1), bytes }))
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
}
