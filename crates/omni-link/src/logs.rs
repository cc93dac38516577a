//! The log protocol (LOG_REQUEST_LIST, LOG_REQUEST_DATA, LOG_ERASE,
//! LOG_REQUEST_END): no logs are written on board yet, so a list is PX4's
//! answer for none (one LOG_ENTRY of id 0 with num_logs 0) and a data
//! request gets an empty LOG_DATA (count 0: the end), at once.

use mavlink::common::*;

/// The replies to a log-protocol message (None: not one of them).
pub fn handle(m: &MavMessage) -> Option<Vec<MavMessage>> {
    Some(match m {
        MavMessage::LOG_REQUEST_LIST(_) => vec![MavMessage::LOG_ENTRY(LOG_ENTRY_DATA {
            id: 0,
            num_logs: 0,
            last_log_num: 0,
            time_utc: 0,
            size: 0,
        })],
        MavMessage::LOG_REQUEST_DATA(r) => vec![MavMessage::LOG_DATA(LOG_DATA_DATA {
            ofs: r.ofs,
            id: r.id,
            count: 0,
            data: [0; 90],
        })],
        MavMessage::LOG_ERASE(_) | MavMessage::LOG_REQUEST_END(_) => vec![],
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_list_and_no_data_at_once() {
        let list = MavMessage::LOG_REQUEST_LIST(LOG_REQUEST_LIST_DATA {
            start: 0,
            end: 0xffff,
            target_system: 1,
            target_component: 1,
        });
        let [MavMessage::LOG_ENTRY(e)] = &handle(&list).unwrap()[..] else {
            panic!()
        };
        assert_eq!((e.num_logs, e.last_log_num, e.size), (0, 0, 0));
        let data = MavMessage::LOG_REQUEST_DATA(LOG_REQUEST_DATA_DATA {
            ofs: 90,
            count: 90,
            id: 3,
            target_system: 1,
            target_component: 1,
        });
        let [MavMessage::LOG_DATA(d)] = &handle(&data).unwrap()[..] else {
            panic!()
        };
        assert_eq!((d.id, d.ofs, d.count), (3, 90, 0));
        assert!(handle(&MavMessage::HEARTBEAT(Default::default())).is_none());
    }
}
