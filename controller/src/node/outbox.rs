//! What goes out each tick: the command (loaned, written in place, sent, and the
//! hardware woken) and the telemetry sample. Writing never allocates.

use super::intake::FreshState;
use super::stats::Counters;
use super::tracking::Errors;
use crate::step::{Measured, Output};
use contract::ports::{Svc, publish_in_place};
use contract::scenario::ControlMode;
use contract::wire::{
    CommandFlags, CommandSample, Expect, Header, ProcessInfo, TelemetryFlags, TelemetrySample, kind, mode, phase,
};
use glam::{DQuat, DVec3};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use rtsys::clock::now_ns;

/// What the tick measured: the state it used, the tip pose, the tracking errors.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Measurement<const N: usize> {
    /// The measured state the tick used, if any.
    pub fresh: Option<FreshState<N>>,
    /// Measured tip position (m).
    pub ee: DVec3,
    /// Measured tip orientation.
    pub ee_rot: DQuat,
    /// The tracking errors, when known.
    pub errors: Option<Errors>,
}

impl<const N: usize> Measurement<N> {
    /// No fresh state: nothing measured.
    pub fn none() -> Self {
        Measurement { fresh: None, ee: DVec3::ZERO, ee_rot: DQuat::IDENTITY, errors: None }
    }
}

/// One tick's timings and measurement, as the telemetry sample carries them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TickRecord<const N: usize> {
    pub tick: u64,
    pub flags: TelemetryFlags,
    /// Run time of the tick's wake-up (s).
    pub t_s: f64,
    pub release_ns: u64,
    pub wake_ns: u64,
    pub published_ns: u64,
    pub wake_latency_ns: u64,
    pub compute_ns: u64,
    pub state_age_ns: u64,
    pub round_trip_ns: u64,
    pub command_delivery_ns: u64,
    pub overruns_total: u64,
    pub measurement: Measurement<N>,
}

/// The publishing ports and what every outgoing sample carries.
pub(crate) struct Outbox<const N: usize> {
    pub command: Publisher<Svc, CommandSample, ()>,
    pub telemetry: Publisher<Svc, TelemetrySample, ()>,
    pub command_ready: Notifier<Svc>,
    pub expect: Expect,
    /// The model hash written into commands (differs only under the test hook).
    pub published_hash: u64,
    pub sender: u64,
    pub seq_cmd: u64,
    pub seq_tel: u64,
    pub kp: [f64; N],
    pub kd: [f64; N],
    /// Torque or impedance commands, from the scenario.
    pub control_mode: ControlMode,
    pub deadline_ns: u64,
    pub rate_hz: f64,
    pub planned_duration_s: f64,
    pub info: ProcessInfo,
    /// The hardware is remote (`--remote-hardware`): commands are released at the
    /// answered state's publish time, in the clock of the hardware that checks it.
    pub remote_hw: bool,
    /// The newest answered state: (sequence, publish time in the hardware's clock).
    pub last_answered: Option<(u64, u64)>,
}

impl<const N: usize> Outbox<N> {
    /// Publish the tick's command and wake the hardware; returns its publish time (ns),
    /// which decides the deadline. Position-controlled hardware gets position commands
    /// (the feed-forward torque is computed and reported, not applied). `answered`: the
    /// fresh state the command answers and the measurement the law worked on (that
    /// state, carried forward when it was old: [`Measured::predicted`]).
    #[inline]
    pub fn send_command(
        &mut self,
        out: &Output<N>,
        tick: u64,
        release_ns: u64,
        answered: Option<(&FreshState<N>, &Measured<N>)>,
        position_hw: bool,
    ) -> u64 {
        let answers = answered.map(|(f, _)| f);
        self.seq_cmd += 1;
        let (seq, hash, sender, deadline) = (self.seq_cmd, self.published_hash, self.sender, self.deadline_ns);
        let cmd_mode = out.wire_mode(self.control_mode, position_hw);
        let (expect, kp, kd) = (&self.expect, &self.kp, &self.kd);
        if let Some(f) = answers {
            self.last_answered = Some((f.sequence, f.publish_ns));
        }
        // Remote hardware: released at the answered state's publish time (its clock); the
        // deadline stays in this clock (the monitor compares it with the publish time).
        let release_hw = match (self.remote_hw, answers) {
            (true, Some(f)) => f.publish_ns,
            _ => release_ns,
        };
        let mut stamped = now_ns();
        let _ = publish_in_place(&self.command, |c| {
            c.header = Header::new(kind::COMMAND, expect, sender);
            c.header.model_hash = hash;
            c.header.sequence = seq;
            c.header.tick = tick;
            out.write_command(c, cmd_mode, (kp, kd), position_hw, answered.map(|(_, m)| m));
            c.release_time_ns = release_hw;
            c.deadline_ns = release_ns + deadline;
            c.answers_state_sequence = answers.map_or(0, |f| f.sequence);
            c.answers_state_publish_ns = answers.map_or(0, |f| f.publish_ns);
            let t = now_ns();
            c.header.publish_time_ns = t;
            stamped = t;
        });
        let _ = self.command_ready.notify();
        stamped
    }

