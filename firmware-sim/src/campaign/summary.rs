//! A campaign's rows merged into its summary (the one merge every runner
//! uses: local workers, chunks flown elsewhere), and the files it writes:
//! `runs.jsonl` (one row per run, what a merge reads), `runs.csv` and
//! `summary.json`. Everything here is a function of the rows in index
//! order, so it is equal byte for byte however the runs were flown.

use std::io::Write;
use std::path::Path;

use serde_json::{json, Map, Value};

use super::judge::COLUMNS;
use super::{Campaign, RunRow};

/// Runs listed as the worst in a summary.
pub const WORST: usize = 5;

/// min, median, 95th percentile (nearest rank), max and mean of `v`.
fn stats(v: &[f64]) -> Value {
    if v.is_empty() {
        return Value::Null;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = |q: f64| s[((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1];
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    json!({"min": s[0], "median": rank(0.5), "p95": rank(0.95), "max": s[s.len() - 1], "mean": mean})
}

/// The runs ranked worst first: most criteria broken, then the largest
/// position error, then the lowest index.
pub fn worst(rows: &[RunRow]) -> Vec<&RunRow> {
    let mut w: Vec<&RunRow> = rows.iter().collect();
    w.sort_by(|a, b| {
        b.broken
            .len()
            .cmp(&a.broken.len())
            .then(
                b.figures
                    .position_error
                    .total_cmp(&a.figures.position_error),
            )
            .then(a.run.cmp(&b.run))
    });
    w
}

/// The summary of `rows` (in index order) of campaign `c`.
pub fn summary<const N: usize>(c: &Campaign<N>, rows: &[RunRow]) -> Value {
    let n = rows.len();
    let passed = rows.iter().filter(|r| r.passed()).count();
    let rate = if n == 0 {
        0.0
    } else {
        passed as f64 / n as f64
    };
    let k = &c.criteria;
    let limits = [
        ("position_error", k.position_error),
        ("attitude_error", k.attitude_error),
        ("saturation_time", k.saturation_time),
        ("crashed", k.no_crash.then_some(0.0)),
        ("land_within", k.land_within),
    ];
    let mut criteria = Map::new();
    for (name, limit) in limits.into_iter().filter(|(_, l)| l.is_some()) {
        let broken = rows
            .iter()
            .filter(|r| r.broken.iter().any(|b| b == name))
            .count();
        criteria.insert(name.into(), json!({"limit": limit, "broken": broken}));
    }
    let mut figures = Map::new();
    for (i, name) in COLUMNS.iter().enumerate() {
        let v: Vec<f64> = rows.iter().map(|r| r.figures.values()[i]).collect();
        figures.insert((*name).into(), stats(&v));
    }
    let mut drawn = Map::new();
    for (i, v) in c.varied.iter().enumerate() {
        let d: Vec<f64> = rows
            .iter()
            .filter_map(|r| r.drawn.get(i).copied())
            .collect();
        drawn.insert(v.column.clone(), stats(&d));
    }
    let worst: Vec<Value> = worst(rows)
        .into_iter()
        .take(WORST)
        .map(|r| json!({"run": r.run, "broken": r.broken, "position_error": r.figures.position_error}))
        .collect();
    json!({
        "campaign": c.name,
        "seed": c.seed,
        "runs": c.runs,
        "finished": n,
        "passed": passed,
        "failed": n - passed,
        "pass_rate": rate,
        "min_pass_rate": c.min_pass_rate,
        "campaign_passed": n as u64 == c.runs && c.min_pass_rate.is_none_or(|m| rate >= m),
        "criteria": criteria,
        "figures": figures,
        "drawn": drawn,
        "worst": worst,
    })
}

/// The summary as terminal lines.
pub fn text(s: &Value) -> String {
    let mut out = format!(
        "campaign {}: {} of {} runs finished, {} passed, {} failed (pass rate {:.3})\n",
        s["campaign"].as_str().unwrap_or(""),
        s["finished"],
        s["runs"],
        s["passed"],
        s["failed"],
        s["pass_rate"].as_f64().unwrap_or(0.0)
    );
    if let Some(c) = s["criteria"].as_object() {
        for (name, v) in c {
            out += &format!(
                "  {name:<16} limit {:<8} broken by {}\n",
                v["limit"], v["broken"]
            );
        }
    }
    out += "  figure            min        median     p95        max\n";
    if let Some(f) = s["figures"].as_object() {
        for (name, v) in f.iter().filter(|(_, v)| !v.is_null()) {
            let g = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
            out += &format!(
                "  {name:<16} {:<10.4} {:<10.4} {:<10.4} {:<10.4}\n",
                g("min"),
                g("median"),
                g("p95"),
                g("max")
            );
        }
    }
    if let Some(w) = s["worst"].as_array() {
        let list: Vec<String> = w
            .iter()
            .map(|r| format!("{} {}", r["run"], r["broken"]))
            .collect();
        out += &format!("  worst runs: {}\n", list.join(", "));
    }
    out
}

/// The runs' table as CSV: `run`, the drawn columns, the figures,
/// `passed` (0/1) and `broken` (criteria joined by `;`).
pub fn csv<const N: usize>(c: &Campaign<N>, rows: &[RunRow]) -> String {
    let mut head = vec!["run".to_string()];
    head.extend(c.varied.iter().map(|v| v.column.clone()));
    head.extend(COLUMNS.iter().map(|s| s.to_string()));
    head.extend(["passed".into(), "broken".into()]);
    let mut out = head.join(",") + "\n";
    for r in rows {
        let mut cells = vec![r.run.to_string()];
        cells.extend(
            r.drawn
                .iter()
                .chain(&r.figures.values())
                .map(|v| (v + 0.0).to_string()),
        );
        cells.push(u8::from(r.passed()).to_string());
        cells.push(r.broken.join(";"));
        out += &(cells.join(",") + "\n");
    }
    out
}

/// Writes `text` to `path`, whole or with the error naming the file.
fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::File::create(path)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|()| f.sync_all()))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// The rows as JSON lines.
pub fn jsonl(rows: &[RunRow]) -> String {
    rows.iter()
        .filter_map(|r| serde_json::to_string(r).ok())
        .map(|l| l + "\n")
        .collect()
}

/// Writes `runs.jsonl`, `runs.csv` and `summary.json` into `dir`.
pub fn write_all<const N: usize>(
    c: &Campaign<N>,
    rows: &[RunRow],
    summary: &Value,
    dir: &Path,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    write(&dir.join("runs.jsonl"), &jsonl(rows))?;
    write(&dir.join("runs.csv"), &csv(c, rows))?;
    let pretty = serde_json::to_string_pretty(summary).map_err(|e| e.to_string())?;
    write(&dir.join("summary.json"), &(pretty + "\n"))
}

/// Rows read from JSON-lines files (chunks flown apart), checked against
/// `c`: every run of it once, each with the draws `c` gives it and the
/// criteria its figures break; in index order.
pub fn read_rows<const N: usize>(
    c: &Campaign<N>,
    files: &[std::path::PathBuf],
) -> Result<Vec<RunRow>, String> {
    let mut rows = Vec::new();
    for f in files {
        let text =
            std::fs::read_to_string(f).map_err(|e| format!("cannot read {}: {e}", f.display()))?;
        for (i, line) in text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
        {
            let at = format!("{} line {}", f.display(), i + 1);
            let row: RunRow = serde_json::from_str(line).map_err(|e| format!("{at}: {e}"))?;
            check_row(c, &row).map_err(|e| format!("{at}: run {}: {e}", row.run))?;
            rows.push(row);
        }
    }
    rows.sort_by_key(|r| r.run);
    if let Some(w) = rows.windows(2).find(|w| w[0].run == w[1].run) {
        return Err(format!("run {} is given twice", w[0].run));
    }
    if rows.len() as u64 != c.runs {
        let missing = (0..c.runs).find(|k| rows.get(*k as usize).is_none_or(|r| r.run != *k));
        let first = missing.map_or(String::new(), |k| format!(", the first missing is run {k}"));
        let n = c.runs - rows.len() as u64;
        return Err(format!(
            "{n} of the campaign's {} runs are missing{first}",
            c.runs
        ));
    }
    Ok(rows)
}

/// A row is of `c`: its run in range, the draws `c` gives that run, and
/// the criteria broken that its figures break.
fn check_row<const N: usize>(c: &Campaign<N>, row: &RunRow) -> Result<(), String> {
    if row.run >= c.runs {
        return Err(format!("not of this campaign ({} runs)", c.runs));
    }
    if c.draws(row.run) != row.drawn {
        return Err("its draws are not this campaign's (another file or seed?)".into());
    }
    let broken: Vec<String> = c
        .criteria
        .broken(&row.figures)
        .into_iter()
        .map(String::from)
        .collect();
    if broken != row.broken {
        return Err(format!(
            "its figures break {broken:?}, the row says {:?}",
            row.broken
        ));
    }
    Ok(())
}
