//! A vehicle file from a PX4 airframe's geometry: the control-allocation
//! parameters CA_ROTOR_COUNT, CA_ROTORi_PX/PY/PZ (position, m, body FRD),
//! CA_ROTORi_AX/AY/AZ (thrust axis), CA_ROTORi_CT (thrust at full input,
//! N), CA_ROTORi_KM (moment ratio; its sign is the spin: positive is
//! counter-clockwise seen from the axis tip, PX4's convention, our "ccw")
//! and CA_R_REV (bitmask of reversible rotors), indices from 0. A missing
//! per-rotor parameter takes PX4's default (0, 0, 0; axis 0, 0, -1; CT 6.5;
//! KM 0.05). What PX4 does not store (mass, inertia, propellers, motor lag)
//! is given as [`Px4Inputs`]. Each rotor's propeller is the given one with
//! its speed range scaled so that its largest thrust is CT.
//!
//! Accepted text: PX4 airframe scripts (`param set-default NAME VALUE`,
//! `param set NAME VALUE`), QGroundControl parameter files (`sys comp NAME
//! VALUE type`, tab separated), or plain `NAME VALUE` / `NAME=VALUE` lines;
//! `#` starts a comment. Other parameters are ignored.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::file::FileError;
use crate::propeller::Propeller;

/// What the converter needs beyond PX4's geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct Px4Inputs {
    /// Vehicle name in the file.
    pub name: String,
    /// Mass, kg.
    pub mass: f64,
    /// Inertia about the centre of mass, body FRD, kg m^2.
    pub inertia: [[f64; 3]; 3],
    /// Base propeller (a built-in name, e.g. `apc2`).
    pub propeller: Propeller,
    /// Motor time constant, s.
    pub motor_time_constant: f64,
    /// Rotor inertia, kg m^2.
    pub rotor_inertia: f64,
    /// Centre above the ground at rest, m.
    pub contact_height: f64,
}

/// One rotor as PX4 has it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Px4Rotor {
    /// Position, m, body FRD.
    pub position: [f64; 3],
    /// Thrust axis (not necessarily unit), body FRD.
    pub axis: [f64; 3],
    /// Thrust at full input, N.
    pub ct: f64,
    /// Moment ratio (signed: the spin).
    pub km: f64,
    /// In CA_R_REV.
    pub reversible: bool,
}

/// The parameters of a PX4 parameter text, by name, with their lines (1-based).
pub fn parse_params(src: &str, origin: &str) -> Result<BTreeMap<String, (f64, usize)>, FileError> {
    let mut out = BTreeMap::new();
    for (k, raw) in src.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let words: Vec<&str> = line
            .split(|c: char| c.is_whitespace() || c == '=')
            .filter(|w| !w.is_empty())
            .collect();
        let (name, value) = match words.as_slice() {
            ["param", "set" | "set-default", name, value, ..] => (*name, *value),
            [sys, _comp, name, value, _type] if sys.parse::<u32>().is_ok() => (*name, *value),
            [name, value] if name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
                (*name, *value)
            }
            _ => continue,
        };
        if !name.starts_with("CA_") {
            continue;
        }
        let v: f64 = value
            .parse()
            .map_err(|_| field(origin, k, name, format!("`{value}` is not a number")))?;
        if !v.is_finite() {
            return Err(field(origin, k, name, format!("`{value}` is not finite")));
        }
        out.insert(name.to_string(), (v, k + 1));
    }
    Ok(out)
}

fn field(origin: &str, line0: usize, name: &str, message: String) -> FileError {
    FileError::Field {
        origin: origin.into(),
        field: name.into(),
        line: Some(line0 + 1),
        message,
    }
}

/// The rotors of a parsed parameter set.
pub fn rotors(
    p: &BTreeMap<String, (f64, usize)>,
    origin: &str,
) -> Result<Vec<Px4Rotor>, FileError> {
    let missing = || FileError::Field {
        origin: origin.into(),
        field: "CA_ROTOR_COUNT".into(),
        line: None,
        message: "missing: the number of rotors".into(),
    };
    let &(count, line) = p.get("CA_ROTOR_COUNT").ok_or_else(missing)?;
    if count.fract() != 0.0 || !(1.0..=32.0).contains(&count) {
        return Err(field(
            origin,
            line - 1,
            "CA_ROTOR_COUNT",
            format!("{count} is not a rotor count"),
        ));
    }
    let rev = p.get("CA_R_REV").map_or(0, |v| v.0 as u64);
    let get = |i: usize, k: &str, default: f64| {
        p.get(&format!("CA_ROTOR{i}_{k}")).map_or(default, |v| v.0)
    };
    Ok((0..count as usize)
        .map(|i| Px4Rotor {
            position: [get(i, "PX", 0.0), get(i, "PY", 0.0), get(i, "PZ", 0.0)],
            axis: [get(i, "AX", 0.0), get(i, "AY", 0.0), get(i, "AZ", -1.0)],
            ct: get(i, "CT", 6.5),
            km: get(i, "KM", 0.05),
            reversible: rev & (1 << i) != 0,
        })
        .collect())
}

