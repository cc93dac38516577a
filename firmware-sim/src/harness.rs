//! The receive path without sockets, for the fuzzer (`fuzz/`) and for the
//! test that replays its corpus: bytes as a UDP datagram -> MAVLink 2 frame
//! parsing -> every message handler of the gateway -> one controller and
//! plant tick. After each input the rotor commands must be finite and
//! within the rotors' speed limits, and the plant state finite.

use mavlink::common::{
    MavCmd, MavMessage, COMMAND_LONG_DATA, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
};
use mavlink::{Message, MessageData};
use omni_link::{Gateway, Request, Vitals};
use omni_sim::Tick;

/// A SITL without sockets, fed one input at a time.
pub struct Harness {
    tick: Tick,
    /// Two gateways on the same controller: without and with signing.
    gw: Gateway,
    gw_signed: Gateway,
    step: u64,
}

/// The signing key of the harness's signed gateway.
pub const KEY: [u8; 32] = [0x42; 32];

/// Frames with a valid CRC from `[id u16 LE][len u8][payload]...` chunks,
/// so that the fuzzer reaches the handlers with arbitrary payloads; with
/// `sign`, each frame is also signed with [`KEY`] (link id 1, timestamps
/// from `ts` up), so that it reaches them through the signing check too.
pub fn frames(mut spec: &[u8], sign: Option<u64>) -> Vec<u8> {
    let mut out = Vec::new();
    let mut seq = 0u8;
    while spec.len() >= 3 {
        let id = u32::from(u16::from_le_bytes([spec[0], spec[1]]));
        let len = usize::from(spec[2]).min(spec.len() - 3);
        let payload = &spec[3..3 + len];
        spec = &spec[3 + len..];
        let [i0, i1, i2, _] = id.to_le_bytes();
        let flags = u8::from(sign.is_some());
        let mut f = vec![0xFD, len as u8, flags, 0, seq, 255, 190, i0, i1, i2];
        f.extend_from_slice(payload);
        let crc = mavlink::calculate_crc(&f[1..], MavMessage::extra_crc(id));
        f.extend_from_slice(&crc.to_le_bytes());
        if let Some(ts) = sign {
            f.push(1);
            f.extend_from_slice(&(ts + u64::from(seq)).to_le_bytes()[..6]);
            f.extend_from_slice(&[0; 6]);
            let mut r = mavlink::peek_reader::PeekReader::new(&f[..]);
            if let Ok(raw) = mavlink::read_v2_raw_message::<MavMessage, _>(&mut r) {
                let mut sig = [0u8; 6];
                raw.calculate_signature(&KEY, &mut sig);
                let n = f.len();
                f[n - 6..].copy_from_slice(&sig);
            }
        }
        out.extend_from_slice(&f);
        seq = seq.wrapping_add(1);
    }
    out
}

impl Default for Harness {
    fn default() -> Self {
        Harness::new()
    }
}

impl Harness {
    /// The paper vehicle resting on the ground, defaults, two links.
    pub fn new() -> Harness {
        let mut gw_signed = Gateway::new(2);
        gw_signed.require_signing(KEY);
        Harness {
            tick: Tick::resting_default(),
            gw: Gateway::new(2),
            gw_signed,
            step: 0,
        }
    }

    /// The controller fed.
    pub fn controller(&self) -> &omni_control::FlightController {
        self.tick.controller()
    }

    /// One fuzz input: byte 0 picks the form (bit 0: the rest is
    /// `[id][len][payload]` chunks made into valid frames, bit 3: signed
    /// with [`KEY`]; else the rest is the datagram as it is), the link
    /// (bit 1) and the gateway (bit 2: the one requiring signing). Then one
    /// tick; bit 4 instead takes the rest as a mission to upload and fly
    /// (see `mission`). Err says which invariant broke (also: more items
    /// reached kept than `MissionProgress::KEPT`, memory that grows).
    /// Storage requests are dropped (no file here).
    pub fn feed(&mut self, data: &[u8]) -> Result<(), String> {
        let Some((&head, rest)) = data.split_first() else {
            return Ok(());
        };
        if head & 16 != 0 {
            return self.mission(rest);
        }
        self.datagram(head, rest)
    }

