//! The robot-file validator: every rejected file names the file label, the exact line
//! and the field; the shipped files load with the seed's numbers; the model hash
//! identifies the numbers.

use robot::spec::{RobotSpec, SpecError};

const LABEL: &str = "test-robot.toml";

/// A two-joint robot: row 0 written with inline tables, row 1 with one key per line
/// (sub-tables), so each field has a line of its own.
const BASE: &str = r#"name = "test"
gravity_m_s2 = [0.0, 0.0, -9.81]

[[dh]]
frame = "0-1"
a_m = 0.5
alpha_deg = 0.0
d_m = 0.2
joint = { name = "j1", lower_deg = -90.0, upper_deg = 90.0, velocity_limit_rad_s = 1.0, effort_limit_nm = 10.0 }
link = { mass_kg = 1.0, com_m = [0.25, 0.0, 0.0], inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.02]] }

[[dh]]
frame = "1-2"
a_m = 0.4
alpha_deg = 90.0
d_m = 0.1
theta_deg = 10.0

[dh.joint]
name = "j2"
lower_deg = -45.0
upper_deg = 45.0
velocity_limit_rad_s = 2.0
effort_limit_nm = 20.0

[dh.link]
mass_kg = 2.0
com_m = [0.2, 0.0, 0.0]
inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]]

[[dh]]
frame = "2-t"
a_m = 0.3
alpha_deg = 0.0
d_m = 0.0
"#;

/// Row 1's body as a square tube (from joint 2 to the tool).
const TUBE: &str = "[dh.link.square_tube]\nouter_m = 0.09\ninner_m = 0.08\ndensity_kg_m3 = 7600.0\n";

/// `text` with the first `from` replaced by `to` (which must be there).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` not in the text");
    text.replacen(from, to, 1)
}

/// 1-based line of the `nth` (0-based) line containing `needle`.
fn line_of(text: &str, needle: &str, nth: usize) -> usize {
    text.lines().enumerate().filter(|(_, l)| l.contains(needle)).nth(nth).map(|(i, _)| i + 1).expect("needle")
}

/// Parse `text`, expecting an error at `line` for a field ending in `field`.
fn rejected(text: &str, line: usize, field: &str) -> SpecError {
    let e = RobotSpec::parse(text, LABEL).expect_err("the file should be rejected");
    assert_eq!(e.file, LABEL, "{e}");
    assert_eq!(e.line, line, "{e}");
    assert!(e.field.ends_with(field), "field `{}` should name `{field}` ({e})", e.field);
    assert!(e.line > 1, "a real location, not the start of the file");
    let shown = e.to_string();
    assert!(shown.starts_with(&format!("{LABEL}:{line}:{}: field `", e.column)), "{shown}");
    e
}

