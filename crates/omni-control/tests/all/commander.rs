//! The commander through the whole loop (plant, sensors, controller):
//! missions, failsafes, refusals. Simulation time only.

use nalgebra::{UnitQuaternion, Vector3};
use omni_control::mission::{MissionItem, MissionPlan};
use omni_control::params::{self, Params};
use omni_control::setpoint::Setpoint;
use omni_control::{Command, CommandResult, FlightController, LandedState, Mode};
use omni_model::Vehicle;
use omni_plant::sensors::{SensorConfig, Sensors};
use omni_plant::{Plant, PlantConfig, State};
use omni_sim::Tick;

/// The core tick, with what the controller said.
struct Sim {
    tick: Tick,
    events: Vec<(f64, String)>,
}

impl Sim {
    fn new() -> Sim {
        Sim {
            tick: Tick::resting_default(),
            events: vec![],
        }
    }

    fn fc(&mut self) -> &mut FlightController {
        self.tick.controller_mut()
    }

    fn run(&mut self, seconds: f64, mut each: impl FnMut(&mut FlightController)) {
        for _ in 0..(seconds * 1000.0).round() as usize {
            each(self.tick.controller_mut());
            self.tick.step(None);
            for e in self.tick.take_events() {
                self.events.push((e.t, e.text));
            }
        }
    }

    fn position(&self) -> Vector3<f64> {
        self.tick.plant().state().position
    }

    fn said(&self, what: &str) -> Option<f64> {
        self.events
            .iter()
            .find(|(_, e)| e.contains(what))
            .map(|(t, _)| *t)
    }
}

fn takeoff(sim: &mut Sim) {
    assert_eq!(
        sim.fc().command(Command::Arm { force: false }),
        CommandResult::Accepted
    );
    assert_eq!(
        sim.fc().command(Command::Takeoff {
            altitude: Some(2.0)
        }),
        CommandResult::Accepted
    );
    sim.run(5.0, |_| {});
    assert_eq!(sim.tick.controller().landed_state(), LandedState::InAir);
}

#[test]
fn a_mission_is_flown_item_by_item_with_its_attitude_leg() {
    let mut sim = Sim::new();
    let wp = |x: f64, y: f64| MissionItem::Waypoint {
        position: Vector3::new(x, y, -2.25),
        hold: 0.5,
        acceptance: 0.05,
        yaw: None,
    };
    let plan = MissionPlan {
        items: vec![
            MissionItem::Takeoff { altitude: 2.0 },
            wp(2.0, 0.0),
            MissionItem::Attitude {
                roll: std::f64::consts::FRAC_PI_2,
                pitch: 0.0,
                yaw: 0.0,
            },
            wp(2.0, 2.0),
            MissionItem::Jump {
                target: 1,
                repeat: 1,
            },
            MissionItem::Delay { seconds: 1.0 },
            MissionItem::Land { at: None },
        ],
    };
    assert_eq!(
        sim.fc().command(Command::UploadMission(plan)),
        CommandResult::Accepted
    );
    assert_eq!(
        sim.fc().command(Command::Arm { force: false }),
        CommandResult::Accepted
    );
    assert_eq!(
        sim.fc().command(Command::StartMission),
        CommandResult::Accepted
    );
    sim.run(40.0, |_| {});
    let p = sim.tick.controller().mission_progress();
    // Every item, in order, the jump taken once, trailing items included.
    assert_eq!(
        p.reached,
        vec![0, 1, 2, 3, 4, 1, 2, 3, 4, 5, 6],
        "{:?}",
        sim.events
    );
    assert!(p.finished);
    assert!(
        !sim.tick.controller().armed(),
        "disarmed after the mission's landing"
    );
    assert!(
        (sim.position() - Vector3::new(2.0, 2.0, -0.25)).norm() < 0.05,
        "{}",
        sim.position()
    );
}

