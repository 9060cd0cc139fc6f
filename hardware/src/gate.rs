//! Every received command is validated before the hardware sees it: the header, every
//! number against the model's ranges, and the release time against the clock. A bad
//! one is counted by reason and never applied; a publisher of too many bad commands in
//! a row is ignored for a while ([`contract::senders`]).

use crate::command::JointCommand;
use contract::ownership::Owner;
use contract::ports::{Svc, drain_from};
use contract::senders::SenderLedger;
use contract::wire::{CommandSample, Expect, Ranges, Reject};
use iceoryx2::port::subscriber::Subscriber;
use rtsys::clock::now_ns;

/// A command released more than this long ago is refused (ns; in hardware clock mode the
/// watchdog time instead: [`CommandGate::with_max_age`]).
pub const RELEASE_MAX_AGE_NS: u64 = 1_000_000_000;

/// What a command is checked against.
#[derive(Clone, Copy, Debug)]
struct Checks<const N: usize> {
    expect: Expect,
    ranges: Ranges<N>,
    period_ns: u64,
    max_age_ns: u64,
}

impl<const N: usize> Checks<N> {
    /// Whether a release time is acceptable at `now`: at most 1 s in the past and at
    /// most two periods ahead. One more than two periods ahead is read against the
    /// clock once more: the caller may have been preempted between taking `now` and
    /// draining (a 1-hour soak had 4 such false rejects without this).
    #[inline]
    fn release_ok(&self, release_ns: u64, now: u64) -> bool {
        let ahead = 2 * self.period_ns;
        release_ns.saturating_add(self.max_age_ns) >= now
            && (release_ns <= now.saturating_add(ahead) || release_ns <= now_ns().saturating_add(ahead))
    }

    #[inline]
    fn check(&self, cmd: &CommandSample, now: u64) -> Result<JointCommand<N>, Reject> {
        cmd.validate(&self.expect, &self.ranges)?;
        if !self.release_ok(cmd.release_time_ns, now) {
            return Err(Reject::OutOfRange {
                field: "release_time_ns",
                index: 0,
                value: cmd.release_time_ns as f64,
                limit: now as f64,
            });
        }
        JointCommand::try_from(cmd)
    }
}

/// The validation of received commands.
pub struct CommandGate<const N: usize> {
    checks: Checks<N>,
    /// Publishers of commands.
    pub senders: SenderLedger,
    /// The one controller commands are taken from ([`contract::ownership`]).
    pub owner: Owner,
}

impl<const N: usize> CommandGate<N> {
    /// A gate for a model's `expect`ed header and `ranges`, at a period of `period_ns`;
    /// another controller may take over after `takeover_ns` of silence of the owner
    /// (the watchdog: by then the arm is in safe stop).
    pub fn new(expect: Expect, ranges: Ranges<N>, period_ns: u64, takeover_ns: u64) -> Self {
        CommandGate {
            checks: Checks { expect, ranges, period_ns, max_age_ns: RELEASE_MAX_AGE_NS },
            senders: SenderLedger::default(),
            owner: Owner::new(takeover_ns),
        }
    }

    /// Refuse commands released more than `max_age_ns` ago. In hardware clock mode a
    /// command is released at the publish time of the state it answers (this clock), and
    /// one older than the watchdog time would be applied after the watchdog should have
    /// stopped the arm (a link that delivers late, a bridge across machines).
    pub fn with_max_age(mut self, max_age_ns: u64) -> Self {
        self.checks.max_age_ns = max_age_ns;
        self
    }

    /// Drain the subscriber: the newest valid command, each invalid one passed to
    /// `on_reject`. Allocation-free.
    #[inline]
    pub fn drain(
        &mut self,
        sub: &Subscriber<Svc, CommandSample, ()>,
        now: u64,
        mut on_reject: impl FnMut(Reject),
    ) -> Option<JointCommand<N>> {
        let mut newest = None;
        let (checks, senders, owner) = (&self.checks, &mut self.senders, &mut self.owner);
        drain_from(sub, |origin, cmd| {
            let mut decoded = None;
            let verdict = senders.judge(origin, now, || {
                let c = checks.check(cmd, now)?;
                owner.admit(origin, now)?;
                decoded = Some(c);
                Ok(())
            });
            match verdict {
                Ok(()) => newest = decoded,
                Err(r) => on_reject(r),
            }
        });
        newest
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use contract::wire::{Header, kind};
    use robot::Model;

    const PERIOD: u64 = 1_000_000;
    const MAX_AGE: u64 = 20 * PERIOD;

    fn checks() -> (Checks<3>, Model<3>) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let m = robot::spec::RobotSpec::parse(&text, path).unwrap().chain.into_model::<3>().unwrap();
        let c = Checks {
            expect: Expect::for_model(&m),
            ranges: Ranges::from_model(&m, 0.2, 3.0),
            period_ns: PERIOD,
            max_age_ns: MAX_AGE,
        };
        (c, m)
    }

    /// A valid hold command released at `release`.
    fn command(c: &Checks<3>, m: &Model<3>, release: u64) -> CommandSample {
        let mut s = CommandSample { header: Header::new(kind::COMMAND, &c.expect, 7), ..Default::default() };
        for (i, j) in m.joints.iter().enumerate() {
            let mid = 0.5 * (j.limit.lower_rad + j.limit.upper_rad);
            s.q_d[i] = if mid.is_finite() { mid } else { 0.0 };
        }
        s.release_time_ns = release;
        s
    }

    #[test]
    fn a_late_command_is_refused_as_late_and_one_from_the_future_as_bad() {
        let (c, m) = checks();
        let now = now_ns();
        let ok = c.check(&command(&c, &m, now), now);
        assert!(ok.is_ok(), "released now: valid, got {:?}", ok.err());
        let late = c.check(&command(&c, &m, now - MAX_AGE - 1), now).unwrap_err();
        assert!(late.is_late(), "{late}");
        let early = c.check(&command(&c, &m, now + 10 * PERIOD + 1_000_000_000), now).unwrap_err();
        assert!(!early.is_late(), "{early}");
        // Twenty late commands in a row leave the sender heard: the next valid one is used.
        let mut ledger = SenderLedger::default();
        for _ in 0..20 {
            let r = ledger.judge(7, now, || c.check(&command(&c, &m, now - MAX_AGE - 1), now).map(drop));
            assert!(r.is_err_and(|e| e.is_late()));
        }
        assert!(ledger.judge(7, now, || c.check(&command(&c, &m, now), now).map(drop)).is_ok());
    }
}
