//! Flies a campaign's runs on worker threads: each takes the next index
//! until none is left or a signal stops the campaign; rows come back in
//! any order and are returned in index order.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use super::{Campaign, RunRow};

/// What a set of runs gave.
#[derive(Debug)]
pub struct Flown {
    /// The finished runs' rows, by index.
    pub rows: Vec<RunRow>,
    /// Whether a signal cut it off (the rows are then the runs finished).
    pub cut: bool,
}

/// Flies runs `runs` of `c` on `workers` threads; `progress(done, failed)`
/// after each run finishes.
pub fn fly_runs<const N: usize>(
    c: &Campaign<N>,
    runs: Range<u64>,
    workers: usize,
    mut progress: impl FnMut(u64, u64),
) -> Result<Flown, String> {
    let next = AtomicU64::new(runs.start);
    let (tx, rx) = mpsc::channel::<Result<Option<RunRow>, String>>();
    let end = runs.end;
    let mut rows = Vec::new();
    let mut error = None;
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            let (tx, next) = (tx.clone(), &next);
            scope.spawn(move || loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                if k >= end || crate::signals::stop_requested() {
                    break;
                }
                let row = c.fly(k, None).map(|r| r.map(|(row, _)| row));
                let stop = !matches!(row, Ok(Some(_)));
                if tx.send(row).is_err() || stop {
                    break;
                }
            });
        }
        drop(tx);
        let mut failed = 0;
        for r in rx {
            match r {
                Ok(Some(row)) => {
                    failed += u64::from(!row.passed());
                    rows.push(row);
                    progress(rows.len() as u64, failed);
                }
                Ok(None) => {}
                Err(e) => {
                    // The others stop at their next run.
                    next.store(end, Ordering::Relaxed);
                    error.get_or_insert(e);
                }
            }
        }
    });
    if let Some(e) = error {
        return Err(e);
    }
    rows.sort_by_key(|r| r.run);
    let cut = rows.len() as u64 != runs.end - runs.start;
    Ok(Flown { rows, cut })
}
