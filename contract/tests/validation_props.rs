//! Property tests of the wire validation: any bytes a peer can put in shared memory,
//! reinterpreted as a sample, never make `validate` panic, and a sample that passes has
//! every used number finite and within the model's ranges.

use contract::wire::{
    CommandFlags, CommandSample, Expect, Header, MAGIC, Ranges, StateSample, TelemetrySample, kind, mode,
};
use proptest::prelude::*;
use robot::Model;

const N: usize = 3;

fn model() -> Model<N> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/arm.toml");
    let text = std::fs::read_to_string(path).unwrap();
    robot::spec::RobotSpec::parse(&text, path).unwrap().chain.into_model::<N>().unwrap()
}

/// `bytes` (at least `size_of::<T>()` long) copied into a zeroed `T`.
///
/// Only for the plain-old-data samples of the contract: integers and floats, where
/// every bit pattern is a valid value.
fn from_bytes<T: Copy + Default>(bytes: &[u8]) -> T {
    let mut v = T::default();
    let n = std::mem::size_of::<T>().min(bytes.len());
    // SAFETY: T is a #[repr(C)] struct of integers and f64 (every bit pattern valid);
    // at most size_of::<T>() bytes are written into it.
    unsafe { std::ptr::copy_nonoverlapping(bytes.as_ptr(), (&mut v as *mut T).cast::<u8>(), n) };
    v
}

/// A header that passes, so that the body is what gets checked.
fn good_header(k: u16, ex: &Expect, h: &mut Header) {
    let seq = h.sequence;
    *h = Header::new(k, ex, h.sender_id);
    h.sequence = seq;
}

/// Numbers that exercise the ranges: specials, boundaries, small and huge.
fn num() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        -10.0..10.0f64,
        -1e4..1e4f64,
        any::<f64>(),
    ]
}

fn check_command(c: &CommandSample, ex: &Expect, r: &Ranges<N>) {
    if c.validate(ex, r).is_ok() {
        assert!(c.mode <= mode::POSITION);
        for i in 0..N {
            for v in [c.q_d[i], c.qd_d[i], c.qdd_d[i], c.tau_ff[i], c.tau_fb[i], c.kp[i], c.kd[i]] {
                assert!(v.is_finite());
            }
            assert!(c.q_d[i] >= r.q_lo[i] && c.q_d[i] <= r.q_hi[i]);
            assert!(c.qd_d[i].abs() <= r.qd_max[i]);
            assert!(c.qdd_d[i].abs() <= r.qdd_max);
            assert!(c.tau_ff[i].abs() <= r.tau_max[i]);
            assert!((c.tau_ff[i] + c.tau_fb[i]).abs() <= r.tau_max[i]);
            assert!(c.kp[i] >= 0.0 && c.kp[i] <= r.kp_max);
            assert!(c.kd[i] >= 0.0 && c.kd[i] <= r.kd_max);
        }
        assert!(c.wrench_ff.iter().all(|w| w.is_finite()));
        assert!(c.wrench_ff[..3].iter().all(|w| w.abs() <= r.force_max));
    }
}

fn check_state(s: &StateSample, ex: &Expect, r: &Ranges<N>) {
    if s.validate(ex, r).is_ok() {
        assert!(s.control_mode == mode::TORQUE || s.control_mode == mode::POSITION);
        for i in 0..N {
            assert!(s.q[i].is_finite() && s.qd[i].is_finite() && s.tau_applied[i].is_finite());
            assert!(s.q[i] >= r.q_lo[i] && s.q[i] <= r.q_hi[i]);
            assert!(s.qd[i].abs() <= r.qd_max[i]);
            assert!(s.tau_applied[i].abs() <= r.tau_max[i] * 1.001);
        }
        assert!(s.wrench.iter().chain(&s.ee_position).all(|v| v.is_finite()));
        assert!(s.wrench[..3].iter().all(|w| w.abs() <= r.force_max));
    }
}

