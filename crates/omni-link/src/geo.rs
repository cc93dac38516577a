//! Geodesy: the local NED frame around HOME_LAT / HOME_LON / HOME_ALT on a
//! flat earth (the tangent plane; metres of error only kilometres away).

use mavlink::common::MavFrame;
use nalgebra::Vector3;
use omni_control::params::{Params, HOME_ALT, HOME_LAT, HOME_LON};

/// Earth radius for the local flat-earth projection, m.
const EARTH_RADIUS: f64 = 6_378_137.0;

/// The NED origin on the globe: latitude and longitude in degrees, altitude
/// AMSL in m (the ground).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Origin {
    /// Latitude, deg.
    pub lat: f64,
    /// Longitude, deg.
    pub lon: f64,
    /// Altitude AMSL, m.
    pub alt: f64,
}

impl Origin {
    /// From the parameters (1e-7 degree integers and metres).
    pub fn of(p: &Params) -> Origin {
        Origin {
            lat: f64::from(p.get(HOME_LAT)) * 1e-7,
            lon: f64::from(p.get(HOME_LON)) * 1e-7,
            alt: p.get(HOME_ALT),
        }
    }

    /// Local NED (m) to (lat 1e7 deg, lon 1e7 deg, alt mm AMSL).
    pub fn global(&self, ned: &Vector3<f64>) -> (i32, i32, i32) {
        let lat = self.lat + (ned.x / EARTH_RADIUS).to_degrees();
        let lon = self.lon + (ned.y / (EARTH_RADIUS * self.lat.to_radians().cos())).to_degrees();
        (
            (lat * 1e7).round() as i32,
            (lon * 1e7).round() as i32,
            ((self.alt - ned.z) * 1000.0).round() as i32,
        )
    }

    /// (lat deg, lon deg, alt AMSL m) to local NED, m.
    pub fn local(&self, lat: f64, lon: f64, alt: f64) -> Vector3<f64> {
        Vector3::new(
            (lat - self.lat).to_radians() * EARTH_RADIUS,
            (lon - self.lon).to_radians() * EARTH_RADIUS * self.lat.to_radians().cos(),
            self.alt - alt,
        )
    }
}

/// Why a global position (from a command or a mission item) is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PositionError {
    /// Latitude not a finite number within -90..90 degrees.
    #[error("latitude {0} is not within -90..90 degrees")]
    Latitude(f64),
    /// Longitude not a finite number within -180..180 degrees.
    #[error("longitude {0} is not within -180..180 degrees")]
    Longitude(f64),
    /// Altitude not finite.
    #[error("altitude {0} is not finite")]
    Altitude(f64),
    /// A frame that is not a global one we can fly (terrain needs data we
    /// do not have; local frames are not global positions).
    #[error("frame {0:?} is not supported (GLOBAL or GLOBAL_RELATIVE_ALT)")]
    Frame(MavFrame),
}

/// Where a frame's altitude counts from: mean sea level, or home.
fn relative_to_home(frame: MavFrame) -> Result<bool, PositionError> {
    use MavFrame::*;
    match frame {
        MAV_FRAME_GLOBAL | MAV_FRAME_GLOBAL_INT => Ok(false),
        MAV_FRAME_GLOBAL_RELATIVE_ALT | MAV_FRAME_GLOBAL_RELATIVE_ALT_INT => Ok(true),
        other => Err(PositionError::Frame(other)),
    }
}

/// Latitude and longitude (deg), checked to be on the globe.
pub fn checked_lat_lon(lat: f64, lon: f64) -> Result<(f64, f64), PositionError> {
    if !(-90.0..=90.0).contains(&lat) {
        return Err(PositionError::Latitude(lat));
    }
    if !(-180.0..=180.0).contains(&lon) {
        return Err(PositionError::Longitude(lon));
    }
    Ok((lat, lon))
}

impl Origin {
    /// Local NED z (m) of an altitude (m) in a global frame: above mean sea
    /// level (GLOBAL) or above home (GLOBAL_RELATIVE_ALT, home at NED z
    /// `home_z`).
    pub fn z_in_frame(&self, frame: MavFrame, alt: f64, home_z: f64) -> Result<f64, PositionError> {
        let relative = relative_to_home(frame)?;
        if !alt.is_finite() {
            return Err(PositionError::Altitude(alt));
        }
        Ok(if relative {
            home_z - alt
        } else {
            self.alt - alt
        })
    }

    /// A global position in a MAVLink frame (deg, deg, m as
    /// [`Origin::z_in_frame`]) as local NED, m; checked.
    pub fn local_in_frame(
        &self,
        frame: MavFrame,
        (lat, lon, alt): (f64, f64, f64),
        home_z: f64,
    ) -> Result<Vector3<f64>, PositionError> {
        let z = self.z_in_frame(frame, alt, home_z)?;
        let (lat, lon) = checked_lat_lon(lat, lon)?;
        let ned = self.local(lat, lon, self.alt);
        Ok(Vector3::new(ned.x, ned.y, z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_and_global_are_inverse_to_a_centimetre() {
        let o = Origin::of(&Params::default());
        for ned in [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(120.5, -33.25, -12.0),
            Vector3::new(-2000.0, 1500.0, 3.0),
        ] {
            let (lat, lon, alt) = o.global(&ned);
            let back = o.local(
                f64::from(lat) * 1e-7,
                f64::from(lon) * 1e-7,
                f64::from(alt) * 1e-3,
            );
            assert!((back - ned).norm() < 0.02, "{ned} -> {back}");
        }
        // 1e-7 degree of latitude is 1.1 cm.
        let north = o.local(o.lat + 1e-5, o.lon, o.alt);
        assert!(
            (north.x - 1.1132).abs() < 1e-3 && north.y.abs() < 1e-9,
            "{north}"
        );
    }

    #[test]
    fn frames_give_altitudes_from_sea_level_or_home_and_refuse_the_rest() {
        let o = Origin::of(&Params::default());
        let home_z = -1.5;
        let z = |f, alt| o.z_in_frame(f, alt, home_z);
        assert_eq!(
            z(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 3.0),
            Ok(-4.5)
        );
        assert_eq!(z(MavFrame::MAV_FRAME_GLOBAL_INT, o.alt + 3.0), Ok(-3.0));
        assert!(matches!(
            z(MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT, 3.0),
            Err(PositionError::Frame(_))
        ));
        assert!(matches!(
            z(MavFrame::MAV_FRAME_LOCAL_NED, 3.0),
            Err(PositionError::Frame(_))
        ));
        assert!(matches!(
            z(MavFrame::MAV_FRAME_GLOBAL, f64::NAN),
            Err(PositionError::Altitude(_))
        ));
        let at = |lat, lon| {
            o.local_in_frame(
                MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                (lat, lon, 3.0),
                home_z,
            )
        };
        assert!(at(o.lat, o.lon).is_ok());
        assert_eq!(at(100.0, o.lon), Err(PositionError::Latitude(100.0)));
        assert_eq!(at(-200.0, o.lon), Err(PositionError::Latitude(-200.0)));
        assert_eq!(at(o.lat, 200.0), Err(PositionError::Longitude(200.0)));
        assert!(matches!(
            at(f64::NAN, o.lon),
            Err(PositionError::Latitude(_))
        ));
    }
}
