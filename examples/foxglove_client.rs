//! A Foxglove WebSocket client that subscribes to every channel the live view
//! (`rtbot run --foxglove`) advertises, reads for a while and says what it got: the load
//! a real Foxglove app puts on the monitor, for measuring what a live client costs the
//! loop (`scripts/foxglove_load.sh`).
//!
//! ```sh
//! cargo run --release --example foxglove_client -- 127.0.0.1:8765 60
//! ```

use serde_json::{Value, json};
use std::collections::HashMap;
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::{Message, WebSocket, client::IntoClientRequest};

/// Connect to `addr` (host:port), retrying for up to 60 s while the run starts.
fn connect(addr: &str) -> Result<WebSocket<TcpStream>, String> {
    let t0 = Instant::now();
    loop {
        if let Ok(s) = TcpStream::connect(addr) {
            s.set_read_timeout(Some(Duration::from_secs(5))).map_err(|e| e.to_string())?;
            let mut req = format!("ws://{addr}").into_client_request().map_err(|e| e.to_string())?;
            req.headers_mut().insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
            if let Ok((ws, _)) = tungstenite::client(req, s) {
                return Ok(ws);
            }
        }
        if t0.elapsed() > Duration::from_secs(60) {
            return Err(format!("no Foxglove server at {addr} within 60 s"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let addr = args.get(1).map_or("127.0.0.1:8765", String::as_str);
    let seconds: f64 = args.get(2).map_or(Ok(60.0), |s| s.parse()).map_err(|e| format!("seconds: {e}"))?;
    let mut ws = connect(addr)?;
    let (mut topics, mut counts, mut bytes) = (HashMap::<u32, String>::new(), HashMap::<u32, u64>::new(), 0u64);
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        match ws.read() {
            Ok(Message::Text(t)) => {
                let v: Value = serde_json::from_str(&t).map_err(|e| e.to_string())?;
                if v["op"] != "advertise" {
                    continue;
                }
                // Subscribe to each new channel, with the subscription id = its index.
                let mut subs = Vec::new();
                for c in v["channels"].as_array().into_iter().flatten() {
                    let id = topics.len() as u32 + 1;
                    topics.insert(id, c["topic"].as_str().unwrap_or("?").to_string());
                    subs.push(json!({"id": id, "channelId": c["id"]}));
                }
                let msg = json!({"op": "subscribe", "subscriptions": subs}).to_string();
                ws.send(Message::Text(msg.into())).map_err(|e| e.to_string())?;
            }
            Ok(Message::Binary(b)) if b.len() > 5 && b[0] == 1 => {
                let sub = u32::from_le_bytes([b[1], b[2], b[3], b[4]]);
                *counts.entry(sub).or_default() += 1;
                bytes += b.len() as u64;
            }
            Ok(_) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => break,
            Err(e) => return Err(format!("reading from {addr}: {e}")),
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let total: u64 = counts.values().sum();
    println!(
        "foxglove_client: {total} messages ({:.0}/s), {:.1} MB in {secs:.1} s on {} channels",
        total as f64 / secs,
        bytes as f64 / 1e6,
        topics.len()
    );
    let mut per: Vec<_> = counts.iter().map(|(id, n)| (topics.get(id).cloned().unwrap_or_default(), *n)).collect();
    per.sort();
    for (topic, n) in per {
        println!("foxglove_client: {topic} {n} ({:.0}/s)", n as f64 / secs);
    }
    Ok(())
}
