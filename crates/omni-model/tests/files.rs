//! Bad vehicle files fail with the field and the line at fault.

use omni_model::{FileError, Vehicle};

/// The default vehicle file with one line replaced; returns the text and the
/// 1-based line number of the replacement.
fn edited(find: &str, replace: &str, nth: usize) -> (String, usize) {
    let src = Vehicle::paper_default_toml();
    let mut count = 0;
    let mut out = Vec::new();
    let mut at = 0;
    for (i, line) in src.lines().enumerate() {
        if line.trim_start().starts_with(find) {
            count += 1;
            if count == nth {
                out.push(replace.to_string());
                at = i + 1;
                continue;
            }
        }
        out.push(line.to_string());
    }
    assert!(at > 0, "no line {find} #{nth}");
    (out.join("\n"), at)
}

fn fails(src: &str) -> (String, Option<usize>, String) {
    match Vehicle::<8>::from_toml(src, "test.toml") {
        Err(FileError::Field {
            field,
            line,
            message,
            ..
        }) => (field, line, message),
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("accepted a bad file"),
    }
}

#[test]
fn the_embedded_vehicle_loads() {
    let v = Vehicle::<8>::from_toml(Vehicle::paper_default_toml(), "x").unwrap();
    assert_eq!(v.mass(), 3.0);
    assert_eq!(v.spec().name, "paper-octorotor");
}

