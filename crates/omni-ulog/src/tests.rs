use super::*;
use crate::px4::{EscStatus, VehicleAttitude};

/// The messages of a file after its header: (type, payload).
fn messages(file: &[u8]) -> Vec<(u8, Vec<u8>)> {
    assert_eq!(&file[..7], &MAGIC);
    assert_eq!(file[7], VERSION);
    let mut at = 16;
    let mut out = Vec::new();
    while at + 3 <= file.len() {
        let len = usize::from(u16::from_le_bytes([file[at], file[at + 1]]));
        out.push((file[at + 2], file[at + 3..at + 3 + len].to_vec()));
        at += 3 + len;
    }
    assert_eq!(at, file.len(), "no message cut");
    out
}

/// The size in bytes of a format's fields, from the definitions alone.
fn size_of(format: &str, formats: &[String]) -> usize {
    let (_, fields) = format.split_once(':').unwrap();
    fields
        .split(';')
        .filter(|f| !f.is_empty())
        .map(|f| {
            let ty = f.split(' ').next().unwrap();
            let (base, count) = match ty.split_once('[') {
                Some((b, n)) => (b, n.trim_end_matches(']').parse::<usize>().unwrap()),
                None => (ty, 1),
            };
            let one = match base {
                "uint8_t" | "int8_t" | "bool" | "char" => 1,
                "uint16_t" | "int16_t" => 2,
                "uint32_t" | "int32_t" | "float" => 4,
                "uint64_t" | "int64_t" | "double" => 8,
                nested => {
                    let def = formats
                        .iter()
                        .find(|d| d.starts_with(&format!("{nested}:")))
                        .unwrap_or_else(|| panic!("{nested} defined"));
                    size_of(def, formats)
                }
            };
            one * count
        })
        .sum()
}

#[test]
fn a_file_is_header_flags_definitions_then_data_and_every_sample_fits_its_format() {
    let mut w = Writer::new(Vec::new(), 7).unwrap();
    w.info_str("sys_name", "omni-sitl").unwrap();
    w.define::<VehicleAttitude>().unwrap();
    w.define_as::<VehicleAttitude>("vehicle_attitude_groundtruth")
        .unwrap();
    w.define::<EscStatus>().unwrap();
    w.param("MPC_XY_VEL_MAX", Value::Float(12.0)).unwrap();
    let att = w.subscribe::<VehicleAttitude>(0).unwrap();
    let truth = w
        .subscribe_as::<VehicleAttitude>("vehicle_attitude_groundtruth", 0)
        .unwrap();
    let esc = w.subscribe::<EscStatus>(0).unwrap();
    assert!(matches!(
        w.define::<EscStatus>(),
        Err(UlogError::DefinitionsClosed(_))
    ));
    let q = VehicleAttitude {
        timestamp: 1000,
        q: [1.0, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    w.write(&att, &q).unwrap();
    w.write(&truth, &q).unwrap();
    w.write(&esc, &EscStatus::default()).unwrap();
    w.log(Level::Warning, 1000, "rotor 3 failed").unwrap();
    w.sync().unwrap();
    w.dropout(12).unwrap();
    let file = w.into_inner();
    assert_eq!(u64::from_le_bytes(file[8..16].try_into().unwrap()), 7);
    let msgs = messages(&file);
    let kinds: String = msgs.iter().map(|(k, _)| char::from(*k)).collect();
    assert_eq!(kinds, "BIFFFFPAAADDDLSO");
    assert_eq!(msgs[0].1.len(), 40);
    let formats: Vec<String> = msgs
        .iter()
        .filter(|(k, _)| *k == b'F')
        .map(|(_, p)| String::from_utf8(p.clone()).unwrap())
        .collect();
    assert_eq!(
        formats[0],
        "vehicle_attitude:uint64_t timestamp;uint64_t timestamp_sample;float[4] q;\
         float[4] delta_q_reset;uint8_t quat_reset_counter;"
    );
    assert!(formats[1].starts_with("vehicle_attitude_groundtruth:uint64_t timestamp;"));
    assert!(
        formats[2].starts_with("esc_report:"),
        "nested first: {}",
        formats[2]
    );
    assert!(
        formats[3].ends_with(";esc_report[8] esc;"),
        "{}",
        formats[3]
    );
    // Each data message's payload is its id and exactly its format's size.
    let subs: Vec<String> = msgs
        .iter()
        .filter(|(k, _)| *k == b'A')
        .map(|(_, p)| String::from_utf8(p[3..].to_vec()).unwrap())
        .collect();
    for (_, p) in msgs.iter().filter(|(k, _)| *k == b'D') {
        let id = usize::from(u16::from_le_bytes([p[0], p[1]]));
        let def = formats
            .iter()
            .find(|f| f.starts_with(&format!("{}:", subs[id])))
            .unwrap();
        assert_eq!(p.len() - 2, size_of(def, &formats), "{def}");
    }
    // q's first element, after the two timestamps, is 1.0 little endian.
    let d = &msgs[10].1;
    assert_eq!(&d[2..10], &1000u64.to_le_bytes());
    assert_eq!(&d[18..22], &1.0f32.to_le_bytes());
    let (_, p) = &msgs[6];
    assert_eq!(p[0] as usize, "float MPC_XY_VEL_MAX".len());
    assert_eq!(&p[p.len() - 4..], &12.0f32.to_le_bytes());
    assert_eq!(&msgs[13].1[..9], &[b'4', 232, 3, 0, 0, 0, 0, 0, 0]);
}

#[test]
fn a_subscription_needs_its_format_and_a_long_string_is_cut_to_one_message() {
    let mut w = Writer::new(Vec::new(), 0).unwrap();
    assert!(matches!(
        w.subscribe::<VehicleAttitude>(0),
        Err(UlogError::Undefined(_))
    ));
    let long = "é".repeat(40_000);
    w.log(Level::Info, 0, &long).unwrap();
    let msgs = messages(&w.into_inner());
    let text = &msgs[1].1[9..];
    assert!(text.len() <= 65535 - 9);
    assert!(
        std::str::from_utf8(text).is_ok(),
        "cut at a character boundary"
    );
}
