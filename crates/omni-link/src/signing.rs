//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>):
//! a 48-bit SHA-256 signature over key, frame and a 48-bit timestamp in 10 us
//! units since 2015-01-01 GMT. Pure: the caller gives the current time.
//!
//! Incoming: a signed frame is authentic when its signature matches and its
//! timestamp is newer than the last one accepted from the same stream (link
//! id, system, component); a stream not seen before may not start more than
//! a minute behind the clock given (the wall clock, or a recording's).
//! Everything else is not authentic.

use std::collections::HashMap;

use mavlink::MAVLinkV2MessageRaw;

/// The incompatibility flag of a signed MAVLink 2 frame.
const IFLAG_SIGNED: u8 = 0x01;
/// How far behind our clock a new stream may start, in 10 us units (1 min).
const NEW_STREAM_SLACK: u64 = 60 * 100_000;
/// 2015-01-01T00:00:00Z in Unix seconds.
const EPOCH_2015: u64 = 1_420_070_400;

/// A signing key could not be read.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The key file could not be read.
    #[error("cannot read the signing key {path}: {why}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        why: String,
    },
    /// The file is not 64 hex digits.
    #[error("signing key {path}: expected 64 hexadecimal digits (a 32-byte key) on line 1, {why}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
}

/// A 32-byte secret key from text: 64 hex digits, surrounding whitespace ignored.
pub fn parse_key(text: &str, path: &str) -> Result<[u8; 32], KeyError> {
    let hex = text.trim();
    let bad = |why: String| KeyError::Format {
        path: path.to_string(),
        why,
    };
    if hex.len() != 64 {
        return Err(bad(format!("found {} characters", hex.len())));
    }
    let mut key = [0u8; 32];
    for (i, byte) in key.iter_mut().enumerate() {
        let pair = hex
            .get(2 * i..2 * i + 2)
            .ok_or_else(|| bad("not ASCII".into()))?;
        *byte = u8::from_str_radix(pair, 16)
            .map_err(|_| bad(format!("{pair:?} at column {} is not hex", 2 * i + 1)))?;
    }
    Ok(key)
}

/// Reads a key file (see [`parse_key`]).
pub fn read_key(path: &std::path::Path) -> Result<[u8; 32], KeyError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| KeyError::Io {
        path: shown.clone(),
        why: e.to_string(),
    })?;
    parse_key(&text, &shown)
}

/// A signing timestamp (10 us units since 2015-01-01 GMT) from Unix time in us.
pub fn timestamp(unix_us: u64) -> u64 {
    unix_us.saturating_sub(EPOCH_2015 * 1_000_000) / 10
}

/// What a received frame is, as to signing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Signed with our key and fresh.
    Authentic,
    /// Not signed at all.
    Unsigned,
    /// Signed, but the signature does not match our key.
    BadSignature,
    /// Signed with our key but not newer than its stream's last frame, or a
    /// new stream starting more than a minute in the past: a replay.
    Replay,
}

/// Signing state of the vehicle: key, our link id, the streams seen.
#[derive(Debug, Clone)]
pub struct Signer {
    key: [u8; 32],
    link_id: u8,
    /// Our sending clock: the newest of the wall clock and any timestamp
    /// accepted or sent, plus one per frame sent.
    now: u64,
    streams: HashMap<(u8, u8, u8), u64>,
}

impl Signer {
    /// A signer with a secret key; our outgoing frames carry `link_id`.
    pub fn new(key: [u8; 32], link_id: u8) -> Signer {
        Signer {
            key,
            link_id,
            now: 0,
            streams: HashMap::new(),
        }
    }

