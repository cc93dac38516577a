//! MANUAL_CONTROL (QGroundControl's virtual joystick, MAVSDK's
//! manual_control) to the controller's sticks: x forward, y right, r yaw in
//! -1000..1000, z throttle in 0..1000 (500 centred), INT16_MAX an unused
//! axis (centred); the extension axes s (pitch) and t (roll) when
//! `enabled_extensions` bits 0 and 1 say they are given. Out-of-range values
//! are refused, never passed on.

use mavlink::common::MANUAL_CONTROL_DATA;
use omni_control::navigator::Sticks;

/// An axis in -1..1 from -1000..1000 (INT16_MAX: unused, `unused`).
fn axis(v: i16, unused: f64, name: &str) -> Result<f64, String> {
    match v {
        i16::MAX => Ok(unused),
        -1000..=1000 => Ok(f64::from(v) / 1000.0),
        _ => Err(format!("{name} {v} outside -1000..1000")),
    }
}

/// The sticks of a MANUAL_CONTROL, or why it is refused.
pub fn sticks(m: &MANUAL_CONTROL_DATA) -> Result<Sticks, String> {
    let throttle = match m.z {
        i16::MAX => 0.5,
        0..=1000 => f64::from(m.z) / 1000.0,
        z => return Err(format!("z (throttle) {z} outside 0..1000")),
    };
    let (has_s, has_t) = (m.enabled_extensions & 1 != 0, m.enabled_extensions & 2 != 0);
    let tilt = if has_s || has_t {
        let pitch = if has_s { axis(m.s, 0.0, "s")? } else { 0.0 };
        let roll = if has_t { axis(m.t, 0.0, "t")? } else { 0.0 };
        Some((pitch, roll))
    } else {
        None
    };
    Ok(Sticks {
        forward: axis(m.x, 0.0, "x")?,
        right: axis(m.y, 0.0, "y")?,
        throttle,
        yaw: axis(m.r, 0.0, "r")?,
        tilt,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manual(x: i16, y: i16, z: i16, r: i16) -> MANUAL_CONTROL_DATA {
        MANUAL_CONTROL_DATA {
            x,
            y,
            z,
            r,
            target: 1,
            ..Default::default()
        }
    }

    #[test]
    fn axes_scale_unused_ones_centre_and_out_of_range_is_refused() {
        let s = sticks(&manual(1000, -500, 750, i16::MAX)).unwrap();
        assert_eq!(
            (s.forward, s.right, s.throttle, s.yaw, s.tilt),
            (1.0, -0.5, 0.75, 0.0, None)
        );
        assert!(sticks(&manual(1001, 0, 500, 0))
            .unwrap_err()
            .contains("x 1001"));
        assert!(sticks(&manual(0, 0, -1, 0))
            .unwrap_err()
            .contains("throttle"));
        let mut m = manual(0, 0, 500, 0);
        m.enabled_extensions = 0b10;
        m.t = -1000;
        m.s = 5000; // not given: ignored
        assert_eq!(sticks(&m).unwrap().tilt, Some((0.0, -1.0)));
        m.enabled_extensions = 0b11;
        assert!(sticks(&m).unwrap_err().contains("s 5000"));
        assert!(sticks(&manual(0, 0, 500, 0)).unwrap().valid());
    }
}
