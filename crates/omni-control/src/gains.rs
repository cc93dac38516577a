//! Everything the controller reads of its parameters every step, read once
//! per parameter change (the registry's revision).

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
    /// Allocation weights while rotors are failed (FD_W_TORQUE).
    pub failed_weights: Weights,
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

/// The weights while rotors are failed: CA_W_FZ on every body force axis
/// (the vehicle turns to where its remaining rotors are strong, and its
/// lift may then be along any), FD_W_TORQUE on the torques.
fn failed_weights(p: &Params) -> Weights {
    let (f, t) = (p.get(CA_W_FZ), p.get(FD_W_TORQUE));
    Weights::new(f, f, f, t, t, t)
}
