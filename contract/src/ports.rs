//! The iceoryx2 node, services and ports with the contract's settings.
//!
//! Every service is opened-or-created with the same settings by every process, so
//! processes can start in any order. iceoryx2 refuses to open a service whose sample
//! type (name, size, alignment) differs, which turns a peer built for another
//! contract version into a clear error at start-up; the header check of
//! [`crate::wire`] catches the rest (model hash, joint count) per sample.

use crate::names::Prefix;
use crate::wire::{CommandSample, OperatorSample, StateSample, TelemetrySample};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError};
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use std::fmt::Debug;
use std::time::Duration;

/// The service variant: inter-process, ports used on one thread each.
pub type Svc = ipc::Service;

/// The same services with ports that may move between threads (each port behind a
/// mutex): for a bridge that publishes from Zenoh's receiving task. Interoperates with
/// [`Svc`] (the same shared memory, only the in-process policy differs).
pub type SvcThreadsafe = ipc_threadsafe::Service;

use iceoryx2::service::Service as IoxService;

/// A failure to set up communication, naming the service.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node `{node}`: {message}")]
    Node {
        /// Node name.
        node: String,
        /// Why.
        message: String,
    },
    /// A service exists with another sample layout.
    #[error(
        "service `{service}` exists with another sample layout: the peer was built for another contract version (this build speaks v{})",
        crate::wire::CONTRACT_VERSION
    )]
    IncompatiblePeer {
        /// Service name.
        service: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open service `{service}`: {message}")]
    Service {
        /// Service name.
        service: String,
        /// Why.
        message: String,
    },
    /// The service already has its one publisher, alive: a second controller or
    /// hardware side on a prefix is refused ([`crate::ownership`]).
    #[error(
        "`{service}` already has its {role}: {owner}, publishing for {for_s} s; one {role} per robot: stop it first, or use another --prefix"
    )]
    Owned {
        /// Service name.
        service: String,
        /// `controller` or `hardware side`.
        role: &'static str,
        /// The owner: node, pid, publisher.
        owner: String,
        /// How long it has published (s).
        for_s: u64,
    },
    /// The service exists with more publishers than the contract's one: another program
    /// made it (iceoryx2 opens a service that takes more publishers than asked), so
    /// iceoryx2 would not keep a second controller or hardware side out of it.
    #[error(
        "`{service}` was created by another program with max_publishers {found} (the contract's is {expected}): {publishers}; a second {role} could publish on it. Stop that program (and every process of this prefix, so that the service goes), or use another --prefix"
    )]
    ForeignSettings {
        /// Service name.
        service: String,
        /// `controller` or `hardware side`.
        role: &'static str,
        /// The service's `max_publishers`.
        found: usize,
        /// [`max_publishers`] of the service.
        expected: usize,
        /// Its publishers now, named (or that it has none).
        publishers: String,
    },
    /// The service has all the subscribers it takes ([`MAX_SUBSCRIBERS`]).
    #[error(
        "`{service}` already has the {max} subscribers a service takes (the controller or the hardware side, and up to {} monitors or other observers): stop one, or raise `max_subscribers` in contract::ports for every process",
        max - 1
    )]
    Crowded {
        /// Service name.
        service: String,
        /// [`MAX_SUBSCRIBERS`].
        max: usize,
    },
    /// A port could not be created.
    #[error("cannot create a {what} on `{service}`: {message}")]
    Port {
        /// Publisher, subscriber, notifier or listener.
        what: &'static str,
        /// Service name.
        service: String,
        /// Why.
        message: String,
    },
}

/// Publishers a service takes: one for the command, state and telemetry services (one
/// controller and one hardware side per prefix, [`crate::ownership`]), eight for
/// operator requests (any local tool may send one).
pub fn max_publishers(service: &str) -> usize {
    if service.ends_with("/operator") { 8 } else { 1 }
}

impl PortError {
    /// Whether this is the refusal of a second controller or hardware side (a live
    /// owner, [`PortError::Owned`], or a service made with room for more than one,
    /// [`PortError::ForeignSettings`]): the process exits 2, not 1.
    pub fn is_ownership_refusal(&self) -> bool {
        matches!(self, PortError::Owned { .. } | PortError::ForeignSettings { .. })
    }
}

