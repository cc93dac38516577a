//! The vehicle: rotor geometry, mass properties, and the effectiveness matrix
//! Y that maps rotor thrusts to the body wrench (the paper's Eq. 2-3).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::checks::{check_rotors, check_scalars, inverse_inertia};
pub use crate::checks::{ModelError, AXIS_TOLERANCE, INERTIA_RANGE, MAX_ARM, MIN_ROTOR_SPACING};
use crate::propeller::{Propeller, SpeedInverse};

/// Fewest rotors a vehicle may have (six: the fewest that span six axes).
pub const MIN_ROTORS: usize = 6;
/// Most rotors a vehicle may have. The core is generic over a const rotor
/// count `N` and compiled for each count from [`MIN_ROTORS`] to this one
/// (see [`with_rotor_count`](crate::with_rotor_count)); `N` defaults to 8,
/// the paper's octorotor.
pub const MAX_ROTORS: usize = 12;

/// Standard gravity, m/s^2.
pub const GRAVITY: f64 = 9.80665;

/// Body wrench [fx, fy, fz, tx, ty, tz]: body FRD, N and N m.
pub type Wrench = SVector<f64, 6>;
/// One value per rotor (thrusts in N, speeds in rad/s, ...).
pub type RotorVector<const N: usize = 8> = SVector<f64, N>;
/// Effectiveness matrix Y (6 x N): rotor thrusts (N) to body wrench.
pub type Effectiveness<const N: usize = 8> = SMatrix<f64, 6, N>;
/// Allocation matrix (N x 6), e.g. the pseudo-inverse of Y.
pub type AllocationMatrix<const N: usize = 8> = SMatrix<f64, N, 6>;

/// Sense of rotation of a rotor at positive speed, about its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Spin {
    /// Counter-clockwise seen from the axis tip: angular velocity along +axis.
    Ccw,
    /// Clockwise seen from the axis tip: angular velocity along -axis.
    Cw,
}

impl Spin {
    /// +1 for CCW (spin along +axis), -1 for CW.
    pub fn sign(self) -> f64 {
        match self {
            Spin::Ccw => 1.0,
            Spin::Cw => -1.0,
        }
    }
}

/// One rotor as given: position and thrust axis in body FRD.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorSpec {
    /// Hub position from the body centre, body FRD, m.
    pub position: Vector3<f64>,
    /// Direction of positive thrust, body FRD (normalised on validation).
    pub axis: Vector3<f64>,
    /// Rotation sense at positive speed.
    pub spin: Spin,
    /// Propeller mounted on this rotor.
    pub propeller: Propeller,
    /// Whether it turns both ways (a bidirectional ESC and a propeller that
    /// thrusts both ways); a one-way rotor gives thrust along its axis only.
    pub reversible: bool,
}

/// The motor drives (ESCs): a band around zero speed they cannot hold a
/// speed in, and the time they need at standstill to reverse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EscSpec {
    /// Half-width of the band, as a fraction of each rotor's speed limit
    /// (0: an ideal drive that holds any speed).
    pub band: f64,
    /// Time at standstill before a reversed start, s.
    pub reversal_delay: f64,
}

impl Default for EscSpec {
    /// A 10 % band and a 20 ms reversal delay (see the vehicle file).
    fn default() -> Self {
        EscSpec {
            band: 0.10,
            reversal_delay: 0.02,
        }
    }
}

/// A vehicle as given, before validation. All frames body FRD, SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    /// Vehicle name.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Inertia about the centre of mass, body FRD, kg m^2.
    pub inertia: Matrix3<f64>,
    /// Rotors ([`MIN_ROTORS`] to [`MAX_ROTORS`]).
    pub rotors: Vec<RotorSpec>,
    /// First-order time constant of the rotor speed, s.
    pub motor_time_constant: f64,
    /// Inertia of one rotor (motor bell + propeller) about its axis, kg m^2.
    pub rotor_inertia: f64,
    /// Air density, kg/m^3.
    pub air_density: f64,
    /// Height of the centre above flat ground when resting, m.
    pub contact_height: f64,
    /// Whether the rotor drag torque enters Y and the plant.
    pub drag_torque: bool,
    /// The motor drives.
    pub esc: EscSpec,
    /// The airframe's drag per body axis (zero: none).
    pub airframe_drag: AirframeDrag,
}

