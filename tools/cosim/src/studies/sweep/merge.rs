//! The merge of shards into exactly the rows of the whole sweep.

use super::results::{aggregate, read_rows, write_rows, write_summary, Summary};
use anyhow::{bail, ensure, Context, Result};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Joins the shards in `dirs` (each with `runs.csv` and `summary.json`) into `out`; fails on a
/// missing or repeated run, or on shards of different sweeps.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Summary> {
    ensure!(!dirs.is_empty(), "sweep-merge: no folders given");
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if let Some(input) = dirs.iter().find(|d| same(d, out)) {
        bail!(
            "--out {} is one of the shards being merged ({}): choose another folder",
            out.display(),
            input.display()
        );
    }
    let mut first: Option<Summary> = None;
    let mut header: Option<Vec<String>> = None;
    let mut by_id: BTreeMap<usize, (Vec<String>, usize)> = BTreeMap::new();
    let mut total = None;
    let (mut periods, mut wall, mut threads) = (0u64, 0.0, 0usize);
    let mut description = String::new();
    for (n, dir) in dirs.iter().enumerate() {
        let text = std::fs::read_to_string(dir.join("summary.json"))
            .with_context(|| format!("reading {}", dir.join("summary.json").display()))?;
        let s: Summary = serde_json::from_str(&text)
            .with_context(|| format!("parsing {}", dir.join("summary.json").display()))?;
        if dir.join(super::partial::PARTIAL).exists() {
            bail!(
                "{}: this shard is not finished ({} is there): run it again with --resume first",
                dir.display(),
                super::partial::PARTIAL
            );
        }
        match &first {
            None => first = Some(s.clone()),
            Some(f) => {
                ensure!(
                    f.sweep_hash == s.sweep_hash && f.description == s.description,
                    "{}: a shard of another sweep (sweep {}, \"{}\") than {} (sweep {}, \"{}\")",
                    dir.display(),
                    s.sweep_hash.as_deref().unwrap_or("unrecorded"),
                    s.description,
                    dirs[0].display(),
                    f.sweep_hash.as_deref().unwrap_or("unrecorded"),
                    f.description
                );
            }
        }
        match total {
            None => total = Some(s.total_runs),
            Some(t) => ensure!(
                t == s.total_runs,
                "{}: a sweep of {} runs, the first folder's has {t}",
                dir.display(),
                s.total_runs
            ),
        }
        description = s.description.clone();
        periods += s.periods;
        wall += s.wall_time_s;
        threads = threads.max(s.threads);
        let (h, rows) = read_rows(&dir.join("runs.csv"))?;
        match &header {
            None => header = Some(h),
            Some(first) => ensure!(
                *first == h,
                "{}: runs.csv has other columns than {}",
                dir.display(),
                dirs[0].display()
            ),
        }
        for r in rows {
            let id: usize = r
                .first()
                .and_then(|v| v.parse().ok())
                .with_context(|| format!("{}: a row without an id", dir.display()))?;
            if let Some((_, other)) = by_id.insert(id, (r, n)) {
                bail!(
                    "run {id} appears twice: in {} and in {}",
                    dirs[other].display(),
                    dir.display()
                );
            }
        }
    }
    let total = total.expect("at least one folder");
    let present: BTreeSet<usize> = by_id.keys().copied().collect();
    let missing: Vec<usize> = (0..total).filter(|i| !present.contains(i)).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        bail!(
            "{} of {total} runs are missing (first: {})",
            missing.len(),
            shown.join(", ")
        );
    }
    if let Some(&extra) = present.iter().find(|&&i| i >= total) {
        bail!("run {extra} is not part of a sweep of {total} runs");
    }
    let header = header.expect("at least one folder");
    let rows: Vec<Vec<String>> = by_id.into_values().map(|(r, _)| r).collect();
    std::fs::create_dir_all(out)
        .with_context(|| format!("creating the output folder {}", out.display()))?;
    write_rows(&out.join("runs.csv"), &header, &rows)?;
    let controllers = aggregate(&header, &rows)?;
    let summary = Summary {
        description,
        sweep_hash: first.and_then(|f| f.sweep_hash),
        total_runs: total,
        shard: None,
        runs: rows.len(),
        periods,
        wall_time_s: wall,
        threads,
        periods_per_second: periods as f64 / wall,
        failed: controllers.values().map(|c| c.failed).sum(),
        controllers,
    };
    write_summary(&out.join("summary.json"), &summary)?;
    Ok(summary)
}
