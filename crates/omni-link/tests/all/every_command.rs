//! Every COMMAND_LONG id, 0 to 65535, addressed to us or broadcast, gets
//! exactly one COMMAND_ACK for that id (the shell's, for PREFLIGHT_STORAGE,
//! which the gateway hands on); addressed to another system, none. Frames
//! are built byte by byte, as a client that knows ids the dialect does not
//! would send them.

use mavlink::common::{MavMessage, MavResult, COMMAND_ACK_DATA};
use mavlink::{MavlinkVersion, Message, MessageData};
use omni_link::{Gateway, Request, Vitals};
use omni_sim::Tick;

const NOW_US: u64 = 1_765_000_000_000_000;

/// CRC-16/MCRF4XX (MAVLink's X.25) of `bytes`, then of `extra`.
fn crc(bytes: &[u8], extra: u8) -> u16 {
    let mut c: u16 = 0xffff;
    for &b in bytes.iter().chain(std::iter::once(&extra)) {
        let mut t = b ^ (c & 0xff) as u8;
        t ^= t << 4;
        c = (c >> 8) ^ (u16::from(t) << 8) ^ (u16::from(t) << 3) ^ (u16::from(t) >> 4);
    }
    c
}

/// A MAVLink 2 frame of message `id` from (255, 190).
fn frame(id: u32, payload: &[u8], extra: u8) -> Vec<u8> {
    let mut f = vec![0xfd, payload.len() as u8, 0, 0, 0, 255, 190];
    f.extend_from_slice(&id.to_le_bytes()[..3]);
    f.extend_from_slice(payload);
    let c = crc(&f[1..], extra);
    f.extend_from_slice(&c.to_le_bytes());
    f
}

/// COMMAND_LONG (id 76, CRC extra 152) of a command id, params 0.
fn command_long(command: u16, target: u8) -> Vec<u8> {
    let mut p = vec![0u8; 33];
    p[28..30].copy_from_slice(&command.to_le_bytes());
    p[30] = target;
    p[31] = 1;
    frame(76, &p, 152)
}

/// The command ids of the COMMAND_ACKs in a reply (parsed or framed).
fn acks(replies: &[MavMessage], frames: &[Vec<u8>]) -> Vec<u16> {
    let mut ids: Vec<u16> = replies
        .iter()
        .filter_map(|m| match m {
            MavMessage::COMMAND_ACK(a) => Some(a.command as u16),
            _ => None,
        })
        .collect();
    for f in frames {
        let id = u32::from_le_bytes([f[7], f[8], f[9], 0]);
        assert_eq!(id, COMMAND_ACK_DATA::ID, "a framed reply is a COMMAND_ACK");
        assert_eq!(f[10 + 2], MavResult::MAV_RESULT_UNSUPPORTED as u8);
        ids.push(u16::from_le_bytes([f[10], f[11]]));
    }
    ids
}

#[test]
fn every_command_id_gets_exactly_one_ack() {
    let mut tick = Tick::resting_default();
    let mut gw = Gateway::new(1);
    let mut unsupported = 0;
    for id in 0..=u16::MAX {
        for target in [1u8, 0] {
            let v = Vitals::resting(tick.time());
            let got = gw.ingest(
                0,
                &command_long(id, target),
                NOW_US,
                tick.controller_mut(),
                &v,
            );
            let mut ids = acks(&got.replies, &got.frames);
            let storage = gw
                .take_requests()
                .iter()
                .any(|r| matches!(r, Request::Storage { .. }));
            if storage {
                ids.push(id); // the shell acks it
            }
            assert_eq!(ids, vec![id], "command {id} to system {target}");
            unsupported += got.frames.len();
        }
        let v = Vitals::resting(tick.time());
        let other = gw.ingest(0, &command_long(id, 7), NOW_US, tick.controller_mut(), &v);
        assert!(
            acks(&other.replies, &other.frames).is_empty(),
            "command {id} to system 7 answered"
        );
        assert!(gw.take_requests().is_empty());
    }
    // Most ids are not in the dialect: acked from raw frames.
    assert!(unsupported > 2 * 60_000, "{unsupported}");
}

#[test]
fn the_raw_ack_is_the_dialects_command_ack_for_known_ids() {
    let ack = omni_link::RawAck {
        command: 400,
        result: MavResult::MAV_RESULT_UNSUPPORTED,
        to: (255, 190),
    };
    let mut bytes = [0u8; 255];
    let n = ack.ser(MavlinkVersion::V2, &mut bytes);
    let parsed = MavMessage::parse(MavlinkVersion::V2, COMMAND_ACK_DATA::ID, &bytes[..n]);
    let Ok(MavMessage::COMMAND_ACK(a)) = parsed else {
        panic!("{parsed:?}")
    };
    assert_eq!(a.command as u16, 400);
    assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
    assert_eq!((a.target_system, a.target_component), (255, 190));
}
