//! Property tests of the robot-file parser: arbitrary text and mutated versions of the
//! shipped arm never make `RobotSpec::parse` panic, and every error it returns points
//! at a line (and column) inside the text, with the file label.

use proptest::prelude::*;
use robot::spec::RobotSpec;

const ARM: &str = include_str!("../../config/robots/arm.toml");
const LABEL: &str = "props.toml";

fn check(text: &str) {
    match RobotSpec::parse(text, LABEL) {
        Ok(spec) => assert!(!spec.dh.is_empty()),
        Err(e) => {
            let lines = text.split('\n').count().max(1);
            assert_eq!(e.file, LABEL);
            assert!(e.line >= 1 && e.line <= lines, "line {} of {lines}: {e}", e.line);
            let line_text = text.split('\n').nth(e.line - 1).unwrap_or("");
            assert!(e.column >= 1 && e.column <= line_text.len() + 1, "column {} of {:?}: {e}", e.column, line_text);
            assert!(!e.message.is_empty());
        }
    }
}

/// One edit of the arm file.
#[derive(Clone, Debug)]
enum Edit {
    /// Replace a byte range (clamped to char boundaries) with a string.
    Splice(usize, usize, String),
    /// Delete one line.
    DropLine(usize),
    /// Duplicate one line.
    DupLine(usize),
    /// Replace the n-th number with another.
    Number(usize, String),
}

fn edit() -> impl Strategy<Value = Edit> {
    let token = prop_oneof![
        Just(String::new()),
        Just("=".to_string()),
        Just("[[dh]]".to_string()),
        Just("\"".to_string()),
        Just("{".to_string()),
        Just("]".to_string()),
        Just("\n".to_string()),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("joint = { name = \"x\" }".to_string()),
        "[a-z_]{1,12} = [-0-9.e]{1,8}",
        any::<String>(),
    ];
    let number = prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-1.0".to_string()),
        Just("0".to_string()),
        Just("1e308".to_string()),
        Just("-1e-320".to_string()),
        Just("\"1\"".to_string()),
        Just("[]".to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
    ];
    prop_oneof![
        (any::<usize>(), 0usize..40, token).prop_map(|(a, n, s)| Edit::Splice(a, n, s)),
        any::<usize>().prop_map(Edit::DropLine),
        any::<usize>().prop_map(Edit::DupLine),
        (any::<usize>(), number).prop_map(|(i, s)| Edit::Number(i, s)),
    ]
}

fn floor_char(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, e: &Edit) -> String {
    match e {
        Edit::Splice(at, len, with) => {
            let a = floor_char(text, at % (text.len() + 1));
            let b = floor_char(text, a + len);
            format!("{}{}{}", &text[..a], with, &text[b..])
        }
        Edit::DropLine(i) | Edit::DupLine(i) => {
            let mut lines: Vec<&str> = text.split('\n').collect();
            let i = i % lines.len();
            if matches!(e, Edit::DropLine(_)) {
                lines.remove(i);
            } else {
                lines.insert(i, lines[i]);
            }
            lines.join("\n")
        }
        Edit::Number(i, with) => {
            // Byte ranges of the numbers written after `= ` or in arrays.
            let b = text.as_bytes();
            let mut spans = Vec::new();
            let mut k = 0;
            while k < b.len() {
                if (b[k].is_ascii_digit() || b[k] == b'-') && k > 0 && matches!(b[k - 1], b' ' | b'[') {
                    let s = k;
                    while k < b.len() && (b[k].is_ascii_digit() || matches!(b[k], b'.' | b'-' | b'e')) {
                        k += 1;
                    }
                    spans.push((s, k));
                } else {
                    k += 1;
                }
            }
            if spans.is_empty() {
                return text.to_string();
            }
            let (s, t) = spans[i % spans.len()];
            format!("{}{}{}", &text[..s], with, &text[t..])
        }
    }
}

#[test]
fn the_shipped_arm_parses() {
    check(ARM);
    assert!(RobotSpec::parse(ARM, LABEL).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        check(&text);
    }

    #[test]
    fn toml_like_text_never_panics(text in "([a-z_\\[\\]{}=\", .0-9\n-]|nan|inf|dh|joint|link){0,200}") {
        check(&text);
    }

    #[test]
    fn mutated_arm_files_never_panic(edits in proptest::collection::vec(edit(), 1..6)) {
        let mut text = ARM.to_string();
        for e in &edits {
            text = apply(&text, e);
        }
        check(&text);
    }
}
