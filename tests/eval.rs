//! `rtbot eval` end to end: the binary is run on JSON lines and its answers are
//! checked against the seed's numbers and against each other.

mod common;

use common::run_with_stdin;
use serde_json::Value;
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Output, Stdio};
use std::sync::mpsc;
use std::time::Duration;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn robot(name: &str) -> String {
    format!("{ROOT}/config/robots/{name}")
}

/// Run `rtbot eval [--robot path]` with `input` on stdin.
fn eval_raw(robot: Option<&str>, input: &str) -> Output {
    let mut args = vec!["eval"];
    args.extend(robot.into_iter().flat_map(|r| ["--robot", r]));
    run_with_stdin(&args, input)
}

/// Run and parse every stdout line; the command must succeed.
fn eval(robot: Option<&str>, input: &str) -> Vec<Value> {
    let out = eval_raw(robot, input);
    assert!(out.status.success(), "rtbot eval failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).expect("answer is JSON")).collect()
}

fn vector(v: &Value, key: &str) -> Vec<f64> {
    v[key].as_array().unwrap_or_else(|| panic!("no `{key}` in {v}")).iter().map(|x| x.as_f64().unwrap()).collect()
}

fn matrix(v: &Value, key: &str) -> Vec<Vec<f64>> {
    let rows = v[key].as_array().unwrap_or_else(|| panic!("no `{key}` in {v}"));
    rows.iter().map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()).collect()
}

/// `n` deterministic numbers in [-scale, scale).
fn draw(rng: &mut robot::rng::XorShift, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| rng.uniform(-scale, scale)).collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn arm_start_pose_is_at_the_seeds_point() {
    let input = format!("{{\"q\":[0, {}, {}]}}\n", 45f64.to_radians(), -45f64.to_radians());
    let out = eval(Some(&robot("arm.toml")), &input);
    assert_eq!(out.len(), 1);
    let fk = matrix(&out[0], "fk");
    assert_eq!(fk.len(), 4);
    let p = [fk[0][3], fk[1][3], fk[2][3]];
    for (got, want) in p.iter().zip([1.70711, 0.0, 1.90711]) {
        assert!((got - want).abs() < 1e-5, "end effector at {p:?}");
    }
    assert_eq!(fk[3], vec![0.0, 0.0, 0.0, 1.0]);
    // At rest with no load the torque is the gravity torque.
    let (tau, g) = (vector(&out[0], "tau"), vector(&out[0], "gravity"));
    assert!(tau.iter().zip(&g).all(|(a, b)| close(*a, *b, 1e-12)), "{tau:?} vs {g:?}");
    assert!(g[1].abs() > 1.0, "gravity loads joint 2: {g:?}");
}

#[test]
fn default_robot_is_the_arm() {
    let out = eval(None, "{\"q\":[0,0,0]}\n");
    assert_eq!(out.len(), 1);
    assert_eq!(vector(&out[0], "gravity").len(), 3);
}

/// `tau` from RNEA equals `M qdd + c + g + J^T w` assembled from the other answers,
/// and the Christoffel `C(q, qd)` times `qd` equals RNEA's `c`.
fn check_tau_against_parts(file: &str, n: usize, seed: u64) {
    let mut rng = robot::rng::XorShift::from_state(seed);
    let mut input = String::new();
    let mut queries = Vec::new();
    for _ in 0..20 {
        let (q, qd, qdd, w) =
            (draw(&mut rng, n, 1.5), draw(&mut rng, n, 2.0), draw(&mut rng, n, 3.0), draw(&mut rng, 6, 10.0));
        let line = serde_json::json!({ "q": q, "qd": qd, "qdd": qdd, "wrench": w });
        input.push_str(&format!("{line}\n"));
        queries.push((qd, qdd, w));
    }
    let out = eval(Some(&robot(file)), &input);
    assert_eq!(out.len(), queries.len());
    for (k, (a, (qd, qdd, w))) in out.iter().zip(&queries).enumerate() {
        assert_eq!(a["line"].as_u64(), Some(k as u64 + 1));
        let (m, j, cm) = (matrix(a, "mass"), matrix(a, "jacobian"), matrix(a, "coriolis_matrix"));
        let (c, g, tau) = (vector(a, "coriolis"), vector(a, "gravity"), vector(a, "tau"));
        assert_eq!((m.len(), j.len(), cm.len(), c.len(), g.len(), tau.len()), (n, 6, n, n, n, n));
        assert!(j.iter().all(|r| r.len() == n) && m.iter().all(|r| r.len() == n));
        for r in 0..n {
            let mqdd: f64 = (0..n).map(|s| m[r][s] * qdd[s]).sum();
            let jtw: f64 = (0..6).map(|s| j[s][r] * w[s]).sum();
            let expect = mqdd + c[r] + g[r] + jtw;
            assert!(close(tau[r], expect, 1e-9), "{file} line {}: tau[{r}] = {} vs {expect}", k + 1, tau[r]);
            let cqd: f64 = (0..n).map(|s| cm[r][s] * qd[s]).sum();
            assert!(close(c[r], cqd, 1e-8), "{file} line {}: c[{r}] = {} vs C qd = {cqd}", k + 1, c[r]);
            assert!(m[r].iter().enumerate().all(|(s, x)| close(*x, m[s][r], 1e-12)), "mass not symmetric");
            assert!(m[r][r] > 0.0, "mass diagonal must be positive");
        }
    }
}

