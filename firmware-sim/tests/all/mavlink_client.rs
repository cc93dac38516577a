//! The real `omni-sitl run` binary over real UDP, with the `mavlink` crate
//! as the client: identity, command acknowledgement, parameters, bad input.

use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mavlink::common::*;
use mavlink::{MavHeader, MavlinkVersion, Message};

struct Sitl {
    child: Child,
    socket: UdpSocket,
    peer: Option<std::net::SocketAddr>,
    seq: u8,
}

impl Drop for Sitl {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Sitl {
    fn start() -> Sitl {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let port = socket.local_addr().unwrap().port();
        let child = Command::new(env!("CARGO_BIN_EXE_omni-sitl"))
            .args(["run", "--no-default-links", "--speed", "5", "--link"])
            .arg(format!("udp://127.0.0.1:{port}"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        Sitl {
            child,
            socket,
            peer: None,
            seq: 0,
        }
    }

    /// The next message meeting `want`, within `timeout` (wall clock).
    fn recv<T>(
        &mut self,
        timeout: Duration,
        mut want: impl FnMut(&MavHeader, &MavMessage) -> Option<T>,
    ) -> T {
        let end = Instant::now() + timeout;
        let mut buf = [0u8; 2048];
        while Instant::now() < end {
            let Ok((n, from)) = self.socket.recv_from(&mut buf) else {
                continue;
            };
            self.peer = Some(from);
            let mut r = mavlink::peek_reader::PeekReader::new(&buf[..n]);
            while let Ok((h, m)) = mavlink::read_v2_msg::<MavMessage, _>(&mut r) {
                if let Some(t) = want(&h, &m) {
                    return t;
                }
            }
        }
        panic!("timed out");
    }

    fn send(&mut self, msg: &MavMessage) {
        let mut buf = Vec::new();
        let h = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        mavlink::write_v2_msg(&mut buf, h, msg).unwrap();
        self.socket
            .send_to(&buf, self.peer.expect("heard the SITL first"))
            .unwrap();
    }

    fn command(&mut self, command: MavCmd, p: [f32; 7]) -> MavResult {
        self.send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: p[0],
            param2: p[1],
            param3: p[2],
            param4: p[3],
            param5: p[4],
            param6: p[5],
            param7: p[6],
            command,
            target_system: 1,
            target_component: 0,
            confirmation: 0,
        }));
        self.recv(Duration::from_secs(5), |_, m| match m {
            MavMessage::COMMAND_ACK(a) if a.command == command => Some(a.result),
            _ => None,
        })
    }
}

#[test]
fn heartbeat_identity_and_first_heartbeat_soon() {
    let start = Instant::now();
    let mut s = Sitl::start();
    let (h, hb) = s.recv(Duration::from_secs(5), |h, m| match m {
        MavMessage::HEARTBEAT(hb) => Some((*h, hb.clone())),
        _ => None,
    });
    println!("first heartbeat after {:?}", start.elapsed());
    assert_eq!((h.system_id, h.component_id), (1, 1));
    assert_eq!(hb.mavtype, MavType::MAV_TYPE_OCTOROTOR);
    assert_eq!(hb.autopilot, MavAutopilot::MAV_AUTOPILOT_PX4);
    assert!(hb
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED));
    assert!(!hb
        .base_mode
        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED));
    assert_eq!(hb.custom_mode, 3 << 16, "POSCTL");
    // It is MAVLink 2: the parse above used the v2 reader, and the id fits.
    assert_eq!(MavMessage::HEARTBEAT(hb).message_id(), 0);
    let _ = MavlinkVersion::V2;
}

#[test]
fn arm_is_acknowledged_and_unknown_commands_are_unsupported() {
    let mut s = Sitl::start();
    s.recv(Duration::from_secs(5), |_, m| {
        matches!(m, MavMessage::HEARTBEAT(_)).then_some(())
    });
    assert_eq!(
        s.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    let armed = s.recv(Duration::from_secs(5), |_, m| match m {
        MavMessage::HEARTBEAT(hb) => Some(
            hb.base_mode
                .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
        ),
        _ => None,
    });
    assert!(armed);
    assert_eq!(
        s.command(MavCmd::MAV_CMD_DO_SET_SERVO, [1.0; 7]),
        MavResult::MAV_RESULT_UNSUPPORTED
    );
    assert_eq!(
        s.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7]),
        MavResult::MAV_RESULT_ACCEPTED
    );
}

#[test]
fn parameters_read_and_a_refused_set_leaves_the_value() {
    let mut s = Sitl::start();
    s.recv(Duration::from_secs(5), |_, m| {
        matches!(m, MavMessage::HEARTBEAT(_)).then_some(())
    });
    let id = |name: &str| -> mavlink::types::CharArray<16> {
        let mut b = [0u8; 16];
        b[..name.len()].copy_from_slice(name.as_bytes());
        b.into()
    };
    s.send(&MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
        param_index: -1,
        target_system: 1,
        target_component: 1,
        param_id: id("POS_KP"),
    }));
    let v = s.recv(Duration::from_secs(5), |_, m| match m {
        MavMessage::PARAM_VALUE(p) if p.param_id.to_str().unwrap_or("").starts_with("POS_KP") => {
            Some(p.param_value)
        }
        _ => None,
    });
    assert_eq!(v, 108.0);
    s.send(&MavMessage::PARAM_SET(PARAM_SET_DATA {
        param_value: f32::NAN,
        target_system: 1,
        target_component: 1,
        param_id: id("POS_KP"),
        param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
    }));
    let v = s.recv(Duration::from_secs(5), |_, m| match m {
        MavMessage::PARAM_VALUE(p) if p.param_id.to_str().unwrap_or("").starts_with("POS_KP") => {
            Some(p.param_value)
        }
        _ => None,
    });
    assert_eq!(v, 108.0, "unchanged");
}

#[test]
fn garbage_datagrams_do_not_stop_the_sitl() {
    let mut s = Sitl::start();
    s.recv(Duration::from_secs(5), |_, m| {
        matches!(m, MavMessage::HEARTBEAT(_)).then_some(())
    });
    let peer = s.peer.unwrap();
    // Junk, a frame start with nothing after it, a frame with a bad CRC.
    let mut frame = Vec::new();
    mavlink::write_v2_msg(
        &mut frame,
        MavHeader::default(),
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    )
    .unwrap();
    let n = frame.len();
    frame[n - 1] ^= 0xff;
    for d in [
        vec![0u8; 300],
        vec![0xfd],
        vec![0xfd, 9, 0, 0, 0, 1, 1, 0, 0, 0],
        frame,
    ] {
        s.socket.send_to(&d, peer).unwrap();
    }
    assert_eq!(
        s.command(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        ),
        MavResult::MAV_RESULT_ACCEPTED
    );
    assert!(s.child.try_wait().unwrap().is_none(), "still running");
}
