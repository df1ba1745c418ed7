//! `[[process_fault]]`: a process of the run stopped, killed or slowed at a
//! time, carried out by the launcher (which owns the processes).
//!
//! ```toml
//! [[process_fault]]
//! at = 6.0              # sim time, s, in [0, duration]
//! process = "balance"   # estimator | balance | motion | simulator | logger
//! kind = "stall"        # "stall" | "kill" | "delay"
//! duration = 5.0        # stall and delay: how long, s (> 0)
//! # delay_ms = 7.5      # delay only: how late each output is, ms (> 0)
//! ```
//!
//! - `stall`: SIGSTOP, then SIGCONT `duration` seconds of wall time later if
//!   the process still runs (in lockstep no sim time passes while a layer
//!   is stopped).
//! - `kill`: SIGKILL.
//! - `delay`: every output of a cycle with sim time in [at, at + duration)
//!   is published `delay_ms` late (estimator, balance and motion only: a
//!   hook in their cycle loop, [`DelayFaults`]).

use std::time::Duration;

use crate::config::{ConfigError, Table};

/// Processes a fault may name.
pub const PROCESSES: [&str; 5] = ["estimator", "balance", "motion", "simulator", "logger"];
/// Processes whose outputs a `delay` can slow.
pub const DELAYABLE: [&str; 3] = ["estimator", "balance", "motion"];

/// What happens to the process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ProcessFaultKind {
    /// SIGSTOP, then SIGCONT after `duration` s of wall time.
    Stall { duration: f64 },
    /// SIGKILL.
    Kill,
    /// Outputs of cycles in [at, at + duration) of sim time `delay_ms` late.
    Delay { duration: f64, delay_ms: f64 },
}

impl ProcessFaultKind {
    /// Its name in the file.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Stall { .. } => "stall",
            Self::Kill => "kill",
            Self::Delay { .. } => "delay",
        }
    }
}

/// One `[[process_fault]]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessFault {
    /// Sim time, s.
    pub at: f64,
    pub process: String,
    pub kind: ProcessFaultKind,
}

/// The `delay` faults of one process, as the launcher hands them to it in
/// the environment variable [`DelayFaults::ENV`]: `at,duration,delay_ms`
/// triples separated by `;` (a test hook, not a user interface).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DelayFaults(Vec<[f64; 3]>);

impl DelayFaults {
    pub const ENV: &'static str = "CAPSTEP_FAULT_DELAY";

    /// The delays of `process` among `faults`.
    pub fn of(faults: &[ProcessFault], process: &str) -> Self {
        Self(
            faults
                .iter()
                .filter(|f| f.process == process)
                .filter_map(|f| match f.kind {
                    ProcessFaultKind::Delay { duration, delay_ms } => {
                        Some([f.at, duration, delay_ms])
                    }
                    _ => None,
                })
                .collect(),
        )
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The environment variable's value (floats print exactly).
    pub fn encode(&self) -> String {
        let triples: Vec<String> = self
            .0
            .iter()
            .map(|[a, d, ms]| format!("{a},{d},{ms}"))
            .collect();
        triples.join(";")
    }

    /// Parses [`DelayFaults::encode`]'s text.
    pub fn decode(text: &str) -> Result<Self, String> {
        let mut out = Vec::new();
        for triple in text.split(';').filter(|s| !s.trim().is_empty()) {
            let v: Vec<f64> = triple
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("{}: \"{triple}\": {e}", Self::ENV))?;
            match v[..] {
                [a, d, ms] if a >= 0.0 && d > 0.0 && ms > 0.0 && ms <= 1000.0 => {
                    out.push([a, d, ms])
                }
                _ => {
                    return Err(format!(
                        "{}: \"{triple}\": expected at >= 0, duration > 0 and 0 < delay_ms <= 1000",
                        Self::ENV
                    ))
                }
            }
        }
        Ok(Self(out))
    }

    /// The process's own faults: from [`DelayFaults::ENV`], none if unset.
    pub fn from_env() -> Result<Self, String> {
        match std::env::var(Self::ENV) {
            Ok(text) => Self::decode(&text),
            Err(_) => Ok(Self::default()),
        }
    }

