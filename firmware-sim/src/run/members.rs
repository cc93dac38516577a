//! The vehicles of a run, from the command line: `--count N` copies of
//! one vehicle, or the entries of a fleet file (`--fleet FILE`); each with
//! its instance, links and start.

use nalgebra::UnitQuaternion;

use super::fleet_file::{Entry, SPACING_M};
use super::net::url;
use super::Member;
use crate::scenario::Scenario;

/// `count` vehicles flying `flown`, instances `first` on (None: one vehicle
/// keeping MAV_SYS_ID's id), 3 m apart eastwards; links: PX4's two of each
/// (if `defaults`), then each `--link` of `given` that is its own.
pub fn of_count<const N: usize>(
    flown: &Scenario<N>,
    first: Option<u32>,
    count: u32,
    defaults: bool,
    given: &[String],
) -> anyhow::Result<Vec<Member<N>>> {
    if count == 0 {
        anyhow::bail!("--count must be at least 1");
    }
    let start = first.unwrap_or(0);
    let instances: Vec<u32> = (0..count).map(|k| start.saturating_add(k)).collect();
    let links =
        url::fleet_links(&instances, defaults, given).map_err(|e| anyhow::anyhow!("--link {e}"))?;
    let named = count > 1 || first.is_some();
    Ok(links
        .into_iter()
        .zip(instances)
        .zip(0u32..)
        .map(|((links, i), k)| Member {
            scenario: flown.clone(),
            instance: named.then_some(i),
            links,
            start: [0.0, SPACING_M * f64::from(k)],
        })
        .collect())
}

/// The vehicles of a fleet file, each resting at its start with its
/// heading; links: PX4's two of each (if `defaults`), the file's, then each
/// `--link` of `given` that is its own.
pub fn of_fleet<const N: usize>(
    entries: &[Entry],
    defaults: bool,
    given: &[String],
) -> anyhow::Result<Vec<Member<N>>> {
    let instances: Vec<u32> = entries.iter().map(|e| e.instance).collect();
    let extra =
        url::fleet_links(&instances, false, given).map_err(|e| anyhow::anyhow!("--link {e}"))?;
    let own =
        url::fleet_links(&instances, defaults, &[]).map_err(|e| anyhow::anyhow!("--fleet {e}"))?;
    let mut out = Vec::new();
    for ((e, mut links), extra) in entries.iter().zip(own).zip(extra) {
        let vehicle = e.vehicle.vehicle::<N>()?;
        let mut scenario = Scenario::idle(vehicle, Default::default(), u64::MAX);
        scenario.initial.attitude = UnitQuaternion::from_euler_angles(0.0, 0.0, e.yaw);
        links.extend(e.links.iter().copied());
        links.extend(extra);
        out.push(Member {
            scenario,
            instance: Some(e.instance),
            links,
            start: e.start,
        });
    }
    Ok(out)
}

/// The vehicles of a scenario's fleet, each flying it from its own start
/// in the scenario's one frame (their local origins are the scenario's:
/// no start moves them); links as [`of_count`]'s.
pub fn of_scenario<const N: usize>(
    flown: &Scenario<N>,
    defaults: bool,
    given: &[String],
) -> anyhow::Result<Vec<Member<N>>> {
    let seats = flown.fleet_scenarios();
    let instances: Vec<u32> = seats.iter().map(|(i, _)| *i).collect();
    let links =
        url::fleet_links(&instances, defaults, given).map_err(|e| anyhow::anyhow!("--link {e}"))?;
    Ok(seats
        .into_iter()
        .zip(links)
        .map(|((i, scenario), links)| Member {
            scenario,
            instance: Some(i),
            links,
            start: [0.0; 2],
        })
        .collect())
}
