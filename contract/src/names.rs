//! Service names: `rtbot/<prefix>/<service>`, so that runs with different prefixes
//! never see each other's samples.

/// A validated run prefix (letters, digits, `-`, `_`; 1 to 64 characters).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Prefix(String);

/// A prefix with characters other than letters, digits, `-` and `_`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("run prefix `{0}` is invalid: use 1 to 64 letters, digits, `-` or `_`")]
pub struct BadPrefix(pub String);

impl Prefix {
    /// Validate a prefix.
    pub fn new(s: &str) -> Result<Prefix, BadPrefix> {
        let ok = !s.is_empty() && s.len() <= 64 && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if ok { Ok(Prefix(s.to_string())) } else { Err(BadPrefix(s.to_string())) }
    }

    /// The prefix text.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// Commands, controller to hardware (publish-subscribe).
    pub fn command(&self) -> String {
        format!("rtbot/{}/command", self.0)
    }
    /// States, hardware to controller and monitor (publish-subscribe).
    pub fn state(&self) -> String {
        format!("rtbot/{}/state", self.0)
    }
    /// Telemetry, controller to monitor (publish-subscribe).
    pub fn telemetry(&self) -> String {
        format!("rtbot/{}/telemetry", self.0)
    }
    /// Operator requests such as resume (publish-subscribe).
    pub fn operator(&self) -> String {
        format!("rtbot/{}/operator", self.0)
    }
    /// Event: a new command was published.
    pub fn command_event(&self) -> String {
        format!("rtbot/{}/command-ready", self.0)
    }
    /// Event: a new state was published.
    pub fn state_event(&self) -> String {
        format!("rtbot/{}/state-ready", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes_are_validated_and_separate_services() {
        assert!(Prefix::new("run-1_a").is_ok());
        for bad in ["", "a/b", "a b", "ü", &"x".repeat(65)] {
            assert!(Prefix::new(bad).is_err(), "{bad}");
        }
        let a = Prefix::new("a").unwrap();
        let b = Prefix::new("b").unwrap();
        assert_ne!(a.command(), b.command());
        assert_eq!(a.state(), "rtbot/a/state");
    }
}
