//! Everything the controller reads of its parameters every step, read once
//! per parameter change (the registry's revision).

use nalgebra::{UnitQuaternion, Vector3};
use omni_alloc::Weights;

use crate::commander::failsafe::{FailsafeAction, FailsafeLimits};
use crate::commander::BatteryLimits;
use crate::estimator::EstimatorGains;
use crate::failover::{AttitudeChoice, FailoverSettings};
use crate::failure::FailureLimits;
use crate::geofence::FenceLimits;
use crate::navigator::NavSettings;
use crate::params::*;
use crate::pose::PoseGains;
use crate::reference::Shaping;

/// The parameters in the form the parts use them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Registry revision these were read at.
    pub revision: u64,
    /// Failsafe settings.
    pub failsafe: FailsafeLimits,
    /// Failure detector settings.
    pub failure: FailureLimits,
    /// Pose PID.
    pub pose: PoseGains,
    /// Position reference shaping.
    pub pos: Shaping,
    /// Attitude reference shaping.
    pub att: Shaping,
    /// Estimator.
    pub est: EstimatorGains,
    /// Allocation weights (fx fy fz tx ty tz).
    pub weights: Weights,
    /// Allocation weights while rotors are failed (FD_W_*).
    pub failed_weights: FailedWeights,
    /// CA_BAND_MARGIN.
    pub band_margin: f64,
    /// CA_BAND_TARGET.
    pub band_target: f64,
    /// What rotor failures in flight do (FD_ATT_*, COM_ACT_FAIL_ACT).
    pub failover: FailoverSettings,
    /// The navigator's settings.
    pub nav: NavSettings,
}

impl Gains {
    /// Reads them from the registry.
    pub fn read(p: &Params) -> Gains {
        Gains {
            revision: p.revision(),
            nav: NavSettings::of(p),
            failsafe: FailsafeLimits {
                offboard_timeout: p.get(COM_OF_LOSS_T),
                offboard_hold: p.get(COM_OBL_HOLD_T),
                link_timeout: p.get(COM_DL_LOSS_T),
                link_action: FailsafeAction::from_nav_dll_act(p.get(NAV_DLL_ACT)),
                fence: FenceLimits {
                    horizontal: p.get(GF_MAX_HOR_DIST),
                    vertical: p.get(GF_MAX_VER_DIST),
                },
                fence_action: FailsafeAction::from_gf_action(p.get(GF_ACTION)),
                fix_timeout: p.get(COM_POS_FS_DELAY),
                sticks_timeout: p.get(COM_RC_LOSS_T),
                sticks_action: FailsafeAction::from_nav_rcl_act(p.get(NAV_RCL_ACT)),
                battery: BatteryLimits {
                    thresholds: [
                        p.get(BAT_LOW_THR),
                        p.get(BAT_CRIT_THR),
                        p.get(BAT_EMERGEN_THR),
                    ],
                    action: p.get(COM_LOW_BAT_ACT),
                },
            },
            failure: FailureLimits {
                tolerance: p.get(FD_ROTOR_TOL),
                hold: p.get(FD_ROTOR_T),
            },
            pose: PoseGains {
                pos_kp: p.get(POS_KP),
                pos_kd: p.get(POS_KD),
                pos_ki: p.get(POS_KI),
                pos_i_max: p.get(POS_I_MAX),
                pos_acc_max: p.get(POS_ACC_MAX),
                att_kp: p.get(ATT_KP),
                att_kd: p.get(ATT_KD),
                att_ki: p.get(ATT_KI),
                att_i_max: p.get(ATT_I_MAX),
            },
            pos: Shaping {
                omega: p.get(REF_POS_W),
                rate_max: p.get(REF_VEL_MAX),
                accel_max: p.get(REF_ACC_MAX),
            },
            att: Shaping {
                omega: p.get(REF_ATT_W),
                rate_max: p.get(REF_RATE_MAX),
                accel_max: p.get(REF_ANGACC_MAX),
            },
            est: EstimatorGains {
                attitude: p.get(EST_ATT_GAIN),
                bias: p.get(EST_BIAS_GAIN),
                position: p.get(EST_POS_GAIN),
                velocity: p.get(EST_VEL_GAIN),
            },
            weights: weights(p),
            failed_weights: failed_weights(p),
            band_margin: p.get(CA_BAND_MARGIN),
            band_target: p.get(CA_BAND_TARGET),
            failover: FailoverSettings {
                margin: p.get(FD_ATT_MARGIN),
                target: p.get(FD_ATT_TARGET),
                torque_max: p.get(FD_TORQUE_MAX),
                accel_share: p.get(FD_ACC_SHARE),
                band_clear: p.get(FD_BAND_CLEAR),
                band_margin: p.get(CA_BAND_MARGIN),
                choice: if p.get(FD_ATT_MODE) == 1 {
                    AttitudeChoice::Strongest
                } else {
                    AttitudeChoice::Nearest
                },
                action: FailsafeAction::from_com_act_fail_act(p.get(COM_ACT_FAIL_ACT)),
            },
        }
    }
}

