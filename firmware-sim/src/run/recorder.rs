//! What `run` writes besides the trajectory: the input record (every
//! received datagram with its tick, for `--replay`) and the telemetry log
//! (`.tlog`: each frame after a big-endian microsecond Unix timestamp, as
//! MAVProxy writes it).

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;

/// What a recorded input is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A datagram (UDP) or a frame (TCP) received.
    Bytes = 0,
    /// A TCP connection opened on the link: its state starts afresh.
    Opened = 1,
}

/// One recorded input: tick, wall clock (us since the Unix epoch),
/// vehicle, link, what it is, bytes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Input {
    /// Tick before which it took effect.
    pub step: u64,
    /// Wall clock when it arrived, us since the Unix epoch.
    pub unix_us: u64,
    /// The vehicle it is for (0: the only one).
    pub vehicle: u8,
    /// Link it came on.
    pub link: u8,
    /// A datagram, or a connection's start.
    pub kind: Kind,
    /// The datagram (empty for a connection's start).
    pub bytes: Vec<u8>,
}

/// The head of a recording: a name and the format's version.
pub const MAGIC: &[u8; 7] = b"OMNIREC";
/// This format's version.
pub const VERSION: u8 = 2;
/// Length of a record's head: step, unix_us, vehicle, link, kind, length.
const HEAD: usize = 21;
/// Length of a version-1 record's head (no file head): step, unix_us, link, length.
const HEAD_V1: usize = 19;

/// The file's head, written once before the records.
pub fn write_head(w: &mut impl Write) -> std::io::Result<()> {
    w.write_all(MAGIC)?;
    w.write_all(&[VERSION])
}

/// Input record (version 2): `step u64 | unix_us u64 | vehicle u8 | link u8
/// | kind u8 | length u16 | bytes`, little endian.
pub fn write_input(w: &mut impl Write, i: &Input) -> std::io::Result<()> {
    w.write_all(&i.step.to_le_bytes())?;
    w.write_all(&i.unix_us.to_le_bytes())?;
    w.write_all(&[i.vehicle, i.link, i.kind as u8])?;
    w.write_all(&(i.bytes.len() as u16).to_le_bytes())?;
    w.write_all(&i.bytes)
}

/// A whole input record, checked: a cut or out-of-order record, or an
/// unknown version or kind, is named with its byte offset. A file without
/// a head is version 1 (one vehicle, datagrams only) and is read as such.
pub fn read_inputs(path: &Path) -> anyhow::Result<Vec<Input>> {
    let mut data = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut data))
        .with_context(|| format!("cannot read {}", path.display()))?;
    let name = path.display();
    let (v2, mut at) = match data.strip_prefix(&MAGIC[..]) {
        Some([VERSION, ..]) => (true, MAGIC.len() + 1),
        Some(rest) => anyhow::bail!(
            "{name}: recording format version {} (this omni-sitl reads 1 and {VERSION})",
            rest.first().map_or("missing".into(), |v| v.to_string())
        ),
        None => (false, 0),
    };
    let cut = |at: usize| format!("{name}: record at byte {at} is cut short");
    let mut out: Vec<Input> = Vec::new();
    while at < data.len() {
        let head_len = if v2 { HEAD } else { HEAD_V1 };
        let head = data.get(at..at + head_len).with_context(|| cut(at))?;
        let u64_at = |k: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&head[k..k + 8]);
            u64::from_le_bytes(b)
        };
        let (vehicle, link, kind) = if v2 {
            let kind = match head[18] {
                0 => Kind::Bytes,
                1 => Kind::Opened,
                k => anyhow::bail!("{name}: record at byte {at} is of unknown kind {k}"),
            };
            (head[16], head[17], kind)
        } else {
            (0, head[16], Kind::Bytes)
        };
        let len = usize::from(u16::from_le_bytes([head[head_len - 2], head[head_len - 1]]));
        let bytes = data
            .get(at + head_len..at + head_len + len)
            .with_context(|| cut(at))?;
        let input = Input {
            step: u64_at(0),
            unix_us: u64_at(8),
            vehicle,
            link,
            kind,
            bytes: bytes.to_vec(),
        };
        if out.last().is_some_and(|p| p.step > input.step) {
            anyhow::bail!("{name}: record at byte {at} goes back in time");
        }
        out.push(input);
        at += head_len + len;
    }
    Ok(out)
}

