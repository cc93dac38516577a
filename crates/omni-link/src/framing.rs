//! Frames in and out: MAVLink 2 frames cut from a datagram (at most
//! [`FRAMES_PER_DATAGRAM`], our own reflected frames ignored), the signing
//! gate each must pass, and frames built (signed when signing is on).

use mavlink::common::{
    MavMessage, MavResult, COMMAND_ACK_DATA, COMMAND_INT_DATA, COMMAND_LONG_DATA,
};
use mavlink::error::ParserError;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message, MessageData};

use crate::identity::{COMPONENT_ID, SYSTEM_ID};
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
    /// A COMMAND_LONG or COMMAND_INT this dialect cannot read (a command id
    /// or a frame it has no name for), authentic: it still gets its ack.
    Unknown(UnknownCommand),
}

/// What is read of a command the dialect cannot parse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownCommand {
    /// The command id.
    pub command: u16,
    /// Its target system and component.
    pub target: (u8, u8),
}

/// COMMAND_LONG's and COMMAND_INT's command (at byte 28 of both payloads)
/// and targets (30, 31), from a payload MAVLink 2 may have cut short.
fn unknown_command(id: u32, payload: &[u8]) -> Option<UnknownCommand> {
    if id != COMMAND_LONG_DATA::ID && id != COMMAND_INT_DATA::ID {
        return None;
    }
    let mut p = [0u8; 32];
    for (d, b) in p.iter_mut().zip(payload) {
        *d = *b;
    }
    Some(UnknownCommand {
        command: u16::from_le_bytes([p[28], p[29]]),
        target: (p[30], p[31]),
    })
}

/// COMMAND_ACK for any command id (the dialect's COMMAND_ACK_DATA holds a
/// MavCmd, which has no value for the ids it does not know).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawAck {
    /// The command id acknowledged.
    pub command: u16,
    /// The result.
    pub result: MavResult,
}

impl Message for RawAck {
    fn message_id(&self) -> u32 {
        COMMAND_ACK_DATA::ID
    }
    fn message_name(&self) -> &'static str {
        COMMAND_ACK_DATA::NAME
    }
    fn target_system_id(&self) -> Option<u8> {
        None
    }
    fn target_component_id(&self) -> Option<u8> {
        None
    }
    fn ser(&self, _: MavlinkVersion, bytes: &mut [u8]) -> usize {
        let c = self.command.to_le_bytes();
        let payload = [c[0], c[1], self.result as u8];
        bytes[..3].copy_from_slice(&payload);
        // MAVLink 2 sends a payload without its trailing zeros (one kept).
        payload.iter().rposition(|b| *b != 0).map_or(1, |i| i + 1)
    }
    fn parse(_: MavlinkVersion, id: u32, _: &[u8]) -> Result<Self, ParserError> {
        Err(ParserError::UnknownMessage { id })
    }
    fn message_id_from_name(_: &str) -> Option<u32> {
        None
    }
    fn default_message_from_id(_: u32) -> Option<Self> {
        None
    }
    fn extra_crc(_: u32) -> u8 {
        COMMAND_ACK_DATA::EXTRA_CRC
    }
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
pub fn cut(datagram: &[u8], signer: Option<&mut Signer>, unix_us: u64) -> Cut {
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
        if raw.system_id() == SYSTEM_ID && raw.component_id() == COMPONENT_ID {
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
            match unknown_command(raw.message_id(), raw.payload()) {
                Some(c) if authentic => out.pieces.push(Piece::Unknown(c)),
                Some(_) => out
                    .pieces
                    .push(Piece::Refused(verdict, COMMAND_LONG_DATA::NAME)),
                None => {}
            }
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
    sequence: u8,
    signer: Option<&mut Signer>,
    unix_us: u64,
) -> Vec<u8> {
    let header = MavHeader {
        system_id: SYSTEM_ID,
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
