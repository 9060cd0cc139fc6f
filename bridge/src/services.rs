//! The services a bridge can carry, their Zenoh key expressions, and the presets of what
//! each machine forwards in which direction.

use contract::names::Prefix;
use contract::wire::{CommandSample, Header, OperatorSample, StateSample, TelemetrySample, kind};
use iceoryx2::prelude::ZeroCopySend;
use std::fmt::Debug;

/// A publish-subscribe service of the contract that can cross the network.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Service {
    /// Controller to hardware.
    Command,
    /// Hardware to controller and monitors.
    State,
    /// Controller to monitors.
    Telemetry,
    /// Operators to the controller.
    Operator,
}

/// A service name that is not one of the contract's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown service `{0}`: use command, state, telemetry or operator")]
pub struct UnknownService(pub String);

impl Service {
    /// Every service, in a fixed order.
    pub const ALL: [Service; 4] = [Service::Command, Service::State, Service::Telemetry, Service::Operator];

    /// The service's name, as in `rtbot/<prefix>/<name>`.
    pub fn name(self) -> &'static str {
        match self {
            Service::Command => "command",
            Service::State => "state",
            Service::Telemetry => "telemetry",
            Service::Operator => "operator",
        }
    }

    /// Parse a name.
    pub fn parse(s: &str) -> Result<Service, UnknownService> {
        Service::ALL.into_iter().find(|x| x.name() == s.trim()).ok_or_else(|| UnknownService(s.to_string()))
    }

    /// Parse a comma-separated list (empty: none).
    pub fn parse_list(s: &str) -> Result<Vec<Service>, UnknownService> {
        s.split(',').filter(|p| !p.trim().is_empty()).map(Service::parse).collect()
    }

    /// The iceoryx2 service name and, the same text, the Zenoh key expression:
    /// `rtbot/<prefix>/<service>`.
    pub fn key(self, prefix: &Prefix) -> String {
        match self {
            Service::Command => prefix.command(),
            Service::State => prefix.state(),
            Service::Telemetry => prefix.telemetry(),
            Service::Operator => prefix.operator(),
        }
    }

    /// Whether an import takes this stream from one sender at a time ([`crate::owner`]):
    /// commands (one controller), states (one hardware side) and telemetry (the one
    /// controller's); operator requests come from any operator.
    pub fn has_one_sender(self) -> bool {
        !matches!(self, Service::Operator)
    }

    /// The event service notified after each sample of this service, if the contract has one.
    pub fn event(self, prefix: &Prefix) -> Option<String> {
        match self {
            Service::Command => Some(prefix.command_event()),
            Service::State => Some(prefix.state_event()),
            Service::Telemetry | Service::Operator => None,
        }
    }

    /// The sample size (bytes) the service carries.
    pub fn sample_size(self) -> usize {
        match self {
            Service::Command => std::mem::size_of::<CommandSample>(),
            Service::State => std::mem::size_of::<StateSample>(),
            Service::Telemetry => std::mem::size_of::<TelemetrySample>(),
            Service::Operator => std::mem::size_of::<OperatorSample>(),
        }
    }
}

/// A sample type of the contract, with its kind and header.
pub trait Wire: Copy + Debug + Default + ZeroCopySend + Send + 'static {
    /// `header.kind` of this type.
    const KIND: u16;
    /// The header.
    fn header(&self) -> &Header;
}

impl Wire for CommandSample {
    const KIND: u16 = kind::COMMAND;
    fn header(&self) -> &Header {
        &self.header
    }
}
impl Wire for StateSample {
    const KIND: u16 = kind::STATE;
    fn header(&self) -> &Header {
        &self.header
    }
}
impl Wire for TelemetrySample {
    const KIND: u16 = kind::TELEMETRY;
    fn header(&self) -> &Header {
        &self.header
    }
}
impl Wire for OperatorSample {
    const KIND: u16 = kind::OPERATOR;
    fn header(&self) -> &Header {
        &self.header
    }
}

