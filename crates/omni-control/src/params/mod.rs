//! One typed parameter registry: every gain, limit and failsafe setting of
//! the flight controller, with its type, default, range, unit and meaning
//! ([`table`]). Code reads a parameter through its typed handle
//! (`params.get(POS_KP)`, an index, no lookup by name); MAVLink and files
//! reach them by name. Sets outside the range (or non-finite, or fractional
//! for integers) are refused and change nothing.

use std::marker::PhantomData;

mod file;
pub mod table;

pub use table::*;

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

/// The Rust type a parameter is read as: `f64` (REAL32) or `i32` (INT32).
pub trait Kind: Copy {
    /// Its MAVLink storage type.
    const TYPE: ParamType;
    /// The stored value (already in range) as this type.
    fn from_stored(value: f64) -> Self;
    /// This value as the registry stores it.
    fn to_f64(self) -> f64;
}

impl Kind for f64 {
    const TYPE: ParamType = ParamType::Float;
    fn from_stored(value: f64) -> f64 {
        value
    }
    fn to_f64(self) -> f64 {
        self
    }
}

impl Kind for i32 {
    const TYPE: ParamType = ParamType::Int;
    fn from_stored(value: f64) -> i32 {
        value as i32
    }
    fn to_f64(self) -> f64 {
        f64::from(self)
    }
}

/// A typed handle of one parameter of [`SPECS`].
#[derive(Debug)]
pub struct Key<T> {
    index: usize,
    kind: PhantomData<T>,
}

impl<T> Clone for Key<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Key<T> {}

impl<T> Key<T> {
    const fn at(index: usize) -> Key<T> {
        Key {
            index,
            kind: PhantomData,
        }
    }

    /// Its index in [`SPECS`] (its MAVLink param_index).
    pub fn index(self) -> usize {
        self.index
    }

    /// Its definition.
    pub fn spec(self) -> &'static ParamSpec {
        &SPECS[self.index]
    }
}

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
    /// Index of a parameter by name (for MAVLink and files).
    pub fn index(name: &str) -> Option<usize> {
        SPECS.iter().position(|s| s.name == name)
    }

    /// The value of a parameter.
    pub fn get<T: Kind>(&self, key: Key<T>) -> T {
        T::from_stored(self.values[key.index])
    }

    /// Value by name (None if unknown).
    pub fn by_name(&self, name: &str) -> Option<f64> {
        Params::index(name).map(|i| self.values[i])
    }

    /// Value by index as stored (integers as whole f64); None past the end.
    pub fn at(&self, index: usize) -> Option<f64> {
        self.values.get(index).copied()
    }

    /// All (definition, value) pairs, in index order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static ParamSpec, f64)> + '_ {
        SPECS.iter().zip(self.values.iter().copied())
    }

    /// Counter bumped by every successful change, so users can cache.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Checks a value against a parameter's definition; its index if good.
    pub fn check(name: &str, value: f64) -> Result<usize, ParamError> {
        let i = Params::index(name).ok_or_else(|| ParamError::Unknown(name.into()))?;
        let s = &SPECS[i];
        let name = name.to_string();
        if !value.is_finite() {
            return Err(ParamError::NonFinite { name, value });
        }
        // Bounds as a REAL32 holds them: a REAL32 set to a bound is in range.
        let v = stored(s, value);
        if v < stored(s, s.min) || v > stored(s, s.max) {
            let (min, max) = (s.min, s.max);
            return Err(ParamError::OutOfRange {
                name,
                value,
                min,
                max,
            });
        }
        if s.ty == ParamType::Int && value.fract() != 0.0 {
            return Err(ParamError::NotInteger { name, value });
        }
        Ok(i)
    }

    /// Sets a value by name; a refused set changes nothing. Returns the
    /// stored value.
    pub fn set_named(&mut self, name: &str, value: f64) -> Result<f64, ParamError> {
        let i = Params::check(name, value)?;
        let stored = stored(&SPECS[i], value);
        self.values[i] = stored;
        self.revision += 1;
        Ok(stored)
    }

    /// Sets a parameter through its handle (range-checked as by name).
    pub fn set<T: Kind>(&mut self, key: Key<T>, value: T) -> Result<f64, ParamError> {
        self.set_named(key.spec().name, value.to_f64())
    }
}
