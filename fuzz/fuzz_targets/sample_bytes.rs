//! Raw sample bytes, as a peer can write them into shared memory: reinterpreted as a
//! command, state or telemetry sample, `validate` never panics, and a sample that
//! passes has its used numbers finite and within the model's ranges. The first byte
//! chooses whether the header is forced to pass, so that the body gets fuzzed too.
#![no_main]

use contract::wire::{CommandSample, Expect, Header, Ranges, StateSample, TelemetrySample, kind};
use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;

const ARM: &str = include_str!("../../config/robots/arm.toml");

fn setup() -> &'static (Expect, Ranges<3>) {
    static S: OnceLock<(Expect, Ranges<3>)> = OnceLock::new();
    S.get_or_init(|| {
        let m = robot::spec::RobotSpec::parse(ARM, "arm.toml").unwrap().chain.into_model::<3>().unwrap();
        (Expect::for_model(&m), Ranges::from_model(&m, 0.2, 3.0))
    })
}

fn from_bytes<T: Copy + Default>(bytes: &[u8]) -> T {
    let mut v = T::default();
    let n = std::mem::size_of::<T>().min(bytes.len());
    // SAFETY: the samples are #[repr(C)] integers and f64: every bit pattern is valid.
    unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), (&mut v as *mut T).cast::<u8>(), n) };
    v
}

fn fix(h: &mut Header, k: u16, ex: &Expect) {
    let (id, seq) = (h.sender_id, h.sequence);
    *h = Header::new(k, ex, id);
    h.sequence = seq;
}

fuzz_target!(|data: &[u8]| {
    let Some((&sel, body)) = data.split_first() else { return };
    let (ex, r) = setup();
    let good = sel & 1 != 0;
    let mut c: CommandSample = from_bytes(body);
    let mut s: StateSample = from_bytes(body);
    let mut t: TelemetrySample = from_bytes(body);
    if good {
        fix(&mut c.header, kind::COMMAND, ex);
        fix(&mut s.header, kind::STATE, ex);
        fix(&mut t.header, kind::TELEMETRY, ex);
    }
    if c.validate(ex, r).is_ok() {
        for i in 0..3 {
            assert!(c.q_d[i] >= r.q_lo[i] && c.q_d[i] <= r.q_hi[i]);
            assert!(c.qd_d[i].abs() <= r.qd_max[i] && c.tau_ff[i].abs() <= r.tau_max[i]);
            assert!((c.tau_ff[i] + c.tau_fb[i]).abs() <= r.tau_max[i]);
            assert!(c.kp[i] >= 0.0 && c.kd[i] >= 0.0 && c.kp[i] <= r.kp_max && c.kd[i] <= r.kd_max);
            assert!(c.qdd_d[i].is_finite());
        }
        assert!(c.wrench_ff.iter().all(|w| w.is_finite()));
    }
    if s.validate(ex, r).is_ok() {
        for i in 0..3 {
            assert!(s.q[i] >= r.q_lo[i] && s.q[i] <= r.q_hi[i] && s.qd[i].abs() <= r.qd_max[i]);
            assert!(s.tau_applied[i].abs() <= r.tau_max[i] * 1.001);
        }
        assert!(s.wrench.iter().chain(&s.ee_position).all(|v| v.is_finite()));
    }
    if t.validate(ex).is_ok() {
        assert!(t.q[..3].iter().chain(&t.q_d[..3]).chain(&t.tau[..3]).all(|v| v.is_finite()));
    }
});
