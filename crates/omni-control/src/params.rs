//! One typed parameter registry: every gain, limit and failsafe setting of
//! the flight controller, with its type, default, range, unit and meaning.
//! Sets outside the range (or non-finite, or fractional for integers) are
//! refused and change nothing. Files are `NAME = value` lines, `#` comments;
//! a bad file is reported with its line and changes nothing; saving writes a
//! temporary file and renames it over the old one.

use std::path::Path;

/// Storage type of a parameter (MAVLink's REAL32 or INT32).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    /// 32-bit float.
    Float,
    /// 32-bit signed integer.
    Int,
}

/// A parameter's definition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpec {
    /// Name, at most 16 characters (MAVLink's param_id).
    pub name: &'static str,
    /// Storage type.
    pub ty: ParamType,
    /// Default value.
    pub default: f64,
    /// Smallest allowed value.
    pub min: f64,
    /// Largest allowed value.
    pub max: f64,
    /// Unit (SI), or "" for none.
    pub unit: &'static str,
    /// One line on what it does.
    pub description: &'static str,
}

const fn f(
    name: &'static str,
    default: f64,
    min: f64,
    max: f64,
    unit: &'static str,
    description: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Float,
        default,
        min,
        max,
        unit,
        description,
    }
}

const fn i(
    name: &'static str,
    default: f64,
    min: f64,
    max: f64,
    description: &'static str,
) -> ParamSpec {
    ParamSpec {
        name,
        ty: ParamType::Int,
        default,
        min,
        max,
        unit: "",
        description,
    }
}