#[test]
fn arm_tau_equals_its_parts() {
    check_tau_against_parts("arm.toml", 3, 0x1234_5678);
}

#[test]
fn snake_tau_equals_its_parts() {
    check_tau_against_parts("snake.toml", 10, 0x9876_5431);
}

#[test]
fn malformed_lines_get_numbered_errors_and_the_rest_is_answered() {
    let input = [
        r#"{"q":[0,0,0]}"#,                    // 1 ok
        "",                                    // 2 blank, skipped
        "this is not json",                    // 3
        r#"{"q":[0,0]}"#,                      // 4 wrong length
        r#"{"q":[0,0,0],"speed":[1,2,3]}"#,    // 5 unknown key
        r#"{"q":[0,0,0],"wrench":[1,2,3]}"#,   // 6 wrench length
        r#"{"q":[0,0,1e999]}"#,                // 7 not finite
        r#"{"qd":[0,0,0]}"#,                   // 8 q missing
        "   ",                                 // 9 blank
        r#"{"q":[0.1,0.2,0.3],"qd":[1,1,1]}"#, // 10 ok
        r#"{"q":[0,0,0],"qdd":[0,null,0]}"#,   // 11 null
    ]
    .join("\n");
    let out = eval(Some(&robot("arm.toml")), &input);
    let lines: Vec<u64> = out.iter().map(|v| v["line"].as_u64().expect("every answer has `line`")).collect();
    assert_eq!(lines, [1, 3, 4, 5, 6, 7, 8, 10, 11]);
    let err = |k: usize| out[k]["error"].as_str().unwrap_or_else(|| panic!("line {} should be an error", lines[k]));
    for (k, needle) in
        [(1, "invalid"), (2, "`q`"), (3, "speed"), (4, "wrench"), (5, "number"), (6, "missing field `q`"), (8, "null")]
    {
        assert!(err(k).contains(needle), "line {}: {:?} should mention {needle}", lines[k], err(k));
        assert!(out[k].get("tau").is_none());
    }
    for k in [0, 7] {
        assert!(out[k].get("error").is_none(), "{}", out[k]);
        assert_eq!(vector(&out[k], "tau").len(), 3);
    }
    // Moving, so the Coriolis torques are not all zero.
    assert!(vector(&out[7], "coriolis").iter().any(|c| c.abs() > 1e-6));
}

#[test]
fn answers_arrive_one_per_line_as_a_coprocess() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rtbot"))
        .args(["eval", "--robot", &robot("snake.toml")])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = stdout.read_line(&mut line);
        let _ = tx.send(line);
    });
    // stdin stays open: the answer must come without end of input.
    writeln!(stdin, "{{\"q\":[0,0,0,0,0,0,0,0,0,0]}}").unwrap();
    stdin.flush().unwrap();
    let answer = rx.recv_timeout(Duration::from_secs(60));
    drop(stdin);
    let _ = child.kill();
    let _ = child.wait();
    let v: Value = serde_json::from_str(&answer.expect("no answer while stdin was open")).unwrap();
    // The seed's check: all zeros puts the snake's tip at x = 1 m.
    assert!((matrix(&v, "fk")[0][3] - 1.0).abs() < 1e-12);
}

#[test]
fn broken_robot_file_exits_nonzero_with_its_location() {
    let arm = std::fs::read_to_string(robot("arm.toml")).unwrap();
    // Make joint 2 (the row with `lower_deg = -60.0`) have its limits the wrong way round.
    let line = arm.lines().position(|l| l.contains("name = \"q2\"")).unwrap() + 1;
    let broken = arm.replace(
        "name = \"q2\", lower_deg = -60.0, upper_deg = 60.0",
        "name = \"q2\", lower_deg = 70.0, upper_deg = 60.0",
    );
    assert_ne!(broken, arm);
    let path = format!("{}/eval_broken_arm.toml", env!("CARGO_TARGET_TMPDIR"));
    std::fs::write(&path, broken).unwrap();
    // More input than a pipe holds: rtbot must refuse the file without
    // reading it, so this also covers the broken pipe on the writer's side.
    let out = eval_raw(Some(&path), &"{\"q\":[0,0,0]}\n".repeat(20_000));
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(&format!("{path}:{line}:")), "stderr: {stderr}");
    assert!(stderr.contains("lower_deg"), "stderr: {stderr}");
    assert!(out.stdout.is_empty());

    let out = eval_raw(Some("/nonexistent/robot.toml"), "");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/robot.toml"));
}