/// The airframe's drag: a coefficient and a reference area per body FRD
/// axis; the force along axis i is -1/2 rho C_D,i A_i |a_i| a_i for the
/// air-relative velocity a (body FRD, m/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AirframeDrag {
    /// Drag coefficient C_D per body axis (dimensionless).
    pub coefficient: Vector3<f64>,
    /// Reference area per body axis, m^2.
    pub area: Vector3<f64>,
}

impl AirframeDrag {
    /// C_D A per body axis, m^2.
    pub fn drag_area(&self) -> Vector3<f64> {
        self.coefficient.component_mul(&self.area)
    }
}

/// A validated rotor: unit axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Rotor {
    /// Hub position, body FRD, m.
    pub position: Vector3<f64>,
    /// Unit thrust axis, body FRD.
    pub axis: Vector3<f64>,
    /// Rotation sense at positive speed.
    pub spin: Spin,
    /// Propeller.
    pub propeller: Propeller,
    /// Turns both ways.
    pub reversible: bool,
}

/// A validated vehicle of `N` rotors with its derived matrices.
#[derive(Debug, Clone, PartialEq)]
pub struct Vehicle<const N: usize = 8> {
    spec: VehicleSpec,
    rotors: [Rotor; N],
    inertia_inv: Matrix3<f64>,
    drag_arms: RotorVector<N>,
    y: Effectiveness<N>,
    y_pinv: AllocationMatrix<N>,
    inverse: SpeedInverse<N>,
}

/// Y from geometry: column i is [X_i ; P_i x X_i + yaw_arm_i X_i], body frame.
///
/// `yaw_arm_i` (m) is the signed drag torque per unit thrust about the axis
/// (-spin * C_Q/C_T * D for a real rotor, 0 to ignore drag as the paper does).
pub fn effectiveness_matrix<const N: usize>(
    positions: &[Vector3<f64>; N],
    axes: &[Vector3<f64>; N],
    yaw_arms: &RotorVector<N>,
) -> Effectiveness<N> {
    let mut y = Effectiveness::<N>::zeros();
    for i in 0..N {
        let x = axes[i];
        let t = positions[i].cross(&x) + x * yaw_arms[i];
        y.fixed_view_mut::<3, 1>(0, i).copy_from(&x);
        y.fixed_view_mut::<3, 1>(3, i).copy_from(&t);
    }
    y
}

/// Moore-Penrose pseudo-inverse Y^T (Y Y^T)^-1 of a full-rank Y (Eq. 10).
pub fn pseudo_inverse<const N: usize>(y: &Effectiveness<N>) -> Option<AllocationMatrix<N>> {
    let yyt = y * y.transpose();
    yyt.cholesky().map(|c| y.transpose() * c.inverse())
}

/// Numerical rank of Y and its singular values (descending).
pub fn rank<const N: usize>(y: &Effectiveness<N>) -> (usize, Vec<f64>) {
    let (rank, singular, _) = rank_and_missing(y);
    (rank, singular)
}

/// The rank of `y` over the rotors that work (those marked failed dropped).
pub fn working_rank<const N: usize>(y: &Effectiveness<N>, failed: &[bool; N]) -> usize {
    let mut y = *y;
    for i in (0..N).filter(|&i| failed[i]) {
        y.column_mut(i).fill(0.0);
    }
    rank(&y).0
}