    /// A datagram as `feed` describes it, then one tick.
    fn datagram(&mut self, head: u8, rest: &[u8]) -> Result<(), String> {
        let unix_us = 1_765_000_000_000_000 + self.step * 1000;
        let datagram = if head & 1 == 1 {
            let ts = omni_link::signing::timestamp(unix_us) + self.step * 256;
            frames(rest, (head & 8 != 0).then_some(ts))
        } else {
            rest.to_vec()
        };
        let gw = if head & 4 != 0 {
            &mut self.gw_signed
        } else {
            &mut self.gw
        };
        let link = usize::from(head >> 1 & 1);
        let t = self.tick.time();
        let v = Vitals {
            esc: self.tick.plant().state().rotor_speeds,
            ..Vitals::resting(t)
        };
        let got = gw.ingest(link, &datagram, unix_us, self.tick.controller_mut(), &v);
        for m in &got.replies {
            // Every reply must encode.
            if gw.encode(link, m, unix_us).is_empty() {
                return Err(format!("reply {} did not encode", m.message_name()));
            }
        }
        if got.frames.iter().any(|f| f.is_empty()) {
            return Err("a framed reply is empty".into());
        }
        for r in gw.take_requests() {
            if let Request::Rotor { index, failed } = r {
                self.tick.plant_mut().set_rotor_failed(index, failed);
            }
        }
        let out = *self.tick.step(None);
        let max = self.tick.plant().vehicle().max_speeds();
        for (i, (n, m)) in out.speeds.iter().zip(max.iter()).enumerate() {
            if !(n.abs() <= *m) {
                return Err(format!("rotor {} commanded {n} rad/s (limit {m})", i + 1));
            }
        }
        // As the shell does: the controller's events become STATUSTEXTs.
        omni_link::events(&self.tick.take_events());
        gw.broadcast(self.tick.controller());
        gw.periodic(link, self.tick.controller(), &v);
        self.step += 1;
        let s = self.tick.plant().state();
        if !(s.position.iter().all(|x| x.is_finite()) && s.velocity.iter().all(|x| x.is_finite())) {
            return Err(format!("plant state not finite: {s:?}"));
        }
        let kept = self.tick.controller().mission_progress().reached.len();
        if kept > omni_control::topics::MissionProgress::KEPT {
            return Err(format!("{kept} items reached kept: memory grows"));
        }
        Ok(())
    }

    /// The mission path (byte 0 bit 4): the rest as items of
    /// [`ITEM_BYTES`] (command u16, frame u8, param1..4 f32, x, y i32, z
    /// f32, all LE), uploaded by the whole protocol (MISSION_COUNT, each
    /// item as asked), started, armed, taken off and flown for
    /// [`MISSION_TICKS`] ticks, each checked as `feed` checks.
    fn mission(&mut self, rest: &[u8]) -> Result<(), String> {
        let items: Vec<&[u8]> = rest.chunks_exact(ITEM_BYTES).take(64).collect();
        let mut inputs = vec![MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })];
        for cmd in [
            MavCmd::MAV_CMD_MISSION_START,
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
        ] {
            inputs.push(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                command: cmd,
                param1: 1.0,
                target_system: 1,
                target_component: 1,
                ..Default::default()
            }));
        }
        let mut chunks = vec![chunk(&inputs[0])];
        // The items as a client would frame them (the parser drops those
        // with a command or frame the dialect does not name).
        for (seq, b) in items.iter().enumerate() {
            chunks.push(item_chunk(seq as u16, b));
        }
        chunks.extend(inputs[1..].iter().map(chunk));
        for c in &chunks {
            self.datagram(1, c)?;
        }
        for _ in 0..MISSION_TICKS {
            self.datagram(0, &[])?;
        }
        Ok(())
    }
}

/// A message as one `[id][len][payload]` chunk of the structured form.
fn chunk(m: &MavMessage) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = m.ser(mavlink::MavlinkVersion::V2, &mut payload);
    let mut c = (m.message_id() as u16).to_le_bytes().to_vec();
    c.push(n as u8);
    c.extend_from_slice(&payload[..n]);
    c
}

/// A MISSION_ITEM_INT chunk from fuzz bytes: command u16, frame u8,
/// param1..4, x, y, z (LE) laid out as the message's payload.
fn item_chunk(seq: u16, b: &[u8]) -> Vec<u8> {
    let mut p = [0u8; 38];
    p[..28].copy_from_slice(&b[3..31]); // params, x, y, z
    p[28..30].copy_from_slice(&seq.to_le_bytes());
    p[30..32].copy_from_slice(&b[0..2]); // command
    p[32] = 1;
    p[33] = 1;
    p[34] = b[2]; // frame
    p[36] = 1; // autocontinue
    let mut c = (MISSION_ITEM_INT_DATA::ID as u16).to_le_bytes().to_vec();
    c.push(p.len() as u8);
    c.extend_from_slice(&p);
    c
}

/// Bytes of one fuzzed mission item.
pub const ITEM_BYTES: usize = 31;
/// Ticks a fuzzed mission is flown.
pub const MISSION_TICKS: usize = 2_000;