fn role_of(service: &str) -> &'static str {
    if service.ends_with("/state") { "hardware side" } else { "controller" }
}

fn owned(service: &str, owner: &PublisherNode) -> PortError {
    let made = seconds_of_iceoryx2_id(owner.origin) as u64;
    let now = rtsys::clock::now_ns() / 1_000_000_000;
    let role = role_of(service);
    PortError::Owned { service: service.into(), role, owner: owner.to_string(), for_s: now.saturating_sub(made) }
}

/// How often [`Ipc::publisher`] removes dead nodes and tries again when a dead owner
/// still holds the one publisher slot, and how long each removal may wait for another
/// process that removes the same node (5 x 100 ms).
const DEAD_OWNER_RETRIES: u32 = 5;
const DEAD_NODE_CLEANUP_WAIT: Duration = Duration::from_millis(100);

/// Capacity of the buffers of subscribers that must not miss samples (the monitor).
pub const MONITOR_BUFFER: usize = 8192;

/// Operator requests a subscriber keeps (8 lost 4 of 40 requests sent every 15 ms while
/// a loaded machine stalled the monitor).
pub const OPERATOR_BUFFER: usize = 256;

/// Subscribers a publish-subscribe service takes: the controller or the hardware side,
/// and up to seven monitors or other observers (a bridge, a test's watcher).
pub const MAX_SUBSCRIBERS: usize = 8;

/// Quiet iceoryx2's own console logger (it writes to stderr) down to errors.
pub fn quiet_iceoryx2_log() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// A node of the stack, with the services of one run prefix.
pub struct Ipc<S: IoxService = Svc> {
    /// The iceoryx2 node.
    pub node: Node<S>,
    /// The run prefix.
    pub prefix: Prefix,
}

impl Ipc {
    /// Create the node (this also removes the resources of dead nodes of earlier runs).
    pub fn new(prefix: &Prefix, node_name: &str) -> Result<Ipc, PortError> {
        Self::create(prefix, node_name)
    }
}

impl Ipc<SvcThreadsafe> {
    /// [`Ipc::new`] with ports that may move between threads ([`SvcThreadsafe`]).
    pub fn new_threadsafe(prefix: &Prefix, node_name: &str) -> Result<Self, PortError> {
        Self::create(prefix, node_name)
    }
}

