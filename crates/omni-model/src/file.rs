//! TOML files: vehicle and propeller files, and the error type that names the
//! field and line of whatever is wrong. The scenario loader reuses
//! [`parse_toml`], [`locate`] and [`Finite`].

use std::collections::BTreeMap;
use std::fmt;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer};

use crate::frame::Frame;
use crate::propeller::Propeller;
use crate::vehicle::{AirframeDrag, EscSpec, ModelError, RotorSpec, Spin, Vehicle, VehicleSpec};

const PAPER_VEHICLE: &str = include_str!("../vehicles/paper-octorotor.toml");
const APC_PROPELLERS: &str = include_str!("../data/apc-propellers.toml");

/// A file that cannot be used, with the field and line at fault.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A field is missing, mistyped, non-finite or fails validation.
    #[error("{origin}{}: field `{field}`: {message}", Line(*.line))]
    Field {
        /// File name (or `<embedded>`).
        origin: String,
        /// Path of the field, e.g. `rotors[2].axis[0]`.
        field: String,
        /// 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
}

struct Line(Option<usize>);
impl fmt::Display for Line {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(l) => write!(f, ", line {l}"),
            None => Ok(()),
        }
    }
}

impl FileError {
    /// An error about `field` of the file `src`, located by its path.
    pub fn at(origin: &str, src: &str, field: &str, message: impl Into<String>) -> Self {
        FileError::Field {
            origin: origin.into(),
            field: field.into(),
            line: locate(src, field),
            message: message.into(),
        }
    }
}

/// A finite f64: NaN and infinities are refused where the value stands.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct Finite(pub f64);

impl<'de> Deserialize<'de> for Finite {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() {
            Ok(Finite(v))
        } else {
            Err(D::Error::custom(format!(
                "must be a finite number, got {v}"
            )))
        }
    }
}

/// Exactly `K` values: a longer or shorter array is refused where it
/// stands (serde's fixed-size arrays would take the first `K` of a longer
/// one and drop the rest without a word).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exactly<T, const K: usize>(pub [T; K]);

impl<'de, T: Deserialize<'de>, const K: usize> Deserialize<'de> for Exactly<T, K> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<T>::deserialize(d)?;
        let n = v.len();
        v.try_into()
            .map(Exactly)
            .map_err(|_| D::Error::custom(format!("must hold {K} values, got {n}")))
    }
}

impl<T, const K: usize> std::ops::Index<usize> for Exactly<T, K> {
    type Output = T;
    fn index(&self, i: usize) -> &T {
        &self.0[i]
    }
}

/// Three finite numbers, exactly.
pub type Three = Exactly<Finite, 3>;

/// Three finite numbers as a vector.
pub fn vec3(v: Three) -> Vector3<f64> {
    Vector3::new(v.0[0].0, v.0[1].0, v.0[2].0)
}

/// Deserialises TOML, reporting the field path and line of the first error.
pub fn parse_toml<T: DeserializeOwned>(src: &str, origin: &str) -> Result<T, FileError> {
    let de = toml::Deserializer::new(src);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let line = inner
            .span()
            .map(|s| line_of(src, s.start))
            .or_else(|| locate(src, &field));
        FileError::Field {
            origin: origin.into(),
            field: if field == "." {
                "(top level)".into()
            } else {
                field
            },
            line,
            message: inner.message().trim().to_string(),
        }
    })
}