/// CA_W_* as the allocator's weights.
fn weights(p: &Params) -> Weights {
    let (fxy, fz, t) = (p.get(CA_W_FXY), p.get(CA_W_FZ), p.get(CA_W_TORQUE));
    Weights::new(fxy, fxy, fz, t, t, t)
}

/// The weights while rotors are failed: the forces weighed in world axes
/// (the vehicle turns to where its remaining rotors are strong, and its
/// lift may then be along any body axis).
fn failed_weights(p: &Params) -> FailedWeights {
    FailedWeights {
        horizontal: p.get(FD_W_HOR),
        up: p.get(FD_W_UP),
        torque: p.get(FD_W_TORQUE),
    }
}

/// The allocation's weights while rotors are failed: world-horizontal
/// and world-vertical force (1/N^2), torque (1/(N m)^2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailedWeights {
    /// World-horizontal force, 1/N^2 (FD_W_HOR).
    pub horizontal: f64,
    /// World-vertical force, 1/N^2 (FD_W_UP).
    pub up: f64,
    /// Torque about every body axis, 1/(N m)^2 (FD_W_TORQUE).
    pub torque: f64,
}

impl FailedWeights {
    /// The body-axis weights at `attitude` (body FRD to NED): the diagonal
    /// of R^T diag(h, h, up) R, body axis i weighted h + (up - h) z_i^2
    /// with z the world vertical in body axes (the allocator's weights are
    /// per body axis; the off-diagonal terms are dropped).
    pub fn at(&self, attitude: &UnitQuaternion<f64>) -> Weights {
        let z = attitude.inverse_transform_vector(&Vector3::z());
        let f = |i: usize| self.horizontal + (self.up - self.horizontal) * z[i] * z[i];
        let t = self.torque;
        Weights::new(f(0), f(1), f(2), t, t, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Level, the world vertical is body z; rolled 90 degrees, body y;
    /// between, the weights share it as the squared direction cosines do.
    #[test]
    fn the_failure_weights_put_the_world_vertical_where_it_is_in_the_body() {
        let w = FailedWeights {
            horizontal: 10.0,
            up: 20.0,
            torque: 600.0,
        };
        let close = |a: Weights, b: [f64; 6]| (a - Weights::from(b)).amax() < 1e-12;
        let q = |roll: f64, pitch: f64| {
            UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), 0.3)
        };
        for ((roll, pitch), force) in [
            ((0.0, 0.0), [10.0, 10.0, 20.0]),
            ((90.0, 0.0), [10.0, 20.0, 10.0]),
            ((0.0, 90.0), [20.0, 10.0, 10.0]),
            ((45.0, 0.0), [10.0, 15.0, 15.0]),
        ] {
            let [x, y, z] = force;
            let at = w.at(&q(roll, pitch));
            assert!(
                close(at, [x, y, z, 600.0, 600.0, 600.0]),
                "roll {roll} pitch {pitch}: {at:?}"
            );
        }
        for (r, p) in [(30.0, -60.0), (135.0, 20.0), (-170.0, 75.0)] {
            let f = w.at(&q(r, p)).fixed_rows::<3>(0).sum();
            assert!((f - 40.0).abs() < 1e-12, "the trace stays 2 h + up: {f}");
        }
    }
}