impl<S: IoxService> Ipc<S> {
    fn create(prefix: &Prefix, node_name: &str) -> Result<Self, PortError> {
        quiet_iceoryx2_log();
        let name = format!("rtbot-{}-{node_name}", prefix.as_str());
        let node_name_v =
            NodeName::new(&name).map_err(|e| PortError::Node { node: name.clone(), message: format!("{e:?}") })?;
        let node = NodeBuilder::new()
            .name(&node_name_v)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| PortError::Node { node: name.clone(), message: format!("{e:?}") })?;
        Ok(Ipc { node, prefix: prefix.clone() })
    }

    fn pubsub<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        history: usize,
    ) -> Result<PortFactory<S, T, ()>, PortError> {
        let sn = ServiceName::new(service)
            .map_err(|e| PortError::Service { service: service.into(), message: format!("{e:?}") })?;
        self.node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .history_size(history)
            .subscriber_max_buffer_size(MONITOR_BUFFER)
            .subscriber_max_borrowed_samples(4)
            .max_publishers(max_publishers(service))
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(16)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| match e {
                PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                    PublishSubscribeOpenError::IncompatibleTypes,
                ) => PortError::IncompatiblePeer { service: service.into() },
                other => PortError::Service { service: service.into(), message: format!("{other:?}") },
            })
    }

    fn event(&self, service: &str) -> Result<iceoryx2::service::port_factory::event::PortFactory<S>, PortError> {
        let sn = ServiceName::new(service)
            .map_err(|e| PortError::Service { service: service.into(), message: format!("{e:?}") })?;
        self.node
            .service_builder(&sn)
            .event()
            .max_notifiers(8)
            .max_listeners(8)
            .max_nodes(16)
            .open_or_create()
            .map_err(|e| PortError::Service { service: service.into(), message: format!("{e:?}") })
    }

    /// Publisher of one of the contract's services. On a service with one publisher
    /// (command, state, telemetry) a live one is refused, named ([`PortError::Owned`]),
    /// and so is a service another program made with room for more publishers
    /// ([`PortError::ForeignSettings`]). A dead owner whose node iceoryx2 has not removed
    /// yet (another process was removing it when this node was created, or the iceoryx2
    /// config does not remove dead nodes at creation) is removed here and the slot taken
    /// over: a restart after a SIGKILL takes over rather than fail.
    pub fn publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Publisher<S, T, ()>, PortError> {
        use iceoryx2::port::publisher::PublisherCreateError;
        use iceoryx2::service::port_factory::PortFactory as _;
        let factory = self.pubsub::<T>(service, 1)?;
        let one = max_publishers(service) == 1;
        if one {
            self.check_max_publishers::<T>(service, factory.static_config().max_publishers())?;
            let pubs = self.publisher_nodes::<T>(service).unwrap_or_default();
            if let Some(owner) = pubs.iter().find(|p| p.alive) {
                return Err(owned(service, owner));
            }
            if !pubs.is_empty() {
                // Only dead publishers: remove their nodes before taking the slot.
                self.node.blocking_cleanup_dead_nodes(DEAD_NODE_CLEANUP_WAIT);
            }
        }
        let mut tries = 0;
        loop {
            let e = match factory.publisher_builder().max_loaned_samples(2).create() {
                Ok(p) => return Ok(p),
                Err(e) => e,
            };
            // Two starting at once: the other one got the one slot.
            if let Some(owner) = self.live_publisher::<T>(service).filter(|_| one) {
                return Err(owned(service, &owner));
            }
            if e != PublisherCreateError::ExceedsMaxSupportedPublishers || tries == DEAD_OWNER_RETRIES {
                return Err(PortError::Port { what: "publisher", service: service.into(), message: format!("{e:?}") });
            }
            // Only dead publishers hold the slots: remove their nodes, then try again.
            tries += 1;
            self.node.blocking_cleanup_dead_nodes(DEAD_NODE_CLEANUP_WAIT);
            if tries > 1 {
                std::thread::sleep(DEAD_NODE_CLEANUP_WAIT);
            }
        }
    }

    /// Refuse a one-publisher service whose `max_publishers` (`found`) is not the
    /// contract's, naming its publishers.
    fn check_max_publishers<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        found: usize,
    ) -> Result<(), PortError> {
        let expected = max_publishers(service);
        if found == expected {
            return Ok(());
        }
        let pubs = self.publisher_nodes::<T>(service).unwrap_or_default();
        let publishers = if pubs.is_empty() {
            "no publisher now".to_string()
        } else {
            let names: Vec<String> = pubs.iter().map(|p| p.to_string()).collect();
            format!("its publishers now: {}", names.join(", "))
        };
        Err(PortError::ForeignSettings { service: service.into(), role: role_of(service), found, expected, publishers })
    }

    /// Whether a new controller and hardware side may start on this prefix: the refusal
    /// one of them would get when its command, state or telemetry service already has a
    /// live publisher ([`PortError::Owned`]), was made by another program with room for
    /// more publishers ([`PortError::ForeignSettings`]), or exists with another sample
    /// layout ([`PortError::IncompatiblePeer`]). Looks only at services that exist (creates
    /// none); other failures are left to the processes to report. Off the control loop.
    pub fn check_unowned(&self) -> Result<(), PortError> {
        let p = &self.prefix;
        self.check_service::<CommandSample>(&p.command())?;
        self.check_service::<StateSample>(&p.state())?;
        self.check_service::<TelemetrySample>(&p.telemetry())
    }

    fn check_service<T: Debug + ZeroCopySend + Copy + 'static>(&self, service: &str) -> Result<(), PortError> {
        let Ok(sn) = ServiceName::new(service) else { return Ok(()) };
        if !S::does_exist(&sn, self.node.config(), MessagingPattern::PublishSubscribe).unwrap_or(false) {
            return Ok(());
        }
        use iceoryx2::service::port_factory::PortFactory as _;
        match self.pubsub::<T>(service, 1) {
            Ok(f) => self.check_max_publishers::<T>(service, f.static_config().max_publishers())?,
            Err(e @ PortError::IncompatiblePeer { .. }) => return Err(e),
            Err(_) => return Ok(()),
        }
        match self.publisher_nodes::<T>(service) {
            Ok(pubs) => pubs.iter().find(|p| p.alive).map_or(Ok(()), |owner| Err(owned(service, owner))),
            Err(e @ PortError::IncompatiblePeer { .. }) => Err(e),
            Err(_) => Ok(()),
        }
    }

    /// The live publisher of `service`, if any (dead ones are cleaned up when a node is
    /// created).
    fn live_publisher<T: Debug + ZeroCopySend + Copy + 'static>(&self, service: &str) -> Option<PublisherNode> {
        self.publisher_nodes::<T>(service).ok()?.into_iter().find(|p| p.alive)
    }

    /// Subscriber with a buffer of `buffer` samples (newest kept on overflow).
    pub fn subscriber<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        buffer: usize,
    ) -> Result<Subscriber<S, T, ()>, PortError> {
        self.pubsub::<T>(service, 1)?
            .subscriber_builder()
            .buffer_size(buffer.clamp(1, MONITOR_BUFFER))
            .create()
            .map_err(|e| match e {
                SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                    PortError::Crowded { service: service.into(), max: MAX_SUBSCRIBERS }
                }
                e => PortError::Port { what: "subscriber", service: service.into(), message: format!("{e:?}") },
            })
    }

    /// Notifier of an event service.
    pub fn notifier(&self, service: &str) -> Result<Notifier<S>, PortError> {
        self.event(service)?.notifier_builder().create().map_err(|e| PortError::Port {
            what: "notifier",
            service: service.into(),
            message: format!("{e:?}"),
        })
    }

    /// Listener of an event service.
    pub fn listener(&self, service: &str) -> Result<Listener<S>, PortError> {
        self.event(service)?.listener_builder().create().map_err(|e| PortError::Port {
            what: "listener",
            service: service.into(),
            message: format!("{e:?}"),
        })
    }

    /// Command publisher.
    pub fn command_publisher(&self) -> Result<Publisher<S, CommandSample, ()>, PortError> {
        self.publisher(&self.prefix.command())
    }
    /// Command subscriber.
    pub fn command_subscriber(&self, buffer: usize) -> Result<Subscriber<S, CommandSample, ()>, PortError> {
        self.subscriber(&self.prefix.command(), buffer)
    }
    /// State publisher.
    pub fn state_publisher(&self) -> Result<Publisher<S, StateSample, ()>, PortError> {
        self.publisher(&self.prefix.state())
    }
    /// State subscriber.
    pub fn state_subscriber(&self, buffer: usize) -> Result<Subscriber<S, StateSample, ()>, PortError> {
        self.subscriber(&self.prefix.state(), buffer)
    }
    /// Telemetry publisher.
    pub fn telemetry_publisher(&self) -> Result<Publisher<S, TelemetrySample, ()>, PortError> {
        self.publisher(&self.prefix.telemetry())
    }
    /// Telemetry subscriber.
    pub fn telemetry_subscriber(&self, buffer: usize) -> Result<Subscriber<S, TelemetrySample, ()>, PortError> {
        self.subscriber(&self.prefix.telemetry(), buffer)
    }
    /// Operator publisher.
    pub fn operator_publisher(&self) -> Result<Publisher<S, OperatorSample, ()>, PortError> {
        self.publisher(&self.prefix.operator())
    }
    /// Operator subscriber, with room for [`OPERATOR_BUFFER`] requests: a burst of
    /// requests during a stall of the receiver is kept, not overwritten.
    pub fn operator_subscriber(&self) -> Result<Subscriber<S, OperatorSample, ()>, PortError> {
        self.subscriber(&self.prefix.operator(), OPERATOR_BUFFER)
    }
}