/// 1-based line of a byte offset.
fn line_of(src: &str, byte: usize) -> usize {
    src.as_bytes()[..byte.min(src.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Line (1-based) of the value at a field path such as `rotors[2].axis`,
/// falling back to the nearest enclosing item that has a position.
pub fn locate(src: &str, path: &str) -> Option<usize> {
    let doc = toml_edit::ImDocument::parse(src).ok()?;
    let mut item = doc.as_item();
    let mut best = None;
    for part in path.split('.') {
        let (key, indices) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if !key.is_empty() {
            match item.get(key) {
                Some(next) => item = next,
                None => break,
            }
            best = item.span().or(best);
        }
        for idx in indices
            .split(['[', ']'])
            .filter(|s| !s.is_empty())
            .filter_map(|s| s.parse::<usize>().ok())
        {
            let next = match item {
                toml_edit::Item::ArrayOfTables(a) => a.get(idx).and_then(|t| t.span()),
                _ => item.get(idx).and_then(|i| i.span()),
            };
            best = next.or(best);
            match item.get(idx) {
                Some(i) => item = i,
                None => return best.map(|s| line_of(src, s.start)),
            }
        }
    }
    best.map(|s| line_of(src, s.start))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPropeller {
    diameter: Finite,
    #[serde(default)]
    pitch: Option<Finite>,
    rpm_range: Exactly<Finite, 2>,
    ct_range: Exactly<Finite, 2>,
    cp_range: Exactly<Finite, 2>,
    #[serde(default)]
    reverse_ct_ratio: Option<Finite>,
}

impl RawPropeller {
    fn build(self, name: &str) -> Propeller {
        Propeller {
            name: name.into(),
            diameter: self.diameter.0,
            pitch: self.pitch.map_or(0.0, |p| p.0),
            rpm_min: self.rpm_range.0[0].0,
            rpm_max: self.rpm_range.0[1].0,
            ct: self.ct_range.0.map(|c| c.0),
            cp: self.cp_range.0.map(|c| c.0),
            reverse_ct_ratio: self.reverse_ct_ratio.map_or(1.0, |r| r.0),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRotor {
    position: Three,
    axis: Three,
    spin: Spin,
    propeller: String,
    #[serde(default)]
    reversible: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    frame: Frame,
    mass: Finite,
    inertia: Exactly<Three, 3>,
    motor_time_constant: Finite,
    #[serde(default)]
    rotor_inertia: Option<Finite>,
    #[serde(default)]
    air_density: Option<Finite>,
    #[serde(default)]
    contact_height: Option<Finite>,
    #[serde(default)]
    drag_torque: Option<bool>,
    #[serde(default)]
    centre_of_mass: Option<Three>,
    #[serde(default)]
    esc_band: Option<Finite>,
    #[serde(default)]
    esc_reversal_delay: Option<Finite>,
    #[serde(default)]
    airframe_drag: Option<RawDrag>,
    #[serde(default)]
    propellers: BTreeMap<String, RawPropeller>,
    rotors: Vec<RawRotor>,
}

/// `airframe_drag = { coefficient = [..], area = [..] }`, per body axis of
/// the file's frame.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrag {
    coefficient: Three,
    area: Three,
}

/// The built-in propeller models (the paper's APC models 1-3).
pub fn builtin_propellers() -> Vec<Propeller> {
    let raw: BTreeMap<String, RawPropeller> = parse_toml(APC_PROPELLERS, "<apc-propellers.toml>")
        .unwrap_or_else(|e| panic!("the embedded propeller data is broken: {e}"));
    raw.into_iter().map(|(n, p)| p.build(&n)).collect()
}

impl Vehicle {
    /// The embedded default: the paper's vehicle with APC model 2 propellers.
    pub fn paper_default() -> Vehicle {
        Vehicle::<8>::from_toml(PAPER_VEHICLE, "<embedded paper-octorotor.toml>")
            .unwrap_or_else(|e| panic!("the embedded vehicle is broken: {e}"))
    }

    /// The embedded default vehicle file's text.
    pub fn paper_default_toml() -> &'static str {
        PAPER_VEHICLE
    }
}

/// A vehicle file as read: its text, its name for errors, and its
/// description (not yet validated, so that the rotor count can choose the
/// `Vehicle<N>` to build).
#[derive(Debug, Clone)]
pub struct VehicleFile {
    /// The file's text.
    pub src: String,
    /// Its name in errors.
    pub origin: String,
    /// What it describes.
    pub spec: VehicleSpec,
}

impl VehicleFile {
    /// Reads and parses a vehicle file.
    pub fn read(path: &Path) -> Result<VehicleFile, FileError> {
        let src = std::fs::read_to_string(path).map_err(|source| FileError::Io {
            path: path.display().to_string(),
            source,
        })?;
        VehicleFile::parse(src, &path.display().to_string())
    }

    /// The embedded default vehicle's file.
    pub fn paper_default() -> VehicleFile {
        VehicleFile::parse(PAPER_VEHICLE.into(), "<embedded paper-octorotor.toml>")
            .unwrap_or_else(|e| panic!("the embedded vehicle is broken: {e}"))
    }

    /// Parses a vehicle file's text; `origin` names it in errors.
    pub fn parse(src: String, origin: &str) -> Result<VehicleFile, FileError> {
        let spec = spec_from_toml(&src, origin)?;
        Ok(VehicleFile {
            src,
            origin: origin.into(),
            spec,
        })
    }

    /// How many rotors it has.
    pub fn rotor_count(&self) -> usize {
        self.spec.rotors.len()
    }

    /// The validated vehicle of `N` rotors, errors located in the file.
    pub fn vehicle<const N: usize>(&self) -> Result<Vehicle<N>, FileError> {
        Vehicle::<N>::new(self.spec.clone()).map_err(|e| model_error(&self.origin, &self.src, &e))
    }

    /// An error about the rotor count, located at the rotors.
    pub fn unsupported_count(&self) -> FileError {
        let n = self.rotor_count();
        let msg = format!(
            "{n} rotors: omni-sitl flies vehicles of {} to {} rotors",
            crate::MIN_ROTORS,
            crate::MAX_ROTORS
        );
        FileError::at(&self.origin, &self.src, "rotors", msg)
    }
}

impl<const N: usize> Vehicle<N> {
    /// Reads and validates a vehicle file of `N` rotors.
    pub fn from_file(path: &Path) -> Result<Vehicle<N>, FileError> {
        VehicleFile::read(path)?.vehicle()
    }

    /// Parses and validates a vehicle file's text; `origin` names it in errors.
    pub fn from_toml(src: &str, origin: &str) -> Result<Vehicle<N>, FileError> {
        VehicleFile::parse(src.into(), origin)?.vehicle()
    }
}

/// A validation error located in the file it came from.
pub fn model_error(origin: &str, src: &str, e: &ModelError) -> FileError {
    FileError::at(origin, src, &e.field(), e.to_string())
}

/// Parses a vehicle file into an unvalidated description (body FRD).
pub fn spec_from_toml(src: &str, origin: &str) -> Result<VehicleSpec, FileError> {
    let raw: RawVehicle = parse_toml(src, origin)?;
    let mut library: BTreeMap<String, Propeller> = builtin_propellers()
        .into_iter()
        .map(|p| (p.name.clone(), p))
        .collect();
    for (name, p) in raw.propellers {
        let p = p.build(&name);
        library.insert(name, p);
    }
    let frame = raw.frame;
    // Rotor positions are given from the file's origin; the body frame's
    // origin is the centre of mass.
    let com = frame.map(raw.centre_of_mass.map_or_else(Vector3::zeros, vec3));
    let mut rotors = Vec::with_capacity(raw.rotors.len());
    for (i, r) in raw.rotors.into_iter().enumerate() {
        let propeller = library.get(&r.propeller).cloned().ok_or_else(|| {
            let known: Vec<&str> = library.keys().map(String::as_str).collect();
            FileError::at(
                origin,
                src,
                &format!("rotors[{i}].propeller"),
                format!(
                    "unknown propeller `{}` (known: {})",
                    r.propeller,
                    known.join(", ")
                ),
            )
        })?;
        rotors.push(RotorSpec {
            position: frame.map(vec3(r.position)) - com,
            axis: frame.map(vec3(r.axis)),
            spin: r.spin,
            propeller,
            reversible: r.reversible.unwrap_or(true),
        });
    }
    let j = Matrix3::from_fn(|r, c| raw.inertia.0[r].0[c].0);
    let c = Matrix3::from_diagonal(&frame.map(Vector3::new(1.0, 1.0, 1.0)));
    Ok(VehicleSpec {
        name: raw.name.unwrap_or_else(|| "vehicle".into()),
        mass: raw.mass.0,
        inertia: c * j * c,
        rotors,
        motor_time_constant: raw.motor_time_constant.0,
        rotor_inertia: raw.rotor_inertia.map_or(0.0, |v| v.0),
        air_density: raw.air_density.map_or(1.225, |v| v.0),
        contact_height: raw.contact_height.map_or(0.0, |v| v.0),
        drag_torque: raw.drag_torque.unwrap_or(true),
        esc: EscSpec {
            band: raw.esc_band.map_or(EscSpec::default().band, |v| v.0),
            reversal_delay: raw
                .esc_reversal_delay
                .map_or(EscSpec::default().reversal_delay, |v| v.0),
        },
        // Per-axis magnitudes: the frame changes an axis's sign only.
        airframe_drag: raw
            .airframe_drag
            .map_or_else(AirframeDrag::default, |d| AirframeDrag {
                coefficient: frame.map(vec3(d.coefficient)).abs(),
                area: frame.map(vec3(d.area)).abs(),
            }),
    })
}
