//! Scenario files: what happens during a run (pure parsing, no I/O besides
//! [`Scenario::load`] reading the file).
//!
//! ```toml
//! description = "stand, then walk forward, pushed from the side" # optional
//! duration = 20.0                       # s, > 0
//! # end_after_recovery = 1.0            # optional, s: end the run this long after every push
//! #                                     # is graded recovered, or at a fall (see below)
//!
//! [[velocity]]                          # velocity command segments
//! at = 2.0                              # s, start of the segment, in [0, duration]
//! v = [0.1, 0.0, 0.0]                   # V = (Vx m/s, Vy m/s, Vθ rad/s), heading frame
//!
//! [[push]]                              # an impulse on the trunk
//! at = 5.0                              # s, in [0, duration]
//! impulse = [0.0, 1.0, 0.0]             # N·s, in `frame`
//! # frame = "world"                     # optional: "world" (W, default) | "heading"
//! # phase = 0.3                         # optional, in [0, 1): see below
//! # support = "left"                    # optional with phase: "left" | "right"
//!
//! [[sensor_fault]]                      # sensor readings replaced for a few cycles
//! at = 2.0                              # s, in [0, duration]
//! cycles = 5                            # >= 1
//! value = nan                           # any float (nan, inf, -inf, -0.0) or "NaN:0x<16 hex>"
//! fields = ["q", "imu"]                 # optional, default all: q qd imu gyro accel foot_force
//!
//! [[process_fault]]                     # a process stopped, killed or slowed (by the launcher)
//! at = 6.0                              # s, in [0, duration]
//! process = "balance"                   # estimator | balance | motion | simulator | logger
//! kind = "stall"                        # "stall" (SIGSTOP, SIGCONT after duration) | "kill" | "delay"
//! duration = 5.0                        # stall, delay: s (> 0); a stall's is wall time
//! # delay_ms = 7.5                      # delay only: each output this late, ms
//! ```
//!
//! A push with `phase` is timed by the gait instead of the clock: at the first
//! touch-down (ground truth) at or after `at` — of the foot named by `support`,
//! which becomes the support foot, or of either foot — once two step durations
//! have been measured, the push waits `phase` × T̄ and is then applied, where
//! T̄ is the mean of the last two measured step durations (touch-down to
//! touch-down, ground truth). See `capstep_simulator::schedule`.
//!
//! A push in `frame = "heading"` is given in the robot's heading frame (x
//! along the trunk's heading, y to its left, z up): "from behind" stays from
//! behind when the robot has turned. It is rotated into W when applied.
//!
//! `[[sensor_fault]]` tables replace sensor readings by NaN, ±∞ or another
//! value for a few cycles (see [`SensorFault`] for the keys).
//! `[[process_fault]]` tables are carried out by the launcher; the
//! simulator reads and ignores them (see [`ProcessFault`]).
//!
//! `end_after_recovery` ends a pushed run once its outcome is known, for
//! experiments that only want the grade: at a fall, or that many seconds
//! after the last push's recovery (two footsteps back on the undisturbed
//! walk, see `capstep_simulator::evaluate`). Without it a run lasts
//! `duration`.
//!
//! Before the first velocity segment V = 0. Segments, pushes and sensor
//! faults must each be listed in the order of their times. Every number is
//! finite unless said otherwise, and every time is ≥ 0; an unknown key, a
//! wrong type or a bad value is an error naming file, line and key.

use std::path::Path;

use crate::config::{ConfigError, Table, TomlDoc};

mod faults;
mod process_faults;
pub use faults::{FaultFields, SensorFault};
pub use process_faults::{DelayFaults, ProcessFault, ProcessFaultKind, DELAYABLE, PROCESSES};

/// A velocity command V that holds from `at` until the next segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocitySegment {
    /// Start time, s.
    pub at: f64,
    /// V = (Vx, Vy, Vθ) in the robot's heading frame: m/s, m/s, rad/s.
    pub v: [f64; 3],
}

