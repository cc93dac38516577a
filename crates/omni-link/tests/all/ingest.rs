//! The gateway's receive path: what a datagram may and may not do.

// PING is deprecated in the dialect but still sent by the clients we serve.
#![allow(deprecated)]

use mavlink::common::{MavMessage, PING_DATA};
use mavlink::{MAVLinkV2MessageRaw, MavHeader};
use omni_control::params::Params;
use omni_control::FlightController;
use omni_link::signing::{timestamp, Signer};
use omni_link::{Gateway, Vitals, FRAMES_PER_DATAGRAM};
use omni_model::Vehicle;

const NOW_US: u64 = 1_765_000_000_000_000;

fn vitals() -> Vitals {
    Vitals::resting(1.0)
}

fn ping() -> MavMessage {
    MavMessage::PING(PING_DATA {
        time_usec: 1,
        seq: 1,
        target_system: 0,
        target_component: 0,
    })
}

fn frame(msg: &MavMessage, signer: Option<&mut Signer>) -> Vec<u8> {
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    let mut raw = MAVLinkV2MessageRaw::new();
    match signer {
        Some(s) => {
            raw.serialize_message_for_signing(header, msg);
            s.sign(&mut raw, timestamp(NOW_US));
        }
        None => raw.serialize_message(header, msg),
    }
    raw.raw_bytes().to_vec()
}

#[test]
fn our_own_signed_frames_sent_back_are_not_authentic() {
    let key = [5u8; 32];
    let mut fc = FlightController::new(&Vehicle::paper_default(), Params::default());
    let mut gw = Gateway::new(2);
    gw.require_signing(key);
    // An unsigned PING is read-only: answered (signed), but not authentic.
    let got = gw.ingest(0, &frame(&ping(), None), NOW_US, &mut fc, &vitals());
    assert!(!got.authentic);
    assert_eq!(got.replies.len(), 1);
    let reply = gw.encode(0, &got.replies[0], NOW_US);
    // Reflected to either link, our own signed frame counts for nothing.
    for link in 0..2 {
        let back = gw.ingest(link, &reply, NOW_US, &mut fc, &vitals());
        assert!(!back.authentic && back.replies.is_empty(), "link {link}");
    }
    assert_eq!(gw.dropped_frames(), 2);
    // A client with the key is authentic.
    let mut client = Signer::new(key, 1);
    let signed = frame(&ping(), Some(&mut client));
    assert!(gw.ingest(0, &signed, NOW_US, &mut fc, &vitals()).authentic);
}

#[test]
fn a_datagram_packed_with_frames_buys_a_bounded_number_of_replies() {
    let mut fc = FlightController::new(&Vehicle::paper_default(), Params::default());
    let mut gw = Gateway::new(1);
    let one = frame(&ping(), None);
    let packed: Vec<u8> = std::iter::repeat_n(one, 1000).flatten().collect();
    let got = gw.ingest(0, &packed, NOW_US, &mut fc, &vitals());
    assert_eq!(got.replies.len(), FRAMES_PER_DATAGRAM);
    assert_eq!(gw.dropped_frames(), 1, "the rest of the datagram, once");
}

#[test]
fn a_new_stream_is_judged_by_the_wall_clock_not_by_what_we_saw_or_sent() {
    let key = [9u8; 32];
    let mut fc = FlightController::new(&Vehicle::paper_default(), Params::default());
    let mut gw = Gateway::new(1);
    gw.require_signing(key);
    let signed_at = |link_id: u8, unix_us: u64| {
        let mut s = Signer::new(key, link_id);
        let mut raw = MAVLinkV2MessageRaw::new();
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        raw.serialize_message_for_signing(header, &ping());
        s.sign(&mut raw, timestamp(unix_us));
        raw.raw_bytes().to_vec()
    };
    // A key holder's clock ten minutes ahead is accepted (it is newer) ...
    let ahead = signed_at(1, NOW_US + 600_000_000);
    assert!(gw.ingest(0, &ahead, NOW_US, &mut fc, &vitals()).authentic);
    // ... and does not lock out a client on the wall clock, nor do the
    // frames we send (each moves our signing clock on by 10 us), nor does
    // sending on a live clock an hour later, as a replay of an old
    // recording does: what is verified is judged by the recorded clock.
    for _ in 0..10_000 {
        gw.encode(0, &ping(), NOW_US);
    }
    gw.encode(0, &ping(), NOW_US + 3_600_000_000);
    let now = signed_at(2, NOW_US);
    assert!(gw.ingest(0, &now, NOW_US, &mut fc, &vitals()).authentic);
    // A new stream 90 s behind the wall clock is a replay.
    let stale = signed_at(3, NOW_US - 90_000_000);
    assert!(!gw.ingest(0, &stale, NOW_US, &mut fc, &vitals()).authentic);
}
