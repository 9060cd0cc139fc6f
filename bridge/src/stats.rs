//! What a bridge counts and measures, shared by its threads (off any control loop).

use crate::report::{BridgeLatency, BridgeReport, FlowReport, RefusalsReport};
use crate::services::Service;
use contract::latency::LatencySummary;
use contract::wire::Reject;
use hdrhistogram::Histogram;
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// A latency histogram ([`contract::latency::histogram`]).
pub fn histogram() -> Histogram<u64> {
    contract::latency::histogram().expect("valid histogram bounds")
}

/// Counters of one service in one direction.
#[derive(Default)]
pub struct Flow {
    /// Samples taken in (from iceoryx2 for an export, from Zenoh for an import).
    pub received: AtomicU64,
    /// Samples passed on: for an export, handed to Zenoh (its congestion control may
    /// still drop one on the way; the receiver counts those as sequence gaps); for an
    /// import, published into iceoryx2.
    pub forwarded: AtomicU64,
    /// Refused on arrival, by header reason ([`Reject::code`]).
    pub refused_header: [AtomicU64; Reject::CODES],
    /// Refused on arrival: not the size of the service's sample.
    pub refused_size: AtomicU64,
    /// Refused on arrival: another sender than the stream's live owner.
    pub refused_not_owner: AtomicU64,
    /// Zenoh or iceoryx2 refused to send.
    pub send_errors: AtomicU64,
}

impl Flow {
    fn report(&self) -> FlowReport {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        FlowReport {
            received: get(&self.received),
            forwarded: get(&self.forwarded),
            refused_header: Reject::CODE_NAMES
                .iter()
                .zip(&self.refused_header)
                .map(|(n, c)| (n.to_string(), get(c)))
                .collect(),
            refused_size: get(&self.refused_size),
            refused_not_owner: get(&self.refused_not_owner),
            send_errors: get(&self.send_errors),
        }
    }

    /// Every sample refused on arrival.
    pub fn refused(&self) -> u64 {
        self.refused_header.iter().map(|c| c.load(Ordering::Relaxed)).sum::<u64>()
            + self.refused_size.load(Ordering::Relaxed)
            + self.refused_not_owner.load(Ordering::Relaxed)
    }
}

/// Ticks of (state sequence, arrival ns) kept to match commands with their state.
pub const ARRIVALS: usize = 256;

/// Everything a bridge counts.
pub struct Stats {
    /// Per service, iceoryx2 to Zenoh.
    pub export: [Flow; 4],
    /// Per service, Zenoh to iceoryx2.
    pub import: [Flow; 4],
    /// Where this bridge exports states and imports commands (the hardware's machine):
    /// a state's publish to the arrival here of the command answering it, both in this
    /// machine's clock (ns). Everything but the last iceoryx2 hop to the hardware.
    pub hardware_round_trip: Mutex<Histogram<u64>>,
    /// Where this bridge imports states and exports commands (the controller's machine):
    /// a state's arrival here to the departure of the command answering it (ns).
    pub controller_turnaround: Mutex<Histogram<u64>>,
    /// Round trip of a ping to the nearest other bridge of the prefix (ns).
    pub network_round_trip: Mutex<Histogram<u64>>,
    /// Pings without an answer within their timeout.
    pub pings_lost: AtomicU64,
    /// Recent imported states: (sequence, arrival ns).
    pub state_arrivals: Mutex<[(u64, u64); ARRIVALS]>,
}

impl Default for Stats {
    fn default() -> Self {
        Stats {
            export: Default::default(),
            import: Default::default(),
            hardware_round_trip: Mutex::new(histogram()),
            controller_turnaround: Mutex::new(histogram()),
            network_round_trip: Mutex::new(histogram()),
            pings_lost: AtomicU64::new(0),
            state_arrivals: Mutex::new([(0, 0); ARRIVALS]),
        }
    }
}

fn index(s: Service) -> usize {
    Service::ALL.iter().position(|x| *x == s).unwrap_or(0)
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Stats {
    /// The export counters of a service.
    pub fn out(&self, s: Service) -> &Flow {
        &self.export[index(s)]
    }
    /// The import counters of a service.
    pub fn inn(&self, s: Service) -> &Flow {
        &self.import[index(s)]
    }

    /// Record `v` (ns) into one of the histograms.
    pub fn record(h: &Mutex<Histogram<u64>>, v: u64) {
        lock(h).saturating_record(v.max(1));
    }

    /// Note an imported state's arrival.
    pub fn state_arrived(&self, sequence: u64, at_ns: u64) {
        lock(&self.state_arrivals)[(sequence % ARRIVALS as u64) as usize] = (sequence, at_ns);
    }

    /// When the imported state `sequence` arrived, if it is still known.
    pub fn arrival_of(&self, sequence: u64) -> Option<u64> {
        let (s, t) = lock(&self.state_arrivals)[(sequence % ARRIVALS as u64) as usize];
        (s == sequence && sequence != 0).then_some(t)
    }

    /// Every sample refused on arrival, all services.
    pub fn refused(&self) -> u64 {
        self.import.iter().map(Flow::refused).sum()
    }

    /// The counters and histograms; the name and the service lists are the caller's.
    pub fn report(&self, directions: &crate::services::Directions) -> BridgeReport {
        fn flows<'a>(list: &[Service], f: impl Fn(Service) -> &'a Flow) -> BTreeMap<String, FlowReport> {
            list.iter().map(|s| (s.name().to_string(), f(*s).report())).collect()
        }
        let (tls, access) = crate::refusals::counts();
        let summary = |h: &Mutex<Histogram<u64>>| LatencySummary::of(&lock(h));
        BridgeReport {
            export: flows(&directions.export, |s| self.out(s)),
            import: flows(&directions.import, |s| self.inn(s)),
            refusals: RefusalsReport {
                tls_connections_refused: tls,
                access_denied_messages: access,
                samples_refused_on_arrival: self.refused(),
            },
            latency: BridgeLatency {
                hardware_round_trip: summary(&self.hardware_round_trip),
                controller_turnaround: summary(&self.controller_turnaround),
                network_round_trip: summary(&self.network_round_trip),
            },
            pings_lost: self.pings_lost.load(Ordering::Relaxed),
            ..BridgeReport::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrivals_are_found_by_sequence_until_overwritten() {
        let s = Stats::default();
        s.state_arrived(5, 1000);
        assert_eq!(s.arrival_of(5), Some(1000));
        assert_eq!(s.arrival_of(6), None);
        s.state_arrived(5 + ARRIVALS as u64, 2000);
        assert_eq!(s.arrival_of(5), None);
        assert_eq!(s.arrival_of(0), None);
    }

    #[test]
    fn refusals_add_up_over_reasons_and_services() {
        let s = Stats::default();
        s.inn(Service::Command).refused_header[2].fetch_add(3, Ordering::Relaxed);
        s.inn(Service::Command).refused_not_owner.fetch_add(1, Ordering::Relaxed);
        s.inn(Service::State).refused_size.fetch_add(2, Ordering::Relaxed);
        assert_eq!(s.refused(), 6);
        let d = crate::services::Directions::new(vec![], vec![Service::Command]).unwrap();
        let r = s.report(&d);
        assert_eq!(r.import["command"].refused_header["model_hash"], 3);
        assert_eq!(r.refusals.samples_refused_on_arrival, 6);
        assert!(!r.import.contains_key("state"));
    }
}
