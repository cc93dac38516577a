//! Frames at the edges: the internal world frame is NED with body FRD; the
//! paper's world is z-up with a body x forward, y left, z up (FLU). The two
//! differ by a half turn about x, which maps (x, y, z) to (x, -y, -z) and is
//! its own inverse, so one map serves both directions.

use nalgebra::Vector3;

/// Frame in which a file gives its vectors and angles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
pub enum Frame {
    /// World NED, body FRD (MAVLink's frames, used internally).
    #[default]
    #[serde(rename = "ned", alias = "frd")]
    Ned,
    /// The paper's frames: world z-up (x, y left, z up), body FLU.
    #[serde(rename = "zup", alias = "flu")]
    ZUp,
}

impl Frame {
    /// Maps a vector between this frame and NED/FRD (either direction).
    pub fn map(self, v: Vector3<f64>) -> Vector3<f64> {
        match self {
            Frame::Ned => v,
            Frame::ZUp => Vector3::new(v.x, -v.y, -v.z),
        }
    }

    /// Maps roll, pitch, yaw (ZYX Euler, rad) between this frame and NED/FRD:
    /// the half turn about x keeps roll and negates pitch and yaw.
    pub fn map_euler(self, rpy: [f64; 3]) -> [f64; 3] {
        match self {
            Frame::Ned => rpy,
            Frame::ZUp => [rpy[0], -rpy[1], -rpy[2]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Rotation3};

    #[test]
    fn euler_map_matches_the_rotation_conjugation() {
        let c = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
        let (r, p, y) = (0.3, -0.7, 2.1);
        let ned = Rotation3::from_euler_angles(r, p, y);
        let zup = c * ned.matrix() * c;
        let [r2, p2, y2] = Frame::ZUp.map_euler([r, p, y]);
        let expect = Rotation3::from_euler_angles(r2, p2, y2);
        assert!((zup - expect.matrix()).abs().max() < 1e-12);
    }
}
