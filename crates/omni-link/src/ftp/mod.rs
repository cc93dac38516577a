//! MAVLink FTP (FILE_TRANSFER_PROTOCOL) over a small read-only file system:
//!
//! ```text
//! /                   the root
//! /logs/              flight logs: the shell's ULog files ([`LogFiles`]), if it keeps any
//! /parameters.params  the parameters now, in QGroundControl's file format
//! ```
//!
//! As PX4's server: list, open, read, burst read, CRC32, terminate and reset
//! sessions; writes are refused (FileProtected), unknown paths get
//! FileNotFound at once (MAVProxy asks for `@PARAM/param.pck` at connect and
//! waited 11 s for an answer), unknown opcodes UnknownCommand. Each reply's
//! sequence number is the request's plus one, addressed to its sender.

use mavlink::common::*;
use omni_control::params::{ParamType, Params, MAV_SYS_ID};

use crate::param::crc32_part;

/// Bytes of data a payload carries.
const DATA: usize = 239;
/// Open files at once.
const SESSIONS: usize = 4;
/// Payloads in one burst (a client asks for the rest with another).
const BURST: usize = 64;

/// Operations (MAVLink FTP opcodes).
mod op {
    pub const TERMINATE_SESSION: u8 = 1;
    pub const RESET_SESSIONS: u8 = 2;
    pub const LIST_DIRECTORY: u8 = 3;
    pub const OPEN_FILE_RO: u8 = 4;
    pub const READ_FILE: u8 = 5;
    pub const CREATE_FILE: u8 = 6;
    pub const CALC_FILE_CRC32: u8 = 14;
    pub const BURST_READ_FILE: u8 = 15;
    pub const ACK: u8 = 128;
    pub const NAK: u8 = 129;
}

/// NAK error codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Nak {
    InvalidDataSize = 3,
    InvalidSession = 4,
    NoSessionsAvailable = 5,
    EndOfFile = 6,
    UnknownCommand = 7,
    FileProtected = 9,
    FileNotFound = 10,
}

/// A request's header fields and data.
#[derive(Debug, Clone, PartialEq)]
struct Request {
    seq: u16,
    session: u8,
    opcode: u8,
    offset: u32,
    size: u8,
    data: Vec<u8>,
}

impl Request {
    /// The header of a payload (seq, session, opcode, size, req_opcode,
    /// burst_complete, padding, offset) and its data.
    fn parse(p: &[u8; 251]) -> Request {
        let size = p[4];
        Request {
            seq: u16::from_le_bytes([p[0], p[1]]),
            session: p[2],
            opcode: p[3],
            offset: u32::from_le_bytes([p[8], p[9], p[10], p[11]]),
            size,
            data: p[12..12 + usize::from(size).min(DATA)].to_vec(),
        }
    }

    /// The path in the data (up to a NUL).
    fn path(&self) -> String {
        let end = self
            .data
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(self.data.len());
        String::from_utf8_lossy(&self.data[..end]).into_owned()
    }
}

/// The flight logs a shell keeps, served read-only under /logs/.
pub trait LogFiles {
    /// Each log's file name and size in bytes, oldest first.
    fn list(&self) -> Vec<(String, u32)>;
    /// A log's bytes as they are now (None: no such log, or unreadable).
    fn read(&self, name: &str) -> Option<Vec<u8>>;
}

/// What a path names.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Node {
    Root,
    Logs,
    Parameters,
    /// A file in /logs/ (its name).
    Log(String),
}

/// The node of a path ("/", "", "/logs/", "parameters.params",
/// "/logs/NAME", ...); a log's name is not checked here.
fn node(path: &str) -> Option<Node> {
    match path.trim_matches('/') {
        "" | "." => Some(Node::Root),
        "logs" => Some(Node::Logs),
        PARAMETERS => Some(Node::Parameters),
        other => match other.strip_prefix("logs/") {
            Some(name) if !name.is_empty() && !name.contains('/') => Some(Node::Log(name.into())),
            _ => None,
        },
    }
}

/// The bytes of a file node (None: not a file, or no such log).
fn content(n: &Node, p: &Params, logs: Option<&dyn LogFiles>) -> Option<Vec<u8>> {
    match n {
        Node::Parameters => Some(parameters_file(p)),
        Node::Log(name) => logs?.read(name),
        Node::Root | Node::Logs => None,
    }
}

