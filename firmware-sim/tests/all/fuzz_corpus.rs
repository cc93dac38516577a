//! Replays the fuzzer's seeds and minimised corpus (`fuzz/`) through the
//! same harness the fuzz target uses, on the stable toolchain: each input
//! once into a fresh SITL, then all of them in order into one (state
//! carries over, as in the fuzzer). No panic, no broken invariant.

use std::path::Path;

use firmware_sim::harness::{frames, Harness};

fn inputs() -> Vec<(String, Vec<u8>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let mut out = Vec::new();
    for dir in ["seeds", "corpus/ingest"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        for e in entries.flatten() {
            if let Ok(bytes) = std::fs::read(e.path()) {
                out.push((e.path().display().to_string(), bytes));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_fuzz_corpus_breaks_nothing() {
    let all = inputs();
    assert!(all.len() >= 36, "seeds and corpus present: {}", all.len());
    let mut shared = Harness::new();
    for (name, data) in &all {
        Harness::new()
            .feed(data)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        shared
            .feed(data)
            .unwrap_or_else(|e| panic!("{name} (in sequence): {e}"));
    }
}

/// A fuzzed mission item: command, frame, params 1-4, x, y, z.
fn item(command: u16, frame: u8, p: [f32; 4], xyz: (i32, i32, f32)) -> Vec<u8> {
    let mut b = command.to_le_bytes().to_vec();
    b.push(frame);
    for v in p {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&xyz.0.to_le_bytes());
    b.extend_from_slice(&xyz.1.to_le_bytes());
    b.extend_from_slice(&xyz.2.to_le_bytes());
    assert_eq!(b.len(), firmware_sim::harness::ITEM_BYTES);
    b
}

#[test]
fn a_mission_that_loops_for_ever_keeps_its_memory_bounded() {
    // Take off to 2 m, a waypoint there, DO_JUMP back to it 65535 times:
    // each loop is reached every few ticks, the reached list stays bounded.
    let mut data = vec![16u8];
    data.extend(item(22, 6, [0.0; 4], (0, 0, 2.0)));
    data.extend(item(16, 1, [0.0, 5.0, 0.0, f32::NAN], (0, 0, -2.25)));
    data.extend(item(177, 2, [1.0, 65535.0, 0.0, 0.0], (0, 0, 0.0)));
    let mut h = Harness::new();
    for _ in 0..3 {
        h.feed(&data).unwrap_or_else(|e| panic!("{e}"));
    }
    let p = h.controller().mission_progress();
    assert!(p.reached_count > 200, "the loop ran: {}", p.reached_count);
    assert!(p.reached.len() <= omni_control::topics::MissionProgress::KEPT);
}

#[test]
fn structured_inputs_become_frames_with_valid_crcs() {
    // HEARTBEAT (id 0), 9 bytes of payload: one valid frame that parses.
    let spec = [0u8, 0, 9, 0, 0, 0, 0, 6, 8, 0, 0, 4];
    let bytes = frames(&spec, None);
    assert_eq!(bytes.len(), 10 + 9 + 2);
    let mut r = mavlink::peek_reader::PeekReader::new(&bytes[..]);
    let raw = mavlink::read_v2_raw_message::<mavlink::common::MavMessage, _>(&mut r)
        .expect("valid frame");
    assert_eq!(raw.message_id(), 0);
    // A length longer than what follows is cut to what is there.
    assert_eq!(frames(&[0, 0, 200, 1, 2], None).len(), 10 + 2 + 2);
    // Signed with the harness key: a signer with it finds them authentic.
    let signed = frames(&spec, Some(1_000_000));
    assert_eq!(signed.len(), 10 + 9 + 2 + 13);
    let mut r = mavlink::peek_reader::PeekReader::new(&signed[..]);
    let raw = mavlink::read_v2_raw_message::<mavlink::common::MavMessage, _>(&mut r)
        .expect("valid signed frame");
    let mut s = omni_link::signing::Signer::new(firmware_sim::harness::KEY, 0);
    assert_eq!(
        s.verify(&raw, 1_000_000),
        omni_link::signing::Verdict::Authentic
    );
}