#[test]
fn missing_field_is_named() {
    let (src, _) = edited("mass =", "", 1);
    let (field, _line, message) = fails(&src);
    assert!(message.contains("missing field `mass`"), "{message}");
    assert!(
        field.contains("top level") || field.is_empty() || field == ".",
        "{field}"
    );
    let err = Vehicle::<8>::from_toml(&src, "test.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("mass") && err.contains("test.toml"), "{err}");
}

#[test]
fn mistyped_field_names_field_and_line() {
    let (src, at) = edited("mass =", "mass = \"heavy\"", 1);
    let (field, line, message) = fails(&src);
    assert_eq!(field, "mass");
    assert_eq!(line, Some(at));
    assert!(message.contains("invalid type"), "{message}");
}

#[test]
fn non_finite_values_are_refused_where_they_stand() {
    for bad in ["nan", "inf", "-inf"] {
        let (src, at) = edited("mass =", &format!("mass = {bad}"), 1);
        let (field, line, message) = fails(&src);
        assert_eq!(field, "mass");
        assert_eq!(line, Some(at));
        assert!(message.contains("finite"), "{message}");
    }
    let (src, at) = edited("axis =", "axis = [0.1, nan, 0.5]", 3);
    let (field, line, _) = fails(&src);
    assert_eq!(field, "rotors[2].axis[1]");
    assert_eq!(line, Some(at));
}

#[test]
fn zero_axis_is_refused_with_its_rotor_and_line() {
    let (src, at) = edited("axis =", "axis = [0.0, 0.0, 0.0]", 4);
    let (field, line, message) = fails(&src);
    assert_eq!(field, "rotors[3].axis");
    assert_eq!(line, Some(at));
    assert!(
        message.contains("rotor 4") && message.contains("length 0"),
        "{message}"
    );
}

/// Each edit (find, replacement, nth) is refused: (field, message part).
const UNPHYSICAL: &[(&str, &str, usize, &str, &str)] = &[
    ("mass =", "mass = 1e154", 1, "mass", "[0.01, 1000] kg"),
    ("mass =", "mass = 0.0", 1, "mass", "[0.01, 1000] kg"),
    (
        "rotor_inertia =",
        "rotor_inertia = 1e300",
        1,
        "rotor_inertia",
        "0.1] kg m^2, got 1e300",
    ),
    (
        "motor_time_constant =",
        "motor_time_constant = 10.0",
        1,
        "motor_time_constant",
        "[1e-4, 1] s",
    ),
    (
        "position =",
        "position = [0.186667, 0.186667, 0.186667, 99.0]",
        2,
        "rotors[1].position",
        "3 values, got 4",
    ),
    (
        "axis =",
        "axis = [0.0, 0.0, 2.0]",
        1,
        "rotors[0].axis",
        "length 2",
    ),
    (
        "axis =",
        "axis = [0.0, 0.0]",
        1,
        "rotors[0].axis",
        "3 values, got 2",
    ),
    (
        "position =",
        "position = [0.186667, 0.186667, 0.186667]",
        2,
        "rotors[1].position",
        "rotors 1 and 2",
    ),
    (
        "position =",
        "position = [20.0, 0.0, 0.0]",
        1,
        "rotors[0].position",
        "within 10 m",
    ),
    // Principal moments 0.1, 0.1, 0.8: no rigid body.
    (
        "inertia =",
        "inertia = [[0.1, 0.0, 0.0],",
        1,
        "inertia",
        "triangle inequality",
    ),
];

#[test]
fn physically_impossible_values_are_refused_with_field_and_line() {
    for &(find, replace, nth, field, part) in UNPHYSICAL {
        let (mut src, at) = edited(find, replace, nth);
        if find == "inertia =" {
            src = src.replacen("[0.0, 0.8, 0.0]", "[0.0, 0.1, 0.0]", 1);
        }
        let (f, line, message) = fails(&src);
        assert_eq!(f, field, "{replace}: {message}");
        assert!(message.contains(part), "{replace}: {message}");
        if !field.contains("rotors[1].position") || part.contains("values") {
            assert_eq!(line, Some(at), "{replace}");
        }
    }
}

#[test]
fn a_four_by_four_inertia_is_refused() {
    let src = Vehicle::paper_default_toml().replacen(
        "inertia = [[0.8, 0.0, 0.0],",
        "inertia = [[0.8, 0.0, 0.0, 0.0],",
        1,
    );
    let (field, _, message) = fails(&src);
    assert_eq!(field, "inertia[0]");
    assert!(message.contains("3 values, got 4"), "{message}");
}

#[test]
fn inertia_not_positive_definite_is_refused() {
    let (src, at) = edited("inertia =", "inertia = [[0.8, 0.0, 0.0],", 1);
    let src = src.replace("[0.0, 0.0, 0.8]]", "[0.0, 0.0, -0.1]]");
    let (field, line, message) = fails(&src);
    assert_eq!(field, "inertia");
    assert_eq!(line, Some(at));
    assert!(message.contains("positive definite"), "{message}");
    let src = Vehicle::paper_default_toml().replace("[0.0, 0.8, 0.0],", "[0.3, 0.8, 0.0],");
    let (_, _, message) = fails(&src);
    assert!(message.contains("symmetric"), "{message}");
}

#[test]
fn rank_deficient_geometry_is_refused() {
    // All eight rotors pointing up: no horizontal force, no yaw torque.
    let mut src = Vehicle::paper_default_toml().to_string();
    for axis in [
        "[-0.788675, 0.211325, 0.57735]",
        "[0.211325, 0.788675, -0.57735]",
        "[-0.211325, -0.788675, -0.57735]",
        "[0.788675, -0.211325, 0.57735]",
    ] {
        src = src.replace(axis, "[0.0, 0.0, 1.0]");
    }
    let (field, line, message) = fails(&src);
    assert_eq!(field, "rotors");
    assert!(line.is_some());
    assert!(
        message.contains("rank") && message.contains("< 6"),
        "{message}"
    );
    assert!(message.contains("no thrusts produce"), "{message}");
    // The missing direction named: with every axis along body z, no thrusts
    // give a force along x or y, nor a torque about z.
    let spec = omni_model::VehicleFile::parse(src.clone(), "x")
        .unwrap()
        .spec;
    let pos: [_; 8] = std::array::from_fn(|i| spec.rotors[i].position);
    let axes: [_; 8] = std::array::from_fn(|i| spec.rotors[i].axis);
    let y = omni_model::effectiveness_matrix(&pos, &axes, &omni_model::RotorVector::zeros());
    let (rank, _, missing) = omni_model::vehicle::rank_and_missing(&y);
    assert_eq!(rank, 3);
    let off = missing[2].abs() + missing[3].abs() + missing[4].abs();
    assert!(
        off < 1e-9 && (missing.iter().map(|m| m * m).sum::<f64>() - 1.0).abs() < 1e-9,
        "{missing:?}"
    );
}

#[test]
fn rotor_counts_outside_six_to_twelve_are_named() {
    let src = Vehicle::paper_default_toml();
    let first = src.find("[[rotors]]").unwrap();
    let rotor = &src[first..src[first + 1..].find("[[rotors]]").unwrap() + first + 1];
    let head = &src[..first];
    for n in [1usize, 5, 13] {
        let text = format!("{head}{}", rotor.repeat(n));
        let file = omni_model::VehicleFile::parse(text, "n.toml").unwrap();
        assert_eq!(file.rotor_count(), n);
        let e = file.unsupported_count().to_string();
        assert!(
            e.contains(&format!("{n} rotors")) && e.contains("6 to 12"),
            "{e}"
        );
    }
}

#[test]
fn wrong_rotor_count_unknown_propeller_and_typos_are_refused() {
    let src = Vehicle::paper_default_toml();
    let cut = src.rfind("[[rotors]]").unwrap();
    let (field, _, message) = fails(&src[..cut]);
    assert_eq!(field, "rotors");
    assert!(message.contains("7 rotors: expected 8"), "{message}");

    let (src2, at) = edited("propeller =", "propeller = \"apc9\"", 6);
    let (field, line, message) = fails(&src2);
    assert_eq!(field, "rotors[5].propeller");
    assert_eq!(line, Some(at));
    assert!(
        message.contains("apc9") && message.contains("apc2"),
        "{message}"
    );

    let (src3, at) = edited("mass =", "mas = 3.0", 1);
    let (_, line, message) = fails(&src3);
    assert_eq!(line, Some(at));
    assert!(message.contains("unknown field `mas`"), "{message}");
}

#[test]
fn a_file_defines_its_own_propeller() {
    let src = Vehicle::paper_default_toml().replace("propeller = \"apc2\"", "propeller = \"big\"")
        + "\n[propellers.big]\ndiameter = 0.2\nrpm_range = [1000, 20000]\nct_range = [0.07, 0.07]\ncp_range = [0.03, 0.03]\nreverse_ct_ratio = 0.8\n";
    let v = Vehicle::<8>::from_toml(&src, "big.toml").unwrap();
    assert_eq!(v.rotors()[0].propeller.diameter, 0.2);
    assert_eq!(v.rotors()[0].propeller.reverse_ct_ratio, 0.8);

    let bad = src.replace("diameter = 0.2", "diameter = -0.2");
    let (field, line, message) = fails(&bad);
    assert_eq!(field, "propellers.big.diameter");
    assert!(line.is_some());
    assert!(message.contains("positive"), "{message}");
}
