use super::*;

/// A request payload: seq, session, opcode, size, offset, data.
fn request(
    seq: u16,
    session: u8,
    opcode: u8,
    offset: u32,
    data: &[u8],
) -> FILE_TRANSFER_PROTOCOL_DATA {
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.to_le_bytes());
    payload[2] = session;
    payload[3] = opcode;
    payload[4] = data.len() as u8;
    payload[8..12].copy_from_slice(&offset.to_le_bytes());
    payload[12..12 + data.len()].copy_from_slice(data);
    FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: 1,
        target_component: 1,
        payload,
    }
}

/// (seq, session, opcode, req_opcode, burst_complete, offset, data).
fn reply(m: &MavMessage) -> (u16, u8, u8, u8, u8, u32, Vec<u8>) {
    let MavMessage::FILE_TRANSFER_PROTOCOL(f) = m else {
        panic!("{m:?}")
    };
    assert_eq!((f.target_system, f.target_component), (255, 190));
    let p = &f.payload;
    let size = usize::from(p[4]);
    (
        u16::from_le_bytes([p[0], p[1]]),
        p[2],
        p[3],
        p[5],
        p[6],
        u32::from_le_bytes([p[8], p[9], p[10], p[11]]),
        p[12..12 + size].to_vec(),
    )
}

const GCS: (u8, u8) = (255, 190);

#[test]
fn lists_the_root_and_nak_unknown_paths_and_opcodes_at_once() {
    let (mut ftp, p) = (Ftp::default(), Params::default());
    let out = ftp.handle(&request(7, 0, op::LIST_DIRECTORY, 0, b"/"), GCS, &p, None);
    let (seq, _, opcode, req, _, _, data) = reply(&out[0]);
    assert_eq!((seq, opcode, req), (8, op::ACK, op::LIST_DIRECTORY));
    let size = parameters_file(&p).len();
    assert_eq!(data, format!("Dlogs\0F{PARAMETERS}\t{size}\0").into_bytes());
    // Past the last entry, and the empty logs folder: end of file.
    for (path, offset) in [(&b"/"[..], 2), (b"/logs", 0), (b"logs/", 0)] {
        let out = ftp.handle(
            &request(1, 0, op::LIST_DIRECTORY, offset, path),
            GCS,
            &p,
            None,
        );
        assert_eq!(reply(&out[0]).6, vec![Nak::EndOfFile as u8]);
    }
    for (opcode, path, nak) in [
        (
            op::OPEN_FILE_RO,
            &b"@PARAM/param.pck?withdefaults=1"[..],
            Nak::FileNotFound,
        ),
        (op::LIST_DIRECTORY, b"/fs/microsd", Nak::FileNotFound),
        (op::CREATE_FILE, b"/x", Nak::FileProtected),
        (42, b"", Nak::UnknownCommand),
        (op::READ_FILE, b"", Nak::InvalidSession),
    ] {
        let out = ftp.handle(&request(3, 0, opcode, 0, path), GCS, &p, None);
        let (seq, _, code, req, _, _, data) = reply(&out[0]);
        assert_eq!((out.len(), seq, code, req), (1, 4, op::NAK, opcode));
        assert_eq!(data, vec![nak as u8], "{opcode}");
    }
}

#[test]
fn a_file_read_in_pieces_and_in_a_burst_is_the_file() {
    let (mut ftp, p) = (Ftp::default(), Params::default());
    let file = parameters_file(&p);
    assert!(String::from_utf8_lossy(&file).contains("1\t1\tPOS_KP\t108.0"));
    let out = ftp.handle(
        &request(0, 0, op::OPEN_FILE_RO, 0, b"/parameters.params"),
        GCS,
        &p,
        None,
    );
    let (_, session, opcode, _, _, _, size) = reply(&out[0]);
    assert_eq!(opcode, op::ACK);
    assert_eq!(size, (file.len() as u32).to_le_bytes().to_vec());
    // Read 100 bytes at a time until end of file.
    let (mut got, mut offset) = (Vec::new(), 0u32);
    loop {
        let mut r = request(9, session, op::READ_FILE, offset, &[]);
        r.payload[4] = 100;
        let (_, _, code, _, _, at, data) = reply(&ftp.handle(&r, GCS, &p, None)[0]);
        if code == op::NAK {
            assert_eq!(data, vec![Nak::EndOfFile as u8]);
            break;
        }
        assert_eq!(at, offset);
        offset += data.len() as u32;
        got.extend(data);
    }
    assert_eq!(got, file);
    // A burst: every payload full but the last, which completes it.
    let out = ftp.handle(
        &request(20, session, op::BURST_READ_FILE, 0, &[]),
        GCS,
        &p,
        None,
    );
    let parts: Vec<_> = out.iter().map(reply).collect();
    let burst: Vec<u8> = parts.iter().flat_map(|r| r.6.clone()).collect();
    assert_eq!(burst, file);
    assert!(parts[..parts.len() - 1]
        .iter()
        .all(|r| r.4 == 0 && r.6.len() == DATA));
    assert_eq!(parts.last().map(|r| r.4), Some(1));
    assert_eq!(
        parts.iter().map(|r| r.0).collect::<Vec<_>>(),
        (21..21 + parts.len() as u16).collect::<Vec<_>>()
    );
    // The CRC, then the session closed: reads refused.
    let out = ftp.handle(
        &request(30, 0, op::CALC_FILE_CRC32, 0, b"parameters.params"),
        GCS,
        &p,
        None,
    );
    assert_eq!(
        reply(&out[0]).6,
        crc32_part(0, &file).to_le_bytes().to_vec()
    );
    let out = ftp.handle(
        &request(31, session, op::TERMINATE_SESSION, 0, &[]),
        GCS,
        &p,
        None,
    );
    assert_eq!(reply(&out[0]).2, op::ACK);
    let out = ftp.handle(&request(32, session, op::READ_FILE, 0, &[]), GCS, &p, None);
    assert_eq!(reply(&out[0]).6, vec![Nak::InvalidSession as u8]);
}

