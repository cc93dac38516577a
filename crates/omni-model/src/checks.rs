//! What a vehicle description must satisfy to be flown, and the error
//! that names the field when it does not: physical ranges of every scalar
//! (README, "Bad input"), an inertia a rigid body can have, rotors apart,
//! unit axes, valid propellers.

use nalgebra::Matrix3;

use crate::propeller::PropellerError;
use crate::vehicle::{Rotor, VehicleSpec};

/// Why a vehicle description cannot be flown.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A rotor count this build does not fly, or not the count asked for.
    #[error("{got} rotors: {why}")]
    RotorCount {
        /// Rotors in the description.
        got: usize,
        /// What was expected.
        why: String,
    },
    /// A scalar outside its physical range.
    #[error("must be {bound}, got {}", Num(*.value))]
    OutOfRange {
        /// Field path, e.g. `mass`.
        field: String,
        /// What it must be.
        bound: &'static str,
        /// Its value.
        value: f64,
    },
    /// The inertia matrix is not symmetric.
    #[error("inertia is not symmetric")]
    InertiaNotSymmetric,
    /// The inertia matrix is not positive definite.
    #[error("inertia is not positive definite")]
    InertiaNotPositiveDefinite,
    /// A rotor axis is not a unit vector (within [`AXIS_TOLERANCE`]).
    #[error("rotor {rotor}'s axis has length {length}: give a unit vector (within 1 %)")]
    AxisNotUnit {
        /// Rotor number, 1-based.
        rotor: usize,
        /// Its length.
        length: f64,
    },
    /// No rigid body has this inertia: a principal moment exceeds the sum
    /// of the other two.
    #[error("inertia's principal moments {moments:?} kg m^2 break the triangle inequality (each must be at most the sum of the other two)")]
    InertiaNotPhysical {
        /// The principal moments, kg m^2, ascending.
        moments: [f64; 3],
    },
    /// Two rotors at (nearly) the same place.
    #[error("rotors {a} and {b} are {distance:.4} m apart: at least {MIN_ROTOR_SPACING} m")]
    SharedPosition {
        /// The rotors, 1-based.
        a: usize,
        /// The other.
        b: usize,
        /// Their distance, m.
        distance: f64,
    },
    /// A propeller's data is unusable.
    #[error("propeller `{name}`: {source}")]
    Propeller {
        /// Propeller name.
        name: String,
        /// The reason.
        source: PropellerError,
    },
    /// Y has rank below 6: some wrench direction cannot be produced.
    #[error("the rotor geometry gives Y of rank {rank} < 6 (singular values {singular:?}): the vehicle is not fully actuated; no thrusts produce the body wrench direction [fx, fy, fz, tx, ty, tz] = {missing:.3?}")]
    RankDeficient {
        /// Numerical rank of Y.
        rank: usize,
        /// Singular values of Y, descending.
        singular: Vec<f64>,
        /// A unit wrench direction (body FRD, force then torque) that no
        /// thrusts produce.
        missing: Vec<f64>,
    },
}

/// A number as a person reads it: plain, or in e-notation when huge or tiny.
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

impl ModelError {
    /// The vehicle-file field the error is about, as a path (`rotors[2].axis`).
    pub fn field(&self) -> String {
        match self {
            ModelError::RotorCount { .. } | ModelError::RankDeficient { .. } => "rotors".into(),
            ModelError::OutOfRange { field, .. } => field.clone(),
            ModelError::InertiaNotSymmetric | ModelError::InertiaNotPositiveDefinite => {
                "inertia".into()
            }
            ModelError::AxisNotUnit { rotor, .. } => format!("rotors[{}].axis", rotor - 1),
            ModelError::InertiaNotPhysical { .. } => "inertia".into(),
            ModelError::SharedPosition { b, .. } => format!("rotors[{}].position", b - 1),
            ModelError::Propeller { name, source } => {
                let leaf = match source {
                    PropellerError::NotPositive { field, .. }
                    | PropellerError::Unphysical { field, .. } => field,
                    PropellerError::BadRange(..) => "rpm_range",
                    PropellerError::NotMonotonic => "ct_range",
                };
                format!("propellers.{name}.{leaf}")
            }
        }
    }
}

/// A scalar field that must satisfy `ok`, or the error naming it.
fn check(field: &str, value: f64, bound: &'static str, ok: bool) -> Result<(), ModelError> {
    if ok {
        Ok(())
    } else {
        Err(ModelError::OutOfRange {
            field: field.into(),
            bound,
            value,
        })
    }
}

/// How far a rotor axis's length may be from 1 (it is then normalised).
pub const AXIS_TOLERANCE: f64 = 0.01;
/// Least distance between two rotors' centres, m.
pub const MIN_ROTOR_SPACING: f64 = 0.01;
/// Farthest a rotor may be from the centre of mass, m.
pub const MAX_ARM: f64 = 10.0;
/// Range of the inertia's principal moments, kg m^2.
pub const INERTIA_RANGE: (f64, f64) = (1e-6, 1e4);

