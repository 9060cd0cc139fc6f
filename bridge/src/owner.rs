//! One sender per stream across the network: the bridge that imports commands, states or
//! telemetry follows one sender (the header's `sender_id`) at a time, as the contract's
//! ownership rule does on one machine (on the importing machine every imported sample
//! has the bridge's one iceoryx2 publisher as its origin, so the receivers there cannot
//! tell two remote senders apart: this check is the one that can). Another sender is refused while the owner is alive (it sent
//! within [`TAKEOVER_NS`]); after that silence the next sender takes over, so a restarted
//! controller (a new `sender_id`) resumes the robot within that time.

/// How long an owner must have been silent before another sender may take over (ns).
pub const TAKEOVER_NS: u64 = 500_000_000;

/// The owner of one imported stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Owner {
    current: Option<(u64, u64)>,
    takeovers: u64,
}

impl Owner {
    /// Judge a sample of `sender_id` arriving at `now_ns`: `Ok` to forward it, or
    /// `Err(owner)` naming the live owner it competes with.
    pub fn admit(&mut self, sender_id: u64, now_ns: u64) -> Result<(), u64> {
        match self.current {
            Some((id, _)) if id == sender_id => {
                self.current = Some((id, now_ns));
                Ok(())
            }
            Some((id, last)) if now_ns.saturating_sub(last) < TAKEOVER_NS => Err(id),
            previous => {
                if previous.is_some() {
                    self.takeovers += 1;
                }
                self.current = Some((sender_id, now_ns));
                Ok(())
            }
        }
    }

    /// The current owner's sender id.
    pub fn sender(&self) -> Option<u64> {
        self.current.map(|c| c.0)
    }

    /// How often another sender took over after the owner fell silent.
    pub fn takeovers(&self) -> u64 {
        self.takeovers
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_sender_is_refused_while_the_owner_lives_and_takes_over_after() {
        let mut o = Owner::default();
        assert_eq!(o.admit(7, 1_000), Ok(()));
        assert_eq!(o.admit(7, 2_000), Ok(()));
        assert_eq!(o.admit(9, 3_000), Err(7));
        // The owner keeps sending: still refused.
        assert_eq!(o.admit(7, TAKEOVER_NS), Ok(()));
        assert_eq!(o.admit(9, TAKEOVER_NS + TAKEOVER_NS - 1), Err(7));
        // Silent for the whole takeover time: the other one takes over.
        assert_eq!(o.admit(9, 2 * TAKEOVER_NS), Ok(()));
        assert_eq!((o.sender(), o.takeovers()), (Some(9), 1));
        assert_eq!(o.admit(7, 2 * TAKEOVER_NS + 1), Err(9));
    }
}
