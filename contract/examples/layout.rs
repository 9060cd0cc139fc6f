//! Print the byte layout of every sample as Markdown tables (for docs/contract.md).
use contract::wire::*;
use std::mem::{offset_of, size_of};

macro_rules! table {
    ($t:ty, $($f:ident : $ty:literal),* $(,)?) => {{
        println!("\n### `{}` ({} bytes, alignment {})\n", stringify!($t), size_of::<$t>(), std::mem::align_of::<$t>());
        println!("| offset | field | type |\n|---:|---|---|");
        $( println!("| {} | `{}` | {} |", offset_of!($t, $f), stringify!($f), $ty); )*
    }};
}

fn main() {
    table!(Header, magic: "u32", contract_version: "u16", kind: "u16", model_hash: "u64", sender_id: "u64", sequence: "u64", tick: "u64", publish_time_ns: "u64", n_joints: "u32", reserved: "u32");
    table!(ProcessInfo, pid: "u32", core: "i32", sched_policy: "u32", sched_priority: "i32", memory_locked: "u32", dma_latency_held: "u32");
    table!(CommandSample, header: "Header", mode: "u32", flags: "u32", release_time_ns: "u64", deadline_ns: "u64", answers_state_sequence: "u64", answers_state_publish_ns: "u64", q_d: "f64[12]", qd_d: "f64[12]", qdd_d: "f64[12]", tau_ff: "f64[12]", tau_fb: "f64[12]", kp: "f64[12]", kd: "f64[12]", wrench_ff: "f64[6]");
    table!(StateSample, header: "Header", status: "u32", control_mode: "u32", hardware_time_ns: "u64", measured_at_ns: "u64", command_sequence: "u64", command_publish_ns: "u64", command_receive_ns: "u64", rejected_commands: "u64", ignored_commands: "u64", safe_stop_events: "u64", missed_commands: "u64", q: "f64[12]", qd: "f64[12]", tau_applied: "f64[12]", wrench: "f64[6]", ee_position: "f64[3]", process: "ProcessInfo", reserved: "u32");
    table!(TelemetrySample, header: "Header", flags: "u32", phase: "u32", rate_hz: "f64", t_s: "f64", t_traj_s: "f64", planned_duration_s: "f64", release_ns: "u64", wake_ns: "u64", publish_ns: "u64", wake_latency_ns: "u64", compute_ns: "u64", state_age_ns: "u64", round_trip_ns: "u64", command_delivery_ns: "u64", overruns_total: "u64", deadline_misses_total: "u64", rejected_states_total: "u64", stale_states_total: "u64", measured_at_ns: "u64", q_d: "f64[12]", q: "f64[12]", tau: "f64[12]", ee_ref: "f64[3]", ee_ref_quat: "f64[4]", ee: "f64[3]", ee_quat: "f64[4]", ee_ref_at_ee: "f64[3]", ee_ref_quat_at_ee: "f64[4]", force: "f64[3]", tracking_error_m: "f64", orientation_error_rad: "f64", joint_error_rad: "f64", process: "ProcessInfo", stop_cause: "u32", reserved: "u32");
    table!(OperatorSample, header: "Header", request: "u32", reserved: "u32");
}