#[test]
fn sessions_run_out_and_a_reset_frees_them() {
    let (mut ftp, p) = (Ftp::default(), Params::default());
    let open = |s: u8| request(0, s, op::OPEN_FILE_RO, 0, b"parameters.params");
    for s in 0..SESSIONS as u8 {
        let (_, session, code, ..) = reply(&ftp.handle(&open(s + 70), GCS, &p, None)[0]);
        assert_eq!((session, code), (s + 70, op::ACK), "the client's number");
    }
    // The same number again reopens; a fifth is refused.
    assert_eq!(reply(&ftp.handle(&open(70), GCS, &p, None)[0]).2, op::ACK);
    let full = reply(&ftp.handle(&open(9), GCS, &p, None)[0]);
    assert_eq!(full.6, vec![Nak::NoSessionsAvailable as u8]);
    ftp.handle(&request(0, 0, op::RESET_SESSIONS, 0, &[]), GCS, &p, None);
    assert_eq!(reply(&ftp.handle(&open(9), GCS, &p, None)[0]).2, op::ACK);
}

/// Two logs, one of 500 bytes.
struct Two;

impl LogFiles for Two {
    fn list(&self) -> Vec<(String, u32)> {
        vec![("a.ulg".into(), 500), ("b.ulg".into(), 3)]
    }
    fn read(&self, name: &str) -> Option<Vec<u8>> {
        match name {
            "a.ulg" => Some((0..500).map(|i| i as u8).collect()),
            "b.ulg" => Some(vec![1, 2, 3]),
            _ => None,
        }
    }
}

#[test]
fn the_logs_folder_lists_and_opens_the_shells_logs() {
    let (mut ftp, p) = (Ftp::default(), Params::default());
    let logs: Option<&dyn LogFiles> = Some(&Two);
    let out = ftp.handle(
        &request(1, 0, op::LIST_DIRECTORY, 0, b"/logs/"),
        GCS,
        &p,
        logs,
    );
    assert_eq!(reply(&out[0]).6, b"Fa.ulg\t500\0Fb.ulg\t3\0".to_vec());
    let out = ftp.handle(
        &request(1, 0, op::LIST_DIRECTORY, 0, b"/logs"),
        GCS,
        &p,
        None,
    );
    assert_eq!(
        reply(&out[0]).6,
        vec![Nak::EndOfFile as u8],
        "none kept: empty"
    );
    let out = ftp.handle(
        &request(2, 4, op::OPEN_FILE_RO, 0, b"/logs/a.ulg"),
        GCS,
        &p,
        logs,
    );
    assert_eq!(reply(&out[0]).6, 500u32.to_le_bytes().to_vec());
    let out = ftp.handle(&request(3, 4, op::BURST_READ_FILE, 0, &[]), GCS, &p, logs);
    let got: Vec<u8> = out.iter().flat_map(|m| reply(m).6).collect();
    assert_eq!(got, (0..500).map(|i| i as u8).collect::<Vec<_>>());
    for bad in [&b"/logs/c.ulg"[..], b"/logs/", b"/logs/a/b"] {
        let out = ftp.handle(&request(5, 5, op::OPEN_FILE_RO, 0, bad), GCS, &p, logs);
        assert_eq!(reply(&out[0]).6, vec![Nak::FileNotFound as u8], "{bad:?}");
    }
    let out = ftp.handle(
        &request(6, 0, op::CALC_FILE_CRC32, 0, b"logs/b.ulg"),
        GCS,
        &p,
        logs,
    );
    assert_eq!(
        reply(&out[0]).6,
        crc32_part(0, &[1, 2, 3]).to_le_bytes().to_vec()
    );
}
