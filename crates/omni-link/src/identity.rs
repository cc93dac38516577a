//! Who we are on MAVLink: system and component id, addressing, and PX4's
//! custom modes (`custom_mode = main << 16 | sub << 24`).

use omni_control::Mode;

/// The system id of instance 0 (PX4's numbering: instance `i` is `i + 1`).
pub const SYSTEM_ID: u8 = 1;
/// Our component id (autopilot).
pub const COMPONENT_ID: u8 = 1;

/// Who we are: our system id (MAV_SYS_ID at start), component 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// Our system id, 1..=255.
    pub system: u8,
}

impl Default for Identity {
    fn default() -> Self {
        Identity { system: SYSTEM_ID }
    }
}

impl Identity {
    /// Whether a message addressed to (system, component) is for us (0: broadcast).
    pub fn for_us(self, system: u8, component: u8) -> bool {
        self.for_our_system(system) && (component == COMPONENT_ID || component == 0)
    }

    /// Whether a message addressed to a system is for us (0: broadcast).
    pub fn for_our_system(self, system: u8) -> bool {
        system == self.system || system == 0
    }

    /// Whether a frame's sender is us (our own frame reflected back).
    pub fn is_us(self, system: u8, component: u8) -> bool {
        system == self.system && component == COMPONENT_ID
    }
}

/// PX4's custom mode for a mode: main << 16 | sub << 24.
pub fn custom_mode(mode: Mode) -> u32 {
    let (main, sub): (u32, u32) = match mode {
        Mode::Hold => (3, 0),
        Mode::Orbit => (3, 1),
        Mode::Takeoff => (4, 2),
        Mode::Loiter => (4, 3),
        Mode::Mission => (4, 4),
        Mode::Rtl => (4, 5),
        Mode::Land => (4, 6),
        Mode::Offboard => (6, 0),
    };
    (main << 16) | (sub << 24)
}

/// Our mode for PX4's main and sub mode, or why there is none.
pub fn mode_from_px4(main: u32, sub: u32) -> Result<Mode, String> {
    match (main, sub) {
        (3, 1) => Ok(Mode::Orbit),
        (3, _) => Ok(Mode::Hold),
        (4, 2) => Ok(Mode::Takeoff),
        (4, 3) => Ok(Mode::Loiter),
        (4, 4) => Ok(Mode::Mission),
        (4, 5) => Ok(Mode::Rtl),
        (4, 6) => Ok(Mode::Land),
        (6, _) => Ok(Mode::Offboard),
        (1, _) | (2, _) | (5, _) | (7, _) => {
            Err("manual modes need an RC link, which this SITL has not".into())
        }
        _ => Err(format!("no mode main {main} sub {sub}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_mode_round_trips_through_px4_numbers() {
        use Mode::*;
        for m in [Hold, Loiter, Takeoff, Land, Rtl, Mission, Offboard, Orbit] {
            let c = custom_mode(m);
            assert_eq!(mode_from_px4((c >> 16) & 0xff, (c >> 24) & 0xff), Ok(m));
        }
        assert_eq!(custom_mode(Offboard), 6 << 16);
        assert_eq!(custom_mode(Rtl), (4 << 16) | (5 << 24));
        assert!(mode_from_px4(1, 0).unwrap_err().contains("RC"));
        assert!(mode_from_px4(4, 9).is_err() && mode_from_px4(9, 0).is_err());
    }

    #[test]
    fn broadcast_and_our_ids_are_for_us() {
        let id = Identity::default();
        assert!(id.for_us(1, 1) && id.for_us(0, 0) && id.for_us(1, 0) && id.for_us(0, 1));
        assert!(!id.for_us(2, 1) && !id.for_us(1, 190));
        assert!(id.for_our_system(0) && id.for_our_system(1) && !id.for_our_system(7));
        let third = Identity { system: 3 };
        assert!(third.for_us(3, 1) && third.for_us(0, 1) && !third.for_us(1, 1));
        assert!(third.is_us(3, 1) && !third.is_us(1, 1) && !third.is_us(3, 190));
    }
}
