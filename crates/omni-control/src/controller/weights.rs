//! The allocation's weights a flight controller sets: the all-rotor ones,
//! or while rotors are failed the failure's, following the attitude.

use nalgebra::UnitQuaternion;

use super::FlightController;

/// The attitude change (rad) after which the failure's weights, which
/// follow the world vertical, are set again (each setting restarts the
/// allocator's warm start).
const WEIGHTS_TURN: f64 = 0.05;

impl<const N: usize> FlightController<N> {
    /// The allocation's weights for the attitude now: the all-rotor ones
    /// (CA_W_*), or while rotors are failed the failure's at this
    /// attitude, set again after a turn of [`WEIGHTS_TURN`].
    pub(super) fn follow_weights(&mut self, attitude: &UnitQuaternion<f64>) {
        let failed = self.failures.failed().iter().any(|f| *f);
        let fresh = match (self.weights_for, failed) {
            (None, _) => true,
            (Some(_), false) => false,
            (Some(q), true) => q.angle_to(attitude) > WEIGHTS_TURN,
        };
        if !fresh {
            return;
        }
        let w = if failed {
            self.gains.failed_weights.at(attitude)
        } else {
            self.gains.weights
        };
        if w != *self.alloc.weights() {
            let _ = self.alloc.set_weights(w);
        }
        self.weights_for = Some(*attitude);
    }
}
