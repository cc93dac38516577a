//! A PNG map of the largest pure force over the sphere of body directions
//! (equirectangular: azimuth across, elevation up), drawn without a plotting
//! library: a colour map, a colour bar, and labels in a 3x5 pixel font;
//! below it, the attitude map (`report::AttitudeMap`) on the same axes,
//! and each single failure's feasible set ([`failures`]).

pub mod failures;

use std::io::BufWriter;
use std::path::Path;

use anyhow::Context;
use nalgebra::Vector3;

use crate::report::{AttitudeMap, Cell};

/// Force (N) on an azimuth x elevation grid, row 0 at the top (elevation +90).
pub struct ForceMap {
    /// Values, `rows` x `cols`, N.
    pub values: Vec<f64>,
    /// Number of azimuth columns (-180..180 degrees).
    pub cols: usize,
    /// Number of elevation rows (+90..-90 degrees).
    pub rows: usize,
    /// The weakest direction, to mark (unit, body FRD).
    pub weakest: Vector3<f64>,
    /// The vehicle's weight, N, drawn as a tick on the colour bar.
    pub weight: f64,
    /// The LP's weakest and strongest pure force (refined beyond the grid), N.
    pub min_any: f64,
    /// See `min_any`.
    pub max_any: f64,
}

/// Unit body FRD direction at grid cell (row, col): elevation positive up
/// (-z), azimuth from forward (+x) towards right (+y).
pub fn direction(row: usize, col: usize, rows: usize, cols: usize) -> Vector3<f64> {
    let el = std::f64::consts::FRAC_PI_2 - std::f64::consts::PI * (row as f64 + 0.5) / rows as f64;
    let az = -std::f64::consts::PI + 2.0 * std::f64::consts::PI * (col as f64 + 0.5) / cols as f64;
    Vector3::new(el.cos() * az.cos(), el.cos() * az.sin(), -el.sin())
}

const W: usize = 900;
/// Height of one panel.
const H: usize = 470;
const MAP_X: usize = 70;
const MAP_Y: usize = 60;
const MAP_W: usize = 720;
const MAP_H: usize = 360;

struct Canvas {
    px: Vec<[u8; 3]>,
}

impl Canvas {
    fn height(&self) -> usize {
        self.px.len() / W
    }
}

impl Canvas {
    fn set(&mut self, x: usize, y: usize, c: [u8; 3]) {
        if x < W && y < self.height() {
            self.px[y * W + x] = c;
        }
    }

    fn rect(&mut self, x: usize, y: usize, w: usize, h: usize, c: [u8; 3]) {
        for j in y..y + h {
            for i in x..x + w {
                self.set(i, j, c);
            }
        }
    }

    /// Text in the 3x5 font, `scale` pixels per dot, top-left at (x, y).
    fn text(&mut self, x: usize, y: usize, s: &str, scale: usize) {
        for (k, ch) in s.chars().enumerate() {
            let g = glyph(ch.to_ascii_uppercase());
            for row in 0..5 {
                for col in 0..3 {
                    if g >> (14 - (row * 3 + col)) & 1 == 1 {
                        self.rect(
                            x + (k * 4 + col) * scale,
                            y + row * scale,
                            scale,
                            scale,
                            [20, 20, 20],
                        );
                    }
                }
            }
        }
    }
}