    /// How late the output of a cycle at sim time `t` is to be published.
    pub fn delay_at(&self, t: f64) -> Option<Duration> {
        self.0
            .iter()
            .find(|[a, d, _]| t >= *a && t < a + d)
            .map(|[_, _, ms]| Duration::from_secs_f64(ms * 1e-3))
    }
}

/// Reads one `[[process_fault]]` table; `previous` is the last fault's `at`.
pub(super) fn parse(
    t: &mut Table<'_, '_>,
    duration: f64,
    previous: Option<f64>,
) -> Result<ProcessFault, ConfigError> {
    let at = super::time(t, duration, previous)?;
    let process = t.str("process")?.ok_or_else(|| {
        t.error(
            "process",
            format!("missing required key (one of {})", PROCESSES.join(", ")),
        )
    })?;
    if !PROCESSES.contains(&process.value) {
        return Err(ConfigError {
            line: process.line,
            ..t.error(
                "process",
                format!(
                    "unknown process \"{}\" (known: {})",
                    process.value,
                    PROCESSES.join(", ")
                ),
            )
        });
    }
    let kind = t.str("kind")?.ok_or_else(|| {
        t.error(
            "kind",
            "missing required key (\"stall\", \"kill\" or \"delay\")",
        )
    })?;
    let length = t.f64("duration")?;
    let delay_ms = t.f64("delay_ms")?;
    let positive = |t: &Table<'_, '_>, key: &str, v: Option<crate::config::At<f64>>, what: &str| {
        let v = v.ok_or_else(|| t.error(key, format!("missing required key ({what})")))?;
        if v.value > 0.0 {
            Ok(v.value)
        } else {
            Err(ConfigError {
                line: v.line,
                ..t.error(key, format!("expected {what} > 0, found {}", v.value))
            })
        }
    };
    let not_with = |t: &Table<'_, '_>, key: &str, v: &Option<crate::config::At<f64>>| match v {
        Some(v) => Err(ConfigError {
            line: v.line,
            ..t.error(key, format!("not a key of kind = \"{}\"", kind.value))
        }),
        None => Ok(()),
    };
    let kind = match kind.value {
        "stall" => {
            not_with(t, "delay_ms", &delay_ms)?;
            ProcessFaultKind::Stall {
                duration: positive(t, "duration", length, "a duration in s")?,
            }
        }
        "kill" => {
            not_with(t, "duration", &length)?;
            not_with(t, "delay_ms", &delay_ms)?;
            ProcessFaultKind::Kill
        }
        "delay" => {
            if !DELAYABLE.contains(&process.value) {
                return Err(ConfigError {
                    line: kind.line,
                    ..t.error(
                        "kind",
                        format!(
                            "a delay is for {} only, not \"{}\"",
                            DELAYABLE.join(", "),
                            process.value
                        ),
                    )
                });
            }
            let duration = positive(t, "duration", length, "a duration in s")?;
            let delay_ms = positive(t, "delay_ms", delay_ms, "a delay in ms")?;
            if delay_ms > 1000.0 {
                return Err(t.error(
                    "delay_ms",
                    format!("expected at most 1000 ms, found {delay_ms}"),
                ));
            }
            ProcessFaultKind::Delay { duration, delay_ms }
        }
        other => {
            return Err(ConfigError {
                line: kind.line,
                ..t.error(
                    "kind",
                    format!("expected \"stall\", \"kill\" or \"delay\", found \"{other}\""),
                )
            })
        }
    };
    Ok(ProcessFault {
        at,
        process: process.value.to_owned(),
        kind,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn parse_err(text: &str) -> ConfigError {
        Scenario::parse("f.toml", text).unwrap_err()
    }

    #[test]
    fn each_kind_parses() {
        let s = Scenario::parse(
            "f.toml",
            "duration = 10\n\
             [[process_fault]]\nat = 6\nprocess = \"balance\"\nkind = \"stall\"\nduration = 5\n\
             [[process_fault]]\nat = 7\nprocess = \"motion\"\nkind = \"kill\"\n\
             [[process_fault]]\nat = 8\nprocess = \"estimator\"\nkind = \"delay\"\nduration = 1\ndelay_ms = 7.5\n",
        )
        .unwrap();
        let f = &s.process_faults;
        assert_eq!(f.len(), 3);
        assert_eq!(f[0].process, "balance");
        assert_eq!(f[0].kind, ProcessFaultKind::Stall { duration: 5.0 });
        assert_eq!((f[1].at, f[1].kind), (7.0, ProcessFaultKind::Kill));
        assert_eq!(
            f[2].kind,
            ProcessFaultKind::Delay {
                duration: 1.0,
                delay_ms: 7.5
            }
        );
        assert_eq!(f[2].kind.name(), "delay");
    }

    #[test]
    fn delays_travel_exactly_and_apply_in_their_window() {
        let s = Scenario::parse(
            "f.toml",
            "duration = 10\n\
             [[process_fault]]\nat = 0.1\nprocess = \"motion\"\nkind = \"delay\"\nduration = 0.3\ndelay_ms = 7.5\n\
             [[process_fault]]\nat = 2\nprocess = \"balance\"\nkind = \"delay\"\nduration = 1\ndelay_ms = 1\n\
             [[process_fault]]\nat = 3\nprocess = \"motion\"\nkind = \"kill\"\n",
        )
        .unwrap();
        let d = DelayFaults::of(&s.process_faults, "motion");
        assert_eq!(d.encode(), "0.1,0.3,7.5");
        assert_eq!(DelayFaults::decode(&d.encode()).unwrap(), d);
        assert_eq!(d.delay_at(0.0999), None);
        assert_eq!(d.delay_at(0.1), Some(Duration::from_micros(7500)));
        assert_eq!(d.delay_at(0.3999), Some(Duration::from_micros(7500)));
        // 0.1 + 0.3 in floats: the window is half open.
        assert_eq!(d.delay_at(0.4 + 1e-12), None);
        assert!(DelayFaults::of(&s.process_faults, "estimator").is_empty());
        assert!(DelayFaults::decode("1,2").is_err());
        assert!(DelayFaults::decode("1,0,3").is_err());
        assert!(DelayFaults::decode("x,1,3").is_err());
        assert_eq!(DelayFaults::decode("").unwrap(), DelayFaults::default());
    }

    #[test]
    fn bad_process_faults_name_line_and_key() {
        let base = "duration = 10\n[[process_fault]]\nat = 1\n";
        let cases = [
            ("process = \"planner\"\nkind = \"kill\"\n", 4, "process"),
            ("kind = \"kill\"\n", 0, "process"),
            ("process = \"balance\"\n", 0, "kind"),
            ("process = \"balance\"\nkind = \"freeze\"\n", 5, "kind"),
            ("process = \"balance\"\nkind = \"stall\"\n", 0, "duration"),
            (
                "process = \"balance\"\nkind = \"stall\"\nduration = 0\n",
                6,
                "duration",
            ),
            (
                "process = \"balance\"\nkind = \"stall\"\nduration = 1\ndelay_ms = 3\n",
                7,
                "delay_ms",
            ),
            (
                "process = \"balance\"\nkind = \"kill\"\nduration = 1\n",
                6,
                "duration",
            ),
            (
                "process = \"logger\"\nkind = \"delay\"\nduration = 1\ndelay_ms = 3\n",
                5,
                "kind",
            ),
            (
                "process = \"motion\"\nkind = \"delay\"\nduration = 1\n",
                0,
                "delay_ms",
            ),
            (
                "process = \"motion\"\nkind = \"delay\"\nduration = 1\ndelay_ms = -2\n",
                7,
                "delay_ms",
            ),
            (
                "process = \"motion\"\nkind = \"delay\"\nduration = 1\ndelay_ms = 5000\n",
                0,
                "delay_ms",
            ),
            (
                "process = \"motion\"\nkind = \"kill\"\nsignal = 9\n",
                6,
                "signal",
            ),
            ("process = 3\nkind = \"kill\"\n", 4, "process"),
        ];
        for (body, line, key) in cases {
            let e = parse_err(&format!("{base}{body}"));
            assert_eq!(e.key, key, "{body}: {e}");
            if line > 0 {
                assert_eq!(e.line, line, "{body}: {e}");
            }
            assert!(e.to_string().contains("f.toml"), "{e}");
        }
        let e = parse_err(
            "duration = 10\n[[process_fault]]\nat = 5\nprocess = \"motion\"\nkind = \"kill\"\n\
             [[process_fault]]\nat = 4\nprocess = \"motion\"\nkind = \"kill\"\n",
        );
        assert_eq!((e.line, e.key.as_str()), (7, "at"), "{e}");
    }
}
