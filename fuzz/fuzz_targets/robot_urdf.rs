//! URDF robot files: any text into `RobotSpec::parse` (as `.urdf`) never panics, an
//! error points at a line of the text, and a file that loads has 1 to 12 joints and a
//! finite model.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    match robot::spec::RobotSpec::parse(text, "fuzz.urdf") {
        Err(e) => assert!(e.line >= 1 && e.line <= text.split('\n').count(), "{e}"),
        Ok(spec) => {
            let c = &spec.chain;
            assert!((1..=12).contains(&c.dof()) && c.links.len() == c.dof());
            assert!(c.links.iter().all(|l| l.mass_kg.is_finite() && l.mass_kg >= 0.0 && l.com_m.is_finite()));
            assert!(c.joints.iter().all(|j| j.placement.pos.is_finite() && j.placement.rot.is_finite()));
        }
    }
});
