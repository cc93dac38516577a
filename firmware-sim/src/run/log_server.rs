//! The log protocol's file half: the ULog files in the folder of `--ulog`
//! (this run's, which grows as it flies, and earlier runs'), listed oldest
//! first and sent as LOG_DATA, [`PER_TICK`] messages a tick per link, so a
//! download never floods a socket. Without `--ulog` there are no logs.
//! LOG_ERASE is refused with a STATUSTEXT: the logs are the host's files.
//! The same folder is FTP's /logs/ ([`LogFolder`] as the gateway's [`LogFiles`]).

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::UNIX_EPOCH;

use mavlink::common::MavMessage;
use omni_link::ftp::LogFiles;
use omni_link::logs::{self, LogEntry, LogRequest, DATA_LEN};

/// LOG_DATA messages sent per tick per link (at 1 kHz: 1.4 MB/s of log a
/// second of simulation time).
pub const PER_TICK: usize = 16;

/// A download under way on one link.
struct Transfer {
    id: u16,
    file: File,
    next: u32,
    end: u32,
    to: Option<SocketAddr>,
}

/// The .ulg files of one folder.
#[derive(Debug, Clone)]
pub struct LogFolder {
    dir: PathBuf,
}

impl LogFolder {
    /// The folder of the log file `ulog`.
    pub fn of(ulog: &Path) -> LogFolder {
        let dir = match ulog.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        LogFolder { dir }
    }

    /// Each .ulg file with its entry, oldest first (then by name).
    pub fn scan(&self) -> Vec<(PathBuf, LogEntry)> {
        let mut found: Vec<(u32, PathBuf, u32)> = std::fs::read_dir(&self.dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x == "ulg"))
            .filter_map(|e| {
                let meta = e.metadata().ok().filter(|m| m.is_file())?;
                let time = meta
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(UNIX_EPOCH).ok())
                    .map_or(0, |d| d.as_secs() as u32);
                Some((time, e.path(), meta.len().min(u64::from(u32::MAX)) as u32))
            })
            .collect();
        found.sort();
        found
            .into_iter()
            .map(|(time_utc, p, size)| (p, LogEntry { size, time_utc }))
            .collect()
    }
}

impl LogFiles for LogFolder {
    fn list(&self) -> Vec<(String, u32)> {
        self.scan()
            .into_iter()
            .filter_map(|(p, e)| Some((p.file_name()?.to_str()?.to_string(), e.size)))
            .collect()
    }

    fn read(&self, name: &str) -> Option<Vec<u8>> {
        // Only a name the listing gives: no other path is reachable.
        let (path, _) = self
            .scan()
            .into_iter()
            .find(|(p, _)| p.file_name().is_some_and(|n| n == name))?;
        std::fs::read(path).ok()
    }
}

/// The logs served, and each link's download.
pub struct LogServer {
    folder: Option<LogFolder>,
    /// The files as last listed (ids are indices).
    listed: Vec<PathBuf>,
    transfers: Vec<Option<Transfer>>,
}

impl LogServer {
    /// Serves the .ulg files of `folder` (none if not given) on `links` links.
    pub fn new(folder: Option<LogFolder>, links: usize) -> LogServer {
        LogServer {
            folder,
            listed: Vec::new(),
            transfers: (0..links).map(|_| None).collect(),
        }
    }

    /// The entries of the folder's logs, oldest first; their paths kept as the ids.
    fn scan(&mut self) -> Vec<LogEntry> {
        let found = self
            .folder
            .as_ref()
            .map(LogFolder::scan)
            .unwrap_or_default();
        self.listed = found.iter().map(|(p, _)| p.clone()).collect();
        found.into_iter().map(|(_, e)| e).collect()
    }

    /// The replies to a request from `from` on `link` now (data follows in [`LogServer::due`]).
    pub fn serve(
        &mut self,
        link: usize,
        request: LogRequest,
        from: Option<SocketAddr>,
    ) -> Vec<MavMessage> {
        match request {
            LogRequest::List { start, end } => {
                let entries = self.scan();
                logs::entries(start, end, &entries)
            }
            LogRequest::Data { id, ofs, count } => self.start(link, id, ofs, count, from),
            LogRequest::End => {
                self.set(link, None);
                vec![]
            }
            LogRequest::Erase => omni_link::statustext(
                true,
                "log erase refused: the logs are files of the host; delete them there",
            ),
        }
    }

    fn set(&mut self, link: usize, t: Option<Transfer>) {
        if self.transfers.len() <= link {
            self.transfers.resize_with(link + 1, || None);
        }
        self.transfers[link] = t;
    }

    /// A link (re)opened for a new peer: no download under way on it.
    pub fn reset_link(&mut self, link: usize) {
        self.set(link, None);
    }

    /// A download of `count` bytes of log `id` from `ofs`; nothing there
    /// (an unknown id, an offset at or past the end): one empty LOG_DATA.
    fn start(
        &mut self,
        link: usize,
        id: u16,
        ofs: u32,
        count: u32,
        to: Option<SocketAddr>,
    ) -> Vec<MavMessage> {
        if self.listed.is_empty() {
            self.scan();
        }
        let opened = self.listed.get(usize::from(id)).and_then(|p| {
            let file = File::open(p).ok()?;
            let len = file.metadata().ok()?.len().min(u64::from(u32::MAX)) as u32;
            Some((file, len))
        });
        match opened {
            Some((file, len)) if ofs < len => {
                let end = ofs.saturating_add(count).min(len);
                let t = Transfer {
                    id,
                    file,
                    next: ofs,
                    end,
                    to,
                };
                self.set(link, Some(t));
                vec![]
            }
            _ => {
                self.set(link, None);
                vec![logs::data(id, ofs, &[])]
            }
        }
    }

    /// The LOG_DATA due on `link` this tick, and whom they go to.
    pub fn due(&mut self, link: usize) -> (Vec<MavMessage>, Option<SocketAddr>) {
        let Some(Some(t)) = self.transfers.get_mut(link) else {
            return (Vec::new(), None);
        };
        let to = t.to;
        let mut out = Vec::new();
        let mut buf = [0u8; DATA_LEN];
        let mut done = false;
        while out.len() < PER_TICK && !done {
            let want = (t.end - t.next).min(DATA_LEN as u32) as usize;
            let read = t
                .file
                .seek(SeekFrom::Start(u64::from(t.next)))
                .and_then(|_| t.file.read(&mut buf[..want]));
            match read {
                Ok(n) if n > 0 => {
                    out.push(logs::data(t.id, t.next, &buf[..n]));
                    t.next += n as u32;
                    done = t.next >= t.end;
                }
                // The file ended early or could not be read: the end.
                _ => {
                    out.push(logs::data(t.id, t.next, &[]));
                    done = true;
                }
            }
        }
        if done {
            self.set(link, None);
        }
        (out, to)
    }
}