/// A push on the trunk at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduledPush {
    /// Time, s.
    pub at: f64,
    /// Impulse on the trunk, N·s, in `frame`.
    pub impulse: [f64; 3],
    pub frame: PushFrame,
    /// Timed by the gait: applied at a phase of the step after `at`.
    pub phase: Option<PhaseTrigger>,
}

/// The frame a scheduled push's impulse is given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PushFrame {
    /// The world frame W.
    #[default]
    World,
    /// The robot's heading frame: W turned by the trunk's yaw at the push.
    Heading,
}

impl PushFrame {
    /// `impulse` in W, for a trunk heading (yaw in W) of `heading` rad.
    pub fn to_world(self, impulse: [f64; 3], heading: f64) -> [f64; 3] {
        match self {
            PushFrame::World => impulse,
            PushFrame::Heading => {
                let (s, c) = heading.sin_cos();
                let [x, y, z] = impulse;
                [c * x - s * y, s * x + c * y, z]
            }
        }
    }
}

/// A push timed at a phase of the step (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseTrigger {
    /// Fraction of the step duration T̄ after the touch-down, in [0, 1).
    pub phase: f64,
    /// The touch-down to wait for: 0 left foot, 1 right foot (it becomes the
    /// support foot), None either.
    pub support: Option<usize>,
}

/// A parsed scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub description: String,
    /// Run length, s.
    pub duration: f64,
    pub velocity: Vec<VelocitySegment>,
    pub pushes: Vec<ScheduledPush>,
    /// Sensor readings replaced for a few cycles ([`SensorFault`]).
    pub sensor_faults: Vec<SensorFault>,
    /// Processes stopped, killed or slowed ([`ProcessFault`]).
    pub process_faults: Vec<ProcessFault>,
    /// End the run at a fall, or this long (s) after every push is recovered.
    pub end_after_recovery: Option<f64>,
}

impl Scenario {
    /// Standing still for `duration` seconds: no command, no push.
    pub fn standing(duration: f64) -> Self {
        Self {
            description: "stand still".to_owned(),
            duration,
            velocity: Vec::new(),
            pushes: Vec::new(),
            sensor_faults: Vec::new(),
            process_faults: Vec::new(),
            end_after_recovery: None,
        }
    }

    /// Reads and parses a scenario file. Errors name `path` as given.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let (file, text) = crate::config::read_file(path, "scenario")?;
        Self::parse(&file, &text)
    }

    /// Parses the text of a scenario file named `file` (used in errors).
    pub fn parse(file: &str, text: &str) -> Result<Self, ConfigError> {
        let doc = TomlDoc::parse(file, text)?;
        let mut root = doc.root();
        let description = root.str("description")?.map(|s| s.value.to_owned());
        let duration = root.require_f64("duration")?;
        if duration.value <= 0.0 {
            return Err(ConfigError {
                file: file.to_owned(),
                line: duration.line,
                key: "duration".to_owned(),
                message: format!("expected a duration > 0 s, found {}", duration.value),
            });
        }
        let duration = duration.value;
        let end_after_recovery = root
            .non_negative_f64("end_after_recovery")?
            .map(|e| e.value);

        let mut velocity = Vec::new();
        for mut t in root.tables("velocity")? {
            let at = time(
                &mut t,
                duration,
                velocity.last().map(|s: &VelocitySegment| s.at),
            )?;
            let v = t
                .f64_array::<3>("v")?
                .ok_or_else(|| {
                    t.error("v", "missing required key (3 finite numbers [Vx, Vy, Vθ])")
                })?
                .value;
            t.finish()?;
            velocity.push(VelocitySegment { at, v });
        }

        let mut pushes = Vec::new();
        for mut t in root.tables("push")? {
            let at = time(
                &mut t,
                duration,
                pushes.last().map(|p: &ScheduledPush| p.at),
            )?;
            let impulse = t
                .f64_array::<3>("impulse")?
                .ok_or_else(|| t.error("impulse", "missing required key (3 finite numbers, N·s)"))?
                .value;
            let frame = push_frame(&mut t)?;
            let phase = phase_trigger(&mut t)?;
            t.finish()?;
            pushes.push(ScheduledPush {
                at,
                impulse,
                frame,
                phase,
            });
        }
        let mut sensor_faults = Vec::new();
        for mut t in root.tables("sensor_fault")? {
            let previous = sensor_faults.last().map(|f: &SensorFault| f.at);
            sensor_faults.push(faults::parse(&mut t, duration, previous)?);
            t.finish()?;
        }
        let mut process_faults = Vec::new();
        for mut t in root.tables("process_fault")? {
            let previous = process_faults.last().map(|f: &ProcessFault| f.at);
            process_faults.push(process_faults::parse(&mut t, duration, previous)?);
            t.finish()?;
        }
        root.finish()?;
        Ok(Self {
            description: description.unwrap_or_default(),
            duration,
            velocity,
            pushes,
            sensor_faults,
            process_faults,
            end_after_recovery,
        })
    }

    /// The velocity command V in force at time `t` (zero before the first segment).
    pub fn velocity_at(&self, t: f64) -> [f64; 3] {
        self.velocity
            .iter()
            .rev()
            .find(|s| s.at <= t)
            .map(|s| s.v)
            .unwrap_or([0.0; 3])
    }
}