fn check_telemetry(t: &TelemetrySample, ex: &Expect) {
    if t.validate(ex).is_ok() {
        assert!(t.q_d[..N].iter().chain(&t.q[..N]).chain(&t.tau[..N]).all(|v| v.is_finite()));
        assert!(t.ee.iter().chain(&t.ee_ref).all(|v| v.is_finite()));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Raw bytes: almost always refused by the header, never a panic.
    #[test]
    fn raw_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 816), magic in any::<bool>()) {
        let (m, ex) = { let m = model(); let ex = Expect::for_model(&m); (m, ex) };
        let r = Ranges::from_model(&m, 0.2, 3.0);
        let mut c: CommandSample = from_bytes(&bytes);
        let mut s: StateSample = from_bytes(&bytes);
        let mut t: TelemetrySample = from_bytes(&bytes);
        if magic {
            c.header.magic = MAGIC;
            s.header.magic = MAGIC;
            t.header.magic = MAGIC;
        }
        check_command(&c, &ex, &r);
        check_state(&s, &ex, &r);
        check_telemetry(&t, &ex);
        if !magic && c.header.magic != MAGIC {
            prop_assert!(c.validate(&ex, &r).is_err());
        }
    }

    /// Raw bytes behind a header that passes: the body decides.
    #[test]
    fn raw_bodies_behind_a_good_header(bytes in proptest::collection::vec(any::<u8>(), 816), code in 0u32..6, flags in 0u32..8) {
        let m = model();
        let ex = Expect::for_model(&m);
        let r = Ranges::from_model(&m, 0.2, 3.0);
        let mut c: CommandSample = from_bytes(&bytes);
        good_header(kind::COMMAND, &ex, &mut c.header);
        c.mode = code;
        c.flags = CommandFlags::from_bits_retain(flags);
        check_command(&c, &ex, &r);
        let mut s: StateSample = from_bytes(&bytes);
        good_header(kind::STATE, &ex, &mut s.header);
        s.control_mode = code;
        check_state(&s, &ex, &r);
        let mut t: TelemetrySample = from_bytes(&bytes);
        good_header(kind::TELEMETRY, &ex, &mut t.header);
        check_telemetry(&t, &ex);
    }

    /// Structured numbers (specials, boundaries) behind a good header.
    #[test]
    fn structured_numbers(vals in proptest::collection::vec(num(), 7 * N + 6), code in 0u32..5) {
        let m = model();
        let ex = Expect::for_model(&m);
        let r = Ranges::from_model(&m, 0.2, 3.0);
        let mut c = CommandSample { header: Header::new(kind::COMMAND, &ex, 1), mode: code, ..Default::default() };
        for i in 0..N {
            c.q_d[i] = vals[i];
            c.qd_d[i] = vals[N + i];
            c.qdd_d[i] = vals[2 * N + i];
            c.tau_ff[i] = vals[3 * N + i];
            c.tau_fb[i] = vals[4 * N + i];
            c.kp[i] = vals[5 * N + i];
            c.kd[i] = vals[6 * N + i];
        }
        c.wrench_ff.copy_from_slice(&vals[7 * N..]);
        check_command(&c, &ex, &r);
        let mut s = StateSample { header: Header::new(kind::STATE, &ex, 1), control_mode: code, ..Default::default() };
        s.q[..N].copy_from_slice(&vals[..N]);
        s.qd[..N].copy_from_slice(&vals[N..2 * N]);
        s.tau_applied[..N].copy_from_slice(&vals[3 * N..4 * N]);
        s.wrench.copy_from_slice(&vals[7 * N..]);
        check_state(&s, &ex, &r);
        let mut t = TelemetrySample { header: Header::new(kind::TELEMETRY, &ex, 1), ..Default::default() };
        t.q[..N].copy_from_slice(&vals[..N]);
        t.ee.copy_from_slice(&vals[N..N + 3]);
        check_telemetry(&t, &ex);
    }
}

#[test]
fn a_zeroed_sample_is_refused_and_a_good_one_passes() {
    let m = model();
    let ex = Expect::for_model(&m);
    let r = Ranges::from_model(&m, 0.2, 3.0);
    assert!(CommandSample::default().validate(&ex, &r).is_err());
    let c = CommandSample { header: Header::new(kind::COMMAND, &ex, 1), mode: mode::HOLD, ..Default::default() };
    assert!(c.validate(&ex, &r).is_ok());
}
