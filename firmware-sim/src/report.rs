//! `omni-sitl analyze`: what a vehicle can do (omni-alloc's analysis) as
//! text, as the JSON design.md fixes (new keys beside the old), and as a
//! PNG of the force map over the sphere of body directions above the
//! attitude map: for each body direction "up" of a hover, the sides the
//! rotors run on, where no sides keep them all out of the band, and where
//! the vehicle cannot hover at all. Two neighbouring regions of different
//! sides are where a turn must reverse rotors.

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Vector3;
use omni_alloc::analysis::{self, Capability, Pure, PureWrenchLp};
use omni_alloc::attitude::{hover_sides, sides_text};
use omni_alloc::{Allocator, Method, DEFAULT_BAND_MARGIN};
use omni_model::{Vehicle, VehicleFile, GRAVITY};
use serde_json::json;

use crate::plot;

/// Rows and columns of the attitude map (elevation x azimuth of "up").
const ROWS: usize = 24;
const COLS: usize = 48;

/// What holding a hover with the body's up along one direction takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cell {
    /// The rotors cannot give the weight along it.
    NoHover,
    /// The weight is there, but only with a rotor inside its band.
    InBand,
    /// Every reversible rotor clear of the band on these sides (bit i:
    /// rotor i+1 reversed).
    Sides(u32),
}

/// The attitude map: cells on the `plot::direction` grid, row 0 up.
pub struct AttitudeMap {
    /// Cells, `rows` x `cols`.
    pub cells: Vec<Cell>,
    /// Grid rows (elevation).
    pub rows: usize,
    /// Grid columns (azimuth).
    pub cols: usize,
    /// Rotor count.
    pub n: usize,
}

impl AttitudeMap {
    /// The map of a vehicle on a `rows` x `cols` grid.
    pub fn of<const N: usize>(
        v: &Vehicle<N>,
        rows: usize,
        cols: usize,
    ) -> anyhow::Result<AttitudeMap> {
        let alloc = Allocator::new(v, Method::Qp);
        let (lo, hi) = alloc.bounds();
        let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, alloc.failed(), Pure::Force)?;
        let weight = v.mass() * GRAVITY;
        let mut cells = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let up = plot::direction(r, c, rows, cols);
                let cell = if lp.max_along(&up)? < weight {
                    Cell::NoHover
                } else {
                    hover_sides(v, &up)?.map_or(Cell::InBand, Cell::Sides)
                };
                cells.push(cell);
            }
        }
        Ok(AttitudeMap {
            cells,
            rows,
            cols,
            n: N,
        })
    }

    /// Area weight of a row (cos of its elevation).
    fn weight(&self, r: usize) -> f64 {
        let d = plot::direction(r, 0, self.rows, self.cols);
        (1.0 - d.z * d.z).sqrt()
    }

    /// Whether a cell borders one of other sides (east or south, azimuth
    /// wrapping): a turn across there reverses a rotor.
    pub fn crossing(&self, r: usize, c: usize) -> bool {
        let here = self.cells[r * self.cols + c];
        let east = self.cells[r * self.cols + (c + 1) % self.cols];
        let south = (r + 1 < self.rows).then(|| self.cells[(r + 1) * self.cols + c]);
        let differs = |o: Cell| matches!((here, o), (Cell::Sides(a), Cell::Sides(b)) if a != b);
        differs(east) || south.is_some_and(differs)
    }

    /// The JSON of the map (the `attitude` key of `analyze --json`).
    pub fn json(&self, esc_band: f64) -> serde_json::Value {
        let total: f64 = (0..self.rows)
            .map(|r| self.weight(r) * self.cols as f64)
            .sum();
        let share = |pred: &dyn Fn(usize, usize, Cell) -> bool| {
            let mut s = 0.0;
            for r in 0..self.rows {
                for c in 0..self.cols {
                    if pred(r, c, self.cells[r * self.cols + c]) {
                        s += self.weight(r);
                    }
                }
            }
            s / total
        };
        let hover = share(&|_, _, x| x != Cell::NoHover);
        let clear = share(&|_, _, x| matches!(x, Cell::Sides(_)));
        let crossing = share(&|r, c, _| self.crossing(r, c));
        let regions: Vec<_> = self
            .regions()
            .into_iter()
            .map(|(sides, (area, centre))| {
                json!({
                    "sides": sides_text(sides, self.n),
                    "share": area / total,
                    "centre_up": [centre.x, centre.y, centre.z],
                })
            })
            .collect();
        json!({
            "band_speed_share": esc_band,
            "band_margin": DEFAULT_BAND_MARGIN,
            "grid": [self.rows, self.cols],
            "hover_share": hover,
            "clear_share": clear,
            "in_band_share": hover - clear,
            "crossing_share": crossing,
            "regions": regions,
        })
    }

    /// Each sides pattern: its area (row weights) and mean up direction.
    fn regions(&self) -> BTreeMap<u32, (f64, Vector3<f64>)> {
        let mut out: BTreeMap<u32, (f64, Vector3<f64>)> = BTreeMap::new();
        for r in 0..self.rows {
            for c in 0..self.cols {
                if let Cell::Sides(s) = self.cells[r * self.cols + c] {
                    let w = self.weight(r);
                    let e = out.entry(s).or_insert((0.0, Vector3::zeros()));
                    e.0 += w;
                    e.1 += plot::direction(r, c, self.rows, self.cols) * w;
                }
            }
        }
        for v in out.values_mut() {
            v.1 = v.1.try_normalize(1e-12).unwrap_or_else(Vector3::zeros);
        }
        out
    }
}

