//! A receiver can name the node and process behind the origin of a sample.

use contract::names::Prefix;
use contract::ports::{Ipc, drain_from, publish_in_place};
use contract::wire::CommandSample;
use std::time::Duration;

#[test]
fn the_origin_of_a_sample_names_its_node_and_pid() {
    let prefix = Prefix::new(&format!("names-{}", std::process::id())).unwrap();
    let rogue = Ipc::new(&prefix, "rogue").unwrap();
    let publisher = rogue.command_publisher().unwrap();
    let receiver = Ipc::new(&prefix, "receiver").unwrap();
    let sub = receiver.command_subscriber(8).unwrap();
    let mut origins = Vec::new();
    for _ in 0..100 {
        publish_in_place(&publisher, |c: &mut CommandSample| c.header.sequence = 1).unwrap();
        drain_from(&sub, |o, _| origins.push(o));
        if !origins.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let origin = *origins.first().expect("no sample arrived");
    assert_eq!(origin, publisher.id().value(), "the origin is the publisher's iceoryx2 id");
    let who = receiver.describe_publisher::<CommandSample>(&prefix.command(), origin);
    let name = format!("rtbot-{}-rogue", prefix.as_str());
    assert_eq!(who.node_name.as_deref(), Some(name.as_str()));
    assert_eq!(who.pid, Some(std::process::id() as i32));
    assert!(who.to_string().contains(&name), "{who}");
    assert_eq!(contract::ports::pid_of_iceoryx2_id(origin), std::process::id(), "the id carries the pid");
    let made_s = contract::ports::seconds_of_iceoryx2_id(origin) as u64;
    let now_s = rtsys::clock::now_ns() / 1_000_000_000;
    assert!(made_s <= now_s && made_s + 60 >= now_s, "made at {made_s} s, now {now_s} s (CLOCK_MONOTONIC)");
    // A publisher that is gone has no name any more; its id still gives the pid.
    drop(publisher);
    let gone = receiver.describe_publisher::<CommandSample>(&prefix.command(), origin);
    assert_eq!((gone.node_name.as_deref(), gone.pid), (None, Some(std::process::id() as i32)));
    assert!(gone.to_string().contains("gone"), "{gone}");
}
