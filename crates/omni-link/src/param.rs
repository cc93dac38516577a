//! The parameter protocol: list (a few a tick), read by name or index, set
//! (refused sets echo the unchanged value with a STATUSTEXT). Integers are
//! encoded bytewise in the float field, as PX4 does.

use mavlink::common::*;
use omni_control::params::{ParamType, Params, SPECS};
use omni_control::FlightController;

use crate::text::{chars, statustext};

/// Parameters sent per tick of a list transfer.
const PER_TICK: usize = 5;

/// PARAM_VALUE for parameter `i` (an index of SPECS).
pub fn param_value(p: &Params, i: usize) -> MavMessage {
    let spec = &SPECS[i];
    let value = p.at(i).unwrap_or(spec.default);
    let (param_value, param_type) = match spec.ty {
        ParamType::Float => (value as f32, MavParamType::MAV_PARAM_TYPE_REAL32),
        ParamType::Int => (
            f32::from_bits(value as i32 as u32),
            MavParamType::MAV_PARAM_TYPE_INT32,
        ),
    };
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value,
        param_count: SPECS.len() as u16,
        param_index: i as u16,
        param_id: chars(spec.name),
        param_type,
    })
}

/// A parameter name from a param_id field (trailing NULs dropped).
fn name(id: &mavlink::types::CharArray<16>) -> String {
    id.to_str().unwrap_or("").trim_end_matches('\0').to_string()
}

/// A link's list transfer in progress: the next index to send.
#[derive(Debug, Clone, Copy, Default)]
pub struct ListTransfer(Option<usize>);

impl ListTransfer {
    /// PARAM_REQUEST_LIST: start (again) from the first.
    pub fn start(&mut self) {
        self.0 = Some(0);
    }

    /// The next few PARAM_VALUEs of the transfer, if one runs.
    pub fn next(&mut self, p: &Params) -> Vec<MavMessage> {
        let Some(i) = self.0 else {
            return Vec::new();
        };
        let end = (i + PER_TICK).min(SPECS.len());
        self.0 = Some(end).filter(|&n| n < SPECS.len());
        (i..end).map(|k| param_value(p, k)).collect()
    }
}

/// PARAM_REQUEST_READ: by index (>= 0) or by name; nothing if unknown.
pub fn read(m: &PARAM_REQUEST_READ_DATA, p: &Params) -> Vec<MavMessage> {
    let index = if m.param_index >= 0 {
        Some(m.param_index as usize).filter(|&i| i < SPECS.len())
    } else {
        Params::index(&name(&m.param_id))
    };
    match index {
        Some(i) => vec![param_value(p, i)],
        // PX4 sends nothing; the PARAM_ERROR of the newer parameter
        // protocol is not in this dialect: a text says why.
        None if m.param_index >= 0 => statustext(
            true,
            &format!("no parameter {}: 0 to {}", m.param_index, SPECS.len() - 1),
        ),
        None => statustext(true, &format!("no parameter {}", name(&m.param_id))),
    }
}

/// PARAM_SET: the stored value echoed, changed or (refused) unchanged.
pub fn set<const N: usize>(m: &PARAM_SET_DATA, fc: &mut FlightController<N>) -> Vec<MavMessage> {
    let name = name(&m.param_id);
    let Some(i) = Params::index(&name) else {
        return statustext(true, &format!("no parameter {name}"));
    };
    let value = match SPECS[i].ty {
        ParamType::Int => f64::from(m.param_value.to_bits() as i32),
        ParamType::Float => f64::from(m.param_value),
    };
    let mut out = Vec::new();
    if let Err(e) = fc.set_param(&name, value) {
        out.extend(statustext(true, &format!("parameter refused: {e}")));
    }
    out.push(param_value(fc.params(), i));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use omni_control::params::{GF_ACTION, POS_KP};
    use omni_model::Vehicle;

    fn value(m: &MavMessage) -> &PARAM_VALUE_DATA {
        match m {
            MavMessage::PARAM_VALUE(v) => v,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_list_sends_every_parameter_once_in_order() {
        let (p, mut list) = (Params::default(), ListTransfer::default());
        assert!(list.next(&p).is_empty());
        list.start();
        let mut seen = Vec::new();
        for _ in 0..100 {
            seen.extend(list.next(&p).iter().map(|m| value(m).param_index));
        }
        assert_eq!(seen, (0..SPECS.len() as u16).collect::<Vec<_>>());
    }

    #[test]
    fn integers_are_bytewise_and_sets_echo_the_stored_value() {
        let mut fc = FlightController::new(&Vehicle::paper_default(), Params::default());
        let v = param_value(fc.params(), GF_ACTION.index());
        assert_eq!(value(&v).param_type, MavParamType::MAV_PARAM_TYPE_INT32);
        assert_eq!(value(&v).param_value.to_bits(), 1, "PX4's default: warn");
        let set_kp = |x: f32| PARAM_SET_DATA {
            param_value: x,
            target_system: 1,
            target_component: 1,
            param_id: chars("POS_KP"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        };
        let out = set(&set_kp(50.0), &mut fc);
        assert_eq!((out.len(), value(&out[0]).param_value), (1, 50.0));
        let out = set(&set_kp(f32::NAN), &mut fc);
        assert!(matches!(out[0], MavMessage::STATUSTEXT(_)));
        assert_eq!(value(out.last().unwrap()).param_value, 50.0, "unchanged");
        assert_eq!(fc.params().get(POS_KP), 50.0);
        let by_name = PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: 1,
            target_component: 1,
            param_id: chars("POS_KP"),
        };
        assert_eq!(
            value(&read(&by_name, fc.params())[0]).param_index,
            POS_KP.index() as u16
        );
        let past = PARAM_REQUEST_READ_DATA {
            param_index: 999,
            ..by_name
        };
        let MavMessage::STATUSTEXT(t) = &read(&past, fc.params())[0] else {
            panic!("no PARAM_VALUE for an index out of range, but a text")
        };
        assert!(t
            .text
            .to_str()
            .unwrap()
            .starts_with("no parameter 999: 0 to"));
    }
}