/// The bytes of a sample, unchanged (the contract's `#[repr(C)]` layout).
pub fn bytes_of<T: Wire>(t: &T) -> &[u8] {
    // SAFETY: every sample type of the contract is plain old data (integers, floats and
    // arrays of them, with explicit padding fields), so all its bytes are initialized.
    unsafe { std::slice::from_raw_parts((t as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// A sample from bytes, if there are exactly as many as the type has.
pub fn from_bytes<T: Wire>(b: &[u8]) -> Option<T> {
    if b.len() != std::mem::size_of::<T>() {
        return None;
    }
    // SAFETY: the length matches, the read is unaligned, and every bit pattern is a valid
    // value of these plain-old-data types.
    Some(unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<T>()) })
}

/// What one machine forwards: iceoryx2 to Zenoh (`export`) and Zenoh to iceoryx2 (`import`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Directions {
    /// Services read from this machine's iceoryx2 and published to Zenoh.
    pub export: Vec<Service>,
    /// Services received from Zenoh and published into this machine's iceoryx2.
    pub import: Vec<Service>,
}

/// A service listed in both directions (it would loop back).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("service `{}` is listed both to export and to import: a bridge forwards each service in one direction only", .0.name())]
pub struct BothWays(pub Service);

impl Directions {
    /// Check that no service goes both ways, and drop duplicates.
    pub fn new(mut export: Vec<Service>, mut import: Vec<Service>) -> Result<Directions, BothWays> {
        export.sort();
        export.dedup();
        import.sort();
        import.dedup();
        if let Some(s) = export.iter().find(|s| import.contains(s)) {
            return Err(BothWays(*s));
        }
        Ok(Directions { export, import })
    }
}

/// What a machine is, and so what its bridge forwards by default.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Role {
    /// The whole loop runs here; remote monitors and operators connect: export command,
    /// state, telemetry; import operator.
    Loop,
    /// The arm's computer (the hardware side runs here): export state; import command.
    Hardware,
    /// The control PC of a remote hardware side: export command, telemetry; import state, operator.
    Controller,
    /// A remote monitor: import command, state, telemetry.
    Observe,
    /// A remote operator: export operator.
    Operate,
}

impl Role {
    /// Whether a bridge of this role may run Zenoh on one worker ([`crate::runtime`]), as
    /// it does unless told otherwise: the two ends of a remote arm's command and state
    /// streams. A `loop` bridge serves
    /// remote monitors, whose telemetry waits for room in their queues (congestion
    /// control *block*) inside Zenoh's tasks: with one worker that wait would hold up
    /// every other stream.
    pub fn may_use_one_worker(self) -> bool {
        matches!(self, Role::Hardware | Role::Controller)
    }

    /// The role's default directions.
    pub fn directions(self) -> Directions {
        use Service::*;
        let (e, i) = match self {
            Role::Loop => (vec![Command, State, Telemetry], vec![Operator]),
            Role::Hardware => (vec![State], vec![Command]),
            Role::Controller => (vec![Command, Telemetry], vec![State, Operator]),
            Role::Observe => (vec![], vec![Command, State, Telemetry]),
            Role::Operate => (vec![Operator], vec![]),
        };
        Directions::new(e, i).expect("presets are one-way")
    }

    /// The role's name.
    pub fn name(self) -> &'static str {
        match self {
            Role::Loop => "loop",
            Role::Hardware => "hardware",
            Role::Controller => "controller",
            Role::Observe => "observe",
            Role::Operate => "operate",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_bytes_round_trip_unchanged() {
        let mut c = CommandSample::default();
        c.header.magic = contract::wire::MAGIC;
        c.header.sequence = 42;
        c.q_d[1] = -0.75;
        c.wrench_ff[0] = 10.0;
        let b = bytes_of(&c).to_vec();
        assert_eq!(b.len(), 816);
        assert_eq!(&b[0..4], b"RTB1");
        assert_eq!(u64::from_le_bytes(b[24..32].try_into().unwrap()), 42);
        assert_eq!(f64::from_le_bytes(b[104..112].try_into().unwrap()), -0.75);
        let back: CommandSample = from_bytes(&b).unwrap();
        assert_eq!(back, c);
        assert!(from_bytes::<CommandSample>(&b[..815]).is_none());
        assert!(from_bytes::<StateSample>(&b).is_none());
    }

    #[test]
    fn lists_parse_and_never_go_both_ways() {
        assert_eq!(Service::parse_list("state, command").unwrap(), vec![Service::State, Service::Command]);
        assert_eq!(Service::parse_list("").unwrap(), vec![]);
        assert!(Service::parse_list("state,bogus").is_err());
        assert_eq!(Directions::new(vec![Service::State], vec![Service::State]), Err(BothWays(Service::State)));
        for r in [Role::Loop, Role::Hardware, Role::Controller, Role::Observe, Role::Operate] {
            let d = r.directions();
            assert!(d.export.iter().all(|s| !d.import.contains(s)), "{r:?}");
        }
        let p = Prefix::new("arm1").unwrap();
        assert_eq!(Service::State.key(&p), "rtbot/arm1/state");
        assert_eq!(Service::Command.event(&p).unwrap(), "rtbot/arm1/command-ready");
        assert_eq!(Service::Telemetry.event(&p), None);
    }
}
