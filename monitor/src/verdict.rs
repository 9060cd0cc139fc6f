//! The verdict of a run: it passes only when the run did what it was asked, judged from
//! the samples alone (pure). Every failed rule gives one plain sentence in
//! `verdict_reasons`; the deadline rule alone stays available as `deadline_verdict`.
//!
//! The rules, with their defaults (`[verdict]` of the scenario sets them):
//! 1. the controller ended the run (its `FINAL` sample came) because its duration
//!    elapsed, not on a signal or an operator's stop;
//! 2. the ticks after the hardware's first state (those before it waited for it, in
//!    phase WAITING) cover at least `min_coverage` (99 %) of rate x planned duration;
//! 3. deadline misses are at most `max_miss_fraction` (0.5 %) of the ticks;
//! 4. ticks without a fresh state after the hardware's first one (hardware lost) are
//!    at most `max_stale_fraction`
//!    (0.5 %), and so are running ticks whose tracking error is unknown;
//! 5. the hardware rejected at most `max_rejected_fraction` (0.1 %) of the commands,
//!    and never ignored the controller;
//! 6. the hardware entered at most `max_safe_stops` (0) safe stops;
//! 7. the task ran (there are running ticks), the tip stayed within
//!    `max_tip_error_m` (1 mm) of its reference while running (and within
//!    `max_orientation_error_deg` where orientation is tracked);
//! 8. where a contact force is commanded, its mean while running is within
//!    `max_force_error_n` (0.5 N) of it.
//!
//! With faults expected (`rtbot chaos`, which kills and freezes the processes on
//! purpose, and ends the run with an operator's stop when its events are done) rules 4
//! to 8 and the coverage are reported but not held against the run: the safe stops,
//! lost hardware, tracking excursions and restarts are the faults it injects. The run
//! must still end with the controller's closing sample, by its duration or an
//! operator's stop (not a signal), and keep its deadlines.

use crate::aggregate::Aggregator;
use contract::scenario::VerdictSettings;
use contract::wire::stop_cause;
use serde::{Deserialize, Serialize};

/// Pass or fail.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Every rule held (for a deadline verdict: misses within the allowed fraction,
    /// and the run had ticks).
    Pass,
    /// A rule did not hold.
    Fail,
}

impl Verdict {
    /// `"pass"` or `"fail"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
        }
    }
}

/// The deadline verdict: pass iff `ticks > 0` and `misses <= max_miss_fraction * ticks`.
pub fn verdict(ticks: u64, misses: u64, max_miss_fraction: f64) -> Verdict {
    if ticks > 0 && (misses as f64) <= max_miss_fraction * ticks as f64 { Verdict::Pass } else { Verdict::Fail }
}

/// The rules of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerdictRules {
    /// The scenario's `[verdict]`.
    pub settings: VerdictSettings,
    /// The allowed fraction of deadline misses (the scenario's, else `--max-miss-fraction`).
    pub max_miss_fraction: f64,
    /// The contact force the task commands (N; 0 for none).
    pub commanded_force_n: f64,
    /// Faults are injected on purpose: rules 4 to 8 are not held against the run.
    pub faults_expected: bool,
}

impl VerdictRules {
    /// Every rule with the scenario defaults of `[verdict]`, for a task that commands a
    /// contact force of `commanded_force_n` (N; 0 for none).
    pub fn defaults(max_miss_fraction: f64, commanded_force_n: f64) -> Self {
        VerdictRules {
            settings: VerdictSettings::default(),
            max_miss_fraction,
            commanded_force_n,
            faults_expected: false,
        }
    }

    /// Only the deadline rule (and the run's completeness), for synthetic aggregations.
    pub fn deadline_only(max_miss_fraction: f64) -> Self {
        VerdictRules {
            settings: VerdictSettings::default(),
            max_miss_fraction,
            commanded_force_n: 0.0,
            faults_expected: true,
        }
    }

