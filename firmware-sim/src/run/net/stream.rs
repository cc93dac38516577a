//! MAVLink 2 frames cut from a byte stream (a TCP connection): a frame
//! may arrive in pieces, several in one read, or after junk. Each frame is
//! checked (its CRC, for a message id we know) before it is handed on; a
//! false start byte is skipped and the search resumes one byte later.

use mavlink::common::MavMessage;
use mavlink::peek_reader::PeekReader;

/// MAVLink 2's start byte.
const STX: u8 = 0xFD;
/// Header (start byte to message id) and checksum.
const OVERHEAD: usize = 12;
/// The signature's length, when the frame's incompatibility flag 1 is set.
const SIGNATURE: usize = 13;

/// The frames of one connection's stream, as they complete.
#[derive(Debug, Default)]
pub struct Framer {
    buf: Vec<u8>,
    /// Start of what is not yet cut.
    at: usize,
    /// Bytes skipped: junk, MAVLink 1 frames, frames with a bad CRC.
    skipped: u64,
}

impl Framer {
    /// More bytes of the stream.
    pub fn push(&mut self, bytes: &[u8]) {
        if self.at > 0 && self.at * 2 >= self.buf.len() {
            self.buf.drain(..self.at);
            self.at = 0;
        }
        self.buf.extend_from_slice(bytes);
    }

    /// The next whole, valid frame, if one is complete.
    pub fn next_frame(&mut self) -> Option<Vec<u8>> {
        loop {
            let rest = &self.buf[self.at..];
            let Some(start) = rest.iter().position(|b| *b == STX) else {
                self.skipped += rest.len() as u64;
                self.at = self.buf.len();
                return None;
            };
            self.skipped += start as u64;
            self.at += start;
            let rest = &self.buf[self.at..];
            let (&len, &flags) = (rest.get(1)?, rest.get(2)?);
            let signed = if flags & 1 != 0 { SIGNATURE } else { 0 };
            let candidate = rest.get(..OVERHEAD + usize::from(len) + signed)?;
            if valid(candidate) {
                let frame = candidate.to_vec();
                self.at += frame.len();
                return Some(frame);
            }
            self.skipped += 1;
            self.at += 1;
        }
    }

    /// Bytes skipped so far.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

/// Whether `candidate` is one MAVLink 2 frame of a known message with a good CRC.
fn valid(candidate: &[u8]) -> bool {
    let mut reader = PeekReader::new(candidate);
    mavlink::read_v2_raw_message::<MavMessage, _>(&mut reader)
        .is_ok_and(|raw| raw.raw_bytes().len() == candidate.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::common::{HEARTBEAT_DATA, PARAM_REQUEST_LIST_DATA};
    use mavlink::{MAVLinkV2MessageRaw, MavHeader};

    fn frame(msg: &MavMessage, sequence: u8) -> Vec<u8> {
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence,
        };
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.serialize_message(header, msg);
        raw.raw_bytes().to_vec()
    }

    fn cut(chunks: &[&[u8]]) -> (Vec<Vec<u8>>, u64) {
        let mut f = Framer::default();
        let mut out = Vec::new();
        for c in chunks {
            f.push(c);
            while let Some(fr) = f.next_frame() {
                out.push(fr);
            }
        }
        (out, f.skipped())
    }

    fn stream() -> (Vec<Vec<u8>>, Vec<u8>) {
        let frames: Vec<Vec<u8>> = (0..5)
            .map(|k| {
                let m = if k % 2 == 0 {
                    MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
                } else {
                    MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA::default())
                };
                frame(&m, k)
            })
            .collect();
        (frames.clone(), frames.concat())
    }

    #[test]
    fn frames_split_at_every_byte_come_out_whole_and_in_order() {
        let (frames, bytes) = stream();
        for split in 0..=bytes.len() {
            let (out, skipped) = cut(&[&bytes[..split], &bytes[split..]]);
            assert_eq!((out.len(), skipped), (frames.len(), 0), "split at {split}");
            assert_eq!(out, frames);
        }
        let bytewise: Vec<&[u8]> = bytes.chunks(1).collect();
        assert_eq!(cut(&bytewise).0, frames);
    }

    #[test]
    fn junk_false_starts_and_bad_crcs_are_skipped() {
        let (frames, _) = stream();
        let mut bad = frames[1].clone();
        let last = bad.len() - 1;
        bad[last] ^= 0xff;
        let junk = [0x00, STX, 0x03, 0x00, 0x42, 0x17];
        let bytes = [&junk[..], &frames[0], &bad, &frames[2], &[STX][..]].concat();
        let (out, skipped) = cut(&[&bytes]);
        assert_eq!(out, vec![frames[0].clone(), frames[2].clone()]);
        // The junk (6), the bad frame's bytes up to its next start byte.
        assert!(skipped > junk.len() as u64, "{skipped}");
        // A false start byte at the end waits for the length it claims
        // (here 253 bytes), then the search resumes: nothing after it is lost.
        let more: Vec<u8> = (0..20).flat_map(|_| frames[4].clone()).collect();
        let (out, _) = cut(&[&bytes, &frames[3], &more]);
        assert_eq!(out[2], frames[3]);
        assert_eq!(out.len(), 3 + 20);
    }
}
