//! Frames in and out: MAVLink 2 frames cut from a datagram (at most
//! [`FRAMES_PER_DATAGRAM`], our own reflected frames ignored), the signing
//! gate each must pass, and frames built (signed when signing is on).

use mavlink::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

use crate::identity::{Identity, COMPONENT_ID};
use crate::signing::{self, Signer, Verdict};

/// Frames handled per datagram; the rest of a packed datagram is dropped.
pub const FRAMES_PER_DATAGRAM: usize = 8;

/// Messages that only read; with signing on, these are answered unsigned too.
pub fn read_only(msg: &MavMessage) -> bool {
    matches!(
        msg,
        MavMessage::HEARTBEAT(_)
            | MavMessage::PING(_)
            | MavMessage::TIMESYNC(_)
            | MavMessage::PARAM_REQUEST_READ(_)
            | MavMessage::PARAM_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_LIST(_)
            | MavMessage::MISSION_REQUEST_INT(_)
            | MavMessage::MISSION_REQUEST(_)
    )
}

/// A frame that passed: its sender, its message, its raw payload (for
/// extension fields), and whether it was authentic.
pub struct Frame {
    /// Sender's ids and sequence.
    pub from: MavHeader,
    /// The message.
    pub msg: MavMessage,
    /// Raw payload.
    pub payload: Vec<u8>,
    /// Signed with the key, and new (always, without signing).
    pub authentic: bool,
}

/// One frame of a datagram, as the gate judged it.
pub enum Piece {
    /// To be handled.
    Frame(Box<Frame>),
    /// Dropped for want of a valid signature: why, and the message's name.
    Refused(Verdict, &'static str),
    /// An authentic frame of a message the dialect knows but cannot read
    /// (an enum or flag value it has no name for): its id and payload.
    Unparsed(u32, Vec<u8>, (u8, u8)),
}

/// What came of a datagram's frames.
#[derive(Default)]
pub struct Cut {
    /// Frames to handle and frames refused, in their order.
    pub pieces: Vec<Piece>,
    /// Frames dropped for other reasons (our own reflected; once per
    /// datagram, the rest beyond [`FRAMES_PER_DATAGRAM`]).
    pub other: u64,
}

/// Cuts a datagram into frames: junk, bad CRCs and unknown ids skipped; with
/// a signer, frames that are not authentic are dropped unless they only read.
pub fn cut(datagram: &[u8], id: Identity, signer: Option<&mut Signer>, unix_us: u64) -> Cut {
    let mut out = Cut::default();
    let mut signer = signer;
    let mut reader = mavlink::peek_reader::PeekReader::new(datagram);
    let mut count = 0;
    while let Ok(raw) = mavlink::read_v2_raw_message::<MavMessage, _>(&mut reader) {
        count += 1;
        if count > FRAMES_PER_DATAGRAM {
            // Clients send one frame per datagram; a datagram packed with
            // thousands must not buy thousands of replies (nor their
            // parsing): the rest is dropped, counted once.
            out.other += 1;
            break;
        }
        if id.is_us(raw.system_id(), raw.component_id()) {
            // Our own frames reflected back (signed by us, so they would
            // verify): never a command, never a sign of a live link.
            out.other += 1;
            continue;
        }
        let verdict = signer.as_deref_mut().map_or(Verdict::Authentic, |s| {
            s.verify(&raw, signing::timestamp(unix_us))
        });
        let authentic = verdict == Verdict::Authentic;
        let Ok(msg) = MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload()) else {
            // Its CRC passed with the extra of a known id.
            out.pieces.push(if authentic {
                let from = (raw.system_id(), raw.component_id());
                Piece::Unparsed(raw.message_id(), raw.payload().to_vec(), from)
            } else {
                Piece::Refused(verdict, "unreadable frame")
            });
            continue;
        };
        if !authentic && !read_only(&msg) {
            out.pieces.push(Piece::Refused(verdict, msg.message_name()));
            continue;
        }
        out.pieces.push(Piece::Frame(Box::new(Frame {
            from: MavHeader {
                system_id: raw.system_id(),
                component_id: raw.component_id(),
                sequence: raw.sequence(),
            },
            msg,
            payload: raw.payload().to_vec(),
            authentic,
        })));
    }
    out
}

/// One message as a MAVLink 2 frame from us with a sequence number, signed
/// when a signer is given (timestamp from `unix_us`, the wall clock).
pub fn encode<M: Message>(
    msg: &M,
    id: Identity,
    sequence: u8,
    signer: Option<&mut Signer>,
    unix_us: u64,
) -> Vec<u8> {
    let header = MavHeader {
        system_id: id.system,
        component_id: COMPONENT_ID,
        sequence,
    };
    let mut raw = MAVLinkV2MessageRaw::new();
    match signer {
        Some(signer) => {
            raw.serialize_message_for_signing(header, msg);
            signer.sign(&mut raw, signing::timestamp(unix_us));
        }
        None => raw.serialize_message(header, msg),
    }
    raw.raw_bytes().to_vec()
}
