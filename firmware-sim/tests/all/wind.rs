//! Wind in closed loop: a steady wind pushes a vehicle through its
//! airframe drag only, by the drag law, and the position loop holds
//! against it; turbulence moves it, seeded and repeatable.

use firmware_sim::scenario::{self, Scenario};
use nalgebra::Vector3;

const HOVER: &str = "[[stages]]\nduration = 12.0\n\
setpoint = { position = [0.0, 0.0, -3.25], attitude = [0.0, 0.0, 0.0] }\n";

/// Flies HOVER with `extra` TOML: the last 6 s's largest distance from
/// the setpoint (m), and the rotors' force at the end, world NED, N.
fn hover(extra: &str) -> (f64, Vector3<f64>) {
    let s = Scenario::<8>::from_toml(
        &format!("frame = \"ned\"\n{extra}\n{HOVER}"),
        "wind.toml",
        None,
    )
    .expect("scenario");
    let mut worst: f64 = 0.0;
    let out = scenario::run(&s, |r| {
        if r.t >= 6.0 {
            let p = Vector3::from(r.position) - Vector3::new(0.0, 0.0, -3.25);
            worst = worst.max(p.norm());
        }
    });
    let plant = out.tick.plant();
    let f = plant.state().attitude * plant.rotor_wrench().fixed_rows::<3>(0).into_owned();
    (worst, f)
}

const DRAG: &str = "[vehicle_overrides]\nairframe_drag = { coefficient = [1.0, 1.0, 1.0], area = [0.1, 0.1, 0.1] }\n";

#[test]
fn a_steady_wind_is_met_by_the_drag_laws_force_and_the_position_held() {
    // 8 m/s from the north (the air moves south): drag 1/2 rho C_D A v^2
    // = 3.92 N south, so the rotors push 3.92 N north.
    let wind = "[wind]\nmean = [-8.0, 0.0, 0.0]\n";
    let (off, f) = hover(&format!("{DRAG}{wind}"));
    let drag = 0.5 * 1.225 * 0.1 * 64.0;
    assert!((f.x - drag).abs() < 0.02, "{f}");
    assert!(f.y.abs() < 0.02, "{f}");
    assert!(off < 0.005, "{off}");
    // Without drag the wind has nothing to push.
    let (off, f) = hover(wind);
    assert!(f.x.abs() < 1e-6 && off < 1e-4, "{f} {off}");
}

#[test]
fn turbulence_moves_the_vehicle_repeatably_and_more_when_stronger() {
    let flown = |w20: f64, seed: u64| {
        hover(&format!(
            "seed = {seed}\n{DRAG}[wind]\nmean = [0.0, 6.0, 0.0]\nturbulence = {w20}\n"
        ))
        .0
    };
    let (calm, light, moderate) = (flown(0.0, 1), flown(7.7, 1), flown(15.0, 1));
    eprintln!("last 6 s off the setpoint: calm {calm:.4} m, W20 7.7: {light:.4} m, W20 15: {moderate:.4} m");
    assert_eq!(light, flown(7.7, 1), "the same seed, the same flight");
    assert_ne!(light, flown(7.7, 2), "another seed, another gust");
    assert!(
        calm < 0.002 && light > 2.0 * calm && moderate > light,
        "{calm} {light} {moderate}"
    );
    assert!(
        moderate < 0.2,
        "held within 20 cm in moderate turbulence: {moderate}"
    );
}
