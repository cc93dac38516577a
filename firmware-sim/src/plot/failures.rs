//! The third panel of `analyze --plot`: for each single rotor failure, the
//! hover margin over body up directions (the failover's feasible set,
//! `omni_alloc::feasible::FeasibleSet`), a small map each on the force
//! map's axes: black where the other rotors cannot hover, colour by margin
//! (share of the weight every pure force can move by around hover).

use omni_alloc::feasible::FeasibleSet;
use omni_model::Vehicle;

use super::{direction, viridis, Canvas, H, W};

/// Columns of small maps.
const PER_ROW: usize = 4;

/// One failure's map: rotor (1-based), margins on the grid (row 0 up;
/// None: the others lose rank), share of attitudes with hover, best margin.
pub struct FailureMap {
    /// The failed rotor, 1-based.
    pub rotor: usize,
    /// Margins, `rows` x `cols` (None: the working rotors lose rank).
    pub margins: Option<Vec<f64>>,
    /// Share of up directions with hover, 0..1.
    pub share: f64,
    /// The largest margin.
    pub best: f64,
}

/// Every single failure's map, on a `rows` x `cols` grid of `plot::direction`.
pub struct FailureMaps {
    /// One per rotor.
    pub maps: Vec<FailureMap>,
    /// Elevation rows.
    pub rows: usize,
    /// Azimuth columns.
    pub cols: usize,
}

impl FailureMaps {
    /// The maps of `v`'s single failures (a set each, about 40 ms).
    pub fn of<const N: usize>(v: &Vehicle<N>, rows: usize, cols: usize) -> FailureMaps {
        let maps = (0..N)
            .map(|i| {
                let failed: [bool; N] = std::array::from_fn(|k| k == i);
                let full = omni_model::vehicle::working_rank(v.effectiveness(), &failed) == 6;
                match FeasibleSet::new(v, &failed).ok().filter(|_| full) {
                    Some(set) => FailureMap {
                        rotor: i + 1,
                        margins: Some(
                            (0..rows * cols)
                                .map(|k| set.margin(&direction(k / cols, k % cols, rows, cols)))
                                .collect(),
                        ),
                        share: set.hover_share(),
                        best: set.best().1,
                    },
                    None => FailureMap {
                        rotor: i + 1,
                        margins: None,
                        share: 0.0,
                        best: f64::NEG_INFINITY,
                    },
                }
            })
            .collect();
        FailureMaps { maps, rows, cols }
    }
}

/// The panel at `top`: the small maps in rows of [`PER_ROW`], a shared colour scale.
pub(super) fn panel(cv: &mut Canvas, f: &FailureMaps, top: usize) {
    let top_margin = f
        .maps
        .iter()
        .map(|m| m.best)
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let lines = f.maps.len().div_ceil(PER_ROW).max(1);
    let cell_w = (W - 40) / PER_ROW;
    let (map_w, map_h) = (cell_w - 20, ((cell_w - 20) / 2).min((H - 70) / lines - 26));
    for (k, m) in f.maps.iter().enumerate() {
        let x0 = 20 + (k % PER_ROW) * cell_w;
        let y0 = top + 70 + (k / PER_ROW) * (map_h + 26);
        let title = match &m.margins {
            Some(_) => format!(
                "ROTOR {}: {:.0}%, BEST {:.2}",
                m.rotor,
                100.0 * m.share,
                m.best
            ),
            None => format!("ROTOR {}: RANK LOST", m.rotor),
        };
        cv.text(x0, y0 - 14, &title, 2);
        for y in 0..map_h {
            for x in 0..map_w {
                let colour = match &m.margins {
                    None => [90, 90, 90],
                    Some(v) => {
                        let margin = v[(y * f.rows / map_h) * f.cols + x * f.cols / map_w];
                        if margin < 0.0 {
                            [0, 0, 0]
                        } else {
                            viridis(margin / top_margin)
                        }
                    }
                };
                cv.set(x0 + x, y0 + y, colour);
            }
        }
    }
    cv.text(
        20,
        top + 14,
        "ONE ROTOR OUT: WHERE THE REST HOVER, BY BODY UP (AXES AS ABOVE)",
        3,
    );
    let legend = format!(
        "SHARE OF ATTITUDES WITH HOVER, BEST MARGIN   COLOUR: MARGIN 0 TO {top_margin:.2} OF THE WEIGHT   BLACK: NO HOVER"
    );
    cv.text(20, top + 36, &legend, 2);
}
