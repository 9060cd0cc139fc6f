//! Stage 2, the IPC floor: round trips between this process and a peer process
//! (`rtbot bench-pong`) with the project's own samples: a `CommandSample` out, a
//! `StateSample` back, over iceoryx2 (busy-polling, and woken by events as the
//! controller and the hardware are) and over a Unix-domain stream socket (blocking
//! reads) with the same payload sizes.
//!
//! The ping side runs in a thread of the bench pinned to the controller's core, the
//! peer on the hardware's core. Event-woken and socket modes run at SCHED_FIFO with the
//! controller's and the hardware's priorities (they sleep between messages);
//! busy-polling runs at SCHED_OTHER (a SCHED_FIFO spin would starve the core).

use super::stats::{Progress, hist, record};
use anyhow::{Context, Result, bail};
use contract::names::Prefix;
use contract::ports::{Ipc, drain, publish_in_place, wait_event};
use contract::wire::{CommandFlags, CommandSample, Expect, Header, StateSample, kind, mode};
use hdrhistogram::Histogram;
use rtsys::clock::now_ns;
use rtsys::setup::RtRequest;
use std::io::{Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The transport of a ping-pong.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PongMode {
    /// iceoryx2, both sides spin on `receive()`.
    Poll,
    /// iceoryx2, both sides sleep on a listener and are woken by `notify()`.
    Event,
    /// A Unix-domain stream socket, blocking reads.
    Uds,
}

impl PongMode {
    fn name(self) -> &'static str {
        match self {
            PongMode::Poll => "poll",
            PongMode::Event => "event",
            PongMode::Uds => "uds",
        }
    }
}

/// SCHED_FIFO priorities of the two sides in the sleeping modes (the scenario defaults
/// of the controller and the hardware).
const PING_PRIORITY: i32 = 80;
const PONG_PRIORITY: i32 = 70;
/// Round trips run before recording.
const WARM_UP: u64 = 500;

/// Options of the hidden `rtbot bench-pong` peer.
#[derive(clap::Args, Clone, Debug)]
pub struct PongArgs {
    /// Transport.
    #[arg(long, value_enum)]
    pub mode: PongMode,
    /// iceoryx2 run prefix (poll and event modes).
    #[arg(long, default_value = "bench")]
    pub prefix: String,
    /// Socket path (uds mode).
    #[arg(long)]
    pub socket: Option<PathBuf>,
    /// Core to pin to.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Give up after this long without a message (s).
    #[arg(long, default_value_t = 20.0)]
    pub idle_timeout: f64,
}

/// The result of one ping-pong measurement.
pub struct PingPong {
    /// Round trip: command publish to the answering state's receipt (ns).
    pub round_trip: Histogram<u64>,
    /// One way: command publish to the peer's receipt (ns, same CLOCK_MONOTONIC).
    pub one_way: Histogram<u64>,
    /// Round trips that got no answer within a second.
    pub lost: u64,
    /// What the ping side got (pinning, policy).
    pub granted: String,
}

fn expect() -> Expect {
    Expect { model_hash: 0x0b0b_0b0b_0b0b_0b0b, n_joints: 3 }
}

fn fill_command(c: &mut CommandSample, sender: u64, seq: u64, flags: CommandFlags) {
    c.header = Header::new(kind::COMMAND, &expect(), sender);
    c.header.sequence = seq;
    c.header.tick = seq;
    c.mode = mode::TORQUE;
    c.flags = flags;
    for i in 0..3 {
        c.q_d[i] = 0.1 * i as f64;
        c.tau_ff[i] = 1.0 + i as f64;
        c.kp[i] = 100.0;
        c.kd[i] = 10.0;
    }
    c.header.publish_time_ns = now_ns();
}