    /// Publish the tick's telemetry.
    #[inline]
    pub fn send_telemetry(&mut self, out: &Output<N>, r: &TickRecord<N>, counters: &Counters) {
        self.seq_tel += 1;
        let (seq, sender, rate, info, expect) = (self.seq_tel, self.sender, self.rate_hz, self.info, &self.expect);
        let planned = self.planned_duration_s;
        let m = &r.measurement;
        let q_meas: [f64; N] = match &m.fresh {
            Some(f) => std::array::from_fn(|i| f.measured.q[i]),
            None => [0.0; N],
        };
        let force = m.fresh.map_or([0.0; 3], |f| f.measured.force.to_array());
        let quat = |q: DQuat| q.to_array();
        let _ = publish_in_place(&self.telemetry, |t| {
            t.header = Header::new(kind::TELEMETRY, expect, sender);
            t.header.sequence = seq;
            t.header.tick = r.tick;
            t.flags = r.flags;
            t.phase = out.phase;
            t.rate_hz = rate;
            t.t_s = r.t_s;
            t.t_traj_s = out.t_traj_s;
            t.planned_duration_s = planned;
            t.release_ns = r.release_ns;
            t.wake_ns = r.wake_ns;
            t.publish_ns = r.published_ns;
            t.wake_latency_ns = r.wake_latency_ns;
            t.compute_ns = r.compute_ns;
            t.state_age_ns = r.state_age_ns;
            t.round_trip_ns = r.round_trip_ns;
            t.command_delivery_ns = r.command_delivery_ns;
            t.overruns_total = r.overruns_total;
            t.deadline_misses_total = counters.deadline_misses;
            t.rejected_states_total = counters.rejected_states;
            t.stale_states_total = counters.stale_ticks;
            t.measured_at_ns = m.fresh.map_or(0, |f| f.measured_at_ns);
            t.q[..N].copy_from_slice(&q_meas);
            for i in 0..N {
                t.q_d[i] = out.q_d[i];
                t.tau[i] = out.tau_ff[i] + out.tau_fb[i];
            }
            t.ee_ref = out.ee_ref.to_array();
            t.ee_ref_quat = quat(out.ee_ref_rot);
            t.ee = m.ee.to_array();
            t.ee_quat = quat(m.ee_rot);
            if let Some(e) = &m.errors {
                t.ee_ref_at_ee = e.ref_pos.to_array();
                t.ee_ref_quat_at_ee = quat(e.ref_rot);
                t.tracking_error_m = e.position_m;
                t.orientation_error_rad = e.orientation_rad;
                t.joint_error_rad = e.joint_rad;
            } else {
                t.ee_ref_quat_at_ee = quat(DQuat::IDENTITY);
            }
            t.force = force;
            t.process = info;
            t.header.publish_time_ns = now_ns();
        });
    }

    /// The closing samples: a `HOLD` command flagged `FINAL` (the hardware holds
    /// without tripping its watchdog) and the `FINAL` telemetry that tells the monitor
    /// the run is over.
    pub fn send_final(&mut self, tick: u64, t_s: f64, cause: u32, overruns_total: u64, counters: &Counters) {
        self.seq_cmd += 1;
        let (seq, hash, sender, deadline, expect) =
            (self.seq_cmd, self.published_hash, self.sender, self.deadline_ns, &self.expect);
        let answered = if self.remote_hw { self.last_answered } else { None };
        let _ = publish_in_place(&self.command, |c| {
            c.header = Header::new(kind::COMMAND, expect, sender);
            c.header.model_hash = hash;
            c.header.sequence = seq;
            c.header.tick = tick;
            c.mode = mode::HOLD;
            c.flags = CommandFlags::FINAL;
            let t = now_ns();
            c.release_time_ns = t;
            c.deadline_ns = t + deadline;
            if let Some((s, p)) = answered {
                // Remote hardware: the final hold answers the newest state, in its clock.
                c.release_time_ns = p;
                c.answers_state_sequence = s;
                c.answers_state_publish_ns = p;
            }
            c.header.publish_time_ns = t;
        });
        let _ = self.command_ready.notify();
        self.seq_tel += 1;
        let (seq, rate, info, planned) = (self.seq_tel, self.rate_hz, self.info, self.planned_duration_s);
        let _ = publish_in_place(&self.telemetry, |t| {
            t.header = Header::new(kind::TELEMETRY, expect, sender);
            t.header.sequence = seq;
            t.header.tick = tick;
            t.flags = TelemetryFlags::FINAL;
            t.phase = phase::FINISHED;
            t.rate_hz = rate;
            t.t_s = t_s;
            t.planned_duration_s = planned;
            t.stop_cause = cause;
            t.ee_ref_quat = [0.0, 0.0, 0.0, 1.0];
            t.ee_quat = [0.0, 0.0, 0.0, 1.0];
            t.ee_ref_quat_at_ee = [0.0, 0.0, 0.0, 1.0];
            t.overruns_total = overruns_total;
            t.deadline_misses_total = counters.deadline_misses;
            t.rejected_states_total = counters.rejected_states;
            t.stale_states_total = counters.stale_ticks;
            t.process = info;
            t.header.publish_time_ns = now_ns();
        });
    }
}