/// `omni-sitl analyze`.
pub fn analyze<const N: usize>(
    file: &VehicleFile,
    as_json: bool,
    plot_to: Option<&Path>,
) -> anyhow::Result<()> {
    let v = file.vehicle::<N>()?;
    let c = analysis::analyze(&v, 2000)?;
    let attitude = AttitudeMap::of(&v, ROWS, COLS)?;
    if as_json {
        let mut j = capability_json(&c);
        j["attitude"] = attitude.json(v.spec().esc.band);
        println!("{j}");
    } else {
        print_capability(&v, &c);
        print_attitude(&attitude.json(v.spec().esc.band));
    }
    if let Some(path) = plot_to {
        let map = force_map(&v, &c)?;
        let failures = plot::failures::FailureMaps::of(&v, 36, 72);
        plot::write_png(&map, Some(&attitude), Some(&failures), path)?;
        if !as_json {
            println!("plot: {}", path.display());
        }
    }
    Ok(())
}

/// `analyze --json`: the keys design.md fixes.
fn capability_json<const N: usize>(c: &Capability<N>) -> serde_json::Value {
    let f = &c.max_force;
    json!({
        "max_force_n": {
            "+x": f.axes[0], "-x": f.axes[1], "+y": f.axes[2], "-y": f.axes[3],
            "+z": f.axes[4], "-z": f.axes[5], "min_any": f.min_any, "max_any": f.max_any,
        },
        "max_torque_nm": { "x": c.max_torque[0], "y": c.max_torque[1], "z": c.max_torque[2] },
        "hover": { "rpm": c.hover.rpm.to_vec(), "margin": c.hover.margin, "feasible": c.hover.feasible },
        "hover_any_attitude": c.hover_any_attitude,
        "failures": c.failures.iter().map(|x| json!({
            "failed": x.failed, "hover_feasible": x.hover_feasible, "rank": x.rank,
            "hover_share": x.hover_share,
            "best_attitude": x.best.map(|(q, m)| {
                let (r, p, _) = q.euler_angles();
                json!({ "roll_deg": r.to_degrees(), "pitch_deg": p.to_degrees(), "margin": m })
            }),
        })).collect::<Vec<_>>(),
    })
}

/// `analyze` as text.
fn print_capability<const N: usize>(v: &Vehicle<N>, c: &Capability<N>) {
    let f = &c.max_force;
    let weight = v.mass() * GRAVITY;
    println!(
        "{}: {:.2} kg, weight {:.2} N",
        v.spec().name,
        v.mass(),
        weight
    );
    println!(
        "largest pure force (N, body FRD): +x {:.2} -x {:.2} +y {:.2} -y {:.2} +z {:.2} -z {:.2}",
        f.axes[0], f.axes[1], f.axes[2], f.axes[3], f.axes[4], f.axes[5]
    );
    println!(
        "  weakest direction {:.2} N along ({:.3}, {:.3}, {:.3}); strongest {:.2} N",
        f.min_any, f.min_dir.x, f.min_dir.y, f.min_dir.z, f.max_any
    );
    let t = &c.max_torque;
    println!(
        "largest pure torque (N m): x {:.3} y {:.3} z {:.3}",
        t[0], t[1], t[2]
    );
    match c.hover.refusal(v) {
        None => println!(
            "hover: feasible, {:.0} rpm, speed margin {:.1} %",
            c.hover.rpm.iter().map(|r| r.abs()).fold(0.0, f64::max),
            100.0 * c.hover.margin
        ),
        Some(why) => println!("hover: NOT FEASIBLE: {why}"),
    }
    let any = if c.hover_any_attitude { "yes" } else { "no" };
    println!("hover at any attitude: {any}");
    let bad: Vec<String> = c
        .failures
        .iter()
        .filter(|x| !x.hover_feasible)
        .map(|x| format!("{:?}", x.failed))
        .collect();
    let lost = if bad.is_empty() {
        "none".to_string()
    } else {
        bad.join(" ")
    };
    println!(
        "failures: {} cases; hover lost with {lost}",
        c.failures.len()
    );
    print_failure_attitudes(c);
}

