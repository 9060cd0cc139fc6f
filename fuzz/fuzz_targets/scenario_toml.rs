//! Scenario files: any text into `Scenario::parse` (against the shipped arm) never
//! panics, and an error points at a line of the text. A scenario that parses also
//! computes its start configuration without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const ARM: &str = include_str!("../../config/robots/arm.toml");

fn arm() -> &'static robot::spec::RobotSpec {
    static SPEC: OnceLock<robot::spec::RobotSpec> = OnceLock::new();
    SPEC.get_or_init(|| robot::spec::RobotSpec::parse(ARM, "arm.toml").unwrap())
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let path = Path::new("fuzz-scenario.toml");
    match contract::scenario::Scenario::parse(
        text,
        "fuzz-scenario.toml",
        path,
        PathBuf::from("arm.toml"),
        arm().clone(),
    ) {
        Ok(sc) => {
            if let Ok(model) = sc.robot.chain.clone().into_model::<3>() {
                let _ = robot::ik::start::start_configuration(&model, &sc.start());
            }
        }
        Err(e) => assert!(e.line >= 1 && e.line <= text.split('\n').count()),
    }
});
