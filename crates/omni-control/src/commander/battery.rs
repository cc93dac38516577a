//! The battery failsafe as PX4's: the remaining charge against BAT_LOW_THR,
//! BAT_CRIT_THR and BAT_EMERGEN_THR; each level told once as it is
//! reached, and COM_LOW_BAT_ACT's action at critical and emergency.

use crate::commander::FailsafeAction;
use crate::topics::Log;

/// How low the battery is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Above BAT_LOW_THR.
    #[default]
    Fine,
    /// Below BAT_LOW_THR.
    Low,
    /// Below BAT_CRIT_THR.
    Critical,
    /// Below BAT_EMERGEN_THR.
    Emergency,
}

/// The battery failsafe's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatteryLimits {
    /// BAT_LOW_THR, BAT_CRIT_THR, BAT_EMERGEN_THR: remaining, 0..1.
    pub thresholds: [f64; 3],
    /// COM_LOW_BAT_ACT: 0 warn, 1 return at critical, 2 land at critical,
    /// 3 return at critical and land at emergency.
    pub action: i32,
}

impl BatteryLimits {
    /// The level of a remaining charge (0..1).
    pub fn level(&self, remaining: f64) -> Level {
        let [low, critical, emergency] = self.thresholds;
        if remaining < emergency {
            Level::Emergency
        } else if remaining < critical {
            Level::Critical
        } else if remaining < low {
            Level::Low
        } else {
            Level::Fine
        }
    }

    /// What COM_LOW_BAT_ACT does on reaching `level`.
    pub fn action(&self, level: Level) -> FailsafeAction {
        use FailsafeAction::*;
        match (self.action, level) {
            (1 | 3, Level::Critical) => Return,
            (2, Level::Critical | Level::Emergency) | (3, Level::Emergency) => Land,
            (1, Level::Emergency) => Return,
            _ => Warn,
        }
    }
}

/// The level reached so far (a battery does not recover in flight: a
/// level is told once, and again only after it was left for a better one,
/// a fresh pack).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BatteryWatch {
    level: Level,
}

impl BatteryWatch {
    /// The level last reached.
    pub fn level(&self) -> Level {
        self.level
    }

    /// The remaining charge (0..1) now: a lower level than before is told,
    /// with its action (Warn for a warning only, None otherwise).
    pub fn check(&mut self, remaining: f64, l: &BatteryLimits, log: &mut Log) -> FailsafeAction {
        let level = l.level(remaining);
        if level <= self.level {
            if level < self.level && level == Level::Fine {
                self.level = level;
            }
            return FailsafeAction::None;
        }
        self.level = level;
        let pct = (remaining * 100.0).max(0.0);
        let name = match level {
            Level::Low => "low",
            Level::Critical => "critical",
            _ => "emergency",
        };
        log.say(true, format!("battery {name}: {pct:.0} % remaining"));
        l.action(level)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits(action: i32) -> BatteryLimits {
        BatteryLimits {
            thresholds: [0.15, 0.07, 0.05],
            action,
        }
    }

    #[test]
    fn each_level_is_told_once_with_com_low_bat_act() {
        use FailsafeAction::*;
        for (act, expected) in [
            (0, [Warn, Warn, Warn]),
            (1, [Warn, Return, Return]),
            (2, [Warn, Land, Land]),
            (3, [Warn, Return, Land]),
        ] {
            let (mut w, mut log) = (BatteryWatch::default(), Log::default());
            let mut got = Vec::new();
            // A slow drain from 20 % to 2 %, as the charge falls.
            for k in 0..=180 {
                let a = w.check(0.20 - f64::from(k) * 0.001, &limits(act), &mut log);
                if a != None {
                    got.push(a);
                }
            }
            assert_eq!(got, expected, "COM_LOW_BAT_ACT {act}");
            let said: Vec<_> = log.take().into_iter().map(|e| e.text).collect();
            assert_eq!(
                said,
                [
                    "battery low: 15 % remaining",
                    "battery critical: 7 % remaining",
                    "battery emergency: 5 % remaining"
                ]
            );
        }
    }

    #[test]
    fn a_full_pack_starts_over_and_a_sudden_drop_tells_the_level_reached() {
        let (mut w, mut log) = (BatteryWatch::default(), Log::default());
        let l = limits(3);
        assert_eq!(w.check(0.04, &l, &mut log), FailsafeAction::Land);
        assert_eq!(
            w.check(0.06, &l, &mut log),
            FailsafeAction::None,
            "noise up"
        );
        assert_eq!(w.check(1.0, &l, &mut log), FailsafeAction::None);
        assert_eq!(w.level(), Level::Fine);
        assert_eq!(w.check(0.1, &l, &mut log), FailsafeAction::Warn);
    }
}
