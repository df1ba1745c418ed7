//! Sensor faults of a scenario: for a few cycles the simulator publishes a
//! given value (NaN, ±∞, or any number) in place of some of its sensor
//! readings, to show that the layers hold their last valid output.
//!
//! ```toml
//! [[sensor_fault]]
//! at = 2.0                  # s, in [0, duration]: the first cycle at or after it
//! cycles = 5                # cycles corrupted, >= 1
//! value = nan               # a TOML float (nan, inf, -inf, -0.0, 1.5) or "NaN:0x<16 hex>"
//! fields = ["q", "imu"]     # optional, default all: q qd imu gyro accel foot_force
//! ```

use crate::config::{At, ConfigError, Table};
use crate::messages::{Legs, Sensors};

/// The sensor readings a fault replaces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultFields {
    /// Joint angles `q`.
    pub q: bool,
    /// Joint rates `qd`.
    pub qd: bool,
    /// IMU attitude quaternion.
    pub imu: bool,
    pub gyro: bool,
    pub accel: bool,
    /// The soles' load cells: normal forces and centres of pressure.
    pub foot_force: bool,
}

impl FaultFields {
    /// Every reading.
    pub const ALL: Self = Self {
        q: true,
        qd: true,
        imu: true,
        gyro: true,
        accel: true,
        foot_force: true,
    };
    /// The names accepted in `fields`.
    pub const NAMES: [&'static str; 6] = ["q", "qd", "imu", "gyro", "accel", "foot_force"];

    fn set(&mut self, name: &str) -> bool {
        let flag = match name {
            "q" => &mut self.q,
            "qd" => &mut self.qd,
            "imu" => &mut self.imu,
            "gyro" => &mut self.gyro,
            "accel" => &mut self.accel,
            "foot_force" => &mut self.foot_force,
            _ => return false,
        };
        *flag = true;
        true
    }
}

/// `value` replaces `fields` of Sensors[k] for `cycles` cycles from the first
/// cycle at or after `at`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFault {
    /// Start time, s.
    pub at: f64,
    /// Number of corrupted cycles, ≥ 1.
    pub cycles: u32,
    /// The value published instead of the readings (compared by its bits).
    pub value: f64,
    pub fields: FaultFields,
}

impl SensorFault {
    /// The first cycle k with k · `period` ≥ `at` (`period` in s, > 0).
    pub fn first_cycle(&self, period: f64) -> u64 {
        // The 1e-9 guards against `at` = k · period not being exact in binary.
        let k = (self.at / period - 1e-9).ceil();
        if k > 0.0 {
            k as u64
        } else {
            0
        }
    }

    /// Whether cycle `k` of a run at control period `period` is corrupted.
    pub fn active(&self, k: u64, period: f64) -> bool {
        let first = self.first_cycle(period);
        k >= first && k - first < u64::from(self.cycles)
    }

    /// Puts the fault's value into the chosen readings of `s`.
    pub fn apply(&self, s: &mut Sensors) {
        let v = self.value;
        let f = self.fields;
        let legs = Legs::from_array([v; 12]);
        if f.q {
            s.q = legs;
        }
        if f.qd {
            s.qd = legs;
        }
        if f.imu {
            s.imu_orientation = [v; 4];
        }
        if f.gyro {
            s.gyro = [v; 3];
        }
        if f.accel {
            s.accel = [v; 3];
        }
        if f.foot_force {
            s.foot_force = [v; 2];
            s.foot_cop = [v; 4];
        }
    }
}