    /// The rules in words, for the report.
    pub fn describe(&self) -> String {
        let s = &self.settings;
        let mut t = format!(
            "pass iff the controller ended the run at its duration with ticks >= {} x rate x duration, deadline_misses <= {} x ticks",
            s.min_coverage, self.max_miss_fraction
        );
        if self.faults_expected {
            t.push_str(" (faults expected: an operator's stop may end the run; coverage, lost hardware, safe stops, rejected commands, tracking and force are reported, not judged)");
            return t;
        }
        t.push_str(&format!(
            ", stale-state ticks <= {} x ticks, rejected commands <= {} x ticks and none ignored, safe stops <= {}, running ticks > 0 with the tip within {} mm of its reference",
            s.max_stale_fraction,
            s.max_rejected_fraction,
            s.max_safe_stops,
            s.max_tip_error_m * 1e3
        ));
        if let Some(o) = s.max_orientation_error_rad {
            t.push_str(&format!(" and {:.3} deg", o.to_degrees()));
        }
        if self.commanded_force_n > 0.0 {
            t.push_str(&format!(
                ", and the mean contact force within {} N of the commanded {} N",
                s.max_force_error_n, self.commanded_force_n
            ));
        }
        t
    }
}

/// A verdict with its reasons.
#[derive(Clone, Debug, PartialEq)]
pub struct Judgement {
    /// Pass only when `reasons` is empty.
    pub verdict: Verdict,
    /// One sentence per failed rule.
    pub reasons: Vec<String>,
    /// The deadline rule alone: ticks > 0 and misses within the allowed fraction.
    pub deadline_verdict: Verdict,
}

fn pct(part: u64, whole: u64) -> f64 {
    if whole == 0 { 0.0 } else { 100.0 * part as f64 / whole as f64 }
}

/// Judge what `agg` has seen at `rate_hz`; `stop_reason` says why the monitor stopped.
pub fn judge(agg: &Aggregator, rules: &VerdictRules, rate_hz: f64, stop_reason: Option<&str>) -> Judgement {
    judge_as(agg, rules, rate_hz, Some(stop_reason), false)
}

/// The verdict so far of a run still going (the live view): every rule but those only
/// the end can settle (rules 1 and 2: how the run ended, its coverage); a task that has
/// not reached its running phase yet is not held against it. Once the controller's
/// closing sample came, this is [`judge`].
pub fn judge_so_far(agg: &Aggregator, rules: &VerdictRules, rate_hz: f64) -> Judgement {
    if agg.final_seen() { judge(agg, rules, rate_hz, None) } else { judge_as(agg, rules, rate_hz, None, true) }
}

fn judge_as(
    agg: &Aggregator,
    rules: &VerdictRules,
    rate_hz: f64,
    stop_reason: Option<Option<&str>>,
    so_far: bool,
) -> Judgement {
    let mut reasons = Vec::new();
    let ticks = agg.ticks();
    if let Some(stop) = stop_reason {
        completeness(agg, rules, rate_hz, stop, &mut reasons);
    }
    let misses = agg.deadline_misses();
    let deadline_verdict = verdict(ticks, misses, rules.max_miss_fraction);
    if ticks > 0 && deadline_verdict == Verdict::Fail {
        reasons.push(format!(
            "{misses} of {ticks} ticks missed their deadline ({:.3} %), above the allowed {} %",
            pct(misses, ticks),
            100.0 * rules.max_miss_fraction
        ));
    }
    for (stream, n) in agg.second_publishers() {
        if n > 0 {
            let who = if stream == crate::aggregate::StreamKind::State { "hardware side" } else { "controller" };
            reasons.push(format!(
                "a second {who} published {n} {} samples on this prefix while the first was alive (refused)",
                stream.name()
            ));
        }
    }
    if !rules.faults_expected && ticks > 0 {
        hardware(agg, rules, &mut reasons);
        task(agg, rules, so_far, &mut reasons);
    }
    let verdict = if reasons.is_empty() { Verdict::Pass } else { Verdict::Fail };
    Judgement { verdict, reasons, deadline_verdict }
}

/// Rules 1 and 2: the run ended as planned and covered its duration.
fn completeness(agg: &Aggregator, rules: &VerdictRules, rate_hz: f64, stop: Option<&str>, out: &mut Vec<String>) {
    let ticks = agg.ticks();
    if ticks == 0 {
        out.push("the controller ran no tick".into());
        return;
    }
    match agg.final_telemetry() {
        None => out.push(format!(
            "the run is incomplete: the controller's closing sample never came{}",
            stop.map(|s| format!(" ({s})")).unwrap_or_default()
        )),
        Some(f) if f.stop_cause == stop_cause::OPERATOR && !rules.faults_expected => {
            out.push(format!("an operator stopped the run after {:.3} s of {} s", f.t_s, f.planned_duration_s))
        }
        Some(f) if f.stop_cause == stop_cause::SIGNAL => out.push(format!(
            "the controller was stopped by a signal (SIGINT or SIGTERM) after {:.3} s of {} s",
            f.t_s, f.planned_duration_s
        )),
        Some(_) => {}
    }
    if rules.faults_expected {
        return;
    }
    let planned = (rate_hz * agg.planned_duration_s()).floor() as u64;
    let need = (rules.settings.min_coverage * planned as f64).floor() as u64;
    // The duration counts from the hardware's first state: the ticks before it waited.
    let waiting = agg.waiting_ticks().min(ticks);
    let controlled = ticks - waiting;
    if waiting == ticks {
        out.push(format!("the hardware's first state never came: the controller waited all {ticks} ticks"));
    } else if controlled < need {
        out.push(format!(
            "the run covered {controlled} ticks after the hardware's first state ({waiting} more waited for it), less than {} % of the planned {rate_hz} Hz x {} s = {planned} ticks",
            100.0 * rules.settings.min_coverage,
            agg.planned_duration_s()
        ));
    }
}