#[test]
fn the_attitude_item_is_held_on_the_following_leg() {
    let mut sim = Sim::new();
    let roll = 60f64.to_radians();
    let plan = MissionPlan {
        items: vec![
            MissionItem::Takeoff { altitude: 2.0 },
            MissionItem::Attitude {
                roll,
                pitch: 0.0,
                yaw: 0.0,
            },
            MissionItem::LoiterTime { seconds: 3.0 },
            MissionItem::Waypoint {
                position: Vector3::new(3.0, 0.0, -2.25),
                hold: 1.0,
                acceptance: 0.05,
                yaw: None,
            },
        ],
    };
    sim.fc().command(Command::UploadMission(plan));
    sim.fc().command(Command::Arm { force: false });
    sim.fc().command(Command::StartMission);
    let want = UnitQuaternion::from_euler_angles(roll, 0.0, 0.0);
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        sim.run(0.001, |_| {});
        let p = sim.tick.controller().mission_progress();
        // From 3 s into the loiter to the end of the waypoint leg.
        if p.current == 3 || (p.current == 2 && p.reached.len() == 2 && sim.tick.time() > 8.0) {
            worst = worst.max(
                sim.tick
                    .plant()
                    .state()
                    .attitude
                    .angle_to(&want)
                    .to_degrees(),
            );
        }
    }
    assert!(sim.tick.controller().mission_progress().finished);
    println!("attitude held within {worst:.3} deg on the leg");
    assert!(worst < 2.0, "{worst}");
}

#[test]
fn bad_missions_are_refused_at_upload() {
    let mut sim = Sim::new();
    for (plan, what) in [
        (
            vec![MissionItem::Jump {
                target: 5,
                repeat: 1,
            }],
            "jump",
        ),
        (vec![MissionItem::Takeoff { altitude: f64::NAN }], "takeoff"),
        (
            vec![MissionItem::Waypoint {
                position: Vector3::zeros(),
                hold: 0.0,
                acceptance: 0.0,
                yaw: None,
            }],
            "acceptance",
        ),
    ] {
        match sim
            .fc()
            .command(Command::UploadMission(MissionPlan { items: plan }))
        {
            CommandResult::Denied(why) => {
                assert!(why.contains(what) && why.contains("item 0"), "{why}")
            }
            other => panic!("{other:?}"),
        }
    }
    assert!(
        matches!(
            sim.fc().command(Command::StartMission),
            CommandResult::Denied(_)
        ),
        "no plan kept"
    );
}

