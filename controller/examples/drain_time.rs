use contract::names::Prefix;
use contract::ports::{Ipc, drain, publish_in_place};
use contract::wire::StateSample;
fn main() {
    let p = Prefix::new("draintime").unwrap();
    let ipc = Ipc::new(&p, "d").unwrap();
    let publ = ipc.state_publisher().unwrap();
    let sub = ipc.state_subscriber(8).unwrap();
    let op = ipc.operator_subscriber().unwrap();
    let n = 100_000;
    let t0 = std::time::Instant::now();
    for _ in 0..n { drain(&op, |_| {}); }
    println!("empty drain: {:.0} ns", t0.elapsed().as_nanos() as f64 / n as f64);
    let t0 = std::time::Instant::now();
    for _ in 0..n { publish_in_place(&publ, |s: &mut StateSample| s.header.sequence = 1).unwrap(); }
    println!("publish: {:.0} ns", t0.elapsed().as_nanos() as f64 / n as f64);
    let t0 = std::time::Instant::now();
    for _ in 0..n { publish_in_place(&publ, |s: &mut StateSample| s.header.sequence = 1).unwrap(); let mut c = 0; drain(&sub, |_| c += 1); }
    println!("publish+drain: {:.0} ns", t0.elapsed().as_nanos() as f64 / n as f64);
}
