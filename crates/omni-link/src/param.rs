//! The parameter protocol: list (a few a tick, PX4's `_HASH_CHECK` first),
//! read by name or index, set (refused sets echo the unchanged value with a
//! STATUSTEXT). Integers are encoded bytewise in the float field, as PX4
//! does.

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

/// The name of PX4's parameter-set hash, `_HASH_CHECK`.
pub const HASH_CHECK: &str = "_HASH_CHECK";

/// One step of the CRC-32 PX4 and QGroundControl hash parameters with:
/// the reflected 0xEDB88320 table, no initial or final inversion.
pub(crate) fn crc32_part(mut crc: u32, bytes: &[u8]) -> u32 {
    for &b in bytes {
        let mut c = (crc ^ u32::from(b)) & 0xff;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        crc = c ^ (crc >> 8);
    }
    crc
}

/// PX4's `_HASH_CHECK` of a parameter set: the CRC over every parameter
/// in byte order of the names, each its name (no NUL) then the 4 bytes of
/// its value as PARAM_VALUE carries it. QGroundControl computes the same
/// over its cache and, when they match, takes the cache and stops the list.
pub fn hash_check(p: &Params) -> u32 {
    let mut order: Vec<usize> = (0..SPECS.len()).collect();
    order.sort_by_key(|&i| SPECS[i].name.as_bytes());
    order.iter().fold(0, |crc, &i| {
        let MavMessage::PARAM_VALUE(v) = param_value(p, i) else {
            return crc;
        };
        let crc = crc32_part(crc, SPECS[i].name.as_bytes());
        crc32_part(crc, &v.param_value.to_bits().to_le_bytes())
    })
}

/// The PARAM_VALUE of `_HASH_CHECK`, as PX4 sends it: UINT32, index -1.
pub fn hash_value(p: &Params) -> MavMessage {
    MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
        param_value: f32::from_bits(hash_check(p)),
        param_count: SPECS.len() as u16,
        param_index: u16::MAX,
        param_id: chars(HASH_CHECK),
        param_type: MavParamType::MAV_PARAM_TYPE_UINT32,
    })
}

/// Whether a PARAM_SET is of `_HASH_CHECK`: a ground station that found
/// its cache good, so the list transfer stops (PX4).
pub fn is_hash_set(m: &PARAM_SET_DATA) -> bool {
    name(&m.param_id) == HASH_CHECK
}

/// A link's list transfer: whether the hash is due first, and the next
/// index to send.
#[derive(Debug, Clone, Copy, Default)]
pub struct ListTransfer {
    hash: bool,
    next: Option<usize>,
}

impl ListTransfer {
    /// PARAM_REQUEST_LIST: from the first; as PX4, `_HASH_CHECK` before it
    /// unless a transfer was running (a restart skips the hash).
    pub fn start(&mut self) {
        self.hash = self.next.is_none();
        self.next = Some(0);
    }

    /// PARAM_SET of `_HASH_CHECK`: the ground station has them all.
    pub fn stop(&mut self) {
        *self = ListTransfer::default();
    }

    /// The next few PARAM_VALUEs of the transfer, if one runs.
    pub fn next(&mut self, p: &Params) -> Vec<MavMessage> {
        let Some(i) = self.next else {
            return Vec::new();
        };
        let end = (i + PER_TICK).min(SPECS.len());
        self.next = Some(end).filter(|&n| n < SPECS.len());
        let hash = std::mem::take(&mut self.hash).then(|| hash_value(p));
        hash.into_iter()
            .chain((i..end).map(|k| param_value(p, k)))
            .collect()
    }
}

/// PARAM_REQUEST_READ: by index (>= 0) or by name; nothing if unknown.
pub fn read(m: &PARAM_REQUEST_READ_DATA, p: &Params) -> Vec<MavMessage> {
    if m.param_index < 0 && name(&m.param_id) == HASH_CHECK {
        return vec![hash_value(p)];
    }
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
    fn a_list_sends_the_hash_then_every_parameter_once_in_order() {
        let (p, mut list) = (Params::default(), ListTransfer::default());
        assert!(list.next(&p).is_empty());
        list.start();
        let mut seen = Vec::new();
        for _ in 0..100 {
            seen.extend(list.next(&p).iter().map(|m| value(m).param_index));
        }
        let mut want = vec![u16::MAX];
        want.extend(0..SPECS.len() as u16);
        assert_eq!(seen, want);
        // A restart mid-transfer skips the hash; a hash set stops it.
        list.start();
        list.next(&p);
        list.start();
        assert_eq!(value(&list.next(&p)[0]).param_index, 0);
        list.stop();
        assert!(list.next(&p).is_empty());
    }

    #[test]
    fn the_hash_is_px4s_crc_over_names_and_value_bytes() {
        // Check values computed independently (Python, zlib): the CRC of
        // "123456789" without inversions, and a four-parameter set of
        // PX4's in name order (BAT1_N_CELLS before BAT_LOW_THR: '1' < '_').
        assert_eq!(crc32_part(0, b"123456789"), 0x2DFD_2D88);
        let set: [(&str, [u8; 4]); 4] = [
            ("BAT1_N_CELLS", 4i32.to_le_bytes()),
            ("BAT_LOW_THR", 0.15f32.to_le_bytes()),
            ("MPC_XY_CRUISE", 5.0f32.to_le_bytes()),
            ("SYS_AUTOSTART", 10040i32.to_le_bytes()),
        ];
        let crc = set
            .iter()
            .fold(0, |c, (n, v)| crc32_part(crc32_part(c, n.as_bytes()), v));
        assert_eq!(crc, 0x0ACD_9D24);
        // A change of any parameter changes the hash.
        let mut p = Params::default();
        let before = hash_check(&p);
        p.set(POS_KP, 50.0).unwrap();
        assert_ne!(hash_check(&p), before);
        let MavMessage::PARAM_VALUE(v) = hash_value(&p) else {
            panic!()
        };
        assert_eq!(v.param_value.to_bits(), hash_check(&p));
        assert_eq!(v.param_type, MavParamType::MAV_PARAM_TYPE_UINT32);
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