/// The process that made an iceoryx2 0.10 id (of a node, a service or a port): the ids
/// are `UniqueSystemId`s, four u32 (seconds, nanoseconds, pid, counter) read as one
/// little-endian u128. Known even after the process is gone.
pub fn pid_of_iceoryx2_id(id: u128) -> u32 {
    (id >> 64) as u32
}

/// When an iceoryx2 0.10 id was made: whole seconds of CLOCK_MONOTONIC (the low u32 of
/// the `UniqueSystemId`).
pub fn seconds_of_iceoryx2_id(id: u128) -> u32 {
    id as u32
}

/// A publisher of a service and the node that owns it, for reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PublisherNode {
    /// The iceoryx2 `UniquePublisherId` value (the origin of its samples).
    pub origin: u128,
    /// The owning node's name (`rtbot-<prefix>-<role>` for the stack's own processes).
    pub node_name: Option<String>,
    /// The owning process's id.
    pub pid: Option<i32>,
    /// The owning node is alive.
    pub alive: bool,
}

impl std::fmt::Display for PublisherNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.node_name, self.pid) {
            (Some(n), Some(p)) => write!(f, "node `{n}` (pid {p}, publisher {:032x})", self.origin),
            (Some(n), None) => write!(f, "node `{n}` (publisher {:032x})", self.origin),
            (None, Some(p)) => write!(f, "a node that is gone (pid {p}, publisher {:032x})", self.origin),
            (None, None) => write!(f, "publisher {:032x} (node unknown: gone)", self.origin),
        }
    }
}