/// Rules 4 to 6: the loop had the hardware, and the hardware took the commands.
fn hardware(agg: &Aggregator, rules: &VerdictRules, out: &mut Vec<String>) {
    let s = &rules.settings;
    let ticks = agg.ticks();
    let stale = agg.controller_stale_states();
    if stale as f64 > s.max_stale_fraction * ticks as f64 {
        out.push(format!(
            "{stale} of {ticks} ticks ran without a fresh state from the hardware ({:.3} %), above the allowed {} %",
            pct(stale, ticks),
            100.0 * s.max_stale_fraction
        ));
    }
    let (rejected, ignored) = (agg.hardware_rejected_commands(), agg.hardware_ignored_commands());
    if ignored > 0 {
        out.push(format!(
            "the hardware ignored the controller: {ignored} commands were dropped unread after a run of bad ones"
        ));
    }
    if rejected as f64 > s.max_rejected_fraction * ticks as f64 {
        out.push(format!(
            "the hardware rejected {rejected} commands in {ticks} ticks ({:.3} %), above the allowed {} %",
            pct(rejected, ticks),
            100.0 * s.max_rejected_fraction
        ));
    }
    let stops = agg.safe_stop_events();
    if stops > s.max_safe_stops {
        out.push(format!("the hardware entered {stops} safe stops (allowed: {})", s.max_safe_stops));
    }
}

/// Rules 7 and 8: the task ran, the tip tracked its reference, the force is right.
fn task(agg: &Aggregator, rules: &VerdictRules, so_far: bool, out: &mut Vec<String>) {
    let s = &rules.settings;
    let tr = agg.tracking();
    let unknown = agg.tracking_unknown_ticks();
    let running = tr.n + unknown;
    if running == 0 {
        if !so_far {
            out.push("the task never ran: no tick was in the running phase".into());
        }
        return;
    }
    if unknown as f64 > s.max_stale_fraction * running as f64 {
        out.push(format!(
            "the tracking error is unknown on {unknown} of {running} running ticks ({:.3} %, no measurement at a known instant), above the allowed {} %",
            pct(unknown, running),
            100.0 * s.max_stale_fraction
        ));
    }
    if tr.n > 0 && tr.max() > s.max_tip_error_m {
        out.push(format!(
            "the tip was up to {:.3} mm from its reference while running (RMS {:.3} mm), above the allowed {} mm",
            tr.max() * 1e3,
            tr.rms() * 1e3,
            s.max_tip_error_m * 1e3
        ));
    }
    if let Some(lim) = s.max_orientation_error_rad
        && agg.orientation().n > 0
        && agg.orientation().max() > lim
    {
        out.push(format!(
            "the tip's orientation was up to {:.3} deg from its reference while running, above the allowed {:.3} deg",
            agg.orientation().max().to_degrees(),
            lim.to_degrees()
        ));
    }
    force(agg, rules, out);
}

fn force(agg: &Aggregator, rules: &VerdictRules, out: &mut Vec<String>) {
    let want = rules.commanded_force_n;
    if want <= 0.0 {
        return;
    }
    let f = agg.contact_force();
    if f.n == 0 {
        out.push(format!("the commanded {want} N contact force was never measured: no state in contact while running"));
    } else if (f.mean() - want).abs() > rules.settings.max_force_error_n {
        out.push(format!(
            "the contact force averaged {:.3} N (std {:.3} N) while running, {:.3} N from the commanded {want} N (allowed: {} N)",
            f.mean(),
            f.std(),
            (f.mean() - want).abs(),
            rules.settings.max_force_error_n
        ));
    }
}