fn shipped(name: &str) -> String {
    std::fs::read_to_string(format!("{}/../config/robots/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn base_and_tube_texts_parse() {
    let spec = RobotSpec::parse(BASE, LABEL).unwrap();
    assert_eq!(spec.chain.dof(), 2);
    assert_eq!(spec.dh.len(), 3);
    assert_eq!(spec.chain.links[1].mass_kg, 2.0);
    assert!((spec.chain.joints[1].limit.upper_rad - 45f64.to_radians()).abs() < 1e-15);
    let tube = edit(BASE, "[dh.link]\nmass_kg = 2.0\ncom_m = [0.2, 0.0, 0.0]\n", TUBE);
    let tube = edit(&tube, "inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]]\n", "");
    let spec = RobotSpec::parse(&tube, LABEL).unwrap();
    // m = rho L (a_o^2 - a_i^2); the body spans row 1's d = 0.1 and a = 0.4, then
    // (twisted 90 deg about x) the tool row's a = 0.3: to (0.7, 0, 0.1), L = sqrt(0.5) m.
    let m = 7600.0 * 0.5f64.sqrt() * (0.09f64.powi(2) - 0.08f64.powi(2));
    assert!((spec.chain.links[1].mass_kg - m).abs() < 1e-12, "{}", spec.chain.links[1].mass_kg);
}

#[test]
fn unknown_key_is_located() {
    let t = edit(BASE, "d_m = 0.1\n", "d_m = 0.1\ncolour = \"red\"\n");
    rejected(&t, line_of(&t, "colour", 0), "colour");
    let t = edit(BASE, "effort_limit_nm = 20.0\n", "effort_limit_nm = 20.0\ntorque = 5.0\n");
    rejected(&t, line_of(&t, "torque", 0), "torque");
    let t = edit(BASE, "gravity_m_s2", "gravity");
    rejected(&t, 2, "gravity");
}

#[test]
fn missing_field_points_at_its_table() {
    // Row 1 has no `d_m`: the error is at the row's `[[dh]]` header.
    let t = edit(BASE, "d_m = 0.1\n", "");
    let e = rejected(&t, line_of(&t, "[[dh]]", 1), "d_m");
    assert!(e.message.contains("missing"), "{e}");
    // The joint sub-table of row 1 has no velocity limit.
    let t = edit(BASE, "velocity_limit_rad_s = 2.0\n", "");
    rejected(&t, line_of(&t, "[dh.joint]", 0), "velocity_limit_rad_s");
    // The inline joint table of row 0 has no effort limit.
    let t = edit(BASE, ", effort_limit_nm = 10.0 }", " }");
    rejected(&t, line_of(&t, "name = \"j1\"", 0), "effort_limit_nm");
    // A joint row without a body.
    let t: String = BASE.lines().filter(|l| !l.starts_with("link = {")).map(|l| format!("{l}\n")).collect();
    assert_eq!(t.lines().count() + 1, BASE.lines().count());
    rejected(&t, line_of(&t, "[[dh]]", 0), "dh[0].link");
}

#[test]
fn negative_mass_is_located() {
    let t = edit(BASE, "mass_kg = 2.0", "mass_kg = -2.0");
    let e = rejected(&t, line_of(&t, "mass_kg = -2.0", 0), "dh[1].link.mass_kg");
    assert!(e.message.contains("positive"), "{e}");
    let t = edit(BASE, "mass_kg = 1.0,", "mass_kg = -1.0,");
    rejected(&t, 10, "dh[0].link.mass_kg");
    let t = edit(BASE, "mass_kg = 2.0", "mass_kg = 0.0");
    rejected(&t, line_of(&t, "mass_kg = 0.0", 0), "dh[1].link.mass_kg");
}

#[test]
fn inertia_not_positive_definite_is_located() {
    let line = line_of(BASE, "inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.05", 0);
    // Symmetric, one negative principal moment.
    let t = edit(BASE, "[0.0, 0.05, 0.0]", "[0.0, -0.05, 0.0]");
    let e = rejected(&t, line, "dh[1].link.inertia_kg_m2");
    assert!(e.message.contains("positive definite"), "{e}");
    // Positive diagonal but indefinite (off-diagonal too large): det < 0.
    let t = edit(BASE, "[[0.01, 0.0, 0.0], [0.0, 0.05, 0.0]", "[[0.01, 0.03, 0.0], [0.03, 0.05, 0.0]");
    rejected(&t, line, "dh[1].link.inertia_kg_m2");
    // Not symmetric.
    let t = edit(BASE, "[[0.01, 0.0, 0.0], [0.0, 0.05", "[[0.01, 0.001, 0.0], [0.0, 0.05");
    rejected(&t, line, "dh[1].link.inertia_kg_m2");
    // Positive definite but no body has it (Izz > Ixx + Iyy).
    let t = edit(BASE, "[0.0, 0.0, 0.05]]", "[0.0, 0.0, 0.07]]");
    let e = rejected(&t, line, "dh[1].link.inertia_kg_m2");
    assert!(e.message.contains("triangle"), "{e}");
}

#[test]
fn limits_the_wrong_way_round_are_located() {
    let t = edit(BASE, "lower_deg = -45.0", "lower_deg = 50.0");
    let e = rejected(&t, line_of(&t, "lower_deg = 50.0", 0), "dh[1].joint.lower_deg");
    assert!(e.message.contains("above"), "{e}");
    let t = edit(BASE, "lower_deg = -90.0", "lower_deg = 91.0");
    rejected(&t, 9, "dh[0].joint.lower_deg");
    // Equal limits are a locked joint, not an error.
    let t = edit(BASE, "lower_deg = -45.0", "lower_deg = 45.0");
    assert!(RobotSpec::parse(&t, LABEL).is_ok());
}

#[test]
fn tube_inner_not_below_outer_is_located() {
    let tube = edit(BASE, "[dh.link]\nmass_kg = 2.0\ncom_m = [0.2, 0.0, 0.0]\n", TUBE);
    let tube = edit(&tube, "inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.05, 0.0], [0.0, 0.0, 0.05]]\n", "");
    for inner in ["0.09", "0.1"] {
        let t = edit(&tube, "inner_m = 0.08", &format!("inner_m = {inner}"));
        rejected(&t, line_of(&t, "inner_m", 0), "dh[1].link.square_tube.inner_m");
    }
    // The shipped arm's first tube (an inline table on one line).
    let arm = shipped("arm.toml");
    let t = edit(&arm, "inner_m = 0.08", "inner_m = 0.095");
    let e = RobotSpec::parse(&t, "arm.toml").unwrap_err();
    assert_eq!((e.line, e.field.as_str()), (line_of(&t, "inner_m = 0.095", 0), "dh[1].link.square_tube.inner_m"));
}

#[test]
fn syntax_errors_are_located() {
    let t = edit(BASE, "a_m = 0.4", "a_m = 0.4.1");
    rejected(&t, line_of(&t, "a_m = 0.4.1", 0), "(syntax)");
    let t = edit(BASE, "upper_deg = 45.0", "upper_deg = ");
    rejected(&t, line_of(&t, "upper_deg = ", 1), "(syntax)");
    let t = edit(BASE, "[[dh]]\nframe = \"2-t\"", "[[dh]\nframe = \"2-t\"");
    rejected(&t, line_of(&t, "[[dh]", 2), "(syntax)");
}

#[test]
fn shipped_files_parse() {
    let arm = RobotSpec::parse(&shipped("arm.toml"), "arm.toml").unwrap();
    let snake = RobotSpec::parse(&shipped("snake.toml"), "snake.toml").unwrap();
    assert_eq!(arm.chain.dof(), 3);
    assert_eq!(snake.chain.dof(), 10);
    assert!(arm.chain.clone().into_model::<3>().is_ok());
    assert!(snake.chain.clone().into_model::<10>().is_ok());
    for j in &snake.chain.joints {
        assert!(
            (j.limit.lower_rad + 45f64.to_radians()).abs() < 1e-12
                && (j.limit.upper_rad - 45f64.to_radians()).abs() < 1e-12
        );
    }
    assert!(snake.chain.links.iter().all(|l| l.mass_kg == 0.25));
}

#[test]
fn arm_has_the_seeds_joints_and_links() {
    let arm = RobotSpec::parse(&shipped("arm.toml"), "arm.toml").unwrap().chain;
    let names: Vec<&str> = arm.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["q1", "q2", "q3"]);
    let l1 = arm.joints[0].limit;
    assert!(l1.lower_rad == f64::NEG_INFINITY && l1.upper_rad == f64::INFINITY, "joint 1 is unlimited: {l1:?}");
    for j in &arm.joints[1..] {
        assert!((j.limit.lower_rad + 60f64.to_radians()).abs() < 1e-12, "{}: {:?}", j.name, j.limit);
        assert!((j.limit.upper_rad - 60f64.to_radians()).abs() < 1e-12, "{}: {:?}", j.name, j.limit);
    }
    // ERRATA 7: 12.92 kg tubes, COM at mid-length (0.5 m from the joint).
    for l in &arm.links {
        assert!((l.mass_kg - 12.92).abs() < 1e-9, "{}", l.mass_kg);
        assert!((l.com_m.length() - 0.5).abs() < 1e-12, "{:?}", l.com_m);
    }
    assert_eq!(arm.gravity.to_array(), [0.0, 0.0, -9.81]);
}

fn try_hash(text: &str) -> Result<u64, SpecError> {
    let chain = RobotSpec::parse(text, LABEL)?.chain;
    Ok(match chain.dof() {
        2 => chain.into_model::<2>().unwrap().hash,
        3 => chain.into_model::<3>().unwrap().hash,
        10 => chain.into_model::<10>().unwrap().hash,
        n => panic!("unexpected dof {n}"),
    })
}

fn hash(text: &str) -> u64 {
    try_hash(text).unwrap_or_else(|e| panic!("{e}"))
}

/// Byte ranges of the numeric literals outside strings and comments.
fn numbers(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let (mut out, mut i, mut in_str, mut in_comment) = (Vec::new(), 0, false, false);
    while i < b.len() {
        let c = b[i];
        if in_comment {
            in_comment = c != b'\n';
        } else if in_str {
            in_str = c != b'"';
        } else if c == b'"' {
            in_str = true;
        } else if c == b'#' {
            in_comment = true;
        } else if (c.is_ascii_digit() || (c == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && !(i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
        {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                i += 1;
            }
            out.push((start, i));
            continue;
        }
        i += 1;
    }
    out
}

/// Every number in `text` nudged by one part in a million must change the hash, except
/// `asymmetric` off-diagonal inertia entries, whose nudge the validator must reject.
fn check_hash_tracks_every_number(text: &str, expected_numbers: usize, asymmetric: usize) {
    let h = hash(text);
    assert_eq!(h, hash(text), "same text, same hash");
    let nums = numbers(text);
    let mut rejected = 0;
    assert_eq!(nums.len(), expected_numbers, "numbers found in the text");
    for &(s, e) in &nums {
        let v: f64 = text[s..e].parse().unwrap();
        let nudged = format!("{:?}", v * (1.0 + 1e-6) + 1e-6);
        let t = format!("{}{nudged}{}", &text[..s], &text[e..]);
        let line = text[..s].matches('\n').count() + 1;
        match try_hash(&t) {
            Ok(h2) => {
                assert_ne!(h2, h, "changing `{}` to {nudged} on line {line} left the hash unchanged", &text[s..e])
            }
            Err(e) if e.field.ends_with("inertia_kg_m2") && e.message.contains("symmetric") => rejected += 1,
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(rejected, asymmetric, "asymmetric inertias rejected");
}

#[test]
fn model_hash_is_stable_and_tracks_every_number() {
    check_hash_tracks_every_number(BASE, 3 + (3 + 4 + 1 + 3 + 9) + (4 + 4 + 1 + 3 + 9) + 3, 2 * 6);
    // The arm's `length_m` is only a check against the DH table; drop it so that
    // every remaining number changes the model.
    let arm = shipped("arm.toml").replace(", length_m = 1.0", "");
    check_hash_tracks_every_number(&arm, 3 + 6 * 4 + 2 + 2 * 4 + 3 * 3, 0);
    check_hash_tracks_every_number(&shipped("snake.toml"), 3 + 10 * 10, 0);
    // Names and comments are not numbers of the model.
    let renamed = shipped("snake.toml").replace("seed-snake-10", "another-name").replace("# ", "#  ");
    assert_eq!(hash(&renamed), hash(&shipped("snake.toml")));
}