/// The parameter file's name.
const PARAMETERS: &str = "parameters.params";

/// The parameters in QGroundControl's file format: vehicle id, component
/// id, name, value, MAV_PARAM_TYPE, tab-separated.
pub fn parameters_file(p: &Params) -> Vec<u8> {
    let id = p.get(MAV_SYS_ID);
    let mut s = format!(
        "# Onboard parameters for Vehicle {id}\n#\n# Vehicle-Id Component-Id Name Value Type\n"
    );
    for (spec, value) in p.iter() {
        let (v, ty) = match spec.ty {
            ParamType::Float => (format!("{:.18}", value as f32), 9),
            ParamType::Int => (format!("{}", value as i64), 6),
        };
        s.push_str(&format!("{id}\t1\t{}\t{v}\t{ty}\n", spec.name));
    }
    s.into_bytes()
}

/// A directory's entries as FTP lists them ("F<name>\t<size>", "D<name>").
fn entries(n: &Node, p: &Params, logs: Option<&dyn LogFiles>) -> Vec<String> {
    match n {
        Node::Root => vec![
            "Dlogs".to_string(),
            format!("F{PARAMETERS}\t{}", parameters_file(p).len()),
        ],
        Node::Logs => logs
            .map(|l| l.list())
            .unwrap_or_default()
            .into_iter()
            .map(|(name, size)| format!("F{name}\t{size}"))
            .collect(),
        Node::Parameters | Node::Log(_) => Vec::new(),
    }
}

/// The FTP server of one link: its open files (the content as opened),
/// each under the session number its OpenFileRO carried. Echoing the
/// client's number serves both kinds of client: MAVSDK uses the number an
/// ACK gives, MAVProxy routes replies by the number it chose.
#[derive(Debug, Clone, Default)]
pub struct Ftp {
    sessions: Vec<(u8, Vec<u8>)>,
}

impl Ftp {
    /// The replies to one FILE_TRANSFER_PROTOCOL (a burst read: several).
    pub fn handle(
        &mut self,
        m: &FILE_TRANSFER_PROTOCOL_DATA,
        to: (u8, u8),
        p: &Params,
        logs: Option<&dyn LogFiles>,
    ) -> Vec<MavMessage> {
        let r = Request::parse(&m.payload);
        let reply = |body: Result<(u8, u32, Vec<u8>), Nak>| frame(&r, r.seq, to, body, false);
        match r.opcode {
            op::LIST_DIRECTORY => vec![reply(list(&r, p, logs))],
            op::OPEN_FILE_RO => vec![reply(self.open(&r, p, logs))],
            op::READ_FILE => vec![reply(self.read(&r, r.offset))],
            op::BURST_READ_FILE => self.burst(&r, to),
            op::CALC_FILE_CRC32 => vec![reply(crc(&r, p, logs))],
            op::TERMINATE_SESSION => vec![reply(self.terminate(&r))],
            op::RESET_SESSIONS => {
                self.sessions.clear();
                vec![reply(Ok((r.session, 0, Vec::new())))]
            }
            o if (op::CREATE_FILE..=13).contains(&o) => vec![reply(Err(Nak::FileProtected))],
            _ => vec![reply(Err(Nak::UnknownCommand))],
        }
    }

    fn open(
        &mut self,
        r: &Request,
        p: &Params,
        logs: Option<&dyn LogFiles>,
    ) -> Result<(u8, u32, Vec<u8>), Nak> {
        let n = node(&r.path()).ok_or(Nak::FileNotFound)?;
        let content = content(&n, p, logs).ok_or(Nak::FileNotFound)?;
        let size = (content.len() as u32).to_le_bytes().to_vec();
        // The same number again opens afresh.
        self.sessions.retain(|(id, _)| *id != r.session);
        if self.sessions.len() >= SESSIONS {
            return Err(Nak::NoSessionsAvailable);
        }
        self.sessions.push((r.session, content));
        Ok((r.session, 0, size))
    }

    /// `size` bytes (at most a payload's) of an open file from `offset`.
    fn read(&self, r: &Request, offset: u32) -> Result<(u8, u32, Vec<u8>), Nak> {
        let file = self.file(r.session)?;
        let start = offset as usize;
        if start >= file.len() {
            return Err(Nak::EndOfFile);
        }
        let want = if r.size == 0 {
            DATA
        } else {
            usize::from(r.size).min(DATA)
        };
        let end = (start + want).min(file.len());
        Ok((r.session, offset, file[start..end].to_vec()))
    }

