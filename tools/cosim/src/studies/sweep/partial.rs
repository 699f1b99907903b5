//! The rows of a sweep that is under way, kept on disk as each run ends so that a killed sweep
//! loses nothing: `runs.partial.csv` in the output folder.
//!
//! Its first line names the sweep (the hash of its definition, [`super::Sweep::hash`]) and the
//! shard; the second is the header of `runs.csv`; then one whole line per finished run, in the
//! order the runs end, each written with one write. After a kill the file ends at most with one
//! torn line (no newline yet): [`Partial::open`] with `resume` drops it and the runs it holds
//! whole are not run again. When every run is done the rows are written, in run order, to
//! `runs.csv` and the partial file is removed.

use super::shard::Shard;
use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The file name of the rows of a sweep under way.
pub const PARTIAL: &str = "runs.partial.csv";

/// The rows of a sweep under way, open for appending.
pub struct Partial {
    path: PathBuf,
    file: Mutex<std::fs::File>,
}

/// The first line of a partial file of `hash` and `shard`.
fn marker(hash: u64, shard: Option<Shard>) -> String {
    let part = shard.map_or("all".into(), |s| format!("{}/{}", s.index, s.count));
    format!("# prnn-cosim sweep {hash:016x} shard {part}")
}

/// One row as a line of `runs.csv` (with its newline), quoted as the csv writer quotes it.
pub fn csv_line(row: &[String]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(row)?;
    w.into_inner().context("formatting a row")
}

impl Partial {
    /// Opens `out/runs.partial.csv` (columns `head`) for the sweep of `hash` and `shard`: with `resume`, the rows
    /// an interrupted run of the same sweep and shard finished (by run id) are returned and kept;
    /// without, an existing partial file is refused with a message saying how to go on. A
    /// partial file of another sweep or shard is refused either way.
    pub fn open(
        out: &Path,
        head: &[String],
        hash: u64,
        shard: Option<Shard>,
        resume: bool,
    ) -> Result<(Self, BTreeMap<usize, Vec<String>>)> {
        let path = out.join(PARTIAL);
        let mut done = BTreeMap::new();
        let mut kept = format!("{}\n", marker(hash, shard)).into_bytes();
        kept.extend(csv_line(head)?);
        if path.exists() {
            let text =
                std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
            let text = String::from_utf8_lossy(&text);
            let mut lines = text.split_inclusive('\n');
            let first = lines.next().unwrap_or("").trim_end();
            if first != marker(hash, shard) {
                bail!(
                    "{}: the rows of another sweep or shard ({first}): remove it, or choose another --out",
                    path.display()
                );
            }
            let whole: Vec<&str> = lines.filter(|l| l.ends_with('\n')).collect();
            if whole
                .first()
                .is_some_and(|h| h.as_bytes() != csv_line(head).unwrap_or_default())
            {
                bail!(
                    "{}: its columns are not those of runs.csv: remove it to start again",
                    path.display()
                );
            }
            let rows = whole.len().saturating_sub(1);
            if !resume {
                bail!(
                    "{}: an interrupted run of this sweep is here ({rows} runs done): pass --resume to run only the missing runs, or remove it to start again",
                    path.display()
                );
            }
            let body = whole.concat().into_bytes();
            let mut reader = csv::ReaderBuilder::new()
                .has_headers(true)
                .from_reader(body.as_slice())
                .into_records();
            for (n, record) in reader.by_ref().enumerate() {
                let record = record.with_context(|| {
                    format!("{}: row {} is not a row of runs.csv", path.display(), n + 1)
                })?;
                let row: Vec<String> = record.iter().map(String::from).collect();
                let id: usize = match (row.len() == head.len(), row[0].parse()) {
                    (true, Ok(id)) => id,
                    _ => bail!("{}: row {} is not a row of runs.csv", path.display(), n + 1),
                };
                if shard.is_some_and(|s| !s.contains(id)) || done.contains_key(&id) {
                    bail!(
                        "{}: run {id} is there twice or is not of this shard",
                        path.display()
                    );
                }
                kept.extend(csv_line(&row)?);
                done.insert(id, row);
            }
        }
        // The kept lines (a torn last line dropped), through a temporary name.
        let tmp = out.join(format!("{PARTIAL}.tmp"));
        std::fs::write(&tmp, &kept).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("writing {}", path.display()))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok((
            Self {
                path,
                file: Mutex::new(file),
            },
            done,
        ))
    }

    /// Appends `rows`, each as one whole line written at once.
    pub fn append(&self, rows: &[Vec<String>]) -> Result<()> {
        let mut file = self.file.lock().unwrap_or_else(|e| e.into_inner());
        for row in rows {
            file.write_all(&csv_line(row)?)
                .with_context(|| format!("writing {}", self.path.display()))?;
        }
        Ok(())
    }

    /// Removes the partial file, once `runs.csv` and `summary.json` are whole.
    pub fn finish(self) -> Result<()> {
        drop(self.file);
        std::fs::remove_file(&self.path)
            .with_context(|| format!("removing {}", self.path.display()))
    }
}
