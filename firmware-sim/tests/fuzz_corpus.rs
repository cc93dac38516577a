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
