//! Names on the bus: the instance prefix, service names and node names.
//!
//! Every topic of a running instance lives under `capstep/<instance>/<topic>`,
//! so several runs (and parallel tests) never share a service.

use core::fmt;
use core::str::FromStr;

use super::BusError;

/// Root of every capstep service name.
pub const ROOT: &str = "capstep";
/// The instance name used when `--instance` is not given.
pub const DEFAULT_INSTANCE: &str = "default";
/// Longest instance name accepted, bytes. Keeps every service name far below
/// iceoryx2's limit of 255 bytes.
pub const MAX_INSTANCE_LEN: usize = 64;

/// A validated instance name: 1 to [`MAX_INSTANCE_LEN`] ASCII letters, digits,
/// `-` or `_`, starting with a letter or digit. No `/`, so an instance can never
/// reach into another instance's name space.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InstanceName(String);

impl InstanceName {
    /// Validates `name`; the error says which rule it breaks.
    pub fn new(name: &str) -> Result<Self, BusError> {
        validate(name)
            .map(|()| Self(name.to_owned()))
            .map_err(|reason| BusError::InvalidName {
                kind: "instance",
                name: name.to_owned(),
                reason,
            })
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The service name of `topic` in this instance: `capstep/<instance>/<topic>`.
    pub fn service_name(&self, topic: &str) -> String {
        format!("{ROOT}/{}/{topic}", self.0)
    }

    /// The node name of a process with `role` in this instance:
    /// `capstep/<instance>/<role>`, as listed by [`super::nodes`].
    pub fn node_name(&self, role: &str) -> Result<String, BusError> {
        validate(role).map_err(|reason| BusError::InvalidName {
            kind: "role",
            name: role.to_owned(),
            reason,
        })?;
        Ok(format!("{ROOT}/{}/{role}", self.0))
    }

    /// Whether `node_name` names a node of this instance.
    pub fn owns_node(&self, node_name: &str) -> bool {
        node_name
            .strip_prefix(ROOT)
            .and_then(|rest| rest.strip_prefix('/'))
            .and_then(|rest| rest.strip_prefix(self.0.as_str()))
            .is_some_and(|rest| rest.starts_with('/'))
    }
}

impl Default for InstanceName {
    fn default() -> Self {
        Self(DEFAULT_INSTANCE.to_owned())
    }
}

impl fmt::Display for InstanceName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Lets clap parse `--instance NAME` straight into an [`InstanceName`].
impl FromStr for InstanceName {
    type Err = BusError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::new(s)
    }
}

fn validate(name: &str) -> Result<(), &'static str> {
    let Some(first) = name.chars().next() else {
        return Err("it is empty");
    };
    if name.len() > MAX_INSTANCE_LEN {
        return Err("it is longer than 64 bytes");
    }
    if !first.is_ascii_alphanumeric() {
        return Err("it must start with an ASCII letter or digit");
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err("only ASCII letters, digits, '-' and '_' are allowed");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn service_and_node_names_follow_the_prefix_scheme() {
        let i = InstanceName::new("run-42_b").unwrap();
        assert_eq!(i.service_name("sensors"), "capstep/run-42_b/sensors");
        assert_eq!(
            i.node_name("estimator").unwrap(),
            "capstep/run-42_b/estimator"
        );
        assert_eq!(InstanceName::default().as_str(), "default");
        assert_eq!("x1".parse::<InstanceName>().unwrap().as_str(), "x1");
    }

    #[test]
    fn invalid_instance_names_are_rejected_with_a_reason() {
        let too_long = "a".repeat(MAX_INSTANCE_LEN + 1);
        for (bad, why) in [
            ("", "empty"),
            ("a/b", "only ASCII"),
            ("-a", "start with"),
            ("a b", "only ASCII"),
            ("ä", "start with"),
            (too_long.as_str(), "longer"),
        ] {
            let err = InstanceName::new(bad).unwrap_err().to_string();
            assert!(err.contains(why), "{bad:?}: {err}");
            assert!(err.contains("instance"), "{bad:?}: {err}");
        }
        assert!(InstanceName::new(&"a".repeat(MAX_INSTANCE_LEN)).is_ok());
        assert!(InstanceName::default().node_name("bad/role").is_err());
    }

    #[test]
    fn node_ownership_matches_whole_instance_names_only() {
        let i = InstanceName::new("run1").unwrap();
        assert!(i.owns_node("capstep/run1/sim"));
        assert!(!i.owns_node("capstep/run10/sim"));
        assert!(!i.owns_node("capstep/run1"));
        assert!(!i.owns_node("other/run1/sim"));
    }
}
