//! The geofence as PX4 keeps it: polygons and circles in the horizontal
//! plane (local NED x, y in m), each an inclusion or an exclusion, plus the
//! distance limits around home (GF_MAX_HOR_DIST, GF_MAX_VER_DIST). Inside
//! means inside some inclusion region (when there is one) and outside every
//! exclusion region (PX4's `Geofence::checkPolygons`).

use nalgebra::{Vector2, Vector3};

/// One region of the fence, local NED x, y, m.
#[derive(Debug, Clone, PartialEq)]
pub enum Region {
    /// A simple polygon (three vertices or more, in order).
    Polygon {
        /// Its vertices, NED x, y, m.
        vertices: Vec<Vector2<f64>>,
        /// Inclusion (stay inside) or exclusion (stay out).
        inclusion: bool,
    },
    /// A circle.
    Circle {
        /// Its centre, NED x, y, m.
        centre: Vector2<f64>,
        /// Its radius, m (0 contains nothing: MAVSDK sends such a circle
        /// when it has none).
        radius: f64,
        /// Inclusion (stay inside) or exclusion (stay out).
        inclusion: bool,
    },
}

/// Why a region is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RegionError {
    /// A polygon of fewer than three vertices.
    #[error("a polygon needs at least 3 vertices, not {0}")]
    TooFewVertices(usize),
    /// A coordinate that is not finite.
    #[error("a coordinate is not finite")]
    NotFinite,
    /// A circle's radius negative or not finite.
    #[error("circle radius {0} is not a finite number >= 0")]
    Radius(f64),
}

impl Region {
    /// The region if it is well formed.
    pub fn checked(self) -> Result<Region, RegionError> {
        let finite = |p: &Vector2<f64>| p.iter().all(|v| v.is_finite());
        match &self {
            Region::Polygon { vertices, .. } if vertices.len() < 3 => {
                Err(RegionError::TooFewVertices(vertices.len()))
            }
            Region::Polygon { vertices, .. } if !vertices.iter().all(finite) => {
                Err(RegionError::NotFinite)
            }
            Region::Circle { centre, .. } if !finite(centre) => Err(RegionError::NotFinite),
            Region::Circle { radius, .. } if !(radius.is_finite() && *radius >= 0.0) => {
                Err(RegionError::Radius(*radius))
            }
            _ => Ok(self),
        }
    }

    /// Whether it is an inclusion region.
    pub fn inclusion(&self) -> bool {
        match self {
            Region::Polygon { inclusion, .. } | Region::Circle { inclusion, .. } => *inclusion,
        }
    }

    /// Whether `p` (NED x, y, m) is inside it.
    pub fn contains(&self, p: &Vector2<f64>) -> bool {
        match self {
            Region::Polygon { vertices, .. } => inside_polygon(vertices, p),
            Region::Circle { centre, radius, .. } => (p - centre).norm() < *radius,
        }
    }
}

/// Whether `p` is inside the polygon `v` (crossing number, as PX4's pnpoly).
fn inside_polygon(v: &[Vector2<f64>], p: &Vector2<f64>) -> bool {
    let mut inside = false;
    let mut j = v.len() - 1;
    for i in 0..v.len() {
        let (a, b) = (v[i], v[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Where the vehicle is against the fence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Breach {
    /// Farther from home than GF_MAX_HOR_DIST.
    Distance,
    /// Higher above home than GF_MAX_VER_DIST.
    Altitude,
    /// Outside every inclusion region.
    Outside,
    /// Inside an exclusion region.
    Excluded,
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Breach::Distance => "farther from home than GF_MAX_HOR_DIST",
            Breach::Altitude => "higher above home than GF_MAX_VER_DIST",
            Breach::Outside => "outside the inclusion fence",
            Breach::Excluded => "inside an exclusion fence",
        })
    }
}

/// The limits around home, from parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FenceLimits {
    /// GF_MAX_HOR_DIST: largest horizontal distance from home, m (0: none).
    pub horizontal: f64,
    /// GF_MAX_VER_DIST: largest height above home, m (0: none).
    pub vertical: f64,
}

/// The fence's regions, as uploaded (MISSION_TYPE_FENCE).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fence {
    /// Regions, in the order uploaded.
    pub regions: Vec<Region>,
}

impl Fence {
    /// Whether the regions allow `p` (NED x, y, m): inside an inclusion
    /// region if there is one, and in no exclusion region.
    pub fn allows(&self, p: &Vector2<f64>) -> bool {
        let mut included = None;
        for r in &self.regions {
            let inside = r.contains(p);
            if r.inclusion() {
                included = Some(included.unwrap_or(false) || inside);
            } else if inside {
                return false;
            }
        }
        included.unwrap_or(true)
    }