/// Reads the required `at` of a segment, push or fault: within [0, duration] and not
/// before the previous entry.
fn time(t: &mut Table<'_, '_>, duration: f64, previous: Option<f64>) -> Result<f64, ConfigError> {
    let at = t
        .non_negative_f64("at")?
        .ok_or_else(|| t.error("at", "missing required key (a time in s)"))?;
    let err = |message: String| ConfigError {
        line: at.line,
        key: "at".to_owned(),
        message,
        ..t.error("at", "")
    };
    if at.value > duration {
        return Err(err(format!(
            "time {} s is after the scenario's duration {} s",
            at.value, duration
        )));
    }
    if let Some(p) = previous {
        if at.value < p {
            return Err(err(format!(
                "time {} s is before the previous entry's {} s (list them in time order)",
                at.value, p
            )));
        }
    }
    Ok(at.value)
}

/// Reads the optional `frame` of a push.
fn push_frame(t: &mut Table<'_, '_>) -> Result<PushFrame, ConfigError> {
    let Some(f) = t.str("frame")? else {
        return Ok(PushFrame::World);
    };
    match f.value {
        "world" => Ok(PushFrame::World),
        "heading" => Ok(PushFrame::Heading),
        other => Err(ConfigError {
            line: f.line,
            ..t.error(
                "frame",
                format!("expected \"world\" or \"heading\", found \"{other}\""),
            )
        }),
    }
}

