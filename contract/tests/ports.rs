//! A publisher's liveness as receivers look it up.

use contract::names::Prefix;
use contract::ports::Ipc;
use contract::wire::CommandSample;

#[test]
fn a_publisher_is_alive_while_it_is_connected_and_gone_once_dropped() {
    let prefix = Prefix::new(&format!("alive-{}", std::process::id())).unwrap();
    let owner = Ipc::new(&prefix, "owner").unwrap();
    let publisher = owner.command_publisher().unwrap();
    let origin = publisher.id().value();
    let receiver = Ipc::new(&prefix, "receiver").unwrap();
    let svc = prefix.command();
    assert_eq!(receiver.publisher_alive::<CommandSample>(&svc, origin), Some(true));
    assert_eq!(receiver.publisher_alive::<CommandSample>(&svc, origin ^ 1), Some(false), "never connected");
    drop(publisher);
    assert_eq!(receiver.publisher_alive::<CommandSample>(&svc, origin), Some(false), "disconnected");
}
