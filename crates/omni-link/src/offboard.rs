//! Offboard setpoints: SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT,
//! SET_ATTITUDE_TARGET and SET_ACTUATOR_CONTROL_TARGET into controller
//! setpoints. A client may stream the translation and the rotation in
//! separate messages (even on separate links): each part is stamped, and a
//! fresh part is combined with the other part if that is fresh too.

use mavlink::common::*;
use nalgebra::{UnitQuaternion, Vector3};
use omni_control::params::{COM_OF_LOSS_T, OFF_F_MAX, OFF_T_MAX};
use omni_control::setpoint::{Rotation, Setpoint, Translation};
use omni_control::{Command, CommandResult, FlightController};
use omni_model::Wrench;

use crate::geo::{Origin, PositionError};
use crate::text::statustext;

/// SET_ATTITUDE_TARGET's extension field thrust_body (float[3] at byte 39),
/// which this dialect version does not decode; MAVLink 2 trims trailing
/// zero bytes, so missing bytes read as 0.
pub fn thrust_body(payload: &[u8]) -> [f32; 3] {
    std::array::from_fn(|k| {
        let mut b = [0u8; 4];
        for (j, x) in b.iter_mut().enumerate() {
            *x = payload.get(39 + 4 * k + j).copied().unwrap_or(0);
        }
        f32::from_le_bytes(b)
    })
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn v3(x: [f32; 3]) -> Vector3<f64> {
    Vector3::new(f64::from(x[0]), f64::from(x[1]), f64::from(x[2]))
}

/// The value of a stamped setpoint part if it is at most `timeout` s old.
fn fresh<T: Copy>(x: &Option<(T, f64)>, t: f64, timeout: f64) -> Option<T> {
    x.filter(|(_, at)| t - at <= timeout).map(|(v, _)| v)
}

/// A position target's parts, as the type_mask says.
#[derive(Debug, Clone, Copy)]
pub struct PositionTarget {
    /// type_mask.
    pub mask: PositionTargetTypemask,
    /// Position, NED, m.
    pub position: [f32; 3],
    /// Velocity, NED, m/s.
    pub velocity: [f32; 3],
    /// Acceleration, NED, m/s^2.
    pub acceleration: [f32; 3],
    /// Yaw, rad.
    pub yaw: f32,
    /// Yaw rate, rad/s (about the world's down axis).
    pub yaw_rate: f32,
}

/// The latest parts of the offboard setpoint, each with its time (s).
#[derive(Debug, Clone, Default)]
pub struct Offboard {
    translation: Option<(Translation, f64)>,
    rotation: Option<(Rotation, f64)>,
    yaw: Option<(f64, f64)>,
    yaw_rate: Option<(f64, f64)>,
    /// When a refusal of each kind was last told, s.
    told: Vec<(&'static str, f64)>,
}

/// At most one refusal text this often, s.
pub const REFUSAL_TELL_S: f64 = 1.0;

impl Offboard {
    /// A refusal's STATUSTEXT, at most once per [`REFUSAL_TELL_S`] (setpoints
    /// stream at tens of hertz).
    /// Throttled per kind of message refused ("position target", ...).
    pub(crate) fn refuse(&mut self, t: f64, kind: &'static str, why: &str) -> Vec<MavMessage> {
        match self.told.iter_mut().find(|(k, _)| *k == kind) {
            Some((_, at)) if t - *at < REFUSAL_TELL_S => return vec![],
            Some((_, at)) => *at = t,
            None => self.told.push((kind, t)),
        }
        statustext(true, &format!("{kind} refused: {why}"))
    }

    /// Passes a setpoint to the controller; a refusal becomes a STATUSTEXT.
    fn give<const N: usize>(
        &mut self,
        fc: &mut FlightController<N>,
        sp: Setpoint,
        t: f64,
    ) -> Vec<MavMessage> {
        match fc.command(Command::Offboard(sp)) {
            CommandResult::Accepted => vec![],
            CommandResult::Denied(why) | CommandResult::TemporarilyRejected(why) => {
                self.refuse(t, "setpoint", &why)
            }
        }
    }

    /// The fresh parts combined: a streamed attitude wins, else the yaw of
    /// a position target, else hold.
    fn combine<const N: usize>(&mut self, fc: &mut FlightController<N>, t: f64) -> Vec<MavMessage> {
        let timeout = fc.params().get(COM_OF_LOSS_T);
        let translation = fresh(&self.translation, t, timeout).unwrap_or(Translation::Hold);
        let attitude = fc.estimate().attitude;
        let rotation = fresh(&self.rotation, t, timeout)
            .or_else(|| {
                fresh(&self.yaw, t, timeout)
                    .map(|y| Rotation::Attitude(UnitQuaternion::from_euler_angles(0.0, 0.0, y)))
            })
            .or_else(|| {
                // A yaw rate turns about the world's vertical: as body rates
                // at the attitude now (renewed with every setpoint).
                fresh(&self.yaw_rate, t, timeout).map(|r| {
                    Rotation::Rates(attitude.inverse_transform_vector(&Vector3::new(0.0, 0.0, r)))
                })
            })
            .unwrap_or(Rotation::Hold);
        let sp = Setpoint::Pose {
            translation,
            rotation,
        };
        self.give(fc, sp, t)
    }

    /// SET_POSITION_TARGET_LOCAL_NED in the frames PX4 takes: LOCAL_NED;
    /// LOCAL_OFFSET_NED (position from where the vehicle is); BODY_NED
    /// (velocity and acceleration along the body axes) and BODY_OFFSET_NED
    /// (the position too). For this vehicle the body axes are its whole
    /// attitude now (PX4's multicopters turn them by the heading alone).
    pub fn local<const N: usize>(
        &mut self,
        m: &SET_POSITION_TARGET_LOCAL_NED_DATA,
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        use MavFrame::*;
        let (body, offset) = match m.coordinate_frame {
            MAV_FRAME_LOCAL_NED => (false, false),
            MAV_FRAME_LOCAL_OFFSET_NED => (false, true),
            MAV_FRAME_BODY_NED => (true, false),
            MAV_FRAME_BODY_OFFSET_NED => (true, true),
            _ => return self.refuse(t, "position target", "frame not LOCAL/BODY NED"),
        };
        let e = fc.estimate();
        let turn = |x: [f32; 3]| -> [f32; 3] {
            let v = if body { e.attitude * v3(x) } else { v3(x) };
            [v.x as f32, v.y as f32, v.z as f32]
        };
        let position = {
            let p = if body && offset {
                turn([m.x, m.y, m.z])
            } else {
                [m.x, m.y, m.z]
            };
            let at = if offset { e.position } else { Vector3::zeros() };
            [p[0] + at.x as f32, p[1] + at.y as f32, p[2] + at.z as f32]
        };
        let target = PositionTarget {
            mask: m.type_mask,
            position,
            velocity: turn([m.vx, m.vy, m.vz]),
            acceleration: turn([m.afx, m.afy, m.afz]),
            yaw: m.yaw,
            yaw_rate: m.yaw_rate,
        };
        self.position_target(&target, fc, t)
    }

    /// SET_POSITION_TARGET_GLOBAL_INT: altitude AMSL, or above home in the
    /// relative-altitude frames.
    pub fn global<const N: usize>(
        &mut self,
        m: &SET_POSITION_TARGET_GLOBAL_INT_DATA,
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        use PositionTargetTypemask as M;
        let origin = Origin::of(fc.params());
        let at = (
            f64::from(m.lat_int) * 1e-7,
            f64::from(m.lon_int) * 1e-7,
            f64::from(m.alt),
        );
        let ignored = M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Z_IGNORE;
        // The frame always; the coordinates when the position is used.
        let ned = match origin.local_in_frame(m.coordinate_frame, at, fc.home().z) {
            Ok(ned) => ned,
            Err(PositionError::Frame(f)) => {
                return self.refuse(t, "position target", &format!("frame {}", f as u8))
            }
            Err(_) if m.type_mask.intersects(ignored) => Vector3::repeat(f64::NAN),
            Err(e) => return self.refuse(t, "position target", &e.to_string()),
        };
        let target = PositionTarget {
            mask: m.type_mask,
            position: [ned.x as f32, ned.y as f32, ned.z as f32],
            velocity: [m.vx, m.vy, m.vz],
            acceleration: [m.afx, m.afy, m.afz],
            yaw: m.yaw,
            yaw_rate: m.yaw_rate,
        };
        self.position_target(&target, fc, t)
    }

    /// A position target (either frame, as local NED): position with
    /// velocity and acceleration fed forward, or velocity, or hold; yaw.
    pub fn position_target<const N: usize>(
        &mut self,
        p: &PositionTarget,
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        use PositionTargetTypemask as M;
        let set = |bits: M| !p.mask.intersects(bits);
        let pos_set = set(M::POSITION_TARGET_TYPEMASK_X_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M::POSITION_TARGET_TYPEMASK_Z_IGNORE);
        let vel_set = set(M::POSITION_TARGET_TYPEMASK_VX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_VZ_IGNORE);
        let acc_set = set(M::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M::POSITION_TARGET_TYPEMASK_AZ_IGNORE);
        let yaw_set = set(M::POSITION_TARGET_TYPEMASK_YAW_IGNORE);
        let yaw_rate_set = !yaw_set && set(M::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE);
        let used: Vec<f32> = [
            (pos_set, p.position),
            (vel_set, p.velocity),
            (acc_set, p.acceleration),
        ]
        .iter()
        .filter(|(s, _)| *s)
        .flat_map(|(_, x)| x.to_vec())
        .chain(yaw_set.then_some(p.yaw))
        .chain(yaw_rate_set.then_some(p.yaw_rate))
        .collect();
        if !finite(&used) {
            return self.refuse(t, "position target", "not finite");
        }
        let or_zero = |on: bool, x: [f32; 3]| if on { v3(x) } else { Vector3::zeros() };
        let translation = if pos_set {
            Translation::Position {
                position: v3(p.position),
                velocity: or_zero(vel_set, p.velocity),
                acceleration: or_zero(acc_set, p.acceleration),
            }
        } else if vel_set {
            Translation::Velocity(v3(p.velocity))
        } else {
            Translation::Hold
        };
        self.translation = Some((translation, t));
        if yaw_set {
            self.yaw = Some((f64::from(p.yaw), t));
            self.yaw_rate = None;
        } else if yaw_rate_set {
            self.yaw_rate = Some((f64::from(p.yaw_rate), t));
            self.yaw = None;
        }
        self.combine(fc, t)
    }

    /// SET_ATTITUDE_TARGET: attitude, or body rates, and the translation
    /// by the type_mask: with thrust_body set (bit 5), the 3-D body force
    /// thrust_body x OFF_F_MAX; else with the scalar thrust given (bit 6,
    /// THROTTLE_IGNORE, clear), as PX4, a collective thrust along body -z
    /// of thrust x OFF_F_MAX (-1..1: the rotors reverse); with bit 6 set,
    /// the position is held (or follows a position target streamed beside).
    pub fn attitude<const N: usize>(
        &mut self,
        m: &SET_ATTITUDE_TARGET_DATA,
        payload: &[u8],
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        use AttitudeTargetTypemask as M;
        let thrust = thrust_body(payload);
        let rates_used = !m.type_mask.contains(
            M::ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                | M::ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE,
        );
        let att_used = !m
            .type_mask
            .contains(M::ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE);
        let force_used = m
            .type_mask
            .contains(M::ATTITUDE_TARGET_TYPEMASK_THRUST_BODY_SET);
        let thrust_used = !force_used
            && !m
                .type_mask
                .contains(M::ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE);
        let rates = [m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate];
        if (att_used && !finite(&m.q))
            || (rates_used && !att_used && !finite(&rates))
            || (force_used && (!finite(&thrust) || thrust.iter().any(|f| f.abs() > 1.0)))
            || (thrust_used && (!m.thrust.is_finite() || m.thrust.abs() > 1.0))
        {
            return self.refuse(t, "attitude target", "not finite or out of range");
        }
        let rotation = if att_used {
            let [w, x, y, z] = m.q.map(f64::from);
            let q = nalgebra::Quaternion::new(w, x, y, z);
            if (q.norm() - 1.0).abs() > 0.05 {
                return self.refuse(t, "attitude target", "quaternion not unit");
            }
            Rotation::Attitude(UnitQuaternion::from_quaternion(q))
        } else if rates_used {
            Rotation::Rates(v3(rates))
        } else {
            Rotation::Hold
        };
        self.rotation = Some((rotation, t));
        if force_used {
            let f = v3(thrust) * fc.params().get(OFF_F_MAX);
            self.translation = Some((Translation::BodyForce(f), t));
        } else if thrust_used {
            let f = -f64::from(m.thrust) * fc.params().get(OFF_F_MAX);
            self.translation = Some((Translation::BodyForce(Vector3::new(0.0, 0.0, f)), t));
        }
        self.combine(fc, t)
    }

    /// SET_ACTUATOR_CONTROL_TARGET group 0: `[tx, ty, tz, fx, fy, fz]` in -1..1
    /// of OFF_T_MAX and OFF_F_MAX, an open-loop body wrench.
    pub fn actuator_control<const N: usize>(
        &mut self,
        m: &SET_ACTUATOR_CONTROL_TARGET_DATA,
        fc: &mut FlightController<N>,
        t: f64,
    ) -> Vec<MavMessage> {
        if m.group_mlx != 0 || !finite(&m.controls) || m.controls[..6].iter().any(|c| c.abs() > 1.0)
        {
            return self.refuse(t, "actuator control", "group 0, values in -1..1");
        }
        let (tmax, fmax) = (fc.params().get(OFF_T_MAX), fc.params().get(OFF_F_MAX));
        let c = m.controls.map(f64::from);
        let w = Wrench::new(
            c[3] * fmax,
            c[4] * fmax,
            c[5] * fmax,
            c[0] * tmax,
            c[1] * tmax,
            c[2] * tmax,
        );
        self.give(fc, Setpoint::Wrench(w), t)
    }
}