/// Mass, time constant, rotor inertia, air density, contact height, the
/// drives: each within a physical range (README, "Bad input").
pub(crate) fn check_scalars(spec: &VehicleSpec) -> Result<(), ModelError> {
    let within = |field: &str, v: f64, lo: f64, hi: f64, bound: &'static str| {
        check(field, v, bound, (lo..=hi).contains(&v))
    };
    within("mass", spec.mass, 0.01, 1000.0, "in [0.01, 1000] kg")?;
    let tau = spec.motor_time_constant;
    within("motor_time_constant", tau, 1e-4, 1.0, "in [1e-4, 1] s")?;
    let ri = spec.rotor_inertia;
    within("rotor_inertia", ri, 0.0, 0.1, "in [0, 0.1] kg m^2")?;
    let rho = spec.air_density;
    within("air_density", rho, 0.1, 2.0, "in [0.1, 2] kg/m^3")?;
    let h = spec.contact_height;
    within("contact_height", h, 0.0, 5.0, "in [0, 5] m")?;
    let b = spec.esc.band;
    check("esc_band", b, "in [0, 0.5)", (0.0..0.5).contains(&b))?;
    let d = spec.esc.reversal_delay;
    within("esc_reversal_delay", d, 0.0, 1.0, "in [0, 1] s")?;
    let drag = &spec.airframe_drag;
    for i in 0..3 {
        let c = drag.coefficient[i];
        within(
            "airframe_drag.coefficient",
            c,
            0.0,
            3.0,
            "in [0, 3] on each axis",
        )?;
        let a = drag.area[i];
        within(
            "airframe_drag.area",
            a,
            0.0,
            10.0,
            "in [0, 10] m^2 on each axis",
        )?;
    }
    Ok(())
}

/// The principal moments of a symmetric inertia: each in
/// [`INERTIA_RANGE`], and each at most the sum of the other two.
fn check_moments(j: &Matrix3<f64>) -> Result<(), ModelError> {
    let mut m: Vec<f64> = j.symmetric_eigenvalues().iter().copied().collect();
    m.sort_by(f64::total_cmp);
    let moments = [m[0], m[1], m[2]];
    let (lo, hi) = INERTIA_RANGE;
    if !(moments[0] >= lo && moments[2] <= hi) {
        let bad = if moments[0] < lo {
            moments[0]
        } else {
            moments[2]
        };
        return check(
            "inertia",
            bad,
            "principal moments in [1e-6, 1e4] kg m^2",
            false,
        );
    }
    if moments[2] > (moments[0] + moments[1]) * (1.0 + 1e-9) {
        return Err(ModelError::InertiaNotPhysical { moments });
    }
    Ok(())
}

/// The inverse of a symmetric, positive definite inertia.
pub(crate) fn inverse_inertia(j: &Matrix3<f64>) -> Result<Matrix3<f64>, ModelError> {
    if (j - j.transpose()).abs().max() > 1e-12 * j.abs().max().max(1e-300) {
        return Err(ModelError::InertiaNotSymmetric);
    }
    if j.cholesky().is_none() {
        return Err(ModelError::InertiaNotPositiveDefinite);
    }
    check_moments(j)?;
    j.cholesky()
        .filter(|c| c.l().diagonal().iter().all(|d| *d > 0.0))
        .map(|c| c.inverse())
        .ok_or(ModelError::InertiaNotPositiveDefinite)
}

/// The rotors with unit axes and valid propellers; exactly `N` of them.
pub(crate) fn check_rotors<const N: usize>(spec: &VehicleSpec) -> Result<[Rotor; N], ModelError> {
    let count = |got: usize| ModelError::RotorCount {
        got,
        why: format!("expected {N}"),
    };
    if spec.rotors.len() != N {
        return Err(count(spec.rotors.len()));
    }
    let mut rotors = Vec::with_capacity(N);
    for (i, r) in spec.rotors.iter().enumerate() {
        let norm = r.axis.norm();
        if !((norm - 1.0).abs() <= AXIS_TOLERANCE) {
            return Err(ModelError::AxisNotUnit {
                rotor: i + 1,
                length: norm,
            });
        }
        let arm = r.position.norm();
        let field = format!("rotors[{i}].position");
        check(
            &field,
            arm,
            "within 10 m of the centre of mass",
            arm <= MAX_ARM,
        )?;
        for (k, other) in spec.rotors[..i].iter().enumerate() {
            let distance = (other.position - r.position).norm();
            if distance < MIN_ROTOR_SPACING {
                return Err(ModelError::SharedPosition {
                    a: k + 1,
                    b: i + 1,
                    distance,
                });
            }
        }
        r.propeller
            .validate()
            .map_err(|source| ModelError::Propeller {
                name: r.propeller.name.clone(),
                source,
            })?;
        rotors.push(Rotor {
            position: r.position,
            axis: r.axis / norm,
            spin: r.spin,
            propeller: r.propeller.clone(),
            reversible: r.reversible,
        });
    }
    rotors.try_into().map_err(|v: Vec<Rotor>| count(v.len()))
}