/// Every parameter, in a fixed order (their MAVLink indices).
pub const SPECS: &[ParamSpec] = &[
    f(
        "POS_KP",
        108.0,
        0.0,
        1000.0,
        "1/s^2",
        "position error to acceleration",
    ),
    f(
        "POS_KD",
        18.0,
        0.0,
        200.0,
        "1/s",
        "velocity error to acceleration",
    ),
    f(
        "POS_KI",
        216.0,
        0.0,
        5000.0,
        "1/s^3",
        "integral of position error to acceleration",
    ),
    f(
        "POS_I_MAX",
        4.0,
        0.0,
        20.0,
        "m/s^2",
        "largest integral acceleration",
    ),
    f(
        "ATT_KP",
        144.0,
        0.0,
        2000.0,
        "1/s^2",
        "attitude error to angular acceleration",
    ),
    f(
        "ATT_KD",
        24.0,
        0.0,
        200.0,
        "1/s",
        "rate error to angular acceleration",
    ),
    f(
        "ATT_KI",
        40.0,
        0.0,
        5000.0,
        "1/s^3",
        "integral of attitude error to angular acceleration",
    ),
    f(
        "ATT_I_MAX",
        3.0,
        0.0,
        50.0,
        "rad/s^2",
        "largest integral angular acceleration",
    ),
    f(
        "REF_POS_W",
        3.0,
        0.1,
        20.0,
        "rad/s",
        "bandwidth of the position reference (critically damped)",
    ),
    f(
        "REF_VEL_MAX",
        3.0,
        0.1,
        20.0,
        "m/s",
        "largest reference speed",
    ),
    f(
        "REF_ACC_MAX",
        6.0,
        0.1,
        30.0,
        "m/s^2",
        "largest reference acceleration",
    ),
    f(
        "REF_ATT_W",
        4.0,
        0.1,
        40.0,
        "rad/s",
        "bandwidth of the attitude reference (critically damped)",
    ),
    f(
        "REF_RATE_MAX",
        3.0,
        0.1,
        20.0,
        "rad/s",
        "largest reference angular rate",
    ),
    f(
        "REF_ANGACC_MAX",
        8.0,
        0.1,
        200.0,
        "rad/s^2",
        "largest reference angular acceleration",
    ),
    f(
        "EST_ATT_GAIN",
        0.05,
        0.0,
        1.0,
        "",
        "fraction of an attitude fix's error corrected",
    ),
    f(
        "EST_BIAS_GAIN",
        0.002,
        0.0,
        0.1,
        "",
        "fraction of an attitude fix's error taken as gyro bias",
    ),
    f(
        "EST_POS_GAIN",
        0.2,
        0.0,
        1.0,
        "",
        "fraction of a position fix's error corrected",
    ),
    f(
        "EST_VEL_GAIN",
        0.2,
        0.0,
        1.0,
        "",
        "fraction of a velocity fix's error corrected",
    ),
    f(
        "MIS_TAKEOFF_ALT",
        2.0,
        0.3,
        100.0,
        "m",
        "takeoff altitude above home",
    ),
    f(
        "MPC_LAND_SPEED",
        0.5,
        0.1,
        3.0,
        "m/s",
        "descent speed when landing",
    ),
    f(
        "LNDMC_TRIG_TIME",
        0.5,
        0.1,
        5.0,
        "s",
        "time without descent that means touchdown",
    ),
    f(
        "RTL_RETURN_ALT",
        5.0,
        0.5,
        200.0,
        "m",
        "altitude above home to return at",
    ),
    f(
        "COM_ARM_MAX_VEL",
        0.2,
        0.01,
        5.0,
        "m/s",
        "largest speed at which arming is allowed",
    ),
    f(
        "COM_OF_LOSS_T",
        0.5,
        0.05,
        60.0,
        "s",
        "offboard setpoints older than this are lost",
    ),
    f(
        "COM_OBL_HOLD_T",
        5.0,
        0.0,
        600.0,
        "s",
        "hold after offboard loss before landing",
    ),
    f(
        "COM_DL_LOSS_T",
        10.0,
        1.0,
        600.0,
        "s",
        "ground link silent this long is lost",
    ),
    i(
        "NAV_DLL_ACT",
        0.0,
        0.0,
        3.0,
        "on ground link loss: 0 none, 1 hold, 2 return, 3 land",
    ),
    f(
        "GF_MAX_HOR_DIST",
        100.0,
        1.0,
        10000.0,
        "m",
        "geofence: largest horizontal distance from home",
    ),
    f(
        "GF_MAX_VER_DIST",
        50.0,
        1.0,
        10000.0,
        "m",
        "geofence: largest altitude above home",
    ),
    i(
        "GF_ACTION",
        3.0,
        0.0,
        5.0,
        "on geofence breach: 0 none, 1 warn, 2 hold, 3 return, 5 land",
    ),
    i(
        "SYS_FAILURE_EN",
        0.0,
        0.0,
        1.0,
        "1 allows MAV_CMD_INJECT_FAILURE (motor off/on) as in PX4",
    ),
    f(
        "FD_ROTOR_TOL",
        0.25,
        0.01,
        1.0,
        "",
        "rotor speed error (of the limit) that counts as a failure",
    ),
    f(
        "FD_ROTOR_T",
        0.05,
        0.005,
        2.0,
        "s",
        "how long the error must last",
    ),
    f(
        "CA_W_FXY",
        1.0,
        1e-6,
        1e6,
        "1/N^2",
        "allocation weight of horizontal body force error",
    ),
    f(
        "CA_W_FZ",
        10.0,
        1e-6,
        1e6,
        "1/N^2",
        "allocation weight of body z force error",
    ),
    f(
        "CA_W_TORQUE",
        100.0,
        1e-6,
        1e6,
        "1/(N m)^2",
        "allocation weight of torque error",
    ),
    f(
        "OFF_F_MAX",
        50.0,
        1.0,
        1000.0,
        "N",
        "body force of a normalised offboard force of 1",
    ),
    f(
        "OFF_T_MAX",
        16.0,
        0.1,
        100.0,
        "N m",
        "body torque of a normalised offboard torque of 1",
    ),
    // Integers of 1e-7 degree: a REAL32 latitude would be 0.1 m coarse.
    i(
        "HOME_LAT",
        473977420.0,
        -900000000.0,
        900000000.0,
        "latitude of the local NED origin, 1e-7 deg",
    ),
    i(
        "HOME_LON",
        85455940.0,
        -1800000000.0,
        1800000000.0,
        "longitude of the local NED origin, 1e-7 deg",
    ),
    f(
        "HOME_ALT",
        488.0,
        -500.0,
        9000.0,
        "m",
        "altitude (AMSL) of the local NED origin, the ground",
    ),
];