/// Per failure set: where hover is still possible, and the best attitude
/// (each single failure on a line, double failures as ranges).
fn print_failure_attitudes<const N: usize>(c: &Capability<N>) {
    let best = |x: &omni_alloc::analysis::FailureCase| match x.best {
        Some((q, m)) => {
            let (r, p, _) = q.euler_angles();
            format!(
                "best margin {m:.2} at roll {:.0} pitch {:.0}",
                r.to_degrees(),
                p.to_degrees()
            )
        }
        None => format!("rank {}: no attitude", x.rank),
    };
    for x in c.failures.iter().filter(|x| x.failed.len() == 1) {
        println!(
            "  rotor {} out: hover at {:.0} % of attitudes, {}",
            x.failed[0],
            100.0 * x.hover_share,
            best(x)
        );
    }
    let doubles: Vec<_> = c.failures.iter().filter(|x| x.failed.len() == 2).collect();
    let shares = doubles.iter().map(|x| x.hover_share);
    let (lo, hi) = shares.fold((1.0f64, 0.0f64), |(l, h), s| (l.min(s), h.max(s)));
    let none: Vec<String> = doubles
        .iter()
        .filter(|x| x.best.is_none_or(|(_, m)| m < 0.0))
        .map(|x| format!("{:?}", x.failed))
        .collect();
    if !doubles.is_empty() {
        println!(
            "  two rotors out: hover at {:.0}-{:.0} % of attitudes; with no margin anywhere: {}",
            100.0 * lo,
            100.0 * hi,
            if none.is_empty() {
                "none".to_string()
            } else {
                none.join(" ")
            }
        );
    }
}

/// `analyze --plot`: the largest pure force over the sphere of directions.
fn force_map<const N: usize>(v: &Vehicle<N>, c: &Capability<N>) -> anyhow::Result<plot::ForceMap> {
    let (rows, cols) = (60, 120);
    let alloc = Allocator::new(v, Method::Qp);
    let (lo, hi) = alloc.bounds();
    let pure = Pure::Force;
    let mut lp = PureWrenchLp::new(v.effectiveness(), &lo, &hi, alloc.failed(), pure)?;
    let mut values = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for k in 0..cols {
            values.push(lp.max_along(&plot::direction(r, k, rows, cols))?);
        }
    }
    let f = &c.max_force;
    Ok(plot::ForceMap {
        values,
        cols,
        rows,
        weakest: f.min_dir,
        weight: v.mass() * GRAVITY,
        min_any: f.min_any,
        max_any: f.max_any,
    })
}

/// The attitude map's summary as text.
fn print_attitude(j: &serde_json::Value) {
    let pc = |k: &str| 100.0 * j[k].as_f64().unwrap_or(0.0);
    println!(
        "hover by body direction: possible over {:.1} % of the sphere, every rotor clear of the band over {:.1} %, a rotor inside it over {:.1} %",
        pc("hover_share"), pc("clear_share"), pc("in_band_share")
    );
    let regions = j["regions"].as_array().map_or(&[][..], |v| v.as_slice());
    println!("  {} regions of rotor sides; {:.1} % of the sphere borders another (a turn across reverses rotors)", regions.len(), pc("crossing_share"));
    for r in regions {
        let c = &r["centre_up"];
        println!(
            "  sides {} over {:5.1} %, up about ({:.2}, {:.2}, {:.2})",
            r["sides"].as_str().unwrap_or(""),
            100.0 * r["share"].as_f64().unwrap_or(0.0),
            c[0].as_f64().unwrap_or(0.0),
            c[1].as_f64().unwrap_or(0.0),
            c[2].as_f64().unwrap_or(0.0)
        );
    }
}