/// A buffered output file that keeps its first write error: the run
/// stops at once on it (`failed`), and `finish` names the file.
pub struct Output {
    path: PathBuf,
    w: BufWriter<std::fs::File>,
    error: Option<std::io::Error>,
}

impl Output {
    /// Creates the file.
    pub fn create(path: &Path) -> anyhow::Result<Output> {
        let f = std::fs::File::create(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Output {
            path: path.to_path_buf(),
            w: BufWriter::new(f),
            error: None,
        })
    }

    /// Writes, unless an earlier write failed.
    pub fn write_all(&mut self, bytes: &[u8]) {
        if self.error.is_none() {
            self.error = self.w.write_all(bytes).err();
        }
    }

    /// Flushes the buffer to the file, unless a write failed.
    pub fn flush(&mut self) {
        if self.error.is_none() {
            self.error = self.w.flush().err();
        }
    }

    /// Whether a write failed.
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// Flushes; the first write error, naming the file.
    pub fn finish(&mut self) -> anyhow::Result<()> {
        self.flush();
        match self.error.take() {
            Some(e) => Err(e).with_context(|| format!("cannot write {}", self.path.display())),
            None => Ok(()),
        }
    }
}

/// An output file, or none.
pub type Sink = Option<Output>;

/// Creates the file if a path is given.
pub fn create(path: &Option<PathBuf>) -> anyhow::Result<Sink> {
    path.as_deref().map(Output::create).transpose()
}

/// Creates the input recording, its head written, if a path is given.
pub fn create_record(path: &Option<PathBuf>) -> anyhow::Result<Sink> {
    let mut sink = create(path)?;
    if let Some(w) = sink.as_mut() {
        let mut head = Vec::new();
        write_head(&mut head)?;
        w.write_all(&head);
    }
    Ok(sink)
}

/// One frame into a tlog, stamped with the wall clock (us).
pub fn tlog_write(tlog: &mut Sink, unix_us: u64, bytes: &[u8]) {
    if let Some(w) = tlog {
        w.write_all(&unix_us.to_be_bytes());
        w.write_all(bytes);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(step: u64, kind: Kind, bytes: Vec<u8>) -> Input {
        Input {
            step,
            unix_us: 42,
            vehicle: 0,
            link: 1,
            kind,
            bytes,
        }
    }

    #[test]
    fn records_read_back_and_a_cut_one_is_named() {
        let dir = std::env::temp_dir().join(format!("omni-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("in.rec");
        let inputs = [
            input(3, Kind::Bytes, vec![1u8, 2, 3]),
            input(3, Kind::Opened, vec![]),
            input(9, Kind::Bytes, vec![7; 300]),
        ];
        let mut buf = Vec::new();
        write_head(&mut buf).unwrap();
        for i in &inputs {
            write_input(&mut buf, i).unwrap();
        }
        std::fs::write(&path, &buf).unwrap();
        assert_eq!(read_inputs(&path).unwrap(), inputs);
        std::fs::write(&path, &buf[..buf.len() - 1]).unwrap();
        let err = read_inputs(&path).unwrap_err().to_string();
        assert!(err.ends_with("record at byte 53 is cut short"), "{err}");
        // Version 1: no head, no vehicle or kind.
        let mut v1 = Vec::new();
        v1.extend_from_slice(&5u64.to_le_bytes());
        v1.extend_from_slice(&42u64.to_le_bytes());
        v1.extend_from_slice(&[1, 2, 0, 9, 8]);
        std::fs::write(&path, &v1).unwrap();
        assert_eq!(
            read_inputs(&path).unwrap(),
            [input(5, Kind::Bytes, vec![9, 8])]
        );
        std::fs::write(&path, b"OMNIREC\x07").unwrap();
        let err = read_inputs(&path).unwrap_err().to_string();
        assert!(err.contains("format version 7"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
