//! The verdict on synthetic runs: a run passes only when it did what it was asked, and
//! each rule that fails says why in one sentence.

mod common;
use common::*;
use contract::wire::{Status, TelemetryFlags, TelemetrySample, phase, stop_cause};
use monitor::verdict::{VerdictRules, judge};
use monitor::{Aggregator, Verdict};

const RATE: f64 = 1000.0;
const TICKS: u64 = 2000;

fn rules() -> VerdictRules {
    VerdictRules::defaults(0.005, 10.0)
}

/// A run of `TICKS` ticks planned for 2 s, in contact at 10 N, tracking 0.1 mm; `tel`
/// and `st` change each tick's samples; `cause` ends it (None: no closing sample).
fn run(
    cause: Option<u32>,
    tel: impl Fn(u64, &mut TelemetrySample),
    st: impl Fn(u64, &mut contract::wire::StateSample),
) -> Aggregator {
    let mut a = aggregator();
    for seq in 1..=TICKS {
        let mut t = telemetry(seq);
        t.planned_duration_s = TICKS as f64 / RATE;
        t.tracking_error_m = 1e-4;
        tel(seq, &mut t);
        a.on_telemetry(&t).unwrap();
        let mut s = contact_state(seq, [10.0, 0.0, 0.0]);
        st(seq, &mut s);
        a.on_state(&s).unwrap();
    }
    if let Some(c) = cause {
        let mut f = telemetry(TICKS + 1);
        f.flags = TelemetryFlags::FINAL;
        f.stop_cause = c;
        f.planned_duration_s = a.planned_duration_s();
        f.t_s = TICKS as f64 / RATE;
        a.on_telemetry(&f).unwrap();
    }
    a
}

fn ok() -> Aggregator {
    run(Some(stop_cause::DURATION), |_, _| {}, |_, _| {})
}

fn reasons(a: &Aggregator, r: &VerdictRules) -> Vec<String> {
    let j = judge(a, r, RATE, Some("test"));
    assert_eq!(j.verdict == Verdict::Pass, j.reasons.is_empty(), "pass iff no reason: {:?}", j.reasons);
    j.reasons
}

fn fails_with(a: &Aggregator, words: &str) {
    let r = reasons(a, &rules());
    assert!(r.iter().any(|s| s.contains(words)), "no reason with `{words}` in {r:?}");
}

#[test]
fn a_run_that_did_what_it_was_asked_passes() {
    assert_eq!(reasons(&ok(), &rules()), Vec::<String>::new());
}

#[test]
fn an_unfinished_or_stopped_or_short_run_fails() {
    fails_with(&run(None, |_, _| {}, |_, _| {}), "incomplete");
    fails_with(&run(Some(stop_cause::OPERATOR), |_, _| {}, |_, _| {}), "an operator stopped the run");
    fails_with(&run(Some(stop_cause::SIGNAL), |_, _| {}, |_, _| {}), "stopped by a signal");
    let short = run(Some(stop_cause::DURATION), |_, t| t.planned_duration_s = 4.0, |_, _| {});
    fails_with(&short, "less than 99 % of the planned");
    assert_eq!(judge(&aggregator(), &rules(), RATE, None).reasons, vec!["the controller ran no tick".to_string()]);
}

#[test]
fn ticks_waiting_for_the_hardware_s_first_state_do_not_cover_the_duration() {
    // The first 100 ticks waited (phase WAITING): with the duration counted from the
    // first state, the run needs 99 % of its 2 s after it: 1900 of 2000 ticks is short.
    let waited = |k: u64, t: &mut TelemetrySample| {
        if k <= 100 {
            t.phase = phase::WAITING;
        }
    };
    let short = run(Some(stop_cause::DURATION), waited, |_, _| {});
    assert_eq!(short.waiting_ticks(), 100);
    fails_with(&short, "the run covered 1900 ticks after the hardware's first state (100 more waited for it)");
    // The same wait in a run planned for 1.9 s, which went on for 1.9 s after it, passes:
    // waiting ticks are no stale states.
    let on = run(
        Some(stop_cause::DURATION),
        |k, t| {
            waited(k, t);
            t.planned_duration_s = 1.9;
        },
        |_, _| {},
    );
    assert_eq!(reasons(&on, &rules()), Vec::<String>::new());
    // A hardware side that never started: every tick waited.
    let never = run(Some(stop_cause::DURATION), |_, t| t.phase = phase::WAITING, |_, _| {});
    fails_with(&never, "the hardware's first state never came: the controller waited all 2000 ticks");
}

