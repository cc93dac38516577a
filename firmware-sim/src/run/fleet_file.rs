//! A fleet file (`run --fleet FILE`): the vehicles of one run, each with
//! its instance, vehicle file, start and extra links. Every error names the
//! field and its line.
//!
//! ```toml
//! [[vehicle]]
//! instance = 0                  # PX4's numbering; default: the previous + 1 (the first: 0)
//! file = "tilted.toml"          # its vehicle file, relative to this file; default: the embedded one
//! start = [0.0, 6.0]            # north, east of the fleet's origin, m; default: 3 m east per vehicle
//! yaw = 90.0                    # heading at the start, deg; default 0
//! links = ["tcpin://127.0.0.1:5760"]   # beside PX4's two of its instance
//! ```

use std::path::Path;

use omni_model::file::{parse_toml, Exactly, FileError, Finite};
use omni_model::VehicleFile;
use serde::Deserialize;

use super::net::LinkUrl;

/// How far from the fleet's origin a vehicle may start, m.
const START_MAX_M: f64 = 10_000.0;
/// How far apart vehicles start by default (eastwards), m: as PX4's
/// multi-vehicle SITL spawns them.
pub const SPACING_M: f64 = 3.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Spec {
    vehicle: Vec<EntrySpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntrySpec {
    instance: Option<u32>,
    file: Option<String>,
    start: Option<Exactly<Finite, 2>>,
    yaw: Option<Finite>,
    #[serde(default)]
    links: Vec<String>,
}

/// One vehicle of a fleet file.
pub struct Entry {
    /// PX4's instance number.
    pub instance: u32,
    /// Its vehicle.
    pub vehicle: VehicleFile,
    /// North, east of the fleet's origin at the start, m.
    pub start: [f64; 2],
    /// Heading at the start, rad.
    pub yaw: f64,
    /// Its links beside PX4's two.
    pub links: Vec<LinkUrl>,
}

/// Reads a fleet file: 1 to 255 vehicles, instances 0 to 253 and each once,
/// starts within 10 km, headings within one turn, one rotor count for all.
pub fn read(path: &Path) -> Result<Vec<Entry>, FileError> {
    let src = std::fs::read_to_string(path).map_err(|source| FileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let origin = path.display().to_string();
    let spec: Spec = parse_toml(&src, &origin)?;
    let at = |field: &str, message: String| FileError::at(&origin, &src, field, message);
    if spec.vehicle.is_empty() || spec.vehicle.len() > 255 {
        let n = spec.vehicle.len();
        return Err(at(
            "vehicle",
            format!("a fleet has 1 to 255 vehicles, not {n}"),
        ));
    }
    let mut out: Vec<Entry> = Vec::new();
    for (k, e) in spec.vehicle.into_iter().enumerate() {
        let field = |name: &str| format!("vehicle[{k}].{name}");
        let taken: Vec<u32> = out.iter().map(|p| p.instance).collect();
        let instance = crate::scenario::fleet::instance_of(e.instance, &taken, "vehicle")
            .map_err(|m| at(&field("instance"), m))?;
        let vehicle = match &e.file {
            Some(f) => VehicleFile::read(&path.parent().unwrap_or(Path::new(".")).join(f))?,
            None => VehicleFile::paper_default(),
        };
        if let Some(first) = out.first() {
            let (n, m) = (vehicle.rotor_count(), first.vehicle.rotor_count());
            if n != m {
                let why = format!(
                    "{n} rotors, and vehicle[0] has {m}: a fleet's vehicles share a rotor count"
                );
                return Err(at(&field("file"), why));
            }
        }
        let start = e
            .start
            .map_or([0.0, SPACING_M * k as f64], |s| s.0.map(|v| v.0));
        if start.iter().any(|v| v.abs() > START_MAX_M) {
            return Err(at(
                &field("start"),
                format!("{start:?}: within 10 km of the fleet's origin"),
            ));
        }
        let yaw = e.yaw.map_or(0.0, |y| y.0);
        if yaw.abs() > 360.0 {
            return Err(at(
                &field("yaw"),
                format!("{yaw} deg: within one turn (-360 to 360)"),
            ));
        }
        let mut links = Vec::new();
        for (j, l) in e.links.iter().enumerate() {
            links.push(
                LinkUrl::parse(l)
                    .map_err(|u| at(&format!("vehicle[{k}].links[{j}]"), u.to_string()))?,
            );
        }
        out.push(Entry {
            instance,
            vehicle,
            start,
            yaw: yaw.to_radians(),
            links,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<Vec<Entry>, String> {
        let dir =
            std::env::temp_dir().join(format!("omni-fleet-{}-{}", std::process::id(), text.len()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fleet.toml");
        std::fs::write(&path, text).unwrap();
        let got = read(&path).map_err(|e| e.to_string());
        std::fs::remove_dir_all(&dir).unwrap();
        got
    }

    #[test]
    fn defaults_number_and_space_the_vehicles() {
        let fleet =
            read_text("[[vehicle]]\ninstance = 2\n[[vehicle]]\nyaw = 90\nstart = [5, -1]\n")
                .unwrap();
        assert_eq!(fleet.iter().map(|e| e.instance).collect::<Vec<_>>(), [2, 3]);
        assert_eq!(fleet[0].start, [0.0, 0.0]);
        assert_eq!(fleet[1].start, [5.0, -1.0]);
        assert!((fleet[1].yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(fleet[0].vehicle.rotor_count(), 8);
    }

    #[test]
    fn a_fleet_of_two_rotor_counts_is_refused() {
        let hexa = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../crates/omni-model/vehicles/tilted-hexarotor.toml"
        );
        let err = read_text(&format!("[[vehicle]]\n[[vehicle]]\nfile = \"{hexa}\"\n"))
            .err()
            .unwrap_or_default();
        assert!(
            err.contains("`vehicle[1].file`") && err.contains("6 rotors, and vehicle[0] has 8"),
            "{err}"
        );
    }

    #[test]
    fn a_bad_fleet_names_the_field_and_line() {
        for (text, field, line) in [
            (
                "[[vehicle]]\n[[vehicle]]\ninstance = 0\n",
                "vehicle[1].instance",
                3,
            ),
            ("[[vehicle]]\nstart = [1, 2, 3]\n", "vehicle[0].start", 2),
            ("[[vehicle]]\nyaw = 400\n", "vehicle[0].yaw", 2),
            (
                "[[vehicle]]\n\nlinks = [\"serial:x\"]\n",
                "vehicle[0].links[0]",
                3,
            ),
            ("[[vehicle]]\ninstance = 254\n", "vehicle[0].instance", 2),
            ("[[vehicle]]\nspeed = 2\n", "vehicle[0]", 2),
            ("vehicle = []\n", "vehicle", 1),
        ] {
            let err = read_text(text).err().unwrap_or_default();
            assert!(
                err.contains(&format!("`{field}")) && err.contains(&format!("line {line}")),
                "{text}: {err}"
            );
        }
    }
}
