//! `rtbot eval`'s JSON lines: any bytes as a query line for the arm or the snake (the
//! first byte picks the robot) into `robot::query`, exactly the code the command runs.
//! It never panics; an error names what is wrong; an answer has the robot's shapes,
//! only finite numbers, and a symmetric mass matrix; the output line is valid JSON
//! carrying the line number.
#![no_main]

use libfuzzer_sys::fuzz_target;
use robot::{Data, Model};
use std::sync::OnceLock;

const ARM: &str = include_str!("../../config/robots/arm.toml");
const SNAKE: &str = include_str!("../../config/robots/snake.toml");

fn arm() -> &'static Model<3> {
    static M: OnceLock<Model<3>> = OnceLock::new();
    M.get_or_init(|| robot::spec::RobotSpec::parse(ARM, "arm.toml").unwrap().chain.into_model().unwrap())
}

fn snake() -> &'static Model<10> {
    static M: OnceLock<Model<10>> = OnceLock::new();
    M.get_or_init(|| robot::spec::RobotSpec::parse(SNAKE, "snake.toml").unwrap().chain.into_model().unwrap())
}

fn check<const N: usize>(model: &Model<N>, text: &[u8]) {
    let mut data = Data::new(model);
    match robot::query::answer(model, &mut data, text, 7) {
        Ok(a) => {
            assert_eq!(a.line, 7);
            assert_eq!((a.jacobian.len(), a.jacobian[0].len()), (6, N));
            assert_eq!((a.mass.len(), a.tau.len(), a.gravity.len(), a.coriolis.len()), (N, N, N, N));
            assert!(a.numbers().all(f64::is_finite));
            for i in 0..N {
                for j in 0..N {
                    let (x, y) = (a.mass[i][j], a.mass[j][i]);
                    assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "M not symmetric: {x} vs {y}");
                }
            }
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    let line = robot::query::answer_line(model, &mut data, text, 7);
    let v: serde_json::Value = serde_json::from_str(&line).expect("the output line is JSON");
    assert_eq!(v["line"], 7);
    assert!(v.get("error").is_some() != v.get("tau").is_some());
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, text)) = data.split_first() else { return };
    if pick & 1 == 0 { check(arm(), text) } else { check(snake(), text) }
});
