//! The metadata records at the head of a log: what ran, built from what, with
//! which parameters, so that `capstep replay --verify` can rebuild each
//! layer's core exactly.
//!
//! - `capstep`: version, git commit, rapier3d's dependency lines (version and
//!   feature set), instance, mode, rates (control, physics, display),
//!   encoding.
//! - `capstep.launch`, `capstep.scenario`: file name and text, as run.
//! - `capstep.params`: each layer's parameters as JSON (`estimator`,
//!   `balance`, `motion`, `simulator`), or `default` when the layer ran with
//!   its built-in defaults.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use mcap::records::Metadata;

/// Name of the metadata record with the build and run facts.
pub const RUN: &str = "capstep";
/// Name of the record with the launch file.
pub const LAUNCH: &str = "capstep.launch";
/// Name of the record with the scenario file.
pub const SCENARIO: &str = "capstep.scenario";
/// Name of the record with the layers' parameters.
pub const PARAMS: &str = "capstep.params";
/// The layers whose parameters are recorded.
pub const LAYERS: [&str; 4] = ["estimator", "balance", "motion", "simulator"];
/// Value of a layer's entry in [`PARAMS`] when it used its defaults.
pub const DEFAULT: &str = "default";

/// Git commit the binary was built from, or "unknown".
pub const GIT_COMMIT: &str = match option_env!("CAPSTEP_GIT_COMMIT") {
    Some(c) => c,
    None => "unknown",
};
/// rapier3d's dependency lines (version, features), or "unknown".
pub const RAPIER: &str = match option_env!("CAPSTEP_RAPIER") {
    Some(c) => c,
    None => "unknown",
};

/// What the logger was told about the run.
#[derive(Debug, Clone, Default)]
pub struct RunFacts {
    pub instance: String,
    pub mode: String,
    pub control_hz: f64,
    pub physics_hz: f64,
    /// Rate of the display topics (`/tf`, `/markers`), Hz.
    pub display_hz: f64,
    /// The launch file's name and text.
    pub launch: Option<(String, String)>,
    pub scenario: Option<(String, String)>,
    /// Layer name → parameters as JSON.
    pub params: BTreeMap<String, String>,
}

/// A launch file as the log records it.
#[derive(Debug, Clone, Default)]
pub struct LaunchFile {
    /// As named on the command line (or the built-in file's name).
    pub name: String,
    pub text: String,
    /// Layer name → its `params` table as JSON, for the layers that have one.
    pub params: BTreeMap<String, String>,
}

/// Reads a launch file for the log: the launcher's parser, handed in by the
/// binary (the logger does not depend on the launcher).
pub type LaunchReader = fn(&Path) -> anyhow::Result<LaunchFile>;

impl RunFacts {
    /// Records the launch file (read by `read_launch`, which also resolves
    /// the built-in one by its name) and the scenario file. When no layer's
    /// params were given (`--params`), each layer's `params` are taken from
    /// the launch file.
    pub fn load_files(
        &mut self,
        launch: Option<&Path>,
        scenario: Option<&Path>,
        read_launch: LaunchReader,
    ) -> anyhow::Result<()> {
        if let Some(p) = launch {
            let file = read_launch(p)?;
            self.launch = Some((file.name, file.text));
            let given = self.params.keys().any(|k| LAYERS.contains(&k.as_str()));
            if !given {
                for (name, json) in file.params {
                    if LAYERS.contains(&name.as_str()) {
                        self.params.entry(name).or_insert(json);
                    }
                }
            }
        }
        self.load_scenario(scenario)
    }

    fn load_scenario(&mut self, scenario: Option<&Path>) -> anyhow::Result<()> {
        if let Some(p) = scenario {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("--scenario: cannot read {}", p.display()))?;
            self.scenario = Some((p.display().to_string(), text));
        }
        Ok(())
    }

    /// The metadata records.
    pub fn records(&self) -> Vec<Metadata> {
        let s = |v: &str| v.to_owned();
        let run = BTreeMap::from([
            (s("version"), s(env!("CARGO_PKG_VERSION"))),
            (s("git_commit"), s(GIT_COMMIT)),
            (s("rapier3d"), s(RAPIER)),
            (s("instance"), self.instance.clone()),
            (s("mode"), self.mode.clone()),
            (s("control_hz"), self.control_hz.to_string()),
            (s("physics_hz"), self.physics_hz.to_string()),
            (s("display_hz"), self.display_hz.to_string()),
            (
                s("encoding"),
                s("capstep topics: ros2msg + cdr (little endian, serde); foxglove topics: protobuf (Foxglove SDK)"),
            ),
            (s("log_time"), s("sim time of the cycle, ns")),
        ]);
        let mut out = vec![Metadata {
            name: RUN.into(),
            metadata: run,
        }];
        for (name, file) in [(LAUNCH, &self.launch), (SCENARIO, &self.scenario)] {
            if let Some((f, text)) = file {
                out.push(Metadata {
                    name: name.into(),
                    metadata: BTreeMap::from([(s("file"), f.clone()), (s("text"), text.clone())]),
                });
            }
        }
        let params = LAYERS
            .iter()
            .map(|l| {
                (
                    s(l),
                    self.params.get(*l).cloned().unwrap_or_else(|| s(DEFAULT)),
                )
            })
            .collect();
        out.push(Metadata {
            name: PARAMS.into(),
            metadata: params,
        });
        out
    }
}

/// Parses `NAME=JSON` (a `--params` flag): a known layer and valid JSON.
pub fn parse_layer_params(s: &str) -> Result<(String, String), String> {
    let (name, json) = s
        .split_once('=')
        .ok_or_else(|| format!("expected LAYER=JSON, got {s:?}"))?;
    if !LAYERS.contains(&name) {
        return Err(format!(
            "unknown layer {name:?}; known: {}",
            LAYERS.join(", ")
        ));
    }
    serde_json::from_str::<serde_json::Value>(json)
        .map_err(|e| format!("{name}: bad JSON: {e}"))?;
    Ok((name.to_owned(), json.to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layer_params_flag_is_checked() {
        assert_eq!(
            parse_layer_params("balance={\"C\":4}").unwrap(),
            ("balance".to_owned(), "{\"C\":4}".to_owned())
        );
        assert!(parse_layer_params("nope={}")
            .unwrap_err()
            .contains("unknown layer"));
        assert!(parse_layer_params("balance={")
            .unwrap_err()
            .contains("bad JSON"));
        assert!(parse_layer_params("balance").is_err());
    }
}
