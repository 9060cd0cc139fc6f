//! `--foxglove`: a WebSocket client gets the channel advertisements, subscribes and
//! receives decodable messages at the loop's rate while the run goes on; a client that
//! stops reading does not grow the monitor's memory without bound.

mod common;
use common::*;
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::ErrorKind;
use std::net::TcpStream;
use std::path::PathBuf;
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket, client::IntoClientRequest};

type Ws = WebSocket<TcpStream>;

fn connect(port: u16) -> Ws {
    let t0 = Instant::now();
    loop {
        if let Ok(s) = TcpStream::connect(("127.0.0.1", port)) {
            s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
            let mut req = format!("ws://127.0.0.1:{port}").into_client_request().unwrap();
            req.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
            if let Ok((ws, _)) = tungstenite::client(req, s) {
                return ws;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "no Foxglove server on port {port}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Read until the channels named are advertised; returns topic -> channel id.
fn advertised(ws: &mut Ws, want: &[&str]) -> HashMap<String, u64> {
    let mut ids = HashMap::new();
    let t0 = Instant::now();
    while !want.iter().all(|t| ids.contains_key(*t)) {
        assert!(t0.elapsed() < Duration::from_secs(30), "advertised only {ids:?}");
        if let Message::Text(t) = ws.read().expect("a message from the server") {
            let v: Value = serde_json::from_str(&t).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    ids.insert(c["topic"].as_str().unwrap().to_string(), c["id"].as_u64().unwrap());
                }
            }
        }
    }
    ids
}

fn subscribe(ws: &mut Ws, ids: &HashMap<String, u64>, topics: &[&str]) {
    let subs: Vec<Value> =
        topics.iter().enumerate().map(|(i, t)| json!({"id": i as u64 + 1, "channelId": ids[*t]})).collect();
    ws.send(Message::Text(json!({"op": "subscribe", "subscriptions": subs}).to_string().into())).unwrap();
}

fn rss_kb(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let l = s.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    l.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn a_client_gets_the_run_live_and_a_stalled_one_does_not_grow_the_monitor() {
    let p = prefix("live");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("foxglove-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let (sc, d, addr) = (tolerant_scenario(), dir.display().to_string(), format!("127.0.0.1:{port}"));
    let _hw = hardware_in(&sc, Kind::Sim, &p, &[]);
    let monitor_args = ["--scenario", &sc, "--prefix", &p, "--run-dir", &d, "--view", "none", "--no-lock-memory"];
    // Every sample live (the default is 100 Hz per stream), so that the stalled client
    // below is offered the full stream.
    let mon_out = dir.with_extension("monitor.out");
    let mut mon = monitor_to(&[&monitor_args[..], &["--foxglove", &addr, "--foxglove-hz", "1000"]].concat(), &mon_out);
    let mut ctl = controller_in(&sc, &p, "30", &[]);

    let mut ws = connect(port);
    let topics = ["/telemetry", "/joint_states", "/tf", "/robot_description"];
    let ids = advertised(&mut ws, &topics);
    subscribe(&mut ws, &ids, &topics);
    // A client that subscribes to everything and never reads again.
    let mut stalled = connect(port);
    let all = advertised(&mut stalled, &topics);
    let every: Vec<&str> = all.keys().map(String::as_str).collect();
    subscribe(&mut stalled, &all, &every);
    let rss0 = rss_kb(mon.pid());

    let (me, stalled_at) = (ws.get_ref().local_addr().unwrap(), stalled.get_ref().local_addr().unwrap());
    let (mut counts, mut ticks, mut urdf) = (HashMap::<u32, u64>::new(), Vec::new(), String::new());
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(10) {
        let Message::Binary(b) = ws.read().expect("live messages") else { continue };
        assert_eq!(b[0], 1, "message data");
        let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
        *counts.entry(sub).or_default() += 1;
        let payload = &b[13..];
        match sub {
            1 => ticks.push(serde_json::from_slice::<Value>(payload).unwrap()["tick"].as_u64().unwrap()),
            2 => assert!(serde_json::from_slice::<Value>(payload).unwrap()["position"].is_array()),
            4 => urdf = serde_json::from_slice::<Value>(payload).unwrap()["data"].as_str().unwrap().to_string(),
            _ => {}
        }
    }
    let grown_kb = rss_kb(mon.pid()).saturating_sub(rss0);
    let secs = t0.elapsed().as_secs_f64();
    assert!(urdf.contains("<robot name=\"seed-elbow-arm\">"), "the robot description reached the late client");
    let rate = counts[&1] as f64 / secs;
    eprintln!("live: {counts:?} in {secs:.1} s; the monitor grew by {grown_kb} kB with a stalled client");
    // 1 kHz nominal; a loaded debug run and a lossy client keep well above a third of it.
    assert!(rate > 300.0 && rate < 1500.0, "telemetry at {rate:.0} Hz");
    assert!(counts[&2] as f64 / secs > 300.0, "joint states at {:.0} Hz", counts[&2] as f64 / secs);
    assert!(counts.get(&3).copied().unwrap_or(0) as f64 / secs > 300.0, "frames");
    assert!(ticks.windows(2).all(|w| w[0] < w[1]), "ticks in order");
    // The stalled client was sent about 3 kB per tick for 10 s (30 MB); the server keeps
    // at most its backlog of 1024 messages for it.
    assert!(grown_kb < 12_000, "the monitor grew by {grown_kb} kB with a stalled client");

    // The run ends; the reading client takes everything until the monitor closes it.
    ctl.signal(libc::SIGINT);
    let mut received: u64 = counts.values().sum();
    let t1 = Instant::now();
    while t1.elapsed() < Duration::from_secs(60) {
        match ws.read() {
            Ok(m) => received += u64::from(matches!(m, Message::Binary(b) if b[0] == 1)),
            Err(tungstenite::Error::Io(e)) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {}
            Err(_) => break,
        }
    }
    assert!(mon.wait_timeout(Duration::from_secs(60)).is_some(), "the monitor ended");
    let out = std::fs::read_to_string(&mon_out).unwrap();
    let (reader, slow) = (client_count(&out, me), client_count(&out, stalled_at));
    eprintln!("relay: reading client {reader:?} (received {received}); stalled client {slow:?}");
    for c in [reader, slow] {
        assert_eq!(c[0], c[1] + c[2] + c[3], "offered = written + dropped + unsent: {c:?}");
    }
    assert_eq!(reader[1], received, "every sample written to the reading client arrived");
    // Unsent: its backlog of 1024, and the one being written when it was closed.
    assert!(slow[2] > 0 && slow[3] <= 1025, "the stalled client's oldest were dropped, counted: {slow:?}");
    assert!(slow[2] > reader[2], "the stalled client lost more than the reading one");
    drop(stalled);
}

fn monitor_to(args: &[&str], out: &std::path::Path) -> Proc {
    let mut c = std::process::Command::new(exe());
    c.arg("monitor").args(args).current_dir(root());
    Proc::spawn("monitor", c, &Output::File(out.to_path_buf())).expect("start the monitor")
}

/// `[offered, written, dropped, unsent]` of the monitor's line for the live client at `peer`.
fn client_count(out: &str, peer: std::net::SocketAddr) -> [u64; 4] {
    let tag = format!("monitor: live client {peer}: ");
    let line = out.lines().find_map(|l| l.strip_prefix(&tag)).unwrap_or_else(|| panic!("no `{tag}` in:\n{out}"));
    let nums: Vec<u64> = line.split(|c: char| !c.is_ascii_digit()).filter_map(|w| w.parse().ok()).collect();
    // offered, written, dropped, (the backlog's size), unsent
    [nums[0], nums[1], nums[2], nums[4]]
}
