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
        let instance = r
            .instance
            .unwrap_or(out.last().map_or(0, |p| p.instance + 1));
        let field = |f: &str| format!("fleet[{k}].{f}");
        if instance > 253 {
            return Err(err(
                &field("instance"),
                format!("{instance}: PX4's instances are 0 to 253"),
            ));
        }
        if let Some(j) = out.iter().position(|p| p.instance == instance) {
            return Err(err(
                &field("instance"),
                format!("{instance} is fleet[{j}]'s too"),
            ));
        }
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
