//! Frames of known messages that the dialect cannot read, because a field
//! holds an enum or flag value it has no name for (a command id, a frame,
//! type_mask bits): a client that sent one waits for an answer. Commands
//! get their COMMAND_ACK (UNSUPPORTED), framed from the raw id; position
//! and attitude targets a STATUSTEXT naming the field, at most once a
//! second per link (offboard would otherwise time out with no reason); the
//! legacy SET_MODE (base_mode holds flags, not a MavMode) is handled.

#![allow(deprecated)] // SET_MODE

use mavlink::common::*;
use mavlink::error::ParserError;
use mavlink::{MavlinkVersion, Message, MessageData};

use crate::identity::Identity;

/// At most one STATUSTEXT per link this often about unreadable targets, s.
pub const UNREADABLE_TELL_S: f64 = 1.0;

/// COMMAND_ACK for any command id (the dialect's COMMAND_ACK_DATA holds a
/// MavCmd, which has no value for the ids it does not know).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawAck {
    /// The command id acknowledged.
    pub command: u16,
    /// The result.
    pub result: MavResult,
    /// The sender of the command (system, component).
    pub to: (u8, u8),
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
        // command, result, progress, result_param2 (i32), target_system,
        // target_component.
        let (s, k) = self.to;
        let payload = [c[0], c[1], self.result as u8, 0, 0, 0, 0, 0, s, k];
        bytes[..payload.len()].copy_from_slice(&payload);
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

/// What an unreadable frame asks of us.
#[derive(Debug, Clone, PartialEq)]
pub enum Answer {
    /// Nothing (not addressed to us, or nothing waits for an answer).
    Nothing,
    /// A COMMAND_ACK, UNSUPPORTED.
    Ack(RawAck),
    /// A refusal text (throttled by the caller).
    Text(String),
    /// The legacy SET_MODE, its base_mode a set of flags.
    SetMode {
        /// base_mode (MAV_MODE_FLAG bits).
        base: u8,
        /// custom_mode (PX4's main and sub mode).
        custom: u32,
    },
}

/// The payload, padded with the zeros MAVLink 2 may have cut.
fn padded(payload: &[u8]) -> [u8; 64] {
    let mut p = [0u8; 64];
    for (d, b) in p.iter_mut().zip(payload) {
        *d = *b;
    }
    p
}

/// What to answer to message `id` with this payload from `from`.
pub fn answer(us: Identity, id: u32, payload: &[u8], from: (u8, u8)) -> Answer {
    let p = padded(payload);
    // COMMAND_LONG, COMMAND_INT: command at 28, targets at 30, 31; the
    // position targets: type_mask at 48, targets at 50, 51, frame at 52;
    // SET_ATTITUDE_TARGET: targets at 36, 37, type_mask at 38.
    let to_us = |at: usize| us.for_us(p[at], p[at + 1]);
    match id {
        COMMAND_LONG_DATA::ID | COMMAND_INT_DATA::ID if to_us(30) => Answer::Ack(RawAck {
            command: u16::from_le_bytes([p[28], p[29]]),
            result: MavResult::MAV_RESULT_UNSUPPORTED,
            to: from,
        }),
        SET_POSITION_TARGET_LOCAL_NED_DATA::ID | SET_POSITION_TARGET_GLOBAL_INT_DATA::ID
            if to_us(50) =>
        {
            let mask = u16::from_le_bytes([p[48], p[49]]);
            let unknown = mask & !PositionTargetTypemask::all().bits();
            Answer::Text(if unknown != 0 {
                format!("position target refused: type_mask {unknown:#06x}")
            } else {
                format!("position target refused: frame {}", p[52])
            })
        }
        SET_ATTITUDE_TARGET_DATA::ID if to_us(36) => {
            let unknown = p[38] & !AttitudeTargetTypemask::all().bits();
            Answer::Text(format!("attitude target refused: type_mask {unknown:#04x}"))
        }
        // SET_MODE: custom_mode at 0, target_system at 4, base_mode at 5.
        SET_MODE_DATA::ID if us.for_our_system(p[4]) => Answer::SetMode {
            base: p[5],
            custom: u32::from_le_bytes([p[0], p[1], p[2], p[3]]),
        },
        _ => Answer::Nothing,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_are_acked_and_targets_named_when_addressed_to_us() {
        let mut cmd = [0u8; 33];
        cmd[28..30].copy_from_slice(&43001u16.to_le_bytes());
        cmd[30] = 1;
        let Answer::Ack(a) = answer(Identity::default(), COMMAND_LONG_DATA::ID, &cmd, (255, 190))
        else {
            panic!()
        };
        assert_eq!(a.command, 43001);
        cmd[30] = 9;
        assert_eq!(
            answer(Identity::default(), COMMAND_LONG_DATA::ID, &cmd, (255, 190)),
            Answer::Nothing
        );
        let mut target = [0u8; 53];
        target[48..50].copy_from_slice(&0xf000u16.to_le_bytes());
        assert_eq!(
            answer(
                Identity::default(),
                SET_POSITION_TARGET_LOCAL_NED_DATA::ID,
                &target,
                (255, 190)
            ),
            Answer::Text("position target refused: type_mask 0xf000".into())
        );
        target[48..50].copy_from_slice(&0u16.to_le_bytes());
        target[52] = 99;
        assert_eq!(
            answer(
                Identity::default(),
                SET_POSITION_TARGET_GLOBAL_INT_DATA::ID,
                &target,
                (255, 190)
            ),
            Answer::Text("position target refused: frame 99".into())
        );
    }
}