fn fill_state(s: &mut StateSample, sender: u64, seq: u64, cmd: &CommandSample, received_ns: u64) {
    s.header = Header::new(kind::STATE, &expect(), sender);
    s.header.sequence = seq;
    s.header.tick = cmd.header.tick;
    s.control_mode = mode::TORQUE;
    s.command_sequence = cmd.header.sequence;
    s.command_publish_ns = cmd.header.publish_time_ns;
    s.command_receive_ns = received_ns;
    for i in 0..3 {
        s.q[i] = cmd.q_d[i];
        s.tau_applied[i] = cmd.tau_ff[i];
    }
    s.header.publish_time_ns = now_ns();
}

fn as_bytes<T: Copy>(v: &T) -> &[u8] {
    // SAFETY: T is one of the contract's #[repr(C)] plain-data samples.
    unsafe { std::slice::from_raw_parts(v as *const T as *const u8, std::mem::size_of::<T>()) }
}

fn from_bytes<T: Copy + Default>(b: &[u8]) -> T {
    assert_eq!(b.len(), std::mem::size_of::<T>());
    // SAFETY: the length matches and every bit pattern is a valid contract sample
    // (integers and floats only).
    unsafe { std::ptr::read_unaligned(b.as_ptr() as *const T) }
}

/// The peer process: answer each command with a state until told to stop.
pub fn pong(args: PongArgs) -> Result<std::process::ExitCode> {
    let rt = match args.mode {
        PongMode::Poll => RtRequest { core: args.cpu, ..Default::default() },
        _ => {
            RtRequest { core: args.cpu, fifo_priority: Some(PONG_PRIORITY), lock_memory: true, hold_dma_latency: false }
        }
    };
    let idle = Duration::from_secs_f64(args.idle_timeout.max(0.1));
    let sender = contract::wire::new_sender_id();
    match args.mode {
        PongMode::Uds => {
            let path = args.socket.context("--socket is needed in uds mode")?;
            let mut s = UnixStream::connect(&path).with_context(|| format!("connecting to {}", path.display()))?;
            s.set_read_timeout(Some(idle))?;
            let _g = rtsys::setup::apply(&rt);
            rtsys::pool::arm();
            let mut buf = vec![0u8; std::mem::size_of::<CommandSample>()];
            let mut state = StateSample::default();
            let mut seq = 0u64;
            loop {
                if s.read_exact(&mut buf).is_err() {
                    break; // EOF (the ping closed the socket) or idle timeout
                }
                let now = now_ns();
                let cmd: CommandSample = from_bytes(&buf);
                seq += 1;
                fill_state(&mut state, sender, seq, &cmd, now);
                s.write_all(as_bytes(&state))?;
                if cmd.flags.contains(CommandFlags::FINAL) {
                    break;
                }
            }
        }
        PongMode::Poll | PongMode::Event => {
            let prefix = Prefix::new(&args.prefix)?;
            let ipc = Ipc::new(&prefix, "bench-pong")?;
            let commands = ipc.command_subscriber(16)?;
            let states = ipc.state_publisher()?;
            let command_ready = ipc.listener(&prefix.command_event())?;
            let state_ready = ipc.notifier(&prefix.state_event())?;
            let _g = rtsys::setup::apply(&rt);
            rtsys::pool::arm();
            let event = args.mode == PongMode::Event;
            let mut seq = 0u64;
            let mut last_msg = Instant::now();
            let mut spins = 0u32;
            loop {
                if event {
                    wait_event(&command_ready, Duration::from_millis(100));
                }
                let mut newest: Option<CommandSample> = None;
                drain(&commands, |c| newest = Some(*c));
                let now = now_ns();
                if let Some(cmd) = newest {
                    seq += 1;
                    let _ = publish_in_place(&states, |s| fill_state(s, sender, seq, &cmd, now));
                    if event {
                        let _ = state_ready.notify();
                    }
                    if cmd.flags.contains(CommandFlags::FINAL) {
                        break;
                    }
                    last_msg = Instant::now();
                } else {
                    spins = spins.wrapping_add(1);
                    if (event || spins.is_multiple_of(4096)) && last_msg.elapsed() > idle {
                        break;
                    }
                }
            }
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}

struct Peer(Child);

impl Drop for Peer {
    fn drop(&mut self) {
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(3) {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_peer(mode: PongMode, prefix: &str, socket: Option<&Path>, cpu: Option<usize>, log: &Path) -> Result<Peer> {
    let exe = std::env::current_exe().context("finding this executable")?;
    let mut cmd = Command::new(exe);
    cmd.arg("bench-pong").args(["--mode", mode.name(), "--prefix", prefix]);
    if let Some(s) = socket {
        cmd.arg("--socket").arg(s);
    }
    if let Some(c) = cpu {
        cmd.args(["--cpu", &c.to_string()]);
    }
    let f = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    cmd.stdin(Stdio::null()).stdout(f.try_clone()?).stderr(f);
    Ok(Peer(cmd.spawn().context("starting the bench-pong peer")?))
}

/// Measure `n` round trips in `mode`, the ping side pinned to `cpus.0`, the peer to `cpus.1`.
pub fn measure(mode: PongMode, n: u64, cpus: (Option<usize>, Option<usize>), dir: &Path) -> Result<PingPong> {
    let tag = format!("bench{}-{}", std::process::id(), mode.name());
    let log = dir.join(format!("pong-{}.log", mode.name()));
    let label = match mode {
        PongMode::Poll => "ipc: iceoryx2 round trip, busy-polling",
        PongMode::Event => "ipc: iceoryx2 round trip, event-woken",
        PongMode::Uds => "ipc: Unix-socket round trip",
    };
    let rt = match mode {
        PongMode::Poll => RtRequest { core: cpus.0, ..Default::default() },
        _ => {
            RtRequest { core: cpus.0, fifo_priority: Some(PING_PRIORITY), lock_memory: false, hold_dma_latency: false }
        }
    };
    if mode == PongMode::Uds {
        let sock = std::env::temp_dir().join(format!("{tag}.sock"));
        let _ = std::fs::remove_file(&sock);
        let listener = UnixListener::bind(&sock).with_context(|| format!("binding {}", sock.display()))?;
        let peer = spawn_peer(mode, &tag, Some(&sock), cpus.1, &log)?;
        let stream = accept_within(&listener, Duration::from_secs(10));
        let _ = std::fs::remove_file(&sock);
        let stream = stream.with_context(|| format!("the peer did not connect (see {})", log.display()))?;
        let r = std::thread::Builder::new()
            .name("bench-ping".into())
            .spawn(move || ping_uds(stream, n, rt, label))?
            .join()
            .map_err(|_| anyhow::anyhow!("the ping thread panicked"))?;
        drop(peer);
        return r;
    }
    let peer = spawn_peer(mode, &tag, None, cpus.1, &log)?;
    let r = std::thread::Builder::new()
        .name("bench-ping".into())
        .spawn(move || ping_iceoryx2(&tag, mode == PongMode::Event, n, rt, label))?
        .join()
        .map_err(|_| anyhow::anyhow!("the ping thread panicked"))?;
    drop(peer);
    r.with_context(|| format!("see {}", log.display()))
}

fn accept_within(l: &UnixListener, timeout: Duration) -> Result<UnixStream> {
    l.set_nonblocking(true)?;
    let t0 = Instant::now();
    loop {
        match l.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(false)?;
                return Ok(s);
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock && t0.elapsed() < timeout => {
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(e) => return Err(e.into()),
        }
    }
}

fn ping_uds(mut s: UnixStream, n: u64, rt: RtRequest, label: &str) -> Result<PingPong> {
    s.set_read_timeout(Some(Duration::from_secs(5)))?;
    let granted = rtsys::setup::apply(&rt);
    rtsys::pool::arm();
    let sender = contract::wire::new_sender_id();
    let (mut rtt, mut one) = (hist(), hist());
    let mut buf = vec![0u8; std::mem::size_of::<StateSample>()];
    let mut cmd = CommandSample::default();
    let mut bar = Progress::new(label);
    let total = WARM_UP + n;
    for i in 1..=total {
        let flags = if i == total { CommandFlags::FINAL } else { CommandFlags::empty() };
        fill_command(&mut cmd, sender, i, flags);
        let t0 = cmd.header.publish_time_ns;
        s.write_all(as_bytes(&cmd))?;
        s.read_exact(&mut buf).context("no answer from the peer")?;
        let t1 = now_ns();
        let st: StateSample = from_bytes(&buf);
        if i > WARM_UP {
            record(&mut rtt, t1 - t0);
            record(&mut one, st.command_receive_ns.saturating_sub(t0));
        }
        if i % 256 == 0 {
            bar.set(i as f64 / total as f64);
        }
    }
    bar.finish(&format!("p50 {:.1} us", rtt.value_at_quantile(0.5) as f64 / 1e3));
    Ok(PingPong { round_trip: rtt, one_way: one, lost: 0, granted: granted.to_string() })
}

fn ping_iceoryx2(tag: &str, event: bool, n: u64, rt: RtRequest, label: &str) -> Result<PingPong> {
    let prefix = Prefix::new(tag)?;
    let ipc = Ipc::new(&prefix, "bench-ping")?;
    let commands = ipc.command_publisher()?;
    let states = ipc.state_subscriber(16)?;
    let command_ready = ipc.notifier(&prefix.command_event())?;
    let state_ready = ipc.listener(&prefix.state_event())?;
    let sender = contract::wire::new_sender_id();
    // Handshake: publish until the peer answers (it may not be subscribed yet).
    let t_start = Instant::now();
    let mut seq = 0u64;
    'handshake: loop {
        seq += 1;
        let _ = publish_in_place(&commands, |c| fill_command(c, sender, seq, CommandFlags::empty()));
        let _ = command_ready.notify();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_millis(20) {
            let mut answered = false;
            drain(&states, |s| answered |= s.command_sequence == seq);
            if answered {
                break 'handshake;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
        if t_start.elapsed() > Duration::from_secs(15) {
            bail!("the bench-pong peer did not answer within 15 s");
        }
    }
    let granted = rtsys::setup::apply(&rt);
    rtsys::pool::arm();
    let (mut rtt, mut one) = (hist(), hist());
    let mut lost = 0u64;
    let mut bar = Progress::new(label);
    let total = WARM_UP + n;
    for i in 1..=total {
        seq += 1;
        let flags = if i == total { CommandFlags::FINAL } else { CommandFlags::empty() };
        let mut t0 = 0;
        let _ = publish_in_place(&commands, |c| {
            fill_command(c, sender, seq, flags);
            t0 = c.header.publish_time_ns;
        });
        if event {
            let _ = command_ready.notify();
        }
        let deadline = t0 + 1_000_000_000;
        let mut answer: Option<(u64, u64)> = None;
        loop {
            if event {
                wait_event(&state_ready, Duration::from_millis(1000));
            }
            drain(&states, |s| {
                if s.command_sequence == seq {
                    answer = Some((now_ns(), s.command_receive_ns));
                }
            });
            if answer.is_some() || now_ns() > deadline {
                break;
            }
        }
        match answer {
            Some((t1, recv)) if i > WARM_UP => {
                record(&mut rtt, t1 - t0);
                record(&mut one, recv.saturating_sub(t0));
            }
            Some(_) => {}
            None => lost += 1,
        }
        if i % 256 == 0 {
            bar.set(i as f64 / total as f64);
        }
    }
    bar.finish(&format!(
        "p50 {:.1} us{}",
        rtt.value_at_quantile(0.5) as f64 / 1e3,
        if lost > 0 { format!(", {lost} lost") } else { String::new() }
    ));
    Ok(PingPong { round_trip: rtt, one_way: one, lost, granted: granted.to_string() })
}