/// Reads one `[[sensor_fault]]` table; `previous` is the last fault's `at`.
pub(super) fn parse(
    t: &mut Table<'_, '_>,
    duration: f64,
    previous: Option<f64>,
) -> Result<SensorFault, ConfigError> {
    let at = super::time(t, duration, previous)?;
    let cycles = t.require_f64("cycles").map_err(|e| ConfigError {
        message: format!("{} (a whole number of cycles >= 1)", e.message),
        ..e
    })?;
    if cycles.value < 1.0 || cycles.value.fract() != 0.0 || cycles.value > 1e6 {
        return Err(ConfigError {
            line: cycles.line,
            ..t.error(
                "cycles",
                format!(
                    "expected a whole number of cycles in 1..=1000000, found {}",
                    cycles.value
                ),
            )
        });
    }
    let value: At<f64> = t.any_f64("value")?.ok_or_else(|| {
        t.error(
            "value",
            "missing required key (a float such as nan, inf, -inf, or \"NaN:0x<16 hex>\")",
        )
    })?;
    let fields = match t.str_array("fields")? {
        None => FaultFields::ALL,
        Some(names) => {
            let mut f = FaultFields::default();
            for n in names.value.iter() {
                if !f.set(n) {
                    return Err(ConfigError {
                        line: names.line,
                        ..t.error(
                            "fields",
                            format!(
                                "unknown sensor field \"{n}\" (known: {})",
                                FaultFields::NAMES.join(", ")
                            ),
                        )
                    });
                }
            }
            if names.value.is_empty() {
                return Err(ConfigError {
                    line: names.line,
                    ..t.error("fields", "expected at least one sensor field")
                });
            }
            f
        }
    };
    Ok(SensorFault {
        at,
        cycles: cycles.value as u32,
        value: value.value,
        fields,
    })
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;

    use super::*;

    fn parse_err(text: &str) -> ConfigError {
        Scenario::parse("f.toml", text).unwrap_err()
    }

    #[test]
    fn faults_parse_with_every_special_value() {
        let s = Scenario::parse(
            "f.toml",
            "duration = 5\n[[sensor_fault]]\nat = 1.0\ncycles = 3\nvalue = nan\n\
             [[sensor_fault]]\nat = 2\ncycles = 1\nvalue = -inf\nfields = [\"gyro\", \"q\"]\n\
             [[sensor_fault]]\nat = 3\ncycles = 2\nvalue = \"NaN:0x7ff8000000000001\"\n\
             [[sensor_fault]]\nat = 4\ncycles = 2\nvalue = -0.0\nfields = [\"foot_force\"]\n",
        )
        .unwrap();
        let f = &s.sensor_faults;
        assert_eq!(f.len(), 4);
        assert!(f[0].value.is_nan() && f[0].fields == FaultFields::ALL);
        assert_eq!(f[1].value, f64::NEG_INFINITY);
        assert!(f[1].fields.gyro && f[1].fields.q && !f[1].fields.imu);
        assert_eq!(f[2].value.to_bits(), 0x7ff8_0000_0000_0001);
        assert_eq!(f[3].value.to_bits(), (-0.0f64).to_bits());
        // 100 Hz: at = 1.0 s is cycle 100, three cycles.
        assert_eq!(f[0].first_cycle(0.01), 100);
        let active: Vec<u64> = (95..110).filter(|&k| f[0].active(k, 0.01)).collect();
        assert_eq!(active, vec![100, 101, 102]);
        let mut sensors = Sensors::default();
        f[1].apply(&mut sensors);
        assert_eq!(sensors.gyro, [f64::NEG_INFINITY; 3]);
        assert_eq!(sensors.q.left.knee, f64::NEG_INFINITY);
        assert_eq!(sensors.imu_orientation, [0.0; 4]);
    }

    #[test]
    fn bad_faults_name_line_and_key() {
        let base = "duration = 5\n[[sensor_fault]]\nat = 1\n";
        let e = parse_err(&format!("{base}cycles = 0\nvalue = nan\n"));
        assert_eq!((e.line, e.key.as_str()), (4, "cycles"), "{e}");
        let e = parse_err(&format!("{base}cycles = 2.5\nvalue = nan\n"));
        assert_eq!((e.line, e.key.as_str()), (4, "cycles"), "{e}");
        let e = parse_err(&format!("{base}cycles = nan\nvalue = nan\n"));
        assert_eq!((e.line, e.key.as_str()), (4, "cycles"), "{e}");
        let e = parse_err(&format!("{base}cycles = 2\nvalue = \"nan\"\n"));
        assert_eq!((e.line, e.key.as_str()), (5, "value"), "{e}");
        let e = parse_err(&format!(
            "{base}cycles = 2\nvalue = \"NaN:0x7ff0000000000000\"\n"
        ));
        assert_eq!((e.line, e.key.as_str()), (5, "value"), "{e}");
        let e = parse_err(&format!("{base}cycles = 2\n"));
        assert_eq!(e.key, "value", "{e}");
        let e = parse_err(&format!(
            "{base}cycles = 2\nvalue = 1\nfields = [\"knee\"]\n"
        ));
        assert_eq!((e.line, e.key.as_str()), (6, "fields"), "{e}");
        let e = parse_err(&format!("{base}cycles = 2\nvalue = 1\nfields = []\n"));
        assert_eq!((e.line, e.key.as_str()), (6, "fields"), "{e}");
        let e = parse_err(&format!("{base}cycles = 2\nvalue = 1\nfields = \"q\"\n"));
        assert_eq!((e.line, e.key.as_str()), (6, "fields"), "{e}");
        let e = parse_err("duration = 5\n[[sensor_fault]]\nat = -1\ncycles = 1\nvalue = nan\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"), "{e}");
        let e = parse_err("duration = 5\n[[sensor_fault]]\nat = 6\ncycles = 1\nvalue = nan\n");
        assert_eq!((e.line, e.key.as_str()), (3, "at"), "{e}");
        let e = parse_err(&format!("{base}cycles = 1\nvalue = nan\nbogus = 1\n"));
        assert_eq!((e.line, e.key.as_str()), (6, "bogus"), "{e}");
    }
}
