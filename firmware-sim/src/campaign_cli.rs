//! `omni-sitl campaign`: fly a campaign on every core, one run alone, a
//! chunk of runs, or merge chunks flown elsewhere.

use std::io::{IsTerminal, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use firmware_sim::campaign::{runner, summary, Campaign, RunRow};
use firmware_sim::scenario;

/// `omni-sitl campaign`'s options.
#[derive(clap::Args)]
pub struct CampaignArgs {
    /// Campaign file (TOML): its scenario, what to draw, runs, seed, criteria.
    file: PathBuf,
    /// Folder for runs.jsonl, runs.csv, summary.json and the worst runs'
    /// CSVs [default: out/campaign-NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads [default: one per core].
    #[arg(long)]
    workers: Option<usize>,
    /// Fly run K (0-based) alone: its CSV to --csv (default OUT/run-K.csv),
    /// its row printed as one JSON line.
    #[arg(long, value_name = "K")]
    run: Option<u64>,
    /// The CSV of --run K.
    #[arg(long, value_name = "FILE", requires = "run")]
    csv: Option<PathBuf>,
    /// Fly runs A to B-1 only and write their rows (JSON lines) to --rows,
    /// for a later --merge.
    #[arg(long, value_name = "A..B", value_parser = run_range, requires = "rows")]
    runs: Option<Range<u64>>,
    /// Where --runs writes its rows.
    #[arg(long, value_name = "FILE")]
    rows: Option<PathBuf>,
    /// Fly nothing: merge these rows (JSON lines from --runs) into the
    /// campaign's summary and files.
    #[arg(long, value_name = "FILE", num_args = 1.., conflicts_with_all = ["run", "runs"])]
    merge: Vec<PathBuf>,
}

fn run_range(s: &str) -> Result<Range<u64>, String> {
    let (a, b) = s.split_once("..").ok_or("give A..B")?;
    let (a, b) = (a.trim().parse::<u64>(), b.trim().parse::<u64>());
    match (a, b) {
        (Ok(a), Ok(b)) if a < b => Ok(a..b),
        _ => Err("give A..B with whole numbers A < B".into()),
    }
}

/// Runs `omni-sitl campaign`.
pub fn campaign(a: CampaignArgs) -> anyhow::Result<()> {
    let n = firmware_sim::campaign::rotor_count(&a.file)?;
    omni_model::with_rotor_count!(n, N => campaign_n::<N>(a), bail!("{}: {n} rotors are not flown", a.file.display()))
}

fn campaign_n<const N: usize>(a: CampaignArgs) -> anyhow::Result<()> {
    let c = Campaign::<N>::from_file(&a.file)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("out/campaign-{}", c.name)));
    if let Some(k) = a.run {
        return one(
            &c,
            k,
            a.csv.unwrap_or_else(|| out.join(format!("run-{k}.csv"))),
        );
    }
    let workers = a
        .workers
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !a.merge.is_empty() {
        let rows = summary::read_rows(&c, &a.merge).map_err(anyhow::Error::msg)?;
        return finish(&c, &rows, false, &out);
    }
    let range = a.runs.clone().unwrap_or(0..c.runs);
    if range.end > c.runs {
        bail!(
            "--runs {}..{}: the campaign has {} runs",
            range.start,
            range.end,
            c.runs
        );
    }
    let total = range.end - range.start;
    println!(
        "campaign {}: {total} runs of {} on {workers} workers",
        c.name, c.base.name
    );
    let started = Instant::now();
    let bar = Progress::new(total);
    let flown = runner::fly_runs(&c, range, workers, |done, failed| bar.show(done, failed))
        .map_err(anyhow::Error::msg)?;
    bar.done();
    let wall = started.elapsed().as_secs_f64();
    let simulated = c.base.total_steps() as f64 * c.base.plant.dt * flown.rows.len() as f64;
    println!(
        "flown in {wall:.2} s wall: {:.1} runs/s, {:.0} simulated s per wall s",
        flown.rows.len() as f64 / wall,
        simulated / wall
    );
    if let Some(rows) = &a.rows {
        write_rows(rows, &flown.rows)?;
        println!("rows of {} runs in {}", flown.rows.len(), rows.display());
        return cut(&flown);
    }
    finish(&c, &flown.rows, flown.cut, &out)?;
    cut(&flown)
}