/// Viridis, interpolated between eight anchors; t in 0..1.
fn viridis(t: f64) -> [u8; 3] {
    const A: [[f64; 3]; 8] = [
        [68.0, 1.0, 84.0],
        [70.0, 50.0, 127.0],
        [54.0, 92.0, 141.0],
        [39.0, 127.0, 142.0],
        [31.0, 161.0, 135.0],
        [74.0, 194.0, 109.0],
        [159.0, 218.0, 58.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t.clamp(0.0, 1.0) * 7.0;
    let i = (x.floor() as usize).min(6);
    let f = x - i as f64;
    std::array::from_fn(|c| (A[i][c] + f * (A[i + 1][c] - A[i][c])).round() as u8)
}

/// The map's value range, N.
fn range(map: &ForceMap) -> (f64, f64) {
    let lo = map.values.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = map.values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// A value as 0..1 of the range.
fn normalised(v: f64, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        (v - lo) / (hi - lo)
    } else {
        0.5
    }
}

/// The values, coloured, over azimuth and elevation.
fn heatmap(cv: &mut Canvas, map: &ForceMap) {
    let r = range(map);
    for y in 0..MAP_H {
        for x in 0..MAP_W {
            let v = map.values[(y * map.rows / MAP_H) * map.cols + x * map.cols / MAP_W];
            cv.set(MAP_X + x, MAP_Y + y, viridis(normalised(v, r)));
        }
    }
}

/// A grid every 45 degrees with its labels, on the panel at `top`.
fn grid(cv: &mut Canvas, top: usize) {
    let map_y = top + MAP_Y;
    for k in 0..=8 {
        let x = MAP_X + k * (MAP_W - 1) / 8;
        for y in (map_y..map_y + MAP_H).step_by(3) {
            cv.set(x, y, [255, 255, 255]);
        }
        let label = format!("{}", -180 + 45 * k as i32);
        cv.text(
            x.saturating_sub(label.len() * 4),
            map_y + MAP_H + 8,
            &label,
            2,
        );
    }
    for k in 0..=4 {
        let y = map_y + k * (MAP_H - 1) / 4;
        for x in (MAP_X..MAP_X + MAP_W).step_by(3) {
            cv.set(x, y, [255, 255, 255]);
        }
        let label = format!("{}", 90 - 45 * k as i32);
        cv.text(MAP_X - 12 - label.len() * 8, y.saturating_sub(5), &label, 2);
    }
}

/// A cross on a body direction (FRD unit vector).
fn cross(cv: &mut Canvas, d: &Vector3<f64>) {
    use std::f64::consts::{FRAC_PI_2, PI};
    let el = (-d.z).clamp(-1.0, 1.0).asin();
    let az = d.y.atan2(d.x);
    let wx = MAP_X + ((az + PI) / (2.0 * PI) * MAP_W as f64) as usize;
    let wy = MAP_Y + ((FRAC_PI_2 - el) / PI * MAP_H as f64) as usize;
    for k in 0..15 {
        let red = [255, 60, 60];
        cv.rect((wx + k).saturating_sub(7), wy.saturating_sub(1), 1, 3, red);
        cv.rect(wx.saturating_sub(1), (wy + k).saturating_sub(7), 3, 1, red);
    }
}

/// The colour bar with its range and the weight.
fn colour_bar(cv: &mut Canvas, map: &ForceMap) {
    let (lo, hi) = range(map);
    let (bx, bw) = (MAP_X + MAP_W + 25, 22);
    for y in 0..MAP_H {
        let t = 1.0 - y as f64 / (MAP_H - 1) as f64;
        cv.rect(bx, MAP_Y + y, bw, 1, viridis(t));
    }
    cv.text(bx - 4, MAP_Y - 16, &format!("{hi:.1}"), 2);
    cv.text(bx - 4, MAP_Y + MAP_H + 8, &format!("{lo:.1}"), 2);
    if map.weight > lo && map.weight < hi {
        let y = MAP_Y + ((1.0 - normalised(map.weight, (lo, hi))) * (MAP_H - 1) as f64) as usize;
        cv.rect(bx - 6, y, bw + 12, 2, [220, 30, 30]);
        cv.text(bx + bw + 8, y.saturating_sub(4), "MG", 2);
    }
}

/// Title and axis names.
fn titles(cv: &mut Canvas, map: &ForceMap) {
    cv.text(
        MAP_X,
        14,
        "LARGEST PURE FORCE (N) BY BODY DIRECTION (FRD)",
        3,
    );
    let figures = format!(
        "WEAKEST {:.2} N (X)   STRONGEST {:.2} N   WEIGHT {:.2} N",
        map.min_any, map.max_any, map.weight
    );
    cv.text(MAP_X, 36, &figures, 2);
    let azimuth = "AZIMUTH (DEG, 0 FORWARD, 90 RIGHT)";
    cv.text(MAP_X + MAP_W / 2 - 150, MAP_Y + MAP_H + 30, azimuth, 2);
    cv.text(8, MAP_Y - 16, "EL (DEG)", 2);
}

/// A distinct colour for the k-th sides pattern (golden-angle hues).
fn category(k: usize) -> [u8; 3] {
    let h = (k as f64 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let c = |v: f64| (70.0 + 150.0 * v) as u8;
    [c(r), c(g), c(b)]
}

/// The attitude panel at `top`: each sides pattern a colour, dark grey
/// where a rotor must run inside its band, black where the vehicle cannot
/// hover, white where regions of other sides meet (a turn reverses rotors).
fn attitude_panel(cv: &mut Canvas, a: &AttitudeMap, top: usize) {
    let mut patterns: Vec<u32> = a
        .cells
        .iter()
        .filter_map(|c| {
            if let Cell::Sides(s) = c {
                Some(*s)
            } else {
                None
            }
        })
        .collect();
    patterns.sort_unstable();
    patterns.dedup();
    let at = |x: usize, y: usize| {
        a.cells[(y.min(MAP_H - 1) * a.rows / MAP_H) * a.cols + (x % MAP_W) * a.cols / MAP_W]
    };
    let sides_differ =
        |p: Cell, q: Cell| matches!((p, q), (Cell::Sides(u), Cell::Sides(v)) if u != v);
    for y in 0..MAP_H {
        for x in 0..MAP_W {
            let here = at(x, y);
            let border = sides_differ(here, at(x + 1, y)) || sides_differ(here, at(x, y + 1));
            let colour = match here {
                Cell::NoHover => [0, 0, 0],
                Cell::InBand => [90, 90, 90],
                Cell::Sides(_) if border => [255, 255, 255],
                Cell::Sides(s) => category(patterns.binary_search(&s).unwrap_or(0)),
            };
            cv.set(MAP_X + x, top + MAP_Y + y, colour);
        }
    }
    grid(cv, top);
    cv.text(
        MAP_X,
        top + 14,
        "ROTOR SIDES THAT HOLD A HOVER, BY BODY UP DIRECTION",
        3,
    );
    let legend = format!(
        "{} REGIONS   WHITE: A TURN ACROSS REVERSES ROTORS   GREY: A ROTOR IN ITS BAND   BLACK: NO HOVER",
        patterns.len()
    );
    cv.text(MAP_X, top + 36, &legend, 2);
}

/// Writes the force map, and below it the attitude map and the failures'
/// maps when given, as a PNG.
pub fn write_png(
    map: &ForceMap,
    attitude: Option<&AttitudeMap>,
    failures: Option<&failures::FailureMaps>,
    path: &Path,
) -> anyhow::Result<()> {
    let height = H * (1 + usize::from(attitude.is_some()) + usize::from(failures.is_some()));
    let mut cv = Canvas {
        px: vec![[255, 255, 255]; W * height],
    };
    heatmap(&mut cv, map);
    grid(&mut cv, 0);
    cross(&mut cv, &map.weakest);
    colour_bar(&mut cv, map);
    titles(&mut cv, map);
    if let Some(a) = attitude {
        attitude_panel(&mut cv, a, H);
    }
    if let Some(f) = failures {
        let top = H * (1 + usize::from(attitude.is_some()));
        failures::panel(&mut cv, f, top);
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), W as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header()?;
    let data: Vec<u8> = cv.px.iter().flatten().copied().collect();
    writer.write_image_data(&data)?;
    Ok(())
}

/// 3x5 glyphs, 15 bits row by row from the top left.
fn glyph(c: char) -> u16 {
    let rows: [u8; 5] = match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' | 'S' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 1, 1],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        '-' => [0, 0, 7, 0, 0],
        '+' => [0, 2, 7, 2, 0],
        '(' => [2, 4, 4, 4, 2],
        ')' => [2, 1, 1, 1, 2],
        ':' => [0, 2, 0, 2, 0],
        '%' => [5, 1, 2, 4, 5],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 7, 4, 7],
        'F' => [7, 4, 7, 4, 4],
        'G' => [7, 4, 5, 5, 7],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [7, 5, 5, 5, 7],
        'P' => [7, 5, 7, 4, 4],
        'R' => [6, 5, 6, 5, 5],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        _ => [0, 0, 0, 0, 0],
    };
    rows.iter().fold(0u16, |acc, r| (acc << 3) | u16::from(*r))
}
