//! The battery as a fault: its voltage under load caps the drives' top
//! speed in the plant, and the allocation keeps within the same cap.

use omni_control::params::BAT_LOW_THR;
use omni_control::{Command, Mode};
use omni_model::esc::{speed_fraction, CELL_NOMINAL};
use omni_plant::battery::{CAPACITY_MAH, CELLS, CELL_EMPTY, CELL_FULL};
use omni_sim::Tick;

/// Takes off and climbs for `seconds` with the pack at `remaining` (0..1):
/// the largest |speed command| over the rated top speed, the least cap
/// (share of the rated top speed) the plant had, and the final height, m;
/// no rotor is taken for failed meanwhile.
fn climb(remaining: f64, seconds: f64) -> (f64, f64, f64) {
    let mut t = Tick::resting_default();
    t.battery_mut().used_mah = (1.0 - remaining) * CAPACITY_MAH;
    let fc = t.controller_mut();
    assert_eq!(
        fc.command(Command::Arm { force: false }),
        omni_control::CommandResult::Accepted
    );
    fc.command(Command::Takeoff {
        altitude: Some(10.0),
    });
    let max = t.plant().vehicle().max_speeds();
    let (mut worst, mut least) = (0.0f64, 1.0f64);
    for _ in 0..(seconds * 1000.0) as usize {
        let out = t.step(None).speeds;
        worst = worst.max(out.zip_map(&max, |s, m| s.abs() / m).max());
        least = least.min(speed_fraction(t.battery().voltage(), CELLS));
    }
    assert!(
        !t.controller().failed_rotors().iter().any(|f| *f),
        "a capped rotor is not a failed one"
    );
    (worst, least, -t.plant().state().position.z)
}

#[test]
fn a_full_pack_barely_caps_and_an_empty_one_caps_without_a_false_failure() {
    // The rating holds at CELL_NOMINAL: from full down to 14 % at rest.
    let at = |r: f64| f64::from(CELLS) * (CELL_EMPTY + (CELL_FULL - CELL_EMPTY) * r);
    assert_eq!(speed_fraction(at(1.0), CELLS), 1.0);
    assert!((speed_fraction(at(0.0), CELLS) - 3.5 / CELL_NOMINAL).abs() < 1e-12);
    let (worst, least, _) = climb(1.0, 4.0);
    println!("full pack: cap down to {least:.4}, commands up to {worst:.4}");
    assert!(
        least > 0.99,
        "a full pack sags under a takeoff's load: {least}"
    );
    assert!(
        worst > 0.8 && worst < least,
        "a takeoff asks near the top speed: {worst}"
    );
    // Empty: the cap sags under the climb's own load (250 A through the
    // pack's 10 mOhm) below what the allocation last took (it takes a new
    // cap at most every 0.5 s): the plant holds the rotors to the cap, and
    // the detector does not take the shortfall for a failure.
    let (worst, least, height) = climb(0.0, 8.0);
    println!("empty pack: cap down to {least:.4}, commands up to {worst:.4}, height {height:.2} m");
    assert!(least < 0.85, "{least}");
    assert!(height > 5.0, "it still climbs: {height}");
}

#[test]
fn sim_bat_drain_empties_the_pack_while_armed_and_the_levels_act() {
    let mut t = Tick::resting_default();
    let fc = t.controller_mut();
    for (p, v) in [
        ("SIM_BAT_DRAIN", 20.0),
        ("SIM_BAT_MIN_PCT", 0.0),
        ("COM_LOW_BAT_ACT", 3.0),
    ] {
        fc.set_param(p, v).expect("in range");
    }
    for _ in 0..2000 {
        t.step(None);
    }
    assert!(t.battery().remaining() > 0.999, "not armed: no drain");
    t.controller_mut().command(Command::Arm { force: false });
    t.controller_mut().command(Command::Takeoff {
        altitude: Some(3.0),
    });
    let low = t.controller().params().get(BAT_LOW_THR);
    let mut said = Vec::new();
    let mut modes = Vec::new();
    for _ in 0..25_000 {
        t.step(None);
        for e in t.take_events() {
            if e.text.starts_with("battery") {
                said.push((e.t, e.text, t.battery().remaining()));
            }
        }
        if modes.last() != Some(&t.controller().mode()) {
            modes.push(t.controller().mode());
        }
    }
    println!("{said:?}\n{modes:?}");
    let names: Vec<_> = said
        .iter()
        .map(|s| s.1.split(':').next().unwrap_or(""))
        .collect();
    assert_eq!(
        names,
        ["battery low", "battery critical", "battery emergency"]
    );
    // Told on the tick the level was crossed (20 s from full to empty).
    assert!((said[0].2 - low).abs() < 1e-3, "{:?}", said[0]);
    let at = |m| modes.iter().position(|x| *x == m);
    assert!(
        at(Mode::Rtl) < at(Mode::Land) && at(Mode::Rtl).is_some(),
        "{modes:?}"
    );
    assert!(!t.controller().armed(), "landed and disarmed");
}

/// A rotor fails after 20 s of hover on a pack at `remaining`: the
/// failover's words, "7 rotors left: margin 0.10 at S% of attitudes" and
/// "best: margin M at ...", as (S, M).
fn failover_figures(remaining: f64) -> (f64, f64) {
    let mut t = Tick::resting_default();
    t.battery_mut().used_mah = (1.0 - remaining) * CAPACITY_MAH;
    let fc = t.controller_mut();
    fc.command(Command::Arm { force: false });
    fc.command(Command::Takeoff {
        altitude: Some(3.0),
    });
    for _ in 0..20_000 {
        t.step(None);
    }
    t.take_events();
    t.set_rotor_failed(1, true);
    let mut said = Vec::new();
    for _ in 0..1_000 {
        t.step(None);
        said.extend(t.take_events().into_iter().map(|e| e.text));
    }
    let number = |key: &str, after: &str| -> f64 {
        let s = said
            .iter()
            .find(|s| s.contains(key))
            .unwrap_or_else(|| panic!("no {key:?} in {said:?}"));
        let rest = &s[s.find(after).expect("the figure") + after.len()..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        rest[..end].parse().expect("a number")
    };
    (
        number("rotors left", "at "),
        number("best: margin", "margin "),
    )
}

#[test]
fn a_low_battery_shrinks_the_attitudes_a_failure_leaves() {
    let (share_full, best_full) = failover_figures(1.0);
    let (share_low, best_low) = failover_figures(0.02);
    println!("full pack: {share_full} % of attitudes, best {best_full}; 2 % left: {share_low} %, best {best_low}");
    assert!(share_low < share_full - 3.0, "{share_low} vs {share_full}");
    assert!(best_low < best_full - 0.02, "{best_low} vs {best_full}");
}
