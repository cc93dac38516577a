//! Campaigns through the real binary: the same summary on one worker and
//! on two and merged from chunks, a run flown alone equal to its row, a
//! campaign cut off by SIGINT reporting what finished, criteria that fail,
//! bad files named by field and line; and the draws as they reach the
//! plant.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use firmware_sim::campaign::Campaign;
use firmware_sim::scenario::EventKind;
use omni_model::FileError;

const BIN: &str = env!("CARGO_BIN_EXE_omni-sitl");

/// A fresh folder for one test.
fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omni-campaign-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")
}

/// A campaign file in `d` over the takeoff-land scenario.
fn campaign(d: &Path, rest: &str) -> PathBuf {
    let path = d.join("c.toml");
    let scenario = scenarios().join("takeoff-land.toml");
    let text = format!(
        "name = \"t\"\nscenario = {:?}\n{rest}",
        scenario.display().to_string()
    );
    std::fs::write(&path, text).expect("write campaign");
    path
}

const DRAWS: &str = "runs = 12\nseed = 5\nsensors = \"noisy\"\n[vary]\nmass_scale = { uniform = [0.8, 1.2] }\n\
thrust_scale_each = { normal = [1.0, 0.05], min = 0.9, max = 1.1 }\nfailed_rotor = { choice = [0, 3, 6] }\n\
failure_time = { uniform = [4.0, 8.0] }\npush_y = { uniform = [-3.0, 3.0] }\n[vary.params]\nREF_VEL_MAX = { uniform = [2.0, 4.0] }\n\
[criteria]\nmax_position_error = 0.5\nland_within = 1.0\n";

fn omni(args: &[&str]) -> Output {
    let out = Command::new(BIN)
        .args(args)
        .output()
        .expect("run omni-sitl");
    out
}

