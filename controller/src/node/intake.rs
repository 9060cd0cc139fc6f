//! What comes in each tick: the newest valid state (never blocking) and operator
//! requests. Every sample is validated; a bad one is counted by reason and never used.

use super::stats::Counters;
use crate::step::{Controller, Measured};
use contract::ownership::Owner;
use contract::ports::{Svc, drain_from};
use contract::senders::SenderLedger;
use contract::wire::{
    Expect, OperatorSample, Ranges, Reject, SequenceTracker, StateSample, TelemetryFlags, kind, mode, operator_request,
};
use iceoryx2::port::subscriber::Subscriber;

/// The state the tick uses: validated and fresh.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FreshState<const N: usize> {
    /// The measurement.
    pub measured: Measured<N>,
    /// The state's publish time (ns).
    pub publish_ns: u64,
    /// Its sequence number.
    pub sequence: u64,
    /// The state's time in this process's clock: its publish time, or (remote hardware,
    /// whose clock is another) its arrival here (ns).
    pub local_ns: u64,
    /// The instant the measurement describes (ns): its `measured_at_ns`, or its
    /// publish time from a driver that leaves it 0.
    pub measured_at_ns: u64,
}

/// The newest valid state and the accounting of the state stream.
pub(crate) struct StateIntake<const N: usize> {
    /// The newest valid state (fresh or not).
    pub newest: Option<StateSample>,
    tracker: SequenceTracker,
    /// Command delivery latency reported by the newest state (ns; 0 if unknown).
    pub last_delivery_ns: u64,
    /// Publishers of states; a run of bad samples gets one ignored.
    pub senders: SenderLedger,
    /// The one hardware side states are taken from ([`contract::ownership`]).
    pub owner: Owner,
    expect: Expect,
    ranges: Ranges<N>,
    /// A state older than this is stale (ns).
    timeout_ns: u64,
    /// A state published more than this after the wake-up is from the future (ns).
    future_ns: u64,
    /// The hardware is remote (`--remote-hardware`): its clock is another.
    remote: bool,
    /// When the newest valid state was taken, in this process's clock (ns).
    arrival_ns: u64,
}

impl<const N: usize> StateIntake<N> {
    pub fn new(expect: Expect, ranges: Ranges<N>, timeout_ns: u64, future_ns: u64, remote: bool) -> Self {
        StateIntake {
            newest: None,
            tracker: SequenceTracker::default(),
            last_delivery_ns: 0,
            senders: SenderLedger::default(),
            owner: Owner::new(timeout_ns),
            expect,
            ranges,
            timeout_ns,
            future_ns,
            remote,
            arrival_ns: 0,
        }
    }

    /// Drain the subscriber, keep the newest valid sample, count the rest. Returns
    /// `STATE_REJECTED` when one was rejected.
    #[inline]
    pub fn drain(
        &mut self,
        sub: &Subscriber<Svc, StateSample, ()>,
        counters: &mut Counters,
        now_ns: u64,
    ) -> TelemetryFlags {
        let mut flags = TelemetryFlags::empty();
        let (senders, expect, ranges, owner) = (&mut self.senders, &self.expect, &self.ranges, &mut self.owner);
        let remote = self.remote;
        let mut check = |origin: u128, s: &StateSample| -> Result<(), Reject> {
            // A remote hardware's publish times are in its clock: never "from the future" of ours.
            if remote {
                s.validate(expect, ranges)?
            } else {
                s.validate_at(expect, ranges, now_ns)?
            }
            owner.admit(origin, now_ns)
        };
        drain_from(sub, |origin, s| match senders.judge(origin, now_ns, || check(origin, s)) {
            Ok(()) => {
                self.tracker.observe(&s.header);
                self.arrival_ns = now_ns;
                // Receipt minus publish is a delivery time only within one clock.
                if !remote && s.command_sequence > 0 && s.command_receive_ns >= s.command_publish_ns {
                    self.last_delivery_ns = s.command_receive_ns - s.command_publish_ns;
                }
                self.newest = Some(*s);
            }
            Err(r) => {
                counters.reject_state(r);
                flags |= TelemetryFlags::STATE_REJECTED;
            }
        });
        flags
    }

