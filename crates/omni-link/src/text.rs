//! Texts for the ground: STATUSTEXT, COMMAND_ACK, fixed-size MAVLink strings.

use mavlink::common::*;
use omni_control::Event;

/// A MAVLink char array from a string (cut to fit, zero-padded).
pub fn chars<const N: usize>(s: &str) -> mavlink::types::CharArray<N> {
    let mut b = [0u8; N];
    for (d, c) in b.iter_mut().zip(s.bytes()) {
        *d = c;
    }
    b.into()
}

/// Characters of one STATUSTEXT.
const CHUNK: usize = 50;

/// The id of the next text sent in chunks (0 means a text of one chunk).
static NEXT_ID: std::sync::atomic::AtomicU16 = std::sync::atomic::AtomicU16::new(1);

/// A text as STATUSTEXTs: one, or (longer than 50 bytes) MAVLink 2 chunks
/// of 50 with a common nonzero `id` and `chunk_seq` from 0, the last one
/// shorter than 50 (an empty one if need be), as receivers join them.
pub fn statustext(warning: bool, s: &str) -> Vec<MavMessage> {
    let severity = if warning {
        MavSeverity::MAV_SEVERITY_WARNING
    } else {
        MavSeverity::MAV_SEVERITY_INFO
    };
    let one = |text: &[u8], id: u16, chunk_seq: u8| {
        let mut b = [0u8; CHUNK];
        b[..text.len()].copy_from_slice(text);
        MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity,
            text: b.into(),
            id,
            chunk_seq,
        })
    };
    let bytes = s.as_bytes();
    if bytes.len() <= CHUNK {
        return vec![one(bytes, 0, 0)];
    }
    // 255 chunks at most (12,750 bytes): longer texts are cut there.
    let bytes = &bytes[..bytes.len().min(CHUNK * 255 - 1)];
    let id = match NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed) {
        0 => NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        id => id,
    };
    let mut out: Vec<MavMessage> = bytes
        .chunks(CHUNK)
        .enumerate()
        .map(|(k, c)| one(c, id, k as u8))
        .collect();
    if bytes.len().is_multiple_of(CHUNK) {
        out.push(one(&[], id, out.len() as u8));
    }
    out
}

/// STATUSTEXTs for controller events.
pub fn events(evs: &[Event]) -> Vec<MavMessage> {
    evs.iter()
        .flat_map(|e| statustext(e.warning, &e.text))
        .collect()
}

/// COMMAND_ACK of a command, to its sender (system, component), as PX4
/// addresses it.
pub fn command_ack(command: MavCmd, result: MavResult, to: (u8, u8)) -> MavMessage {
    MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
        command,
        result,
        target_system: to.0,
        target_component: to.1,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_texts_go_in_chunks_of_fifty_with_one_id() {
        let text = |m: &MavMessage| match m {
            MavMessage::STATUSTEXT(t) => (t.text.to_str().unwrap().to_string(), t.id, t.chunk_seq),
            other => panic!("{other:?}"),
        };
        let short = statustext(false, "armed");
        assert_eq!(short.len(), 1);
        assert_eq!(text(&short[0]), ("armed".into(), 0, 0));
        let MavMessage::STATUSTEXT(m) = &statustext(true, "x")[0] else {
            panic!()
        };
        assert_eq!(m.severity, MavSeverity::MAV_SEVERITY_WARNING);
        let long = "0123456789".repeat(7);
        let parts: Vec<_> = statustext(true, &long).iter().map(text).collect();
        assert_eq!(parts.len(), 2);
        let id = parts[0].1;
        assert_ne!(id, 0);
        assert_eq!(parts[0], (long[..50].into(), id, 0));
        assert_eq!(parts[1], (long[50..].into(), id, 1));
        // A multiple of 50 ends with an empty chunk, as receivers wait for
        // one shorter than 50; the next text has another id.
        let exact: Vec<_> = statustext(true, &"y".repeat(100))
            .iter()
            .map(text)
            .collect();
        assert_eq!(exact.len(), 3);
        assert_eq!(exact[2].0, "");
        assert_ne!(exact[0].1, id);
    }
}