    /// Judges a received frame at `now` (signing timestamp units: the wall
    /// clock when it arrived); an authentic frame advances its stream.
    pub fn verify(&mut self, raw: &MAVLinkV2MessageRaw, now: u64) -> Verdict {
        if raw.incompatibility_flags() & IFLAG_SIGNED == 0 {
            return Verdict::Unsigned;
        }
        let mut sig = [0u8; 6];
        raw.calculate_signature(&self.key, &mut sig);
        if sig != raw.signature_value() {
            return Verdict::BadSignature;
        }
        let ts = raw.signature_timestamp();
        let stream = (raw.signature_link_id(), raw.system_id(), raw.component_id());
        let fresh = match self.streams.get(&stream) {
            Some(&last) => ts > last,
            // Against the given clock only: what we sent (one tick per
            // frame) must not push it ahead, nor may a key holder's far
            // future timestamp lock new streams out.
            None => ts + NEW_STREAM_SLACK >= now,
        };
        if !fresh {
            return Verdict::Replay;
        }
        self.streams.insert(stream, ts);
        self.now = self.now.max(ts);
        Verdict::Authentic
    }

    /// Signs a frame serialised with the signed flag set
    /// (`serialize_message_for_signing`), at `now` or later.
    pub fn sign(&mut self, raw: &mut MAVLinkV2MessageRaw, now: u64) {
        self.now = self.now.max(now);
        let ts = self.now.to_le_bytes();
        raw.signature_timestamp_bytes_mut()
            .copy_from_slice(&ts[..6]);
        *raw.signature_link_id_mut() = self.link_id;
        let mut sig = [0u8; 6];
        raw.calculate_signature(&self.key, &mut sig);
        raw.signature_value_mut().copy_from_slice(&sig);
        // Timestamps of one stream strictly increase.
        self.now += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::common::{MavMessage, HEARTBEAT_DATA};
    use mavlink::MavHeader;

    fn frame(signed_by: Option<(&mut Signer, u64)>) -> MAVLinkV2MessageRaw {
        let mut raw = MAVLinkV2MessageRaw::new();
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        match signed_by {
            Some((s, now)) => {
                raw.serialize_message_for_signing(header, &msg);
                s.sign(&mut raw, now);
            }
            None => raw.serialize_message(header, &msg),
        }
        raw
    }

    #[test]
    fn keys_parse_from_hex_and_bad_ones_are_named() {
        let hex = "00ff".repeat(16);
        let k = parse_key(&format!("{hex}\n"), "k").expect("valid");
        assert_eq!((k[0], k[1], k[31]), (0, 255, 255));
        assert!(parse_key("abc", "k")
            .unwrap_err()
            .to_string()
            .contains("found 3"));
        let bad = format!("zz{}", &hex[2..]);
        assert!(parse_key(&bad, "k")
            .unwrap_err()
            .to_string()
            .contains("column 1"));
    }

    #[test]
    fn authentic_unsigned_forged_and_replayed_frames_are_told_apart() {
        let now = timestamp(1_765_000_000_000_000);
        let mut client = Signer::new([7; 32], 3);
        let mut vehicle = Signer::new([7; 32], 0);
        let mut stranger = Signer::new([8; 32], 3);
        let good = frame(Some((&mut client, now)));
        assert_eq!(vehicle.verify(&good, now), Verdict::Authentic);
        assert_eq!(
            vehicle.verify(&good, now),
            Verdict::Replay,
            "same frame again"
        );
        let newer = frame(Some((&mut client, now)));
        assert_eq!(vehicle.verify(&newer, now), Verdict::Authentic);
        assert_eq!(vehicle.verify(&frame(None), now), Verdict::Unsigned);
        let forged = frame(Some((&mut stranger, now)));
        assert_eq!(vehicle.verify(&forged, now), Verdict::BadSignature);
        // A tampered frame (here its link id) breaks the signature.
        let mut tampered = frame(Some((&mut client, now)));
        *tampered.signature_link_id_mut() ^= 1;
        assert_eq!(vehicle.verify(&tampered, now), Verdict::BadSignature);
        // A new stream two minutes in the past is a replay; one second is not.
        let mut old = Signer::new([7; 32], 9);
        let stale = frame(Some((&mut old, now - 120 * 100_000)));
        assert_eq!(vehicle.verify(&stale, now), Verdict::Replay);
        let mut late = Signer::new([7; 32], 10);
        let recent = frame(Some((&mut late, now - 100_000)));
        assert_eq!(vehicle.verify(&recent, now), Verdict::Authentic);
    }
}