/// The base propeller with its speed range scaled to a largest thrust of
/// `ct` N at density `rho` (C_T taken at the new top speed).
fn scaled(base: &Propeller, ct: f64, rho: f64) -> Propeller {
    let mut p = base.clone();
    // T = C_T rho n^2 D^4 (n in rev/s): solve for n with C_T of the top.
    let n = (ct / (base.ct[1] * rho * base.diameter.powi(4))).sqrt();
    p.rpm_max = (n * 60.0).max(base.rpm_min * 2.0);
    p.name = format!("{}-ct{}", base.name, fmt(ct));
    p
}

fn fmt(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.contains('.') || s.contains('e') {
        s.to_string()
    } else {
        format!("{s}.0")
    }
}

fn vec3(v: [f64; 3]) -> String {
    format!("[{}, {}, {}]", fmt(v[0]), fmt(v[1]), fmt(v[2]))
}

/// A PX4 axis as a unit vector: PX4 uses only its direction (a zero one
/// is kept, for the vehicle check to refuse).
fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 {
        v.map(|x| x / n)
    } else {
        v
    }
}

/// The vehicle file (TOML, body FRD) of PX4 rotors and the inputs.
pub fn vehicle_toml(rotors: &[Px4Rotor], inputs: &Px4Inputs, source: &str) -> String {
    let rho = 1.225;
    let mut props: BTreeMap<String, Propeller> = BTreeMap::new();
    for r in rotors {
        let p = scaled(&inputs.propeller, r.ct, rho);
        props.entry(p.name.clone()).or_insert(p);
    }
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Converted from the PX4 airframe geometry in {source} by `omni-sitl px4-vehicle`:"
    );
    let _ = writeln!(
        s,
        "# CA_ROTORi_P* positions and CA_ROTORi_A* axes as given (body FRD), the spin from"
    );
    let _ = writeln!(
        s,
        "# the sign of CA_ROTORi_KM (positive: ccw), CA_R_REV for reversible rotors. Mass,"
    );
    let _ = writeln!(
        s,
        "# inertia, propeller and motor lag were given to the converter; each propeller is"
    );
    let _ = writeln!(
        s,
        "# `{}` with its top speed set so that its largest thrust is CA_ROTORi_CT.",
        inputs.propeller.name
    );
    let _ = writeln!(s, "\nname = \"{}\"\nframe = \"frd\"\n", inputs.name);
    let _ = writeln!(s, "mass = {}", fmt(inputs.mass));
    let j = inputs.inertia;
    let _ = writeln!(
        s,
        "inertia = [{},\n           {},\n           {}]",
        vec3(j[0]),
        vec3(j[1]),
        vec3(j[2])
    );
    let _ = writeln!(
        s,
        "motor_time_constant = {}",
        fmt(inputs.motor_time_constant)
    );
    let _ = writeln!(s, "rotor_inertia = {}", fmt(inputs.rotor_inertia));
    let _ = writeln!(s, "air_density = {}", fmt(rho));
    let _ = writeln!(s, "contact_height = {}", fmt(inputs.contact_height));
    let _ = writeln!(s, "drag_torque = true");
    for p in props.values() {
        let _ = writeln!(s, "\n[propellers.\"{}\"]", p.name);
        let _ = writeln!(
            s,
            "diameter = {}\npitch = {}",
            fmt(p.diameter),
            fmt(p.pitch)
        );
        let _ = writeln!(s, "rpm_range = [{}, {}]", fmt(p.rpm_min), fmt(p.rpm_max));
        let _ = writeln!(s, "ct_range = [{}, {}]", fmt(p.ct[0]), fmt(p.ct[1]));
        let _ = writeln!(s, "cp_range = [{}, {}]", fmt(p.cp[0]), fmt(p.cp[1]));
        let _ = writeln!(s, "reverse_ct_ratio = {}", fmt(p.reverse_ct_ratio));
    }
    for (i, r) in rotors.iter().enumerate() {
        let spin = if r.km >= 0.0 { "ccw" } else { "cw" };
        let name = scaled(&inputs.propeller, r.ct, rho).name;
        let _ = writeln!(
            s,
            "\n[[rotors]] # CA_ROTOR{i}: CT {}, KM {}",
            fmt(r.ct),
            fmt(r.km)
        );
        let _ = writeln!(
            s,
            "position = {}\naxis = {}",
            vec3(r.position),
            vec3(unit(r.axis))
        );
        let _ = writeln!(
            s,
            "spin = \"{spin}\"\npropeller = \"{name}\"\nreversible = {}",
            r.reversible
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Vehicle, VehicleFile};

    /// The shipped tilted hexarotor as a PX4 airframe script would give it
    /// (rotors 2 and 4 leave KM to PX4's default, +0.05).
    const HEX: &str = "\
param set-default CA_ROTOR_COUNT 6
param set-default CA_R_REV 0
param set-default CA_ROTOR0_PX 0.216506
param set-default CA_ROTOR0_PY 0.125
param set-default CA_ROTOR0_AX -0.25
param set-default CA_ROTOR0_AY 0.433013
param set-default CA_ROTOR0_AZ -0.866025
param set-default CA_ROTOR0_KM 0.05
param set-default CA_ROTOR1_PY 0.25
param set-default CA_ROTOR1_AX 0.5
param set-default CA_ROTOR1_AZ -0.866025
param set-default CA_ROTOR1_KM -0.05
param set-default CA_ROTOR2_PX -0.216506
param set-default CA_ROTOR2_PY 0.125
param set-default CA_ROTOR2_AX -0.25
param set-default CA_ROTOR2_AY -0.433013
param set-default CA_ROTOR2_AZ -0.866025
param set-default CA_ROTOR3_PX -0.216506
param set-default CA_ROTOR3_PY -0.125
param set-default CA_ROTOR3_AX -0.25
param set-default CA_ROTOR3_AY 0.433013
param set-default CA_ROTOR3_AZ -0.866025
param set-default CA_ROTOR3_KM -0.05
param set-default CA_ROTOR4_PY -0.25
param set-default CA_ROTOR4_AX 0.5
param set-default CA_ROTOR4_AZ -0.866025
param set-default CA_ROTOR5_PX 0.216506
param set-default CA_ROTOR5_PY -0.125
param set-default CA_ROTOR5_AX -0.25
param set-default CA_ROTOR5_AY -0.433013
param set-default CA_ROTOR5_AZ -0.866025
param set-default CA_ROTOR5_KM -0.05
";

    fn inputs() -> Px4Inputs {
        let apc2 = crate::file::builtin_propellers()
            .into_iter()
            .find(|p| p.name == "apc2")
            .unwrap();
        Px4Inputs {
            name: "px4-hex".into(),
            mass: 2.0,
            inertia: [[0.045, 0.0, 0.0], [0.0, 0.045, 0.0], [0.0, 0.0, 0.08]],
            propeller: apc2,
            motor_time_constant: 0.02,
            rotor_inertia: 2e-5,
            contact_height: 0.1,
        }
    }

    #[test]
    fn a_px4_airframe_becomes_a_vehicle_with_its_geometry_spins_and_thrust() {
        let p = parse_params(HEX, "hex").unwrap();
        let r = rotors(&p, "hex").unwrap();
        assert_eq!(r.len(), 6);
        assert_eq!(r[2].km, 0.05, "KM missing: PX4's default");
        assert_eq!(r[1].position, [0.0, 0.25, 0.0]);
        let text = vehicle_toml(&r, &inputs(), "hex");
        let file = VehicleFile::parse(text, "converted").unwrap();
        let v: Vehicle<6> = file.vehicle().unwrap();
        let (_, hi) = v.thrust_limits();
        // CT 6.5 N (PX4's default) is the largest thrust of each rotor.
        assert!(hi.iter().all(|t| (t - 6.5).abs() < 1e-6), "{hi:?}");
        assert_eq!(v.rotors()[1].spin.sign(), -1.0);
        assert!(v.rotors().iter().all(|r| !r.reversible));
        assert!((v.rotors()[0].axis.norm() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn qgc_files_and_plain_lines_are_read_and_bad_values_named_by_line() {
        let qgc = "# Onboard parameters\n1\t1\tCA_ROTOR_COUNT\t6\t6\n1\t1\tCA_R_REV\t63\t6\n1\t1\tMC_ROLL_P\t6.5\t9\n";
        let p = parse_params(qgc, "q").unwrap();
        assert_eq!(p["CA_ROTOR_COUNT"], (6.0, 2));
        assert!(rotors(&p, "q").unwrap().iter().all(|r| r.reversible));
        assert!(!p.contains_key("MC_ROLL_P"));
        let e = parse_params("CA_ROTOR_COUNT=8\nCA_ROTOR0_PX zero\n", "f")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("CA_ROTOR0_PX"), "{e}");
        let e = rotors(&parse_params("CA_R_REV 3\n", "g").unwrap(), "g")
            .unwrap_err()
            .to_string();
        assert!(e.contains("CA_ROTOR_COUNT"), "{e}");
    }
}
