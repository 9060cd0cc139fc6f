//! The service limits as a user meets them: a publisher's liveness as receivers look it
//! up, the subscriber cap's error, and a service another program made with room for a
//! second publisher.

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

/// A command service made the way another program might: room for two publishers (and
/// otherwise the contract's settings, so that it opens).
fn foreign_command_service(prefix: &Prefix) -> (iceoryx2::node::Node<contract::ports::Svc>, impl Sized) {
    use iceoryx2::prelude::*;
    let node = NodeBuilder::new().create::<contract::ports::Svc>().unwrap();
    let service = node
        .service_builder(&ServiceName::new(&prefix.command()).unwrap())
        .publish_subscribe::<CommandSample>()
        .history_size(1)
        .subscriber_max_buffer_size(contract::ports::MONITOR_BUFFER)
        .subscriber_max_borrowed_samples(4)
        .max_publishers(2)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(16)
        .enable_safe_overflow(true)
        .create()
        .unwrap();
    let publisher = service.publisher_builder().create().unwrap();
    (node, (service, publisher))
}

#[test]
fn a_service_made_with_room_for_a_second_publisher_is_refused_naming_it() {
    let prefix = Prefix::new(&format!("foreign-{}", std::process::id())).unwrap();
    let (_node, _service) = foreign_command_service(&prefix);
    let ipc = Ipc::new(&prefix, "controller").unwrap();
    let Err(e) = ipc.command_publisher() else { panic!("a publisher on a service with room for two was created") };
    assert!(matches!(e, PortError::ForeignSettings { found: 2, expected: 1, .. }), "{e:?}");
    assert!(e.is_ownership_refusal());
    let text = e.to_string();
    assert!(text.contains(&prefix.command()) && text.contains("max_publishers 2"), "{text}");
    assert!(text.contains("its publishers now") && text.contains(&format!("pid {}", std::process::id())), "{text}");
    // The launcher's check before a run says the same.
    assert!(matches!(ipc.check_unowned(), Err(PortError::ForeignSettings { .. })));
    // Observers stay free: a subscriber still opens it.
    assert!(ipc.command_subscriber(8).is_ok());
}
