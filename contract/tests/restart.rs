//! A restart after a SIGKILL takes over even when iceoryx2 has not removed the dead owner
//! (its automatic clean-ups, at node creation and at service open, turned off by the
//! user's iceoryx2 config, or done by another process at that moment): the dead
//! owner's publisher still holds the one slot, and `Ipc::publisher` removes it.
//!
//! Three processes of this test binary: the test, the owner it SIGKILLs, and the restart,
//! which runs in a folder whose `config/iceoryx2.toml` (iceoryx2's project-local config)
//! turns both clean-ups off.

use contract::names::Prefix;
use contract::ports::Ipc;
use contract::wire::CommandSample;
use std::io::BufRead;
use std::process::{Command, Stdio};

/// With `RTBOT_TEST_HOLD_PREFIX`: create the prefix's command publisher, say so, wait.
#[test]
fn child_holding_a_command_publisher() {
    let Ok(p) = std::env::var("RTBOT_TEST_HOLD_PREFIX") else { return };
    let ipc = Ipc::new(&Prefix::new(&p).unwrap(), "doomed").unwrap();
    let _publisher = ipc.command_publisher().unwrap();
    println!("holding");
    std::thread::sleep(std::time::Duration::from_secs(60));
}

/// With `RTBOT_TEST_RESTART_PREFIX`: the restarted controller's command publisher.
#[test]
fn child_restarting_without_automatic_cleanup() {
    let Ok(p) = std::env::var("RTBOT_TEST_RESTART_PREFIX") else { return };
    let prefix = Prefix::new(&p).unwrap();
    let ipc = Ipc::new(&prefix, "restarted").unwrap();
    let pubs = ipc.publisher_nodes::<CommandSample>(&prefix.command()).unwrap();
    println!("dead publishers before: {}", pubs.iter().filter(|p| !p.alive).count());
    match ipc.command_publisher() {
        Ok(_) => println!("took over"),
        Err(e) => panic!("refused: {e}"),
    }
}

fn child(test: &str, env: &str, prefix: &str) -> Command {
    let mut c = Command::new(std::env::current_exe().unwrap());
    c.args(["--exact", test, "--nocapture", "--test-threads", "1"]).env(env, prefix);
    c
}

#[test]
fn a_restart_after_a_sigkill_takes_the_dead_owners_slot() {
    let name = format!("deadslot-{}", std::process::id());
    let mut owner = child("child_holding_a_command_publisher", "RTBOT_TEST_HOLD_PREFIX", &name)
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let out = std::io::BufReader::new(owner.stdout.take().unwrap());
    assert!(out.lines().map_while(Result::ok).any(|l| l.contains("holding")), "the owner never held the publisher");
    owner.kill().unwrap();
    owner.wait().unwrap();
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("deadslot-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("config")).unwrap();
    let mut config = iceoryx2::config::Config::default();
    config.global.node.cleanup_dead_nodes_on_creation = false;
    config.global.service.cleanup_dead_nodes_on_open = false;
    std::fs::write(dir.join("config/iceoryx2.toml"), toml::to_string(&config).unwrap()).unwrap();
    let restart = child("child_restarting_without_automatic_cleanup", "RTBOT_TEST_RESTART_PREFIX", &name)
        .current_dir(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&restart.stdout);
    assert!(restart.status.success(), "the restart did not take over: {text}");
    assert!(text.contains("took over"), "{text}");
    if !text.contains("dead publishers before: 1") {
        // Another process's node removed the dead one first (any iceoryx2 node created on
        // this machine does): taken over, but this run did not exercise the removal.
        println!("not exercised: the dead owner was already removed ({text})");
    }
}