    /// The rest of a file from the offset, a payload each (at most
    /// [`BURST`]), the last marked burst_complete; a NAK EndOfFile when
    /// nothing is left. Sequence numbers go on from the request's.
    fn burst(&self, r: &Request, to: (u8, u8)) -> Vec<MavMessage> {
        let mut out = Vec::new();
        let mut offset = r.offset;
        for k in 0..BURST {
            let seq = r.seq.wrapping_add(k as u16);
            match self.read(r, offset) {
                Ok((session, at, data)) => {
                    let len = self.file(session).map_or(0, Vec::len);
                    let last = at as usize + data.len() >= len || k + 1 == BURST;
                    offset = at + data.len() as u32;
                    out.push(frame(r, seq, to, Ok((session, at, data)), last));
                    if last {
                        break;
                    }
                }
                Err(e) => {
                    out.push(frame(r, seq, to, Err(e), true));
                    break;
                }
            }
        }
        out
    }

    fn terminate(&mut self, r: &Request) -> Result<(u8, u32, Vec<u8>), Nak> {
        self.file(r.session)?;
        self.sessions.retain(|(id, _)| *id != r.session);
        Ok((r.session, 0, Vec::new()))
    }

    fn file(&self, session: u8) -> Result<&Vec<u8>, Nak> {
        self.sessions
            .iter()
            .find(|(id, _)| *id == session)
            .map(|(_, f)| f)
            .ok_or(Nak::InvalidSession)
    }
}

/// ListDirectory: the entries from index `offset` that fit in a payload,
/// each NUL-terminated; EndOfFile past the last.
fn list(r: &Request, p: &Params, logs: Option<&dyn LogFiles>) -> Result<(u8, u32, Vec<u8>), Nak> {
    let n = node(&r.path()).ok_or(Nak::FileNotFound)?;
    if !matches!(n, Node::Root | Node::Logs) {
        return Err(Nak::FileNotFound);
    }
    let mut data = Vec::new();
    for e in entries(&n, p, logs).iter().skip(r.offset as usize) {
        if data.len() + e.len() + 1 > DATA {
            break;
        }
        data.extend_from_slice(e.as_bytes());
        data.push(0);
    }
    if data.is_empty() {
        return Err(Nak::EndOfFile);
    }
    Ok((r.session, r.offset, data))
}

/// CalcFileCRC32: PX4's CRC-32 (as its parameter hash) of a whole file.
fn crc(r: &Request, p: &Params, logs: Option<&dyn LogFiles>) -> Result<(u8, u32, Vec<u8>), Nak> {
    let n = node(&r.path()).ok_or(Nak::FileNotFound)?;
    match content(&n, p, logs) {
        Some(bytes) => Ok((r.session, 0, crc32_part(0, &bytes).to_le_bytes().to_vec())),
        None if matches!(n, Node::Root | Node::Logs) => Err(Nak::InvalidDataSize),
        None => Err(Nak::FileNotFound),
    }
}

/// A reply to `r` (sequence number `seq` + 1): ACK with (session, offset,
/// data), or NAK with its code.
fn frame(
    r: &Request,
    seq: u16,
    to: (u8, u8),
    body: Result<(u8, u32, Vec<u8>), Nak>,
    burst_complete: bool,
) -> MavMessage {
    let (opcode, session, offset, data) = match body {
        Ok((session, offset, data)) => (op::ACK, session, offset, data),
        Err(e) => (op::NAK, r.session, 0, vec![e as u8]),
    };
    let mut payload = [0u8; 251];
    payload[0..2].copy_from_slice(&seq.wrapping_add(1).to_le_bytes());
    payload[2] = session;
    payload[3] = opcode;
    payload[4] = data.len() as u8;
    payload[5] = r.opcode;
    payload[6] = u8::from(burst_complete);
    payload[8..12].copy_from_slice(&offset.to_le_bytes());
    payload[12..12 + data.len()].copy_from_slice(&data);
    MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
        target_network: 0,
        target_system: to.0,
        target_component: to.1,
        payload,
    })
}

#[cfg(test)]
mod tests;