/// Numerical rank of Y, its singular values (descending), and the unit
/// wrench direction Y reaches least (the left singular vector of the
/// smallest singular value: the missing direction when the rank is short).
pub fn rank_and_missing<const N: usize>(y: &Effectiveness<N>) -> (usize, Vec<f64>, Vec<f64>) {
    // nalgebra's SVD wants typenum dimensions: a dynamic copy (at load only).
    let svd = nalgebra::DMatrix::from_column_slice(6, N, y.as_slice()).svd(true, false);
    let mut pairs: Vec<(f64, Vec<f64>)> = (0..svd.singular_values.len())
        .map(|k| {
            let u = svd
                .u
                .as_ref()
                .map_or_else(Vec::new, |u| u.column(k).iter().copied().collect());
            (svd.singular_values[k], u)
        })
        .collect();
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let singular: Vec<f64> = pairs.iter().map(|p| p.0).collect();
    let tol = singular[0] * 1e-9;
    let rank = singular.iter().filter(|&&v| v > tol).count();
    let missing = pairs.last().map_or_else(Vec::new, |p| p.1.clone());
    (rank, singular, missing)
}

/// An error naming the missing wrench direction when Y's rank is short.
fn full_rank<const N: usize>(y: &Effectiveness<N>) -> Result<(), ModelError> {
    let (rank, singular, missing) = rank_and_missing(y);
    if rank < 6 {
        return Err(ModelError::RankDeficient {
            rank,
            singular,
            missing,
        });
    }
    Ok(())
}

/// The pseudo-inverse of a Y known to have full rank (an error otherwise).
fn inverse_of<const N: usize>(y: &Effectiveness<N>) -> Result<AllocationMatrix<N>, ModelError> {
    full_rank(y)?;
    pseudo_inverse(y).ok_or_else(|| {
        let (rank, singular, missing) = rank_and_missing(y);
        ModelError::RankDeficient {
            rank,
            singular,
            missing,
        }
    })
}

/// Y and its pseudo-inverse with the rotor drag torque linearised at the
/// hover speeds: C_Q/C_T * D varies with speed, so the arms are found by
/// fixed-point iteration from no drag (the arm is ~3 % of the beam, so a
/// few rounds converge to 1e-15). Without drag torque, the bare geometry.
#[allow(clippy::type_complexity)]
fn linearised<const N: usize>(
    spec: &VehicleSpec,
    rotors: &[Rotor; N],
) -> Result<(Effectiveness<N>, AllocationMatrix<N>, RotorVector<N>), ModelError> {
    let positions = rotors.each_ref().map(|r| r.position);
    let axes = rotors.each_ref().map(|r| r.axis);
    let mut arms = RotorVector::<N>::zeros();
    if !spec.drag_torque {
        let y = effectiveness_matrix(&positions, &axes, &arms);
        return Ok((y, inverse_of(&y)?, arms));
    }
    // Start from each rotor carrying an equal share of the weight (so that
    // a geometry whose yaw comes from drag alone is judged with its drag).
    let share = spec.mass * GRAVITY / N as f64;
    for (i, r) in rotors.iter().enumerate() {
        let speed = r.propeller.speed_for_thrust(share, spec.air_density);
        arms[i] = -r.spin.sign() * r.propeller.drag_arm(speed);
    }
    let mut y = effectiveness_matrix(&positions, &axes, &arms);
    let mut y_pinv = inverse_of(&y)?;
    let hover = Wrench::new(0.0, 0.0, -spec.mass * GRAVITY, 0.0, 0.0, 0.0);
    for _ in 0..8 {
        let thrust = y_pinv * hover;
        for (i, r) in rotors.iter().enumerate() {
            let speed = r.propeller.speed_for_thrust(thrust[i], spec.air_density);
            arms[i] = -r.spin.sign() * r.propeller.drag_arm(speed);
        }
        y = effectiveness_matrix(&positions, &axes, &arms);
        y_pinv = inverse_of(&y)?;
    }
    Ok((y, y_pinv, arms))
}

impl<const N: usize> Vehicle<N> {
    /// Validates a description of `N` rotors and derives Y (linearised at
    /// hover) and Y^+.
    pub fn new(spec: VehicleSpec) -> Result<Self, ModelError> {
        check_scalars(&spec)?;
        let inertia_inv = inverse_inertia(&spec.inertia)?;
        let rotors = check_rotors::<N>(&spec)?;
        let (y, y_pinv, drag_arms) = linearised(&spec, &rotors)?;
        let inverse = SpeedInverse::new(rotors.each_ref().map(|r| &r.propeller), spec.air_density);
        Ok(Vehicle {
            inverse,
            spec,
            rotors,
            inertia_inv,
            drag_arms,
            y,
            y_pinv,
        })
    }