impl<S: IoxService> Ipc<S> {
    /// The publishers connected to `service` now, with their nodes' names and pids.
    /// Allocates and reads iceoryx2's node files: call it off the control loop.
    pub fn publisher_nodes<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
    ) -> Result<Vec<PublisherNode>, PortError> {
        use iceoryx2::node::NodeView;
        use iceoryx2::service::port_factory::PortFactory as _;
        let factory = self.pubsub::<T>(service, 1)?;
        let mut pubs = Vec::new();
        factory.dynamic_config().list_publishers(|d| {
            pubs.push((d.publisher_id.value(), d.node_id.value()));
            CallbackProgression::Continue
        });
        let mut nodes = Vec::new();
        let _ = Node::<S>::list(self.node.config(), |state| {
            let (id, details, alive) = match &state {
                NodeState::Alive(v) => (v.id().value(), v.details().clone(), true),
                NodeState::Dead(v) => (v.id().value(), v.details().clone(), false),
                _ => return CallbackProgression::Continue,
            };
            if let Some(d) = details {
                nodes.push((id, d.name().as_str().to_string(), d.process_id().value(), alive));
            }
            CallbackProgression::Continue
        });
        Ok(pubs
            .into_iter()
            .map(|(origin, node)| {
                let n = nodes.iter().find(|(id, ..)| *id == node);
                PublisherNode {
                    origin,
                    node_name: n.map(|n| n.1.clone()),
                    pid: n.map(|n| n.2),
                    alive: n.is_some_and(|n| n.3),
                }
            })
            .collect())
    }

    /// Whether the publisher `origin` of `service` is alive: `Some(false)` when it is no
    /// longer connected to the service (iceoryx2 removed it with its dead node) or its
    /// node is dead, `Some(true)` when its node is alive, `None` when that cannot be told
    /// (the service or the node could not be read). Reads iceoryx2's shared memory and
    /// node files: off the control loop.
    pub fn publisher_alive<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        origin: u128,
    ) -> Option<bool> {
        use iceoryx2::node::NodeView;
        use iceoryx2::service::port_factory::PortFactory as _;
        let factory = self.pubsub::<T>(service, 1).ok()?;
        let mut node = None;
        factory.dynamic_config().list_publishers(|d| {
            if d.publisher_id.value() == origin {
                node = Some(d.node_id.value());
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        let Some(node) = node else { return Some(false) };
        let mut alive = None;
        Node::<S>::list(self.node.config(), |state| {
            match &state {
                NodeState::Alive(v) if v.id().value() == node => alive = Some(true),
                NodeState::Dead(v) if v.id().value() == node => alive = Some(false),
                _ => return CallbackProgression::Continue,
            }
            CallbackProgression::Stop
        })
        .ok()?;
        alive
    }

    /// Reports of the publishers in `ledger` that sent at least one bad sample or were
    /// refused as not the owner, named where they are still connected to `service`. Off
    /// the control loop.
    pub fn bad_sender_reports<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        ledger: &crate::senders::SenderLedger,
    ) -> Vec<crate::senders::SenderReport> {
        let nodes = self.publisher_nodes::<T>(service).unwrap_or_default();
        ledger
            .records()
            .filter(|r| r.refused_any())
            .map(|r| {
                let n = nodes.iter().find(|p| p.origin == r.origin);
                crate::senders::SenderReport::new(
                    service,
                    r,
                    ledger.ignore_after(),
                    n.and_then(|n| n.node_name.clone()),
                    Some(n.and_then(|n| n.pid).unwrap_or(pid_of_iceoryx2_id(r.origin) as i32)),
                )
            })
            .collect()
    }

    /// [`Ipc::publisher_nodes`] for one origin; when it is gone, no name and the pid
    /// from the id ([`pid_of_iceoryx2_id`]).
    pub fn describe_publisher<T: Debug + ZeroCopySend + Copy + 'static>(
        &self,
        service: &str,
        origin: u128,
    ) -> PublisherNode {
        self.publisher_nodes::<T>(service).ok().and_then(|v| v.into_iter().find(|p| p.origin == origin)).unwrap_or(
            PublisherNode { origin, node_name: None, pid: Some(pid_of_iceoryx2_id(origin) as i32), alive: false },
        )
    }
}

