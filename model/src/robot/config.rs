//! The robot config (`ROBOT.toml`): what a URDF may lack, given beside it.
//!
//! ```toml
//! [legs]                 # the six joints of each leg, hip yaw to ankle roll
//! left = ["l_hy", "l_hr", "l_hp", "l_kn", "l_ap", "l_ar"]
//! right = ["r_hy", "r_hr", "r_hp", "r_kn", "r_ap", "r_ar"]
//! [limits.l_hy]          # a continuous joint's limits, or an override
//! lower = -0.8
//! upper = 0.8
//! effort = 20.0          # N·m
//! velocity = 7.0         # rad/s
//! [foot]                 # the foot box, when its collision is no box
//! size = [0.2, 0.1, 0.03]
//! centre = [0.02, 0.0, -0.035]   # in the foot link's frame
//! ```
//!
//! Every key is optional; unknown ones are errors naming file, line and key.

use std::collections::BTreeMap;
use std::path::Path;

use capstep_interfaces::config::{ConfigError, TomlDoc};

use super::description::JointLimit;

/// What the robot config adds to a URDF.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RobotConfig {
    /// The joints of the left and the right leg, hip yaw to ankle roll.
    pub legs: Option<[[String; 6]; 2]>,
    /// Joint limits by joint name (required for continuous leg joints).
    pub limits: BTreeMap<String, JointLimit>,
    pub foot: Option<FootBox>,
}

/// The foot's collision box given in the robot config.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootBox {
    /// Extents along x, y, z, m.
    pub size: [f64; 3],
    /// Box centre in the foot link's frame, m.
    pub centre: [f64; 3],
}

impl RobotConfig {
    /// The robot config of a `--robot-config PATH`, or none (the default).
    pub fn from_arg(path: Option<&Path>) -> Result<Self, ConfigError> {
        path.map_or_else(|| Ok(Self::default()), Self::load)
    }

    /// The robot config of `text` (read from `file`), or none (the default).
    pub fn from_text(file: &str, text: Option<&str>) -> Result<Self, ConfigError> {
        text.map_or_else(|| Ok(Self::default()), |t| Self::parse(file, t))
    }

    /// Reads a robot config file; errors name `path` as given.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text) = capstep_interfaces::config::read_file(path, "the robot config")?;
        Self::parse(&file, &text)
    }

    /// Parses the text of a robot config named `file`.
    pub fn parse(file: &str, text: &str) -> Result<Self, ConfigError> {
        let doc = TomlDoc::parse(file, text)?;
        let mut root = doc.root();
        let mut out = RobotConfig::default();
        if let Some(mut legs) = root.table("legs")? {
            let mut side = |key: &str| -> Result<[String; 6], ConfigError> {
                let Some(v) = legs.str_list(key)? else {
                    return Err(legs.error(key, "give the six joints of both legs"));
                };
                let (n, line) = (v.value.len(), v.line);
                <[String; 6]>::try_from(v.value).map_err(|_| ConfigError {
                    file: file.to_owned(),
                    line,
                    key: format!("legs.{key}"),
                    message: format!("a leg has six joints (hip yaw … ankle roll), found {n}"),
                })
            };
            let (l, r) = (side("left")?, side("right")?);
            legs.finish()?;
            out.legs = Some([l, r]);
        }
        if let Some(mut limits) = root.table("limits")? {
            for e in limits.entries() {
                let mut t = limits.entry_table(&e)?;
                let mut get = |k: &str| t.require_f64(k).map(|v| v.value);
                let l = JointLimit {
                    lower: get("lower")?,
                    upper: get("upper")?,
                    effort: get("effort")?,
                    velocity: get("velocity")?,
                };
                t.finish()?;
                out.limits.insert(e.key.to_owned(), l);
            }
            limits.finish()?;
        }
        if let Some(mut foot) = root.table("foot")? {
            let size = foot
                .f64_array::<3>("size")?
                .ok_or_else(|| foot.error("size", "the foot box needs its size [x, y, z], m"))?
                .value;
            if !size.iter().all(|s| *s > 0.0) {
                return Err(foot.error("size", "each extent must be positive"));
            }
            let centre = foot.f64_array::<3>("centre")?.map_or([0.0; 3], |v| v.value);
            foot.finish()?;
            out.foot = Some(FootBox { size, centre });
        }
        root.finish()?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_section_parses_and_a_bad_key_is_named() {
        let c = RobotConfig::parse(
            "r.toml",
            "[legs]\nleft = [\"a\",\"b\",\"c\",\"d\",\"e\",\"f\"]\n\
             right = [\"g\",\"h\",\"i\",\"j\",\"k\",\"l\"]\n\
             [limits.a]\nlower = -1.0\nupper = 1.0\neffort = 5.0\nvelocity = 3.0\n\
             [foot]\nsize = [0.2, 0.1, 0.03]\n",
        )
        .unwrap();
        assert_eq!(c.legs.as_ref().unwrap()[1][5], "l");
        assert_eq!(c.limits["a"].effort, 5.0);
        assert_eq!(c.foot.unwrap().centre, [0.0; 3]);
        let e = RobotConfig::parse("r.toml", "[legs]\nleft = [\"a\"]\nright = []\n").unwrap_err();
        assert_eq!((e.line, e.key.as_str()), (2, "legs.left"), "{e}");
        let e = RobotConfig::parse("r.toml", "\n[foot]\nsize = [1.0, 1.0, 1.0]\nmass = 2\n")
            .unwrap_err();
        assert!(
            e.to_string().contains("r.toml") && e.key.contains("mass"),
            "{e}"
        );
    }
}
