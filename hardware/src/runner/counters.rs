//! What the runner counts.

use contract::wire::Reject;

/// Counters of the hardware loop.
#[derive(Default, Debug)]
pub(crate) struct Counters {
    /// Periods simulated or exchanged with the bus.
    pub periods: u64,
    /// Commands applied.
    pub commands: u64,
    /// Commands rejected (validation or the hardware's own refusal).
    pub rejected: u64,
    /// Of those, commands of an ignored publisher (dropped unread).
    pub ignored: u64,
    /// Rejected commands per [`Reject::code`].
    pub rejected_by_code: [u64; Reject::CODES],
    /// Periods that passed without a fresh command.
    pub missed: u64,
    /// The first reason a command was rejected.
    pub first_reject: Option<Reject>,
}

impl Counters {
    /// Count a rejected command by reason, keeping the first reason.
    pub fn reject(&mut self, r: Reject) {
        self.rejected += 1;
        self.ignored += u64::from(matches!(r, Reject::IgnoredSender { .. }));
        self.rejected_by_code[r.code()] += 1;
        self.first_reject.get_or_insert(r);
    }
}
