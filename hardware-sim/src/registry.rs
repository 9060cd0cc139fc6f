//! The one list of hardware kinds: the launcher (`rtbot run --hardware KIND`), the
//! command line (one subcommand per in-process kind) and the tests read it. Adding a
//! kind is its own file (a [`hardware::Hardware`] and its factory) plus one entry here.

use anyhow::Result;
use hardware::{HardwareArgs, run_hardware};
use std::process::ExitCode;

/// How a hardware side is started.
#[derive(Clone, Copy, Debug)]
pub enum Launch {
    /// In this binary: `rtbot <subcommand> [options]`, running `run`.
    Subcommand {
        /// The subcommand.
        name: &'static str,
        /// Its entry point.
        run: fn(HardwareArgs) -> Result<ExitCode>,
    },
    /// A Python program of the repository, given the same options.
    Python {
        /// The script, relative to the repository root.
        script: &'static str,
        /// Its `pip install -r` file, relative to the repository root.
        requirements: &'static str,
        /// The modules it imports (checked before starting it).
        modules: &'static [&'static str],
    },
}

/// One kind of hardware side.
#[derive(Clone, Copy, Debug)]
pub struct HardwareKind {
    /// The name of `--hardware`.
    pub name: &'static str,
    /// One line of help.
    pub about: &'static str,
    /// How to start it.
    pub launch: Launch,
}

/// Every hardware kind, the default first.
pub const KINDS: &[HardwareKind] = &[
    HardwareKind {
        name: "sim",
        about: "The simulated torque-controlled arm (forward dynamics, actuator limits, wall contact)",
        launch: Launch::Subcommand { name: "hardware-sim", run: |a| run_hardware(a, crate::plant::SimFactory) },
    },
    HardwareKind {
        name: "position",
        about: "A position-controlled arm (first-order servo) behind the contract",
        launch: Launch::Subcommand {
            name: "position-driver",
            run: |a| run_hardware(a, crate::position::PositionFactory),
        },
    },
    HardwareKind {
        name: "mujoco",
        about: "MuJoCo in Python (drivers/mujoco/driver.py)",
        launch: Launch::Python {
            script: "drivers/mujoco/driver.py",
            requirements: "drivers/mujoco/requirements.txt",
            modules: &["mujoco", "iceoryx2"],
        },
    },
];

/// The kind named `name` (the value of `--hardware`).
pub fn find(name: &str) -> Option<&'static HardwareKind> {
    KINDS.iter().find(|k| k.name == name)
}

/// The in-process kind whose subcommand is `sub`.
pub fn by_subcommand(sub: &str) -> Option<&'static HardwareKind> {
    KINDS.iter().find(|k| matches!(k.launch, Launch::Subcommand { name, .. } if name == sub))
}

/// The names of `--hardware`.
pub fn names() -> impl Iterator<Item = &'static str> {
    KINDS.iter().map(|k| k.name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_subcommands_are_unique_and_found() {
        let mut names: Vec<_> = names().collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), KINDS.len());
        assert_eq!(KINDS[0].name, "sim", "the default comes first");
        for k in KINDS {
            assert_eq!(find(k.name).map(|f| f.name), Some(k.name));
            if let Launch::Subcommand { name, .. } = k.launch {
                assert_eq!(by_subcommand(name).map(|f| f.name), Some(k.name));
            }
        }
        assert!(find("nope").is_none() && by_subcommand("nope").is_none());
    }
}