/// Loan a sample, zero it in place, let `fill` write it, and send it: the payload is
/// written directly in shared memory. Returns the number of subscribers reached.
#[inline]
pub fn publish_in_place<S: IoxService, T: Debug + ZeroCopySend + Copy>(
    publisher: &Publisher<S, T, ()>,
    fill: impl FnOnce(&mut T),
) -> Result<usize, iceoryx2::port::SendError> {
    let mut s = publisher.loan_uninit().map_err(iceoryx2::port::SendError::from)?;
    // SAFETY: every sample type of the contract is plain old data (integers, floats and
    // arrays of them), for which all-zero bytes are a valid value.
    let mut s = unsafe {
        std::ptr::write_bytes(s.payload_mut().as_mut_ptr(), 0, 1);
        s.assume_init()
    };
    fill(s.payload_mut());
    s.send()
}

/// Drain a subscriber, passing each sample to `f` (in arrival order). Returns how many
/// were received. Allocation-free.
#[inline]
pub fn drain<S: IoxService, T: Debug + ZeroCopySend + Copy>(
    sub: &Subscriber<S, T, ()>,
    mut f: impl FnMut(&T),
) -> usize {
    let mut n = 0;
    while let Ok(Some(s)) = sub.receive() {
        f(s.payload());
        n += 1;
    }
    n
}

/// Wait up to `timeout` for an event on `listener`, draining every pending one.
/// Returns whether any arrived.
#[inline]
pub fn wait_event<S: IoxService>(listener: &Listener<S>, timeout: Duration) -> bool {
    let mut got = false;
    let _ = listener.timed_wait(|_| got = true, timeout);
    got
}

/// Drain a subscriber like [`drain`], also passing each sample's origin: the value of
/// the iceoryx2 `UniquePublisherId` of its publisher (written by iceoryx2, not by the
/// payload, so a peer cannot pose as another). Allocation-free.
#[inline]
pub fn drain_from<T: Debug + ZeroCopySend + Copy>(sub: &Subscriber<Svc, T, ()>, mut f: impl FnMut(u128, &T)) -> usize {
    let mut n = 0;
    while let Ok(Some(s)) = sub.receive() {
        f(s.origin().value(), s.payload());
        n += 1;
    }
    n
}

/// Drain pending events without waiting.
#[inline]
pub fn take_events<S: IoxService>(listener: &Listener<S>) -> bool {
    let mut got = false;
    let _ = listener.try_wait(|_| got = true);
    got
}
