//! One robot, one controller, one hardware side. The command, state and telemetry
//! services take one publisher each (iceoryx2's `max_publishers(1)`; a second one is
//! refused when it is created, [`crate::ports::PortError::Owned`]); and every receiver
//! takes samples of one publisher only ([`Owner`]): the first valid one it hears, until
//! that one has been silent for a take-over time (the hardware's watchdog, the
//! controller's state timeout), or until the receiver finds it gone ([`Owner::release`]:
//! the monitor looks the owner up in iceoryx2 when another publisher's sample comes). A
//! sample of another publisher meanwhile is refused ([`Reject::NotOwner`]), counted and
//! its publisher named; it is not a bad sample ([`crate::senders`] does not count it
//! towards ignoring its publisher). So a new controller can take over an arm its dead
//! predecessor left in a safe stop, and never one a live controller commands.

use crate::wire::Reject;

/// Other publishers an [`Owner`] remembers (for naming them at the end).
pub const INTRUDERS_KEPT: usize = 4;

/// The one publisher a receiver takes samples from; see the module docs. Fixed size,
/// no allocation: fit for the control loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Owner {
    origin: Option<u128>,
    since_ns: u64,
    last_ns: u64,
    takeover_ns: u64,
    /// Samples refused because another publisher owns the service.
    pub refused: u64,
    /// Owners so far (a take-over after a restart makes a new one).
    pub owners: u64,
    /// The first other publishers refused.
    pub intruders: [Option<u128>; INTRUDERS_KEPT],
}

impl Owner {
    /// A receiver whose owner may be taken over after `takeover_ns` of silence.
    pub fn new(takeover_ns: u64) -> Self {
        Owner {
            origin: None,
            since_ns: 0,
            last_ns: 0,
            takeover_ns,
            refused: 0,
            owners: 0,
            intruders: [None; INTRUDERS_KEPT],
        }
    }

    /// A valid sample of `origin` at `now_ns`: `Ok` if it is (or now becomes) the owner.
    #[inline]
    pub fn admit(&mut self, origin: u128, now_ns: u64) -> Result<(), Reject> {
        match self.origin {
            Some(o) if o == origin => {}
            Some(_) if now_ns.saturating_sub(self.last_ns) <= self.takeover_ns => {
                self.refused += 1;
                if !self.intruders.contains(&Some(origin))
                    && let Some(slot) = self.intruders.iter_mut().find(|s| s.is_none())
                {
                    *slot = Some(origin);
                }
                return Err(Reject::NotOwner { owner_for_ms: now_ns.saturating_sub(self.since_ns) / 1_000_000 });
            }
            _ => {
                self.origin = Some(origin);
                self.since_ns = now_ns;
                self.owners += 1;
            }
        }
        self.last_ns = now_ns;
        Ok(())
    }

    /// The owner is gone (its publisher left the service, or its node is dead, as the
    /// receiver looked up): the next valid sample of any publisher takes over at once.
    pub fn release(&mut self) {
        self.origin = None;
    }

    /// The owner now, if any.
    pub fn origin(&self) -> Option<u128> {
        self.origin
    }

    /// The other publishers refused (the first [`INTRUDERS_KEPT`]).
    pub fn intruders(&self) -> impl Iterator<Item = u128> + '_ {
        self.intruders.iter().flatten().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_publisher_owns_until_it_is_silent_for_the_takeover_time() {
        let mut o = Owner::new(100);
        assert_eq!(o.admit(1, 1000), Ok(()));
        assert_eq!(o.admit(1, 1050), Ok(()));
        assert!(matches!(o.admit(2, 1100), Err(Reject::NotOwner { .. })), "the owner is alive");
        assert!(matches!(o.admit(2, 1150), Err(Reject::NotOwner { .. })), "its last sample was 100 ns ago");
        assert_eq!(o.admit(2, 1151), Ok(()), "silent for longer than the take-over time");
        assert_eq!((o.origin(), o.owners, o.refused), (Some(2), 2, 2));
        assert_eq!(o.intruders().collect::<Vec<_>>(), vec![2]);
        assert!(matches!(o.admit(1, 1200), Err(Reject::NotOwner { .. })), "the old owner cannot take it back at once");
    }

    #[test]
    fn a_released_owner_is_taken_over_at_once() {
        let mut o = Owner::new(100);
        assert_eq!(o.admit(1, 1000), Ok(()));
        o.release();
        assert_eq!(o.admit(2, 1001), Ok(()), "the owner is gone: no wait for the take-over time");
        assert_eq!((o.origin(), o.owners, o.refused), (Some(2), 2, 0));
        assert!(matches!(o.admit(3, 1002), Err(Reject::NotOwner { .. })), "the new owner is alive");
    }
}