    /// The newest state if it is fresh at `wake_ns`: published at most the state
    /// timeout ago, and not from the future.
    #[inline]
    pub fn fresh(&self, wake_ns: u64) -> Option<FreshState<N>> {
        let s = self.newest.as_ref()?;
        let t = s.header.publish_time_ns;
        let measured_at_ns = if s.measured_at_ns > 0 { s.measured_at_ns } else { t };
        let (fresh, local_ns, measured_at_ns) = if self.remote {
            // Remote hardware: arrived at most the timeout ago; its measurement instant
            // moved into this clock by the arrival, keeping its distance to the publish.
            let a = self.arrival_ns;
            (wake_ns.saturating_sub(a) <= self.timeout_ns, a, a.saturating_sub(t.saturating_sub(measured_at_ns)))
        } else {
            (
                wake_ns.saturating_sub(t) <= self.timeout_ns && t <= wake_ns.saturating_add(self.future_ns),
                t,
                measured_at_ns,
            )
        };
        fresh.then(|| FreshState {
            measured: Measured::from(s),
            publish_ns: t,
            sequence: s.header.sequence,
            local_ns,
            measured_at_ns,
        })
    }

    /// The newest state comes from position-controlled hardware.
    pub fn position_hardware(&self) -> bool {
        self.newest.as_ref().is_some_and(|s| s.control_mode == mode::POSITION)
    }
}

/// Operator requests (rare; no allocation): validated, applied in arrival order.
#[derive(Default)]
pub(crate) struct OperatorIntake {
    /// Publishers of operator requests.
    pub senders: SenderLedger,
}

impl OperatorIntake {
    /// Apply every pending request to `ctl`; returns whether one asked to stop the run.
    #[inline]
    pub fn drain<const N: usize>(
        &mut self,
        sub: &Subscriber<Svc, OperatorSample, ()>,
        expect: &Expect,
        ctl: &mut Controller<N>,
        counters: &mut Counters,
        now_ns: u64,
    ) -> bool {
        let mut stop = false;
        let senders = &mut self.senders;
        drain_from(sub, |origin, o| {
            let verdict = senders.judge(origin, now_ns, || {
                o.header.check(kind::OPERATOR, expect)?;
                match o.request {
                    operator_request::RESUME | operator_request::HOLD | operator_request::STOP => Ok(()),
                    other => Err(Reject::UnknownCode(other)),
                }
            });
            match verdict {
                Ok(()) => match o.request {
                    operator_request::RESUME => ctl.request_resume(),
                    operator_request::HOLD => ctl.request_hold(),
                    _ => stop = true,
                },
                Err(_) => counters.rejected_operator += 1,
            }
        });
        stop
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use contract::names::Prefix;
    use contract::ports::{Ipc, publish_in_place};
    use contract::scenario::Scenario;
    use contract::wire::{FUTURE_MARGIN_NS, Header};

    #[test]
    fn a_state_published_in_the_future_is_refused_and_counted_by_its_reason() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/scenarios/default.toml");
        let model = Scenario::load(std::path::Path::new(path)).unwrap().robot.chain.into_model::<3>().unwrap();
        let expect = Expect::for_model(&model);
        let prefix = Prefix::new(&format!("t{}-intake-future", std::process::id())).unwrap();
        let ipc = Ipc::new(&prefix, "intake-test").unwrap();
        let (publisher, sub) = (ipc.state_publisher().unwrap(), ipc.state_subscriber(16).unwrap());
        let mut intake =
            StateIntake::<3>::new(expect, Ranges::from_model(&model, 0.2, 3.0), 20_000_000, 1_000_000, false);
        // The intake's clock is the real one: the check reads it again before refusing.
        let now = rtsys::clock::now_ns();
        for (seq, t) in [(1, now), (2, now + 2_000_000_000), (3, now + FUTURE_MARGIN_NS / 2)] {
            publish_in_place(&publisher, |s| {
                s.header = Header::new(kind::STATE, &expect, 1);
                (s.header.sequence, s.header.publish_time_ns) = (seq, t);
                s.control_mode = mode::TORQUE;
                s.q[..3].copy_from_slice(&[0.0, 0.7, -0.7]);
            })
            .unwrap();
        }
        let mut c = Counters::default();
        let flags = intake.drain(&sub, &mut c, now);
        assert!(flags.contains(TelemetryFlags::STATE_REJECTED));
        let code = Reject::CODE_NAMES.iter().position(|n| *n == "future_publish_time").unwrap();
        assert_eq!((c.rejected_states, c.rejected_by_code[code]), (1, 1));
        assert!(matches!(c.first_reject, Some(Reject::FromTheFuture { margin_ns: FUTURE_MARGIN_NS, .. })));
        // Within the margin is not the future: the newest state is the third.
        assert_eq!(intake.newest.map(|s| s.header.sequence), Some(3));
    }
}