/// Reads the optional `phase` and `support` of a push.
fn phase_trigger(t: &mut Table<'_, '_>) -> Result<Option<PhaseTrigger>, ConfigError> {
    let phase = t.non_negative_f64("phase")?;
    let support = t.str("support")?;
    let support = match support {
        None => None,
        Some(s) => {
            let foot = match s.value {
                "left" => 0,
                "right" => 1,
                other => {
                    return Err(ConfigError {
                        line: s.line,
                        ..t.error(
                            "support",
                            format!("expected \"left\" or \"right\", found \"{other}\""),
                        )
                    })
                }
            };
            if phase.is_none() {
                return Err(ConfigError {
                    line: s.line,
                    ..t.error("support", "only with `phase` (a push timed by the gait)")
                });
            }
            Some(foot)
        }
    };
    match phase {
        None => Ok(None),
        Some(p) if p.value >= 1.0 => Err(ConfigError {
            line: p.line,
            ..t.error(
                "phase",
                format!(
                    "expected a fraction of the step in [0, 1), found {}",
                    p.value
                ),
            )
        }),
        Some(p) => Ok(Some(PhaseTrigger {
            phase: p.value,
            support,
        })),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"description = "walk and push"
duration = 10

[[velocity]]
at = 1.0
v = [0.1, 0, 0]

[[velocity]]
at = 4
v = [0.0, 0.05, 0.2]

[[push]]
at = 5.0
impulse = [0.0, 1.0, 0.0]
"#;

    fn err(text: &str) -> ConfigError {
        Scenario::parse("scenarios/x.toml", text).unwrap_err()
    }

    #[test]
    fn parses_a_good_file() {
        let s = Scenario::parse("g.toml", GOOD).unwrap();
        assert_eq!(s.duration, 10.0);
        assert_eq!(s.description, "walk and push");
        assert_eq!(s.velocity.len(), 2);
        assert_eq!(
            s.pushes,
            vec![ScheduledPush {
                at: 5.0,
                impulse: [0.0, 1.0, 0.0],
                frame: PushFrame::World,
                phase: None,
            }]
        );
        assert_eq!(s.velocity_at(0.5), [0.0; 3]);
        assert_eq!(s.velocity_at(1.0), [0.1, 0.0, 0.0]);
        assert_eq!(s.velocity_at(9.0), [0.0, 0.05, 0.2]);
    }

    #[test]
    fn bad_impulse_names_file_line_key() {
        let e = err("duration = 10\n\n[[push]]\nat = 1\n\n\nimpulse = [1, 2]\n");
        assert_eq!(
            e.to_string(),
            "scenarios/x.toml:7: key 'impulse': expected 3 finite numbers"
        );
        let e = err("duration = 10\n[[push]]\nat = 1\nimpulse = [1, nan, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (4, "impulse"));
    }

    #[test]
    fn a_push_in_the_heading_frame_turns_with_the_robot() {
        let s = Scenario::parse(
            "h.toml",
            "duration = 10\n[[push]]\nat = 1\nimpulse = [6, 0, 0]\nframe = \"heading\"\n",
        )
        .unwrap();
        let p = s.pushes[0];
        assert_eq!(p.frame, PushFrame::Heading);
        // From behind a robot facing +y is along +y in W.
        let w = p.frame.to_world(p.impulse, std::f64::consts::FRAC_PI_2);
        assert!(w[0].abs() < 1e-12 && (w[1] - 6.0).abs() < 1e-12 && w[2] == 0.0);
        assert_eq!(
            PushFrame::World.to_world([1.0, 2.0, 3.0], 0.7),
            [1.0, 2.0, 3.0]
        );
        let e = err("duration = 10\n[[push]]\nat = 1\nimpulse = [1, 0, 0]\nframe = \"robot\"\n");
        assert_eq!(
            e.to_string(),
            "scenarios/x.toml:5: key 'frame': expected \"world\" or \"heading\", found \"robot\""
        );
    }

    #[test]
    fn end_after_recovery_is_an_optional_time() {
        assert_eq!(
            Scenario::parse("g.toml", GOOD).unwrap().end_after_recovery,
            None
        );
        let s = Scenario::parse("e.toml", "duration = 8\nend_after_recovery = 1.5\n").unwrap();
        assert_eq!(s.end_after_recovery, Some(1.5));
        let e = err("duration = 8\nend_after_recovery = -1\n");
        assert_eq!((e.line, e.key.as_str()), (2, "end_after_recovery"));
        let e = err("duration = 8\nend_after_recovery = \"soon\"\n");
        assert_eq!((e.line, e.key.as_str()), (2, "end_after_recovery"));
    }

    #[test]
    fn unknown_key() {
        let e = err("duration = 10\n[[velocity]]\nat = 1\nv = [0, 0, 0]\nspeed = 3\n");
        assert_eq!(
            (e.file.as_str(), e.line, e.key.as_str()),
            ("scenarios/x.toml", 5, "speed")
        );
        let e = err("duraton = 10\n");
        assert_eq!(e.key, "duration", "missing duration reported first: {e}");
        let e = err("duration = 10\nfoo = 1\n");
        assert_eq!((e.line, e.key.as_str()), (2, "foo"));
    }

    #[test]
    fn wrong_type() {
        let e = err("duration = \"ten\"\n");
        assert_eq!((e.line, e.key.as_str()), (1, "duration"));
        let e = err("duration = 10\n[[push]]\nat = \"soon\"\nimpulse = [1, 0, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"));
        let e = err("duration = 10\npush = 3\n");
        assert_eq!((e.line, e.key.as_str()), (2, "push"));
    }

    #[test]
    fn missing_required_keys() {
        let e = err("description = \"x\"\n");
        assert_eq!((e.line, e.key.as_str()), (1, "duration"));
        let e = err("duration = 10\n\n[[push]]\nat = 1\n");
        assert_eq!((e.line, e.key.as_str()), (3, "impulse"), "{e}");
        let e = err("duration = 10\n\n[[velocity]]\nv = [0, 0, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"), "{e}");
    }

    #[test]
    fn non_finite_and_negative_times() {
        let e = err("duration = inf\n");
        assert_eq!((e.line, e.key.as_str()), (1, "duration"));
        let e = err("duration = -3\n");
        assert_eq!((e.line, e.key.as_str()), (1, "duration"));
        let e = err("duration = 10\n[[push]]\nat = -1\nimpulse = [1, 0, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"));
        let e = err("duration = 10\n[[velocity]]\nat = 1\nv = [0, -inf, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (4, "v"));
    }

    #[test]
    fn events_after_duration_or_out_of_order() {
        let e = err("duration = 10\n[[push]]\nat = 11\nimpulse = [1, 0, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"));
        assert!(e.message.contains("after the scenario's duration"), "{e}");
        let e = err("duration = 10\n[[velocity]]\nat = 12\nv = [0, 0, 0]\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"));
        let e = err(
            "duration = 10\n[[push]]\nat = 5\nimpulse = [1, 0, 0]\n[[push]]\nat = 2\nimpulse = [1, 0, 0]\n",
        );
        assert_eq!((e.line, e.key.as_str()), (6, "at"));
    }

    #[test]
    fn phase_triggered_push() {
        let s = Scenario::parse(
            "p.toml",
            "duration = 10\n[[push]]\nat = 3\nimpulse = [0, 1, 0]\nphase = 0.3\nsupport = \"right\"\n\
             [[push]]\nat = 6\nimpulse = [1, 0, 0]\nphase = 0\n",
        )
        .unwrap();
        assert_eq!(
            s.pushes[0].phase,
            Some(PhaseTrigger {
                phase: 0.3,
                support: Some(1)
            })
        );
        assert_eq!(
            s.pushes[1].phase,
            Some(PhaseTrigger {
                phase: 0.0,
                support: None
            })
        );
        let e = err("duration = 10\n[[push]]\nat = 1\nimpulse = [1, 0, 0]\nphase = 1.0\n");
        assert_eq!((e.line, e.key.as_str()), (5, "phase"), "{e}");
        let e = err("duration = 10\n[[push]]\nat = 1\nimpulse = [1, 0, 0]\nphase = -0.1\n");
        assert_eq!((e.line, e.key.as_str()), (5, "phase"), "{e}");
        let e = err(
            "duration = 10\n[[push]]\nat = 1\nimpulse = [1, 0, 0]\nphase = 0.5\nsupport = \"both\"\n",
        );
        assert_eq!((e.line, e.key.as_str()), (6, "support"), "{e}");
        let e = err("duration = 10\n[[push]]\nat = 1\nimpulse = [1, 0, 0]\nsupport = \"left\"\n");
        assert_eq!((e.line, e.key.as_str()), (5, "support"), "{e}");
    }

    #[test]
    fn syntax_error_names_line() {
        let e = err("duration = 10\n[[push]\nat = 1\n");
        assert_eq!((e.file.as_str(), e.line), ("scenarios/x.toml", 2));
    }

    #[test]
    fn unreadable_file() {
        let e = Scenario::load(Path::new("/nonexistent/s.toml")).unwrap_err();
        assert_eq!((e.file.as_str(), e.line), ("/nonexistent/s.toml", 0));
    }
}
