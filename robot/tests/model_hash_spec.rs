//! The model hash as `docs/contract.md` specifies it, computed here from that text
//! alone (the word order, the encoding of numbers, FNV-1a), not with `Model::hash_words`:
//! the worked example the docs give for `config/robots/arm.toml` must come out.

use robot::Model;
use robot::spec::RobotSpec;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The documented words: n; per joint placement columns x, y, z, then position; lower,
/// upper, velocity, effort, mass; centre of mass; inertia columns; a tag for prismatic;
/// then the tool pose and gravity. Each number is its IEEE-754 f64 bits, -0 as +0.
fn documented_words<const N: usize>(m: &Model<N>) -> Vec<u64> {
    let bits = |v: f64| if v == 0.0 { 0u64 } else { v.to_bits() };
    let mut w = vec![N as u64];
    let mut push3 = |w: &mut Vec<u64>, v: glam::DVec3| w.extend([v.x, v.y, v.z].map(bits));
    let pose = |w: &mut Vec<u64>, p: &robot::Pose, push3: &mut dyn FnMut(&mut Vec<u64>, glam::DVec3)| {
        for c in [p.rot.x_axis, p.rot.y_axis, p.rot.z_axis, p.pos] {
            push3(w, c);
        }
    };
    for (j, l) in m.joints.iter().zip(&m.links) {
        pose(&mut w, &j.placement, &mut push3);
        w.extend(
            [j.limit.lower_rad, j.limit.upper_rad, j.limit.velocity_rad_s, j.limit.effort_nm, l.mass_kg].map(bits),
        );
        push3(&mut w, l.com_m);
        for c in [l.inertia_kg_m2.x_axis, l.inertia_kg_m2.y_axis, l.inertia_kg_m2.z_axis] {
            push3(&mut w, c);
        }
        if j.kind == robot::JointKind::Prismatic {
            w.push(0x7ff8_7072_6973_6d00);
        }
    }
    pose(&mut w, &m.tool, &mut push3);
    push3(&mut w, m.gravity);
    w
}

/// FNV-1a, 64 bit, over the little-endian bytes of the words.
fn fnv1a(words: &[u64]) -> u64 {
    words
        .iter()
        .flat_map(|w| w.to_le_bytes())
        .fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ b as u64).wrapping_mul(0x100_0000_01b3))
}

/// The `0x...` value the docs give after "worked example".
fn documented_example() -> (u64, usize) {
    let doc = std::fs::read_to_string(root().join("docs/contract.md")).unwrap();
    let line = doc
        .lines()
        .find(|l| l.to_lowercase().contains("worked example:"))
        .expect("docs/contract.md has a worked example");
    let hex = line.split('`').find(|s| s.starts_with("0x")).expect("a `0x...` hash on the worked example's line");
    let words = line.split_whitespace().find_map(|s| s.strip_suffix("-word").and_then(|n| n.parse().ok()));
    (u64::from_str_radix(&hex[2..], 16).unwrap(), words.expect("the word count (`N-word`) on that line"))
}

#[test]
fn the_documented_hash_of_the_seed_arm_is_what_the_loaded_model_carries() {
    let text = std::fs::read_to_string(root().join("config/robots/arm.toml")).unwrap();
    let m = RobotSpec::parse(&text, "arm.toml").unwrap().chain.into_model::<3>().unwrap();
    let words = documented_words(&m);
    let (hash, count) = documented_example();
    assert_eq!(words.len(), count, "the documented word count");
    assert_eq!(fnv1a(&words), hash, "the docs' recipe gives the docs' example");
    assert_eq!(m.hash, hash, "the docs' example is the model's hash");
    assert_eq!(words, m.hash_words(), "the documented words are the ones hashed");
}