#[test]
fn arming_is_refused_while_moving_or_before_the_estimate_is_healthy() {
    let v = Vehicle::paper_default();
    let mut fc = FlightController::new(&v, Params::default());
    match fc.command(Command::Arm { force: false }) {
        CommandResult::Denied(why) => assert!(why.contains("not healthy"), "{why}"),
        other => panic!("{other:?}"),
    }
    let mut s = State::at_rest(Vector3::new(0.0, 0.0, -5.0));
    s.velocity = Vector3::new(1.0, 0.0, 0.0);
    let plant = Plant::new(v.clone(), PlantConfig::default(), s).unwrap();
    let mut sensors = Sensors::new(SensorConfig::default(), 0.001);
    fc.step(&sensors.sample(&plant));
    match fc.command(Command::Arm { force: false }) {
        CommandResult::Denied(why) => assert!(why.contains("moving"), "{why}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(
        fc.command(Command::Arm { force: true }),
        CommandResult::Accepted
    );
    assert!(fc.armed());
}

#[test]
fn offboard_needs_a_fresh_setpoint_and_refuses_non_finite_ones() {
    let mut sim = Sim::new();
    sim.fc().command(Command::Arm { force: false });
    assert!(matches!(
        sim.fc().command(Command::SetMode(Mode::Offboard)),
        CommandResult::TemporarilyRejected(_)
    ));
    let bad = Setpoint::pose(
        Vector3::new(f64::NAN, 0.0, -2.0),
        UnitQuaternion::identity(),
    );
    assert!(matches!(
        sim.fc().command(Command::Offboard(bad)),
        CommandResult::Denied(_)
    ));
    assert!(matches!(
        sim.fc().command(Command::SetMode(Mode::Offboard)),
        CommandResult::TemporarilyRejected(_)
    ));
    let good = Setpoint::pose(Vector3::new(0.0, 0.0, -1.25), UnitQuaternion::identity());
    assert_eq!(
        sim.fc().command(Command::Offboard(good)),
        CommandResult::Accepted
    );
    assert_eq!(
        sim.fc().command(Command::SetMode(Mode::Offboard)),
        CommandResult::Accepted
    );
    sim.run(4.0, |fc| {
        fc.command(Command::Offboard(good));
    });
    assert!((sim.position() - Vector3::new(0.0, 0.0, -1.25)).norm() < 0.01);
    // Non-finite parameter sets change nothing either.
    assert!(sim.fc().set_param("POS_KP", f64::INFINITY).is_err());
    assert_eq!(sim.tick.controller().params().get(params::POS_KP), 108.0);
}

#[test]
fn ground_link_loss_returns_home_when_configured() {
    let mut sim = Sim::new();
    takeoff(&mut sim);
    // Configured in the air; the link was silent so far, so tell it alive.
    sim.fc().command(Command::LinkAlive);
    sim.fc().set_param("NAV_DLL_ACT", 2.0).unwrap();
    sim.fc().set_param("COM_DL_LOSS_T", 3.0).unwrap();
    sim.fc().command(Command::Reposition {
        position: Vector3::new(4.0, 0.0, -2.25),
    });
    // The link stays alive for 6 s, then goes silent.
    let mut t = 0.0;
    sim.run(20.0, |fc| {
        t += 0.001;
        if t < 6.0 {
            fc.command(Command::LinkAlive);
        }
    });
    let lost = sim.said("ground link lost").expect("link loss detected");
    assert!(
        lost > 5.0 + 6.0 + 3.0 - 0.01 && lost < 5.0 + 6.0 + 3.0 + 0.01,
        "{lost}"
    );
    assert!(sim.said("failsafe (link loss): Rtl").is_some());
    assert!(
        (sim.position().xy() - sim.tick.controller().home().xy()).norm() < 0.05,
        "back home: {}",
        sim.position()
    );
}

#[test]
fn geofence_breach_returns() {
    let mut sim = Sim::new();
    sim.fc().set_param("GF_MAX_HOR_DIST", 3.0).unwrap();
    sim.fc().set_param("GF_ACTION", 3.0).unwrap();
    takeoff(&mut sim);
    sim.fc().command(Command::Reposition {
        position: Vector3::new(6.0, 0.0, -2.25),
    });
    sim.run(15.0, |_| {});
    assert!(sim.said("geofence breached").is_some());
    assert!(sim.said("failsafe (geofence): Rtl").is_some());
    let furthest = 3.2;
    assert!(sim.position().xy().norm() < furthest, "{}", sim.position());
}

#[test]
fn a_land_item_with_a_position_flies_there_first() {
    let mut sim = Sim::new();
    let plan = MissionPlan {
        items: vec![
            MissionItem::Takeoff { altitude: 2.0 },
            MissionItem::Land {
                at: Some(Vector3::new(3.0, -1.0, 0.0)),
            },
        ],
    };
    sim.fc().command(Command::UploadMission(plan));
    sim.fc().command(Command::Arm { force: false });
    sim.fc().command(Command::StartMission);
    sim.run(25.0, |_| {});
    assert!(!sim.tick.controller().armed(), "{:?}", sim.events);
    let p = sim.position();
    assert!(
        (p.xy() - Vector3::new(3.0, -1.0, 0.0).xy()).norm() < 0.05,
        "{p}"
    );
    assert!((p.z + 0.25).abs() < 1e-9);
}

#[test]
fn a_takeoff_altitude_is_the_takeoffs_and_leaves_the_parameter_alone() {
    let mut sim = Sim::new();
    sim.fc().command(Command::Arm { force: false });
    let three = Some(3.0);
    assert_eq!(
        sim.fc().command(Command::Takeoff { altitude: three }),
        CommandResult::Accepted
    );
    sim.run(6.0, |_| {});
    let home = sim.tick.controller().home();
    assert!(
        (home.z - sim.position().z - 3.0).abs() < 0.01,
        "{}",
        sim.position()
    );
    assert_eq!(
        sim.tick.controller().params().get(params::MIS_TAKEOFF_ALT),
        2.0
    );
    // Land, re-arm and take off by mode: MIS_TAKEOFF_ALT (2 m) again.
    sim.fc().command(Command::Land);
    sim.run(10.0, |_| {});
    assert!(!sim.tick.controller().armed());
    sim.fc().command(Command::Arm { force: false });
    sim.fc().command(Command::SetMode(Mode::Takeoff));
    sim.run(6.0, |_| {});
    let home = sim.tick.controller().home();
    assert!(
        (home.z - sim.position().z - 2.0).abs() < 0.01,
        "{}",
        sim.position()
    );
    for bad in [0.1, 150.0, f64::NAN] {
        let r = sim.fc().command(Command::Takeoff {
            altitude: Some(bad),
        });
        assert!(matches!(r, CommandResult::Denied(_)), "{bad}: {r:?}");
    }
}

#[test]
fn a_parameter_set_holds_for_a_command_in_the_same_tick() {
    // A client's burst (PARAM_SET MIS_TAKEOFF_ALT, arm, NAV_TAKEOFF) lands
    // in one tick: the takeoff climbs to the new altitude, not the old one.
    let mut sim = Sim::new();
    sim.fc().set_param("MIS_TAKEOFF_ALT", 3.5).unwrap();
    sim.fc().command(Command::Arm { force: false });
    let r = sim.fc().command(Command::Takeoff { altitude: None });
    assert_eq!(r, CommandResult::Accepted);
    sim.run(7.0, |_| {});
    let home = sim.tick.controller().home();
    let height = home.z - sim.position().z;
    assert!((height - 3.5).abs() < 0.01, "climbed {height} m");
}

/// Largest horizontal speed of the reference over `seconds` of flight, m/s.
fn top_speed(sim: &mut Sim, seconds: f64) -> f64 {
    let mut top: f64 = 0.0;
    for _ in 0..(seconds * 1000.0) as usize {
        sim.run(0.001, |_| {});
        top = top.max(sim.tick.controller().references().0.velocity.xy().norm());
    }
    top
}

#[test]
fn a_mission_speed_change_holds_in_the_mission_only() {
    let mut sim = Sim::new();
    takeoff(&mut sim);
    let plan = MissionPlan {
        items: vec![
            MissionItem::ChangeSpeed { speed: 1.0 },
            MissionItem::Waypoint {
                position: Vector3::new(8.0, 0.0, -2.25),
                hold: 0.0,
                acceptance: 0.1,
                yaw: None,
            },
        ],
    };
    sim.fc().command(Command::UploadMission(plan));
    sim.fc().command(Command::StartMission);
    let in_mission = top_speed(&mut sim, 12.0);
    assert!(sim.tick.controller().mission_progress().finished);
    assert!(
        (0.99..=1.0 + 1e-9).contains(&in_mission),
        "{in_mission} m/s"
    );
    assert_eq!(sim.tick.controller().params().get(params::REF_VEL_MAX), 3.0);
    // Out of the mission, REF_VEL_MAX (3 m/s) shapes the reference again.
    sim.fc().command(Command::Reposition {
        position: Vector3::new(-8.0, 0.0, -2.25),
    });
    let after = top_speed(&mut sim, 8.0);
    assert!((2.99..=3.0 + 1e-9).contains(&after), "{after} m/s");
}