/// A cut-off campaign ends with an error, after what finished is written.
fn cut(flown: &runner::Flown) -> anyhow::Result<()> {
    if flown.cut {
        bail!(
            "cut off by a signal: {} runs finished (written above)",
            flown.rows.len()
        );
    }
    Ok(())
}

fn write_rows(path: &Path, rows: &[RunRow]) -> anyhow::Result<()> {
    std::fs::write(path, summary::jsonl(rows))
        .with_context(|| format!("cannot write {}", path.display()))
}

/// The summary printed and written, the worst runs flown again with their
/// CSVs (unless cut off); fails if the campaign missed its pass rate.
fn finish<const N: usize>(
    c: &Campaign<N>,
    rows: &[RunRow],
    cut: bool,
    out: &Path,
) -> anyhow::Result<()> {
    let s = summary::summary(c, rows);
    summary::write_all(c, rows, &s, out).map_err(anyhow::Error::msg)?;
    print!("{}", summary::text(&s));
    println!("runs.jsonl, runs.csv, summary.json in {}", out.display());
    if !cut {
        for r in summary::worst(rows)
            .into_iter()
            .take(3)
            .filter(|r| !r.passed())
        {
            let path = out.join(format!("worst-run-{}.csv", r.run));
            let (again, _) = fly_csv(c, r.run, &path)?;
            if &again != r {
                bail!(
                    "run {} flown again differs from its row: {again:?} against {r:?}",
                    r.run
                );
            }
            println!("worst run {} flown again: {}", r.run, path.display());
        }
    }
    if s["campaign_passed"] == false && !cut {
        bail!(
            "the campaign failed: pass rate {} below min_pass_rate {}",
            s["pass_rate"],
            s["min_pass_rate"]
        );
    }
    Ok(())
}

/// Flies run `k` writing its CSV: its row and what the controller said.
fn fly_csv<const N: usize>(
    c: &Campaign<N>,
    k: u64,
    path: &Path,
) -> anyhow::Result<(RunRow, Vec<(f64, String)>)> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut w = firmware_sim::run::recorder::Output::create(path)?;
    w.write_all(format!("{}\n", scenario::csv_header(N)).as_bytes());
    let mut sink = |row: &scenario::Row<N>| w.write_all(format!("{}\n", row.csv()).as_bytes());
    let flown = c.fly(k, Some(&mut sink)).map_err(anyhow::Error::msg)?;
    w.finish()?;
    flown.ok_or_else(|| anyhow::anyhow!("run {k} cut off by a signal"))
}

fn one<const N: usize>(c: &Campaign<N>, k: u64, csv: PathBuf) -> anyhow::Result<()> {
    if k >= c.runs {
        bail!("--run {k}: the campaign has runs 0 to {}", c.runs - 1);
    }
    let (row, events) = fly_csv(c, k, &csv)?;
    println!("{}", serde_json::to_string(&row)?);
    for (v, d) in c.varied.iter().zip(&row.drawn) {
        println!("  {:<24} {d}", v.column);
    }
    for (t, text) in &events {
        println!("  [{t:7.3} s] {text}");
    }
    println!(
        "run {k}: {} ({})",
        if row.passed() { "passed" } else { "failed" },
        csv.display()
    );
    Ok(())
}

/// A progress bar on a terminal's stderr (a line per tenth elsewhere).
struct Progress {
    total: u64,
    tty: bool,
}

impl Progress {
    fn new(total: u64) -> Progress {
        Progress {
            total,
            tty: std::io::stderr().is_terminal(),
        }
    }

    fn show(&self, done: u64, failed: u64) {
        let tenth = (self.total / 10).max(1);
        if !self.tty && !done.is_multiple_of(tenth) && done != self.total {
            return;
        }
        let width = 30;
        let filled = (done * width / self.total.max(1)) as usize;
        let bar = format!(
            "[{}{}]",
            "#".repeat(filled),
            ".".repeat(width as usize - filled)
        );
        let line = format!("{bar} {done}/{} runs, {failed} failed", self.total);
        let mut e = std::io::stderr();
        let _ = if self.tty {
            write!(e, "\r{line}")
        } else {
            writeln!(e, "{line}")
        };
        let _ = e.flush();
    }

    fn done(&self) {
        if self.tty {
            eprintln!();
        }
    }
}
