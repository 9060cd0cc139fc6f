//! The service limits as a user meets them: a publisher's liveness as receivers look it
//! up, and the subscriber cap's error.

use contract::names::Prefix;
use contract::ports::{Ipc, MAX_SUBSCRIBERS, PortError};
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

#[test]
fn a_subscriber_beyond_the_cap_is_refused_with_the_limit_named() {
    let prefix = Prefix::new(&format!("crowd-{}", std::process::id())).unwrap();
    let ipc = Ipc::new(&prefix, "observer").unwrap();
    let subs: Vec<_> = (0..MAX_SUBSCRIBERS).map(|_| ipc.command_subscriber(8).expect("within the cap")).collect();
    let Err(e) = ipc.command_subscriber(8) else { panic!("one more subscriber than the cap was accepted") };
    assert!(matches!(e, PortError::Crowded { max: MAX_SUBSCRIBERS, .. }), "{e:?}");
    let text = e.to_string();
    assert!(text.contains(&format!("already has the {MAX_SUBSCRIBERS} subscribers")), "{text}");
    assert!(
        text.contains(&format!("up to {} monitors", MAX_SUBSCRIBERS - 1)) && text.contains(&prefix.command()),
        "{text}"
    );
    // One leaves: room again.
    drop(subs);
    assert!(ipc.command_subscriber(8).is_ok());
}