/// Why a parameter set or file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// No parameter has this name.
    #[error("no parameter named `{0}`")]
    Unknown(String),
    /// NaN or infinite.
    #[error("`{name}`: value must be finite, got {value}")]
    NonFinite {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
    },
    /// Outside [min, max].
    #[error("`{name}`: {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
        /// Smallest allowed.
        min: f64,
        /// Largest allowed.
        max: f64,
    },
    /// An integer parameter given a fraction.
    #[error("`{name}` is an integer, got {value}")]
    NotInteger {
        /// Parameter.
        name: String,
        /// Value given.
        value: f64,
    },
    /// A line of a parameter file that cannot be used.
    #[error("{origin}, line {line}: {message}")]
    File {
        /// File name.
        origin: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing failed.
    #[error("{0}")]
    Io(String),
}

/// A value as MAVLink stores it: REAL32 parameters rounded to f32.
fn stored(spec: &ParamSpec, value: f64) -> f64 {
    match spec.ty {
        ParamType::Float => f64::from(value as f32),
        ParamType::Int => value,
    }
}

/// Current values of every parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: Vec<f64>,
    revision: u64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            values: SPECS.iter().map(|s| stored(s, s.default)).collect(),
            revision: 0,
        }
    }
}

impl Params {
    /// Index of a parameter by name.
    pub fn index(name: &str) -> Option<usize> {
        SPECS.iter().position(|s| s.name == name)
    }

    /// Value by name (None if unknown).
    pub fn get(&self, name: &str) -> Option<f64> {
        Params::index(name).map(|i| self.values[i])
    }

    /// Value of a parameter known to exist (a name from [`SPECS`]).
    pub fn value(&self, name: &str) -> f64 {
        match Params::index(name) {
            Some(i) => self.values[i],
            None => unreachable!("parameter `{name}` is not in SPECS"),
        }
    }