#[test]
fn misses_stale_states_rejected_or_ignored_commands_and_safe_stops_fail() {
    let misses = run(
        Some(stop_cause::DURATION),
        |k, t| {
            if k % 100 == 0 {
                t.flags |= TelemetryFlags::DEADLINE_MISS;
            }
        },
        |_, _| {},
    );
    fails_with(&misses, "missed their deadline");
    let j = judge(&misses, &rules(), RATE, None);
    assert_eq!(j.deadline_verdict, Verdict::Fail);
    let stale = run(Some(stop_cause::DURATION), |k, t| t.stale_states_total = k / 50, |_, _| {});
    fails_with(&stale, "without a fresh state");
    let rejected = run(Some(stop_cause::DURATION), |_, _| {}, |k, s| s.rejected_commands = k / 100);
    fails_with(&rejected, "the hardware rejected 20 commands in 2000 ticks");
    let ignored = run(
        Some(stop_cause::DURATION),
        |_, _| {},
        |k, s| {
            s.ignored_commands = k / 1000;
            s.rejected_commands = k / 1000;
        },
    );
    fails_with(&ignored, "the hardware ignored the controller");
    let stops = run(Some(stop_cause::DURATION), |_, _| {}, |k, s| s.safe_stop_events = u64::from(k > 10));
    fails_with(&stops, "1 safe stops");
}

#[test]
fn the_task_must_run_track_and_press() {
    fails_with(&run(Some(stop_cause::DURATION), |_, t| t.phase = phase::HOLDING, |_, _| {}), "the task never ran");
    let off =
        run(Some(stop_cause::DURATION), |k, t| t.tracking_error_m = if k == 700 { 2.5e-3 } else { 1e-4 }, |_, _| {});
    fails_with(&off, "the tip was up to 2.500 mm from its reference");
    let unknown = run(
        Some(stop_cause::DURATION),
        |k, t| {
            if k % 10 == 0 {
                t.flags |= TelemetryFlags::TRACKING_UNKNOWN;
                t.tracking_error_m = 0.0;
            }
        },
        |_, _| {},
    );
    fails_with(&unknown, "unknown on 200 of 2000 running ticks");
    let weak = run(Some(stop_cause::DURATION), |_, _| {}, |_, s| s.wrench[0] = 9.0);
    fails_with(&weak, "averaged 9.000 N");
    let free = run(Some(stop_cause::DURATION), |_, _| {}, |_, s| s.status = Status::empty());
    fails_with(&free, "never measured");
    let mut r = rules();
    r.settings.max_orientation_error_rad = Some(1f64.to_radians());
    let twisted = run(Some(stop_cause::DURATION), |_, t| t.orientation_error_rad = 2f64.to_radians(), |_, _| {});
    assert!(reasons(&twisted, &r).iter().any(|s| s.contains("orientation was up to 2.000 deg")));
    assert!(reasons(&twisted, &rules()).is_empty(), "orientation is judged only where the task tracks it");
}

#[test]
fn with_faults_expected_only_completeness_and_deadlines_are_judged() {
    let mut r = rules();
    r.faults_expected = true;
    let faulty = run(
        Some(stop_cause::DURATION),
        |k, t| {
            t.stale_states_total = k / 10;
            t.tracking_error_m = 0.05;
        },
        |k, s| s.safe_stop_events = k / 500,
    );
    assert!(!reasons(&faulty, &rules()).is_empty());
    assert_eq!(reasons(&faulty, &r), Vec::<String>::new());
    assert!(!reasons(&run(None, |_, _| {}, |_, _| {}), &r).is_empty(), "an unfinished run still fails");
    assert!(!reasons(&run(Some(stop_cause::SIGNAL), |_, _| {}, |_, _| {}), &r).is_empty(), "a signal still fails");
    let stopped = run(Some(stop_cause::OPERATOR), |_, t| t.planned_duration_s = 100.0, |_, _| {});
    assert_eq!(reasons(&stopped, &r), Vec::<String>::new(), "chaos ends its run with an operator's stop");
}