    /// The description this vehicle was built from.
    pub fn spec(&self) -> &VehicleSpec {
        &self.spec
    }

    /// Validated rotors (unit axes), body FRD.
    pub fn rotors(&self) -> &[Rotor; N] {
        &self.rotors
    }

    /// Mass, kg.
    pub fn mass(&self) -> f64 {
        self.spec.mass
    }

    /// Inertia, body FRD, kg m^2.
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.spec.inertia
    }

    /// Inverse inertia, body FRD, 1/(kg m^2).
    pub fn inertia_inv(&self) -> &Matrix3<f64> {
        &self.inertia_inv
    }

    /// Air density, kg/m^3.
    pub fn air_density(&self) -> f64 {
        self.spec.air_density
    }

    /// Effectiveness matrix Y (body FRD, thrust N to wrench N / N m),
    /// with the rotor drag torque linearised at hover when enabled.
    pub fn effectiveness(&self) -> &Effectiveness<N> {
        &self.y
    }

    /// Pseudo-inverse of Y: wrench to thrusts (the paper's Eq. 13 in thrust).
    pub fn pseudo_inverse(&self) -> &AllocationMatrix<N> {
        &self.y_pinv
    }

    /// Signed drag torque per unit thrust about each axis used in Y, m.
    pub fn drag_arms(&self) -> &RotorVector<N> {
        &self.drag_arms
    }

    /// Wrench that holds the vehicle level against gravity g (m/s^2), body FRD.
    pub fn hover_wrench(&self, gravity: f64) -> Wrench {
        Wrench::new(0.0, 0.0, -self.spec.mass * gravity, 0.0, 0.0, 0.0)
    }

    /// Signed rotor speeds (rad/s) that give the thrusts (N), unclipped.
    #[inline]
    pub fn speeds_for_thrusts(&self, thrusts: &RotorVector<N>) -> RotorVector<N> {
        RotorVector::<N>::from(self.inverse.speeds(&(*thrusts).into()))
    }

    /// Speed limit of each rotor, rad/s.
    pub fn max_speeds(&self) -> RotorVector<N> {
        RotorVector::<N>::from(*self.inverse.max_speeds())
    }

    /// Lowest speed of each rotor, rad/s: minus its limit, or 0 one way.
    pub fn min_speeds(&self) -> RotorVector<N> {
        let max = self.max_speeds();
        RotorVector::<N>::from_fn(|i, _| {
            if self.rotors[i].reversible {
                -max[i]
            } else {
                0.0
            }
        })
    }

    /// Thrust bounds of each rotor, N: (lowest, highest); the lowest is 0
    /// for a one-way rotor.
    pub fn thrust_limits(&self) -> (RotorVector<N>, RotorVector<N>) {
        let rho = self.spec.air_density;
        let mut lo = RotorVector::<N>::zeros();
        let mut hi = RotorVector::<N>::zeros();
        for (i, r) in self.rotors.iter().enumerate() {
            let (l, h) = r.propeller.thrust_limits(rho);
            lo[i] = if r.reversible { l } else { 0.0 };
            hi[i] = h;
        }
        (lo, hi)
    }

    /// Speed of each rotor below which its drive cannot hold a speed, rad/s.
    pub fn band_speeds(&self) -> RotorVector<N> {
        self.max_speeds() * self.spec.esc.band
    }

    /// Signed rotor thrusts (N) at the speeds (rad/s).
    pub fn thrusts_for_speeds(&self, speeds: &RotorVector<N>) -> RotorVector<N> {
        let rho = self.spec.air_density;
        RotorVector::<N>::from_fn(|i, _| self.rotors[i].propeller.thrust(speeds[i], rho))
    }

    /// Total shaft power, W, at the speeds (rad/s), by Eq. 7.
    pub fn power(&self, speeds: &RotorVector<N>) -> f64 {
        let rho = self.spec.air_density;
        (0..N)
            .map(|i| self.rotors[i].propeller.power(speeds[i], rho))
            .sum()
    }
}