    /// All (definition, value) pairs, in index order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static ParamSpec, f64)> + '_ {
        SPECS.iter().zip(self.values.iter().copied())
    }

    /// Counter bumped by every successful change, so users can cache.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Checks a value against a parameter's definition.
    pub fn check(name: &str, value: f64) -> Result<usize, ParamError> {
        let i = Params::index(name).ok_or_else(|| ParamError::Unknown(name.into()))?;
        let s = &SPECS[i];
        if !value.is_finite() {
            return Err(ParamError::NonFinite {
                name: name.into(),
                value,
            });
        }
        if value < s.min || value > s.max {
            return Err(ParamError::OutOfRange {
                name: name.into(),
                value,
                min: s.min,
                max: s.max,
            });
        }
        if s.ty == ParamType::Int && value.fract() != 0.0 {
            return Err(ParamError::NotInteger {
                name: name.into(),
                value,
            });
        }
        Ok(i)
    }

    /// Sets a value; a refused set changes nothing. Returns the stored value.
    pub fn set(&mut self, name: &str, value: f64) -> Result<f64, ParamError> {
        let i = Params::check(name, value)?;
        let stored = stored(&SPECS[i], value);
        self.values[i] = stored;
        self.revision += 1;
        Ok(stored)
    }

    /// The registry as a parameter file.
    pub fn to_text(&self) -> String {
        let mut out = String::from("# omni-sitl parameters: NAME = value\n");
        for (s, v) in self.iter() {
            let unit = if s.unit.is_empty() {
                String::new()
            } else {
                format!(" [{}]", s.unit)
            };
            out += &format!("{} = {}  # {}{}\n", s.name, v, s.description, unit);
        }
        out
    }

    /// Applies a parameter file: all of it, or (on any bad line) none of it.
    pub fn apply_text(&mut self, src: &str, origin: &str) -> Result<usize, ParamError> {
        let mut staged = self.clone();
        let mut count = 0;
        for (n, raw) in src.lines().enumerate() {
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |message: String| ParamError::File {
                origin: origin.into(),
                line: n + 1,
                message,
            };
            let (name, value) = line
                .split_once('=')
                .ok_or_else(|| bad(format!("expected `NAME = value`, got `{line}`")))?;
            let (name, value) = (name.trim(), value.trim());
            let v: f64 = value
                .parse()
                .map_err(|_| bad(format!("`{name}`: `{value}` is not a number")))?;
            staged.set(name, v).map_err(|e| bad(e.to_string()))?;
            count += 1;
        }
        *self = staged;
        Ok(count)
    }

    /// Loads a parameter file (all or nothing).
    pub fn load(&mut self, path: &Path) -> Result<usize, ParamError> {
        let src = std::fs::read_to_string(path)
            .map_err(|e| ParamError::Io(format!("cannot read {}: {e}", path.display())))?;
        self.apply_text(&src, &path.display().to_string())
    }

    /// Saves atomically: a temporary file beside the target, synced, renamed.
    pub fn save(&self, path: &Path) -> Result<(), ParamError> {
        use std::io::Write;
        let io =
            |e: std::io::Error| ParamError::Io(format!("cannot write {}: {e}", path.display()));
        let tmp = path.with_extension("tmp");
        let mut file = std::fs::File::create(&tmp).map_err(io)?;
        file.write_all(self.to_text().as_bytes()).map_err(io)?;
        file.sync_all().map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_fit_mavlink_and_defaults_are_in_range() {
        for s in SPECS {
            assert!(s.name.len() <= 16, "{}", s.name);
            assert!(s.min <= s.default && s.default <= s.max, "{}", s.name);
            assert!(!s.description.is_empty());
        }
        let mut names: Vec<_> = SPECS.iter().map(|s| s.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), SPECS.len(), "unique names");
    }

    #[test]
    fn bad_sets_are_refused_and_change_nothing() {
        let mut p = Params::default();
        let before = p.clone();
        assert!(matches!(
            p.set("POS_KP", f64::NAN),
            Err(ParamError::NonFinite { .. })
        ));
        assert!(matches!(
            p.set("POS_KP", -1.0),
            Err(ParamError::OutOfRange { .. })
        ));
        assert!(matches!(
            p.set("GF_ACTION", 1.5),
            Err(ParamError::NotInteger { .. })
        ));
        assert!(matches!(p.set("NOPE", 1.0), Err(ParamError::Unknown(_))));
        assert_eq!(p, before);
        assert_eq!(p.set("POS_KP", 50.0), Ok(50.0));
        assert_eq!(p.value("POS_KP"), 50.0);
        assert_eq!(p.revision(), 1);
    }

    #[test]
    fn files_round_trip_and_bad_files_change_nothing() {
        let mut p = Params::default();
        p.set("MIS_TAKEOFF_ALT", 3.5).unwrap();
        p.set("NAV_DLL_ACT", 2.0).unwrap();
        let text = p.to_text();
        let mut q = Params::default();
        q.apply_text(&text, "x").unwrap();
        assert_eq!(q.value("MIS_TAKEOFF_ALT"), 3.5);
        assert_eq!(q.value("NAV_DLL_ACT"), 2.0);

        let before = q.clone();
        let bad = "MIS_TAKEOFF_ALT = 4.0\nPOS_KP = lots\n";
        let err = q.apply_text(bad, "p.txt").unwrap_err();
        assert_eq!(
            err.to_string(),
            "p.txt, line 2: `POS_KP`: `lots` is not a number"
        );
        let err = q.apply_text("# c\nGF_ACTION = 9\n", "p.txt").unwrap_err();
        assert!(
            err.to_string()
                .starts_with("p.txt, line 2: `GF_ACTION`: 9 is outside"),
            "{err}"
        );
        assert!(q.apply_text("POS_KP 3\n", "p.txt").is_err());
        assert_eq!(q, before, "a bad file changes nothing");

        let dir = std::env::temp_dir().join(format!("omni-params-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("params.txt");
        q.save(&path).unwrap();
        let mut r = Params::default();
        assert_eq!(r.load(&path).unwrap(), SPECS.len());
        assert_eq!(r.value("MIS_TAKEOFF_ALT"), 3.5);
        assert!(!path.with_extension("tmp").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
