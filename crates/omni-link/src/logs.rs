//! The log protocol (LOG_REQUEST_LIST, LOG_REQUEST_DATA, LOG_ERASE,
//! LOG_REQUEST_END), its pure half: a request read for the shell, which
//! holds the files ([`LogRequest`]), and the replies built from what the
//! shell found ([`entries`], [`data`]). Log ids are 0-based, as PX4 and
//! MAVSDK number them; no logs is PX4's answer for none (one LOG_ENTRY of
//! id 0 with num_logs 0).

use mavlink::common::*;

/// Bytes of log one LOG_DATA carries.
pub const DATA_LEN: usize = 90;

/// A log-protocol request, as the shell serves it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogRequest {
    /// The entries with ids `start..=end`.
    List {
        /// First id.
        start: u16,
        /// Last id (0xffff: all).
        end: u16,
    },
    /// `count` bytes of log `id` from byte `ofs` (0xffffffff: to its end).
    Data {
        /// Log id.
        id: u16,
        /// First byte.
        ofs: u32,
        /// Bytes asked for.
        count: u32,
    },
    /// Erase every log.
    Erase,
    /// Stop sending data.
    End,
}

/// The request in a log-protocol message (None: not one).
pub fn request(m: &MavMessage) -> Option<LogRequest> {
    Some(match m {
        MavMessage::LOG_REQUEST_LIST(r) => LogRequest::List {
            start: r.start,
            end: r.end,
        },
        MavMessage::LOG_REQUEST_DATA(r) => LogRequest::Data {
            id: r.id,
            ofs: r.ofs,
            count: r.count,
        },
        MavMessage::LOG_ERASE(_) => LogRequest::Erase,
        MavMessage::LOG_REQUEST_END(_) => LogRequest::End,
        _ => return None,
    })
}

/// A log the shell serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogEntry {
    /// Size, bytes.
    pub size: u32,
    /// When it was last written, s since the Unix epoch (0: unknown).
    pub time_utc: u32,
}

/// The LOG_ENTRYs for ids `start..=end` of `logs` (none there: PX4's one
/// entry of id 0 with num_logs 0; a range past the last id: nothing).
pub fn entries(start: u16, end: u16, logs: &[LogEntry]) -> Vec<MavMessage> {
    let n = logs.len().min(usize::from(u16::MAX)) as u16;
    if n == 0 {
        return vec![MavMessage::LOG_ENTRY(LOG_ENTRY_DATA::default())];
    }
    (start..=end.min(n - 1))
        .map(|id| {
            let e = logs[usize::from(id)];
            MavMessage::LOG_ENTRY(LOG_ENTRY_DATA {
                time_utc: e.time_utc,
                size: e.size,
                id,
                num_logs: n,
                last_log_num: n - 1,
            })
        })
        .collect()
}

/// One LOG_DATA: `bytes` (at most [`DATA_LEN`]; none: the end) of log `id` at `ofs`.
pub fn data(id: u16, ofs: u32, bytes: &[u8]) -> MavMessage {
    let count = bytes.len().min(DATA_LEN);
    let mut d = [0u8; DATA_LEN];
    d[..count].copy_from_slice(&bytes[..count]);
    MavMessage::LOG_DATA(LOG_DATA_DATA {
        ofs,
        id,
        count: count as u8,
        data: d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn none_is_one_empty_entry_and_a_range_is_clipped_to_the_logs() {
        let [MavMessage::LOG_ENTRY(e)] = &entries(0, 0xffff, &[])[..] else {
            panic!()
        };
        assert_eq!((e.id, e.num_logs, e.last_log_num, e.size), (0, 0, 0, 0));
        let logs = [
            LogEntry {
                size: 10,
                time_utc: 5,
            },
            LogEntry {
                size: 20,
                time_utc: 6,
            },
        ];
        let got: Vec<(u16, u32, u16, u16)> = entries(0, 0xffff, &logs)
            .into_iter()
            .map(|m| match m {
                MavMessage::LOG_ENTRY(e) => (e.id, e.size, e.num_logs, e.last_log_num),
                _ => panic!(),
            })
            .collect();
        assert_eq!(got, [(0, 10, 2, 1), (1, 20, 2, 1)]);
        assert_eq!(entries(1, 1, &logs).len(), 1);
        assert!(entries(2, 9, &logs).is_empty(), "past the last id");
    }

    #[test]
    fn data_carries_at_most_ninety_bytes_and_none_is_the_end() {
        let MavMessage::LOG_DATA(d) = data(3, 180, &[7u8; 200]) else {
            panic!()
        };
        assert_eq!((d.id, d.ofs, d.count, d.data[89]), (3, 180, 90, 7));
        let MavMessage::LOG_DATA(d) = data(3, 270, &[]) else {
            panic!()
        };
        assert_eq!(d.count, 0);
        let list = MavMessage::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
            start: 2,
            end: 5,
            target_system: 1,
            target_component: 1,
        });
        assert_eq!(request(&list), Some(LogRequest::List { start: 2, end: 5 }));
        assert!(request(&MavMessage::HEARTBEAT(Default::default())).is_none());
    }
}
