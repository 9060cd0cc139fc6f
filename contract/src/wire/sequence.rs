//! Sequence accounting: gaps (lost samples), restarts, and the sender id.

use super::samples::Header;

/// Tracks one sender's sequence numbers: gaps (missed samples) and restarts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SequenceTracker {
    /// Sender of the last sample.
    pub sender_id: u64,
    /// Its last sequence number.
    pub last: u64,
    /// Samples missed (gaps) so far.
    pub missed: u64,
    /// Senders seen (restarts of the peer count here).
    pub senders: u64,
    /// Samples that came out of order or twice.
    pub out_of_order: u64,
}

impl SequenceTracker {
    /// Account for a sample; returns the number missed just before it.
    #[inline]
    pub fn observe(&mut self, h: &Header) -> u64 {
        if h.sender_id != self.sender_id || self.senders == 0 {
            self.sender_id = h.sender_id;
            self.senders += 1;
            self.last = h.sequence;
            return 0;
        }
        if h.sequence <= self.last {
            self.out_of_order += 1;
            return 0;
        }
        let gap = h.sequence - self.last - 1;
        self.missed += gap;
        self.last = h.sequence;
        gap
    }
}

/// A fresh, random sender id (time and pid mixed through [`robot::rng::splitmix64`]; never 0).
pub fn new_sender_id() -> u64 {
    let mut seed = rtsys::clock::now_ns() ^ ((std::process::id() as u64) << 32);
    robot::rng::splitmix64(&mut seed) | 1
}
