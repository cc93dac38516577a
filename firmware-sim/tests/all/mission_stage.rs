//! A QGroundControl `.plan` flown headless as a scenario's mission stage:
//! the demo plan's items reached in order, its attitude items held, the
//! landing where it took off; bad plans refused with the stage and item.

use std::path::Path;

use firmware_sim::scenario::{self, Scenario};
use omni_model::FileError;

fn scenarios() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

#[test]
fn the_demo_plan_flies_headless_item_by_item_and_lands_where_it_took_off() {
    let s = Scenario::<8>::from_file(&scenarios().join("demo-mission.toml")).expect("scenario");
    let mut rows = Vec::new();
    let out = scenario::run(&s, |r| rows.push(*r));
    let reached: Vec<&str> = out
        .events
        .iter()
        .filter_map(|(_, t)| t.strip_prefix("mission item "))
        .filter_map(|t| t.strip_suffix(" reached"))
        .collect();
    assert_eq!(reached, ["0", "1", "2", "3", "4", "5"], "{:?}", out.events);
    assert!(
        out.events
            .iter()
            .any(|(_, t)| t == "disarmed after landing"),
        "{:?}",
        out.events
    );
    let end = rows.last().expect("rows");
    assert!(end.position[0].hypot(end.position[1]) < 0.05, "{end:?}");
    // Item 2 (command 31010, the attitude item) turns it to a 45-degree
    // roll and a 90-degree yaw, held at the next waypoint (item 3, 2.5 m
    // up); item 5 levels it again (the reference critically damped at
    // REF_ATT_W 4 rad/s, turning at most at REF_MAN_ANGACC 3 rad/s^2 in a
    // mission: 6.4 degrees left after 1 s, 0.2 after 2 s).
    let at = |t: f64| rows.iter().find(|r| r.t >= t).expect("row");
    let when = |item: &str| {
        let text = format!("mission item {item} reached");
        out.events
            .iter()
            .find(|(_, t)| *t == text)
            .expect("reached")
            .0
    };
    let tilted = at(when("3"));
    assert!(
        (tilted.rpy[0].to_degrees() - 45.0).abs() < 2.0,
        "{tilted:?}"
    );
    assert!(
        (tilted.rpy[2].to_degrees() - 90.0).abs() < 2.0,
        "{tilted:?}"
    );
    assert!(
        (tilted.position[2] + 2.5 + 0.25).abs() < 0.1,
        "2.5 m above home: {tilted:?}"
    );
    let level = at(when("5") + 2.0);
    assert!(level.rpy[0].abs().to_degrees() < 2.0, "{level:?}");
}

/// (the stage's mission file's text, part of the message).
const BAD: &[(&str, &str)] = &[
    ("{", "not JSON"),
    ("{\"mission\": {}}", "no mission.items"),
    ("{\"mission\": {\"items\": []}}", "no mission items"),
    (
        "{\"mission\": {\"items\": [{\"type\": \"ComplexItem\"}]}}",
        "item 0: a \"ComplexItem\" item",
    ),
    (
        "{\"mission\": {\"items\": [{\"type\": \"SimpleItem\", \"command\": 22, \"frame\": 3, \"params\": [0, 0, 0]}]}}",
        "item 0: `params` holds 3 values, not 7",
    ),
    (
        "{\"mission\": {\"items\": [{\"type\": \"SimpleItem\", \"command\": 65000, \"frame\": 3, \"params\": [0, 0, 0, 0, 47.39, 8.54, 2]}]}}",
        "item 0: `command` is not a MAV_CMD",
    ),
    (
        "{\"mission\": {\"items\": [{\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 3, \"params\": [0, 0, 0, 0, 95.0, 8.54, 2]}]}}",
        "item 0: bad latitude",
    ),
];

#[test]
fn bad_plans_are_refused_with_the_stage_and_the_item() {
    let d = std::env::temp_dir().join(format!("omni-mission-stage-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("dir");
    std::fs::write(d.join("bad.plan"), "").expect("plan");
    let src = "[[stages]]\nduration = 1.0\ncommand = \"wait\"\n[[stages]]\nduration = 5.0\nmission = \"bad.plan\"\n";
    for (plan, part) in BAD {
        std::fs::write(d.join("bad.plan"), plan).expect("plan");
        match Scenario::<8>::from_toml(src, "s.toml", Some(&d)) {
            Err(FileError::Field {
                field,
                message,
                line,
                ..
            }) => {
                assert_eq!(field, "stages[1].mission", "{plan}: {message}");
                assert!(message.contains(part), "{plan}: {message}");
                assert_eq!(line, Some(6), "{plan}");
            }
            other => panic!("{plan}: {other:?}"),
        }
    }
    let missing = src.replace("bad.plan", "nowhere.plan");
    let e = Scenario::<8>::from_toml(&missing, "s.toml", Some(&d)).expect_err("missing");
    assert!(
        e.to_string().contains("cannot read") && e.to_string().contains("nowhere.plan"),
        "{e}"
    );
}
