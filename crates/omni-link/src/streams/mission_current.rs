//! MISSION_CURRENT: the mission item flown.

use mavlink::common::*;

use crate::snapshot::Snapshot;

/// MISSION_CURRENT from a snapshot.
pub fn build<const N: usize>(s: &Snapshot<N>) -> MavMessage {
    MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
        seq: s.mission_current as u16,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_current_item() {
        let mut s = Snapshot::<8>::resting(0.0);
        s.mission_current = 4;
        let MavMessage::MISSION_CURRENT(m) = build(&s) else {
            panic!()
        };
        assert_eq!(m.seq, 4);
    }
}