    /// The breach at `position` (NED, m) with home at `home` (NED, m)
    /// and the limits `l` around it, if any.
    #[inline]
    pub fn breach(
        &self,
        position: &Vector3<f64>,
        home: &Vector3<f64>,
        l: &FenceLimits,
    ) -> Option<Breach> {
        let d = position - home;
        // A limit of 0 is no limit (PX4).
        let beyond = |x: f64, limit: f64| limit > 0.0 && x > limit;
        if beyond(d.xy().norm(), l.horizontal) {
            return Some(Breach::Distance);
        }
        if beyond(-d.z, l.vertical) {
            return Some(Breach::Altitude);
        }
        if self.regions.is_empty() || self.allows(&position.xy()) {
            return None;
        }
        let excluded = self
            .regions
            .iter()
            .any(|r| !r.inclusion() && r.contains(&position.xy()));
        Some(if excluded {
            Breach::Excluded
        } else {
            Breach::Outside
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(half: f64, inclusion: bool) -> Region {
        let v = |x, y| Vector2::new(x, y);
        Region::Polygon {
            vertices: vec![
                v(-half, -half),
                v(half, -half),
                v(half, half),
                v(-half, half),
            ],
            inclusion,
        }
    }

    #[test]
    fn polygons_agree_with_a_square_over_a_grid() {
        let r = square(10.0, true);
        for i in -30..=30 {
            for j in -30..=30 {
                let p = Vector2::new(f64::from(i) * 0.7 + 0.01, f64::from(j) * 0.7 + 0.02);
                let inside = p.x.abs() < 10.0 && p.y.abs() < 10.0;
                assert_eq!(r.contains(&p), inside, "{p:?}");
            }
        }
    }

    #[test]
    fn a_concave_polygon_excludes_its_notch() {
        let v = |x, y| Vector2::new(x, y);
        // A U: the notch between x in 4..6, y above 2 is outside.
        let u = Region::Polygon {
            vertices: vec![
                v(0., 0.),
                v(10., 0.),
                v(10., 10.),
                v(6., 10.),
                v(6., 2.),
                v(4., 2.),
                v(4., 10.),
                v(0., 10.),
            ],
            inclusion: true,
        };
        assert!(u.contains(&v(2.0, 8.0)) && u.contains(&v(8.0, 8.0)) && u.contains(&v(5.0, 1.0)));
        assert!(!u.contains(&v(5.0, 8.0)) && !u.contains(&v(11.0, 5.0)));
    }

    #[test]
    fn inclusion_is_any_and_exclusion_is_every_as_px4() {
        let hole = Region::Circle {
            centre: Vector2::new(3.0, 0.0),
            radius: 1.0,
            inclusion: false,
        };
        let empty = Region::Circle {
            centre: Vector2::zeros(),
            radius: 0.0,
            inclusion: true,
        };
        let f = Fence {
            regions: vec![square(5.0, true), hole, empty],
        };
        let none = FenceLimits::default();
        let (home, at) = (Vector3::zeros(), |x, y| Vector3::new(x, y, -3.0));
        assert_eq!(f.breach(&at(0.0, 0.0), &home, &none), None);
        assert_eq!(
            f.breach(&at(3.0, 0.5), &home, &none),
            Some(Breach::Excluded)
        );
        assert_eq!(f.breach(&at(6.0, 0.0), &home, &none), Some(Breach::Outside));
        let only_exclusion = Fence {
            regions: vec![square(5.0, false)],
        };
        assert_eq!(only_exclusion.breach(&at(6.0, 0.0), &home, &none), None);
        assert_eq!(
            only_exclusion.breach(&at(0.0, 0.0), &home, &none),
            Some(Breach::Excluded)
        );
    }

    #[test]
    fn distance_limits_count_from_home_and_zero_is_none() {
        let (f, l) = (
            Fence::default(),
            FenceLimits {
                horizontal: 5.0,
                vertical: 10.0,
            },
        );
        let home = Vector3::new(1.0, 1.0, 0.0);
        let at = |x, y, z| Vector3::new(x, y, z);
        assert_eq!(f.breach(&at(5.0, 4.0, 0.0), &home, &l), None);
        assert_eq!(
            f.breach(&at(5.1, 4.1, 0.0), &home, &l),
            Some(Breach::Distance)
        );
        assert_eq!(
            f.breach(&at(1.0, 1.0, -10.5), &home, &l),
            Some(Breach::Altitude)
        );
        let none = FenceLimits::default();
        assert_eq!(f.breach(&at(1e6, 0.0, -1e4), &home, &none), None);
    }

    #[test]
    fn malformed_regions_are_refused() {
        let v = Vector2::new;
        let two = Region::Polygon {
            vertices: vec![v(0., 0.), v(1., 0.)],
            inclusion: true,
        };
        assert_eq!(two.checked(), Err(RegionError::TooFewVertices(2)));
        let nan = Region::Circle {
            centre: v(f64::NAN, 0.0),
            radius: 1.0,
            inclusion: true,
        };
        assert_eq!(nan.checked(), Err(RegionError::NotFinite));
        let negative = Region::Circle {
            centre: v(0.0, 0.0),
            radius: -1.0,
            inclusion: false,
        };
        assert_eq!(negative.checked(), Err(RegionError::Radius(-1.0)));
        assert!(square(1.0, true).checked().is_ok());
    }
}
