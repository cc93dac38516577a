//! What `run` writes besides the trajectory: the input record (every
//! received datagram with its tick, for `--replay`) and the telemetry log
//! (`.tlog`: each frame after a big-endian microsecond Unix timestamp, as
//! MAVProxy writes it).

use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;

/// One recorded input: tick, wall clock (us since the Unix epoch), link, bytes.
#[derive(Debug)]
pub struct Input {
    /// Tick before which it took effect.
    pub step: u64,
    /// Wall clock when it arrived, us since the Unix epoch.
    pub unix_us: u64,
    /// Link it came on.
    pub link: u8,
    /// The datagram.
    pub bytes: Vec<u8>,
}

/// Length of a record's head: step, unix_us, link, length.
const HEAD: usize = 19;

/// Input record: `step u64 | unix_us u64 | link u8 | length u16 | bytes`, little endian.
pub fn write_input(w: &mut impl Write, i: &Input) -> std::io::Result<()> {
    w.write_all(&i.step.to_le_bytes())?;
    w.write_all(&i.unix_us.to_le_bytes())?;
    w.write_all(&[i.link])?;
    w.write_all(&(i.bytes.len() as u16).to_le_bytes())?;
    w.write_all(&i.bytes)
}

/// A whole input record, checked: a cut or out-of-order record is named
/// with its byte offset.
pub fn read_inputs(path: &Path) -> anyhow::Result<Vec<Input>> {
    let mut data = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut data))
        .with_context(|| format!("cannot read {}", path.display()))?;
    let cut = |at: usize| format!("{}: record at byte {at} is cut short", path.display());
    let mut out: Vec<Input> = Vec::new();
    let mut at = 0usize;
    while at < data.len() {
        let head = data.get(at..at + HEAD).with_context(|| cut(at))?;
        let u64_at = |k: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&head[k..k + 8]);
            u64::from_le_bytes(b)
        };
        let len = usize::from(u16::from_le_bytes([head[17], head[18]]));
        let bytes = data
            .get(at + HEAD..at + HEAD + len)
            .with_context(|| cut(at))?;
        let input = Input {
            step: u64_at(0),
            unix_us: u64_at(8),
            link: head[16],
            bytes: bytes.to_vec(),
        };
        if out.last().is_some_and(|p| p.step > input.step) {
            anyhow::bail!("{}: record at byte {at} goes back in time", path.display());
        }
        out.push(input);
        at += HEAD + len;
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

    #[test]
    fn records_read_back_and_a_cut_one_is_named() {
        let dir = std::env::temp_dir().join(format!("omni-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("in.rec");
        let mut buf = Vec::new();
        for (step, bytes) in [(3u64, vec![1u8, 2, 3]), (3, vec![]), (9, vec![7; 300])] {
            let i = Input {
                step,
                unix_us: 42,
                link: 1,
                bytes,
            };
            write_input(&mut buf, &i).unwrap();
        }
        std::fs::write(&path, &buf).unwrap();
        let back = read_inputs(&path).unwrap();
        assert_eq!(back.iter().map(|i| i.step).collect::<Vec<_>>(), [3, 3, 9]);
        assert_eq!(back[2].bytes.len(), 300);
        std::fs::write(&path, &buf[..buf.len() - 1]).unwrap();
        let err = read_inputs(&path).unwrap_err().to_string();
        assert!(err.ends_with("record at byte 41 is cut short"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
