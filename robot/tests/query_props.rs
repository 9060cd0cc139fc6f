//! Property tests of `robot::query` (the JSON-line queries of `rtbot eval`): arbitrary
//! and JSON-like text never panics and always gets one JSON output line with the line
//! number; a well-formed query's answer agrees with the algorithms called directly.

mod common;

use proptest::prelude::*;
use robot::dynamics::Wrench;
use robot::dynamics::rnea::rnea;
use robot::kinematics::forward_kinematics;
use robot::query::{QueryError, answer, answer_line};
use robot::{Data, JVec, Model};

fn check_line<const N: usize>(model: &Model<N>, text: &[u8]) {
    let mut data = Data::new(model);
    let out = answer_line(model, &mut data, text, 3);
    let v: serde_json::Value = serde_json::from_str(&out).expect("every output line is JSON");
    assert_eq!(v["line"], 3, "{out}");
    match answer(model, &mut data, text, 3) {
        Ok(a) => {
            assert!(v.get("error").is_none());
            assert!(a.numbers().all(f64::is_finite));
            assert_eq!(a.tau.len(), N);
        }
        Err(e) => assert_eq!(v["error"], e.to_string()),
    }
}

fn json_number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("1e999".to_string()),
        Just("-1e-320".to_string()),
        Just("null".to_string()),
        Just("\"1\"".to_string()),
        Just("[]".to_string()),
        Just("true".to_string()),
        (-10.0f64..10.0).prop_map(|x| format!("{x}")),
    ]
}

fn json_query() -> impl Strategy<Value = String> {
    let array = prop::collection::vec(json_number(), 0..12).prop_map(|v| format!("[{}]", v.join(",")));
    let key = prop_oneof![Just("q"), Just("qd"), Just("qdd"), Just("wrench"), Just("speed"), Just("Q")];
    prop::collection::vec((key, array), 0..5).prop_map(|kv| {
        let fields: Vec<String> = kv.iter().map(|(k, a)| format!("\"{k}\":{a}")).collect();
        format!("{{{}}}", fields.join(","))
    })
}

#[test]
fn the_error_names_what_is_wrong() {
    let arm = common::arm();
    let mut data = Data::new(&arm);
    let mut err = |t: &str| answer(&arm, &mut data, t.as_bytes(), 1).unwrap_err();
    assert!(matches!(err(r#"{"q":[0,0]}"#), QueryError::JointCount { key: "q", got: 2, expected: 3, .. }));
    assert!(matches!(err(r#"{"q":[0,0,0],"qd":[0]}"#), QueryError::JointCount { key: "qd", got: 1, .. }));
    assert!(matches!(err(r#"{"q":[0,0,0],"wrench":[1]}"#), QueryError::WrenchLength { got: 1 }));
    // JSON has no inf: an overflowing literal is refused by the parser already.
    assert!(matches!(err(r#"{"q":[0,0,1e999]}"#), QueryError::Json(m) if m.contains("number out of range")));
    assert!(matches!(err(r#"{"q":[0,0,0],"x":1}"#), QueryError::Json(m) if m.contains("unknown field `x`")));
    assert!(matches!(err(r#"{"q":[1e300,0,0],"qd":[1e300,1e300,1e300]}"#), QueryError::ResultNotFinite));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_bytes_never_panic(text in prop::collection::vec(any::<u8>(), 0..200)) {
        check_line(&common::arm(), &text);
    }

    #[test]
    fn json_like_queries_never_panic(text in json_query()) {
        check_line(&common::arm(), text.as_bytes());
        check_line(&common::snake(), text.as_bytes());
    }

    #[test]
    fn answers_agree_with_the_algorithms(q in prop::array::uniform3(-3.0f64..3.0),
                                        qd in prop::array::uniform3(-2.0f64..2.0),
                                        qdd in prop::array::uniform3(-5.0f64..5.0),
                                        w in prop::array::uniform6(-20.0f64..20.0)) {
        let arm = common::arm();
        let mut data = Data::new(&arm);
        let text = serde_json::json!({"q": q, "qd": qd, "qdd": qdd, "wrench": w}).to_string();
        let a = answer(&arm, &mut data, text.as_bytes(), 1).unwrap();
        let (q, qd, qdd) = (JVec::<3>::from(q), JVec::<3>::from(qd), JVec::<3>::from(qdd));
        let tau = rnea(&arm, &mut data, &q, &qd, &qdd, &Wrench::from_array(w));
        let pos = forward_kinematics(&arm, &mut data, &q).pos;
        for i in 0..3 {
            prop_assert!((a.tau[i] - tau[i]).abs() <= 1e-12 * (1.0 + tau[i].abs()));
            prop_assert!((a.fk[i][3] - pos[i]).abs() <= 1e-12);
        }
    }
}
