//! Robot files: any text into `RobotSpec::parse` never panics, and an error points at
//! a line of the text.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Err(e) = robot::spec::RobotSpec::parse(text, "fuzz.toml") {
        assert!(e.line >= 1 && e.line <= text.split('\n').count());
    }
});
