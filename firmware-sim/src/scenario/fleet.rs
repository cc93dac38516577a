//! A scenario's fleet (`[[fleet]]`): the same stages and events flown by
//! several vehicles, each from its own start beside the scenario's initial
//! position, in the scenario's one frame (setpoints are where they say for
//! every vehicle); each is an instance, which names its CSV.

use nalgebra::Vector3;
use omni_model::file::{Exactly, FileError, Finite};
use omni_model::Frame;
use serde::Deserialize;

/// A fleet entry as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSeat {
    instance: Option<u32>,
    start: Option<Exactly<Finite, 2>>,
}

/// One vehicle of a scenario's fleet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seat {
    /// PX4's instance number (names its CSV; its system id is this + 1).
    pub instance: u32,
    /// Its start's offset from the scenario's initial position, NED, m.
    pub offset: Vector3<f64>,
}

/// A fleet entry's instance: `given`, or the previous one's + 1 (the
/// first: 0); refused out of PX4's range (0 to 253) or when `taken`
/// already holds it (`list` names the entries in the message).
pub fn instance_of(given: Option<u32>, taken: &[u32], list: &str) -> Result<u32, String> {
    let instance = given.unwrap_or(taken.last().map_or(0, |p| p + 1));
    if instance > 253 {
        return Err(format!("{instance}: PX4's instances are 0 to 253"));
    }
    match taken.iter().position(|p| *p == instance) {
        Some(j) => Err(format!("{instance} is {list}[{j}]'s too")),
        None => Ok(instance),
    }
}

/// The fleet, checked: instances 0 to 253 and each once (default: the
/// previous one's + 1, the first 0), starts (x, y in the scenario's frame)
/// within 10 km; `err` locates a field's error.
pub(super) fn seats(
    raw: &[RawSeat],
    frame: Frame,
    err: impl Fn(&str, String) -> FileError,
) -> Result<Vec<Seat>, FileError> {
    let mut out: Vec<Seat> = Vec::new();
    for (k, r) in raw.iter().enumerate() {
        let field = |f: &str| format!("fleet[{k}].{f}");
        let taken: Vec<u32> = out.iter().map(|p| p.instance).collect();
        let instance =
            instance_of(r.instance, &taken, "fleet").map_err(|m| err(&field("instance"), m))?;
        let [x, y] = r.start.as_ref().map_or([0.0; 2], |s| s.0.map(|v| v.0));
        if x.hypot(y) > 1e4 {
            return Err(err(&field("start"), format!("[{x}, {y}]: within 10 km")));
        }
        out.push(Seat {
            instance,
            offset: frame.map(Vector3::new(x, y, 0.0)),
        });
    }
    Ok(out)
}