fn ok(args: &[&str]) -> String {
    let out = omni(args);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{args:?}: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

fn read(p: PathBuf) -> String {
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn one_worker_two_workers_and_merged_chunks_give_the_same_summary_and_rows() {
    let d = dir("same");
    let file = campaign(&d, DRAWS);
    let f = file.to_str().expect("path");
    let (one, two, merged) = (d.join("one"), d.join("two"), d.join("merged"));
    ok(&[
        "campaign",
        f,
        "--workers",
        "1",
        "--out",
        one.to_str().expect("path"),
    ]);
    ok(&[
        "campaign",
        f,
        "--workers",
        "2",
        "--out",
        two.to_str().expect("path"),
    ]);
    let (a, b) = (d.join("a.jsonl"), d.join("b.jsonl"));
    ok(&[
        "campaign",
        f,
        "--runs",
        "5..12",
        "--rows",
        b.to_str().expect("path"),
    ]);
    ok(&[
        "campaign",
        f,
        "--runs",
        "0..5",
        "--rows",
        a.to_str().expect("path"),
    ]);
    let (a, b) = (a.to_str().expect("path"), b.to_str().expect("path"));
    ok(&[
        "campaign",
        f,
        "--merge",
        b,
        a,
        "--out",
        merged.to_str().expect("path"),
    ]);
    let summary = read(one.join("summary.json"));
    for other in [&two, &merged] {
        assert_eq!(
            summary,
            read(other.join("summary.json")),
            "{}",
            other.display()
        );
        assert_eq!(read(one.join("runs.jsonl")), read(other.join("runs.jsonl")));
        assert_eq!(read(one.join("runs.csv")), read(other.join("runs.csv")));
    }
    let s: serde_json::Value = serde_json::from_str(&summary).expect("json");
    assert_eq!(s["finished"], 12);
    // The draws differ from run to run (the failure among them).
    let rows = read(one.join("runs.jsonl"));
    let distinct: std::collections::BTreeSet<&str> = rows.lines().collect();
    assert_eq!(distinct.len(), 12);
    // A merge refuses a run given twice, a chunk missing, and rows of
    // another seed (their draws are not this campaign's).
    let refused = |files: &[&str], why: &str| {
        let mut args = vec!["campaign", f, "--merge"];
        args.extend(files);
        args.extend(["--out", merged.to_str().expect("path")]);
        let out = omni(&args);
        let err = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(
            !out.status.success() && err.contains(why),
            "{files:?}: {err}"
        );
    };
    refused(&[a, a, b], "given twice");
    refused(
        &[b],
        "5 of the campaign's 12 runs are missing, the first missing is run 0",
    );
    let other_dir = dir("same-other");
    let other = campaign(&other_dir, &DRAWS.replace("seed = 5", "seed = 6"));
    let rows6 = other_dir.join("other.jsonl");
    let (o, r6) = (other.to_str().expect("path"), rows6.to_str().expect("path"));
    ok(&["campaign", o, "--runs", "0..5", "--rows", r6]);
    refused(&[r6, b], "its draws are not this campaign's");
}

#[test]
fn a_run_flown_alone_equals_its_row_and_writes_its_csv() {
    let d = dir("alone");
    let file = campaign(&d, DRAWS);
    let f = file.to_str().expect("path");
    let all = d.join("all");
    ok(&["campaign", f, "--out", all.to_str().expect("path")]);
    let rows = read(all.join("runs.jsonl"));
    for k in [0usize, 7, 11] {
        let csv = d.join(format!("run-{k}.csv"));
        let out = ok(&[
            "campaign",
            f,
            "--run",
            &k.to_string(),
            "--csv",
            csv.to_str().expect("path"),
        ]);
        assert_eq!(out.lines().next(), rows.lines().nth(k), "run {k}");
        let flown = read(csv);
        // 18.5 s logged every 10 ms, and a header.
        assert_eq!(flown.lines().count(), 1852, "run {k}");
    }
}

#[test]
fn a_campaign_cut_off_by_sigint_reports_and_writes_what_finished() {
    let d = dir("cut");
    let file = campaign(
        &d,
        "runs = 100000\n[vary]\nmass_scale = { uniform = [0.9, 1.1] }\n",
    );
    let out = d.join("out");
    let child = Command::new(BIN)
        .args([
            "campaign",
            file.to_str().expect("path"),
            "--out",
            out.to_str().expect("path"),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let res = child.wait_with_output().expect("wait");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&res.stdout),
        String::from_utf8_lossy(&res.stderr),
    );
    assert!(!res.status.success(), "a cut campaign is not a pass");
    assert!(stderr.contains("cut off by a signal"), "{stderr}");
    let s: serde_json::Value = serde_json::from_str(&read(out.join("summary.json"))).expect("json");
    let done = s["finished"].as_u64().expect("finished");
    assert!(done > 0 && done < 100000, "{done}");
    assert_eq!(read(out.join("runs.jsonl")).lines().count() as u64, done);
    assert!(
        stdout.contains(&format!("{done} of 100000 runs finished")),
        "{stdout}"
    );
    assert_eq!(s["campaign_passed"], false);
    // Every row written is a whole run: the first and the last equal the
    // same runs flown alone (a run cut mid-flight would not).
    let rows = read(out.join("runs.jsonl"));
    let f = file.to_str().expect("path");
    for line in [rows.lines().next(), rows.lines().last()]
        .into_iter()
        .flatten()
    {
        let row: serde_json::Value = serde_json::from_str(line).expect("row");
        let k = row["run"].to_string();
        let csv = d.join(format!("run-{k}.csv"));
        let alone = ok(&[
            "campaign",
            f,
            "--run",
            &k,
            "--csv",
            csv.to_str().expect("path"),
        ]);
        assert_eq!(alone.lines().next(), Some(line), "run {k}");
    }
}

#[test]
fn criteria_that_are_broken_fail_the_runs_and_the_pass_rate_fails_the_campaign() {
    let d = dir("broken");
    // Landing 3 m from where it lands, and a position error no flight keeps.
    let rest = "runs = 4\n[vary]\nmass_scale = { uniform = [0.9, 1.1] }\n[criteria]\n\
max_position_error = 0.001\nland_within = 1.0\nland_at = [3.0, 0.0]\nmin_pass_rate = 0.5\n";
    let file = campaign(&d, rest);
    let out = d.join("out");
    let res = omni(&[
        "campaign",
        file.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
    ]);
    assert!(!res.status.success());
    assert!(String::from_utf8_lossy(&res.stderr).contains("below min_pass_rate"));
    let s: serde_json::Value = serde_json::from_str(&read(out.join("summary.json"))).expect("json");
    assert_eq!(s["failed"], 4);
    assert_eq!(s["criteria"]["position_error"]["broken"], 4);
    assert_eq!(s["criteria"]["land_within"]["broken"], 4);
    let d3 = &s["figures"]["landing_distance"];
    assert!(
        (d3["min"].as_f64().expect("min") - 3.0).abs() < 0.05,
        "{d3}"
    );
    // The worst runs were flown again with their CSVs.
    let worst = s["worst"][0]["run"].as_u64().expect("run");
    assert!(out.join(format!("worst-run-{worst}.csv")).exists());
}

#[test]
fn draws_reach_the_plant_and_not_the_controller() {
    let d = dir("draws");
    let c = Campaign::<8>::from_file(&campaign(&d, DRAWS)).expect("campaign");
    let col = |name: &str| c.varied.iter().position(|v| v.column == name).expect(name);
    let base_mass = c.base.vehicle.spec().mass;
    for k in 0..12 {
        let (s, drawn) = c.scenario(k).expect("scenario");
        let truth = s.truth.as_ref().expect("a drawn vehicle");
        let mass = truth.spec().mass / base_mass;
        assert!((mass - drawn[col("mass_scale")]).abs() < 1e-12);
        assert_eq!(
            s.vehicle.spec().mass,
            base_mass,
            "the controller keeps the nominal mass"
        );
        let ct = |v: &omni_model::Vehicle<8>, i: usize| v.spec().rotors[i].propeller.ct[0];
        for i in 0..8 {
            let k_i = drawn[col(&format!("thrust_scale_each.{}", i + 1))];
            assert!((ct(truth, i) / ct(&s.vehicle, i) - k_i).abs() < 1e-12);
            assert!((0.9..=1.1).contains(&k_i));
        }
        let rotor = drawn[col("failed_rotor")] as usize;
        let step = (drawn[col("failure_time")] / 0.001).round() as u64;
        let failures: Vec<_> = s
            .events
            .iter()
            .filter_map(|e| match e.kind {
                EventKind::RotorFailure(i) => Some((e.step, i)),
                _ => None,
            })
            .collect();
        match rotor {
            0 => assert!(failures.is_empty()),
            r => assert_eq!(failures, vec![(step, r - 1)]),
        }
        let push = drawn[col("push_y")];
        match s.events.first().map(|e| &e.kind) {
            Some(EventKind::Disturbance(w)) => assert_eq!(w.force_world.y, push),
            other => panic!("no push first: {other:?}"),
        }
        let vel = drawn[col("params.REF_VEL_MAX")];
        assert!((2.0..=4.0).contains(&vel));
        let set = s.params.by_name("REF_VEL_MAX").expect("param");
        assert!(
            (set - vel).abs() < 1e-6 * vel,
            "the parameter holds the draw: {set} {vel}"
        );
    }
}

/// (campaign text after `name` and `scenario`, field at fault, part of the message).
const BAD: &[(&str, &str, &str)] = &[
    ("runs = 0\n", "runs", "must be 1 to"),
    ("runs = 3\n[vary]\nmass = { uniform = [0.8, 1.2] }\n", "vary.mass", "not a knob"),
    ("runs = 3\n[vary]\nmass_scale = { uniform = [1.2, 0.8] }\n", "vary.mass_scale", "lo <= hi"),
    ("runs = 3\n[vary]\nmass_scale = { uniform = [0.8, 9.0] }\n", "vary.mass_scale", "must stay in [0.2, 5]"),
    ("runs = 3\n[vary]\nmass_scale = { normal = [1.0, 0.5] }\n", "vary.mass_scale", "six sd"),
    ("runs = 3\n[vary]\nmass_scale = { uniform = [0.8, 1.2], max = 1.0 }\n", "vary.mass_scale", "bound a normal only"),
    ("runs = 3\n[vary]\nmass_scale = { uniform = [0.8, 1.2], normal = [1.0, 0.1] }\n", "vary.mass_scale", "exactly one of"),
    ("runs = 3\n[vary]\nfailed_rotor = { choice = [1, 9] }\nfailure_time = { uniform = [1.0, 2.0] }\n", "vary.failed_rotor", "must stay in [0, 8]"),
    ("runs = 3\n[vary]\nfailed_rotor = { choice = [1.5] }\nfailure_time = { uniform = [1.0, 2.0] }\n", "vary.failed_rotor", "whole numbers"),
    ("runs = 3\n[vary]\nfailed_rotor = { choice = [1] }\n", "vary.failed_rotor", "go together"),
    ("runs = 3\n[vary]\nfailure_time = { uniform = [1.0, 99.0] }\nfailed_rotor = { choice = [1] }\n", "vary.failure_time", "within the scenario"),
    ("runs = 3\n[vary.params]\nNOT_A_PARAM = { uniform = [1.0, 2.0] }\n", "vary.params.NOT_A_PARAM", "no parameter named `NOT_A_PARAM`"),
    ("runs = 3\n[vary.params]\nREF_VEL_MAX = { uniform = [1.0, 1e9] }\n", "vary.params.REF_VEL_MAX", "reaches 1000000000"),
    ("runs = 3\nsensors = \"perfect\"\n", "sensors", "unknown variant"),
    ("runs = 3\n[criteria]\nmax_position_error = -1.0\n", "criteria.max_position_error", "at least 0"),
    ("runs = 3\n[criteria]\nmin_pass_rate = 2.0\n", "criteria.min_pass_rate", "in [0, 1]"),
    ("runs = 3\n[criteria]\nmax_speed = 2.0\n", "criteria.max_speed", "unknown field"),
    ("runs = 3\n[vary.params]\nFD_ATT_MODE = { uniform = [0.0, 1.0] }\n", "vary.params.FD_ATT_MODE", "a choice of whole numbers"),
    ("runs = 3\n[vary]\nwind_speed = { uniform = [0.0, 5.0] }\n", "vary.wind_speed", "no airframe_drag"),
];

#[test]
fn bad_campaign_files_are_refused_with_the_field_and_its_line() {
    let d = dir("bad");
    for (rest, field, part) in BAD {
        let path = campaign(&d, rest);
        match Campaign::<8>::from_file(&path) {
            Err(FileError::Field {
                field: f,
                message,
                line,
                ..
            }) => {
                assert_eq!(&f, field, "{rest}: {message}");
                assert!(message.contains(part), "{rest}: {message}");
                let text = read(path.clone());
                let key = field.rsplit('.').next().expect("key");
                let want = text.lines().position(|l| l.contains(key)).map(|i| i + 1);
                assert_eq!(line, want, "{rest}: line of {field}");
            }
            Err(e) => panic!("{rest}: not a field error: {e}"),
            Ok(_) => panic!("{rest}: accepted"),
        }
    }
    // The scenario named is checked too, and named.
    let path = d.join("c.toml");
    std::fs::write(&path, "scenario = \"nowhere.toml\"\nruns = 2\n").expect("write");
    let e = Campaign::<8>::from_file(&path)
        .expect_err("refused")
        .to_string();
    assert!(e.contains("scenario") && e.contains("nowhere.toml"), "{e}");
}

#[test]
fn wind_knobs_set_the_mean_wind_from_where_it_blows_in_the_files_frame() {
    // A zup scenario with drag: the wind drawn as a speed and where it
    // blows from (degrees from north), the file's own [wind] in its frame.
    let d = dir("wind");
    let scenario = d.join("s.toml");
    let text = "frame = \"zup\"\n[vehicle_overrides]\nairframe_drag = { coefficient = [1.0, 1.0, 1.0], area = [0.1, 0.1, 0.1] }\n\
[wind]\nmean = [1.0, 2.0, 0.5]\n[[stages]]\nduration = 1.0\ncommand = \"wait\"\n";
    std::fs::write(&scenario, text).expect("scenario");
    let with = |vary: &str| {
        let p = d.join("c.toml");
        let name = scenario.display().to_string();
        std::fs::write(&p, format!("scenario = {name:?}\nruns = 1\n{vary}")).expect("campaign");
        let c = Campaign::<8>::from_file(&p).expect("campaign");
        c.scenario(0).expect("run").0.wind.mean
    };
    // zup (x north, y west, z up) -> NED.
    assert_eq!(with(""), nalgebra::Vector3::new(1.0, -2.0, -0.5));
    // From the east: the air moves west (NED y negative); vertical kept.
    let m = with("[vary]\nwind_speed = { choice = [5.0] }\nwind_from = { choice = [90.0] }\n");
    assert!(
        m.x.abs() < 1e-12 && (m.y + 5.0).abs() < 1e-12 && m.z == -0.5,
        "{m}"
    );
    // Only a speed: the scenario's direction kept.
    let m = with("[vary]\nwind_speed = { choice = [10.0] }\n");
    let want = nalgebra::Vector2::new(1.0, -2.0) / 5f64.sqrt();
    assert!((m.xy() / 10.0 - want).norm() < 1e-12, "{m}");
}
