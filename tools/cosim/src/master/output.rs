//! Run output: CSV files in the style of fmpy's (quoted header names, one row per communication
//! point) and PNG figures with plotters, each written whole ([`write_whole`]), and output folders
//! built beside their place and moved into it when whole ([`Staged`]).
//!
//! A full disk or an unwritable folder ends a command with an error naming the file, and never
//! leaves a file that looks complete and is not, nor a folder that mixes new and stale files.

use crate::master::run::RunResult;
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// The temporary name beside `path` that its contents are written to first: `.NAME.partial`
/// with `NAME`'s extension kept last (plotters picks the image format by it).
fn partial_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match name.rsplit_once('.') {
        Some((stem, ext)) => path.with_file_name(format!(".{stem}.partial.{ext}")),
        None => path.with_file_name(format!(".{name}.partial")),
    }
}

/// Writes `bytes` to `path` whole: to a temporary name beside it, flushed to the disk, then
/// renamed into place. A full disk or a kill leaves the old file or none, never a torn one; the
/// error names `path`.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    write_whole_with(path, |tmp| {
        use std::io::Write;
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        Ok(())
    })
}

/// Lets `write` write the file at a temporary path beside `path`, then renames it into place;
/// if `write` fails, the temporary file is removed and the error names `path`.
pub fn write_whole_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = partial_name(path);
    match write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(Into::into)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            bail!("writing {}: {e:#}", path.display())
        }
    }
}

/// An output folder under construction: built in a temporary folder beside its destination and
/// renamed into place by [`Staged::commit`] when whole, replacing what was there. Dropped
/// without a commit (an error, a panic), the temporary folder is removed and the destination
/// is as it was.
pub struct Staged {
    dest: PathBuf,
    dir: crate::cleanup::TempFolder,
}

impl Staged {
    /// A new, empty folder that will become `dest`.
    pub fn new(dest: &Path) -> Result<Self> {
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("creating the output folder {}", parent.display()))?;
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let dir = crate::cleanup::TempFolder::new_in(&format!(".{name}.partial-"), &parent)
            .with_context(|| format!("creating a folder beside {}", dest.display()))?;
        Ok(Self {
            dest: dest.to_path_buf(),
            dir,
        })
    }

    /// Where to write: the folder under construction.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// Moves the folder into place: the old destination, if any, is renamed aside first and
    /// removed after.
    pub fn commit(self) -> Result<()> {
        let Self { dest, dir } = self;
        // Kept on the interrupt's list until it is in place.
        let _registered = crate::cleanup::register(dir.path());
        let mut old = dir.path().as_os_str().to_owned();
        old.push(".old");
        let old = PathBuf::from(old);
        let had = dest.exists();
        if had {
            std::fs::rename(&dest, &old)
                .with_context(|| format!("moving the earlier {} aside", dest.display()))?;
        }
        let built = dir.keep();
        if let Err(e) = std::fs::rename(&built, &dest) {
            if had {
                let _ = std::fs::rename(&old, &dest);
            }
            let _ = std::fs::remove_dir_all(&built);
            bail!("moving the new {} into place: {e}", dest.display());
        }
        if had {
            std::fs::remove_dir_all(&old)
                .with_context(|| format!("removing the earlier {}", old.display()))?;
        }
        Ok(())
    }
}

/// A CSV file written row by row as a run goes (bounded memory however long the run), in the
/// style of [`write_csv`], to a temporary name beside `path`; [`CsvStream::finish`] renames it
/// into place. Dropped without a finish (an error), the temporary file is removed.
pub struct CsvStream {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<csv::Writer<std::io::BufWriter<std::fs::File>>>,
    rows: u64,
}

impl CsvStream {
    /// Starts the file `path` with the header `columns`.
    pub fn create(path: &Path, columns: &[String]) -> Result<Self> {
        let tmp = partial_name(path);
        let file =
            std::fs::File::create(&tmp).with_context(|| format!("writing {}", path.display()))?;
        let mut writer = csv::WriterBuilder::new()
            .quote_style(csv::QuoteStyle::NonNumeric)
            .from_writer(std::io::BufWriter::new(file));
        writer
            .write_record(columns)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(Self {
            path: path.to_path_buf(),
            tmp,
            writer: Some(writer),
            rows: 0,
        })
    }

    /// Appends one row.
    pub fn row(&mut self, row: &[f64]) -> Result<()> {
        let w = self.writer.as_mut().expect("a stream not yet finished");
        w.write_record(row.iter().map(|v| format!("{v:?}")))
            .with_context(|| format!("writing {}", self.path.display()))?;
        self.rows += 1;
        Ok(())
    }

    /// The rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes the file to the disk and renames it into place.
    pub fn finish(mut self) -> Result<()> {
        let w = self.writer.take().expect("a stream not yet finished");
        let file = w
            .into_inner()
            .map_err(|e| anyhow::anyhow!("writing {}: {}", self.path.display(), e.error()))?
            .into_inner()
            .map_err(|e| anyhow::anyhow!("writing {}: {}", self.path.display(), e.error()))?;
        file.sync_all()
            .and_then(|_| std::fs::rename(&self.tmp, &self.path))
            .with_context(|| format!("writing {}", self.path.display()))
    }
}

impl Drop for CsvStream {
    fn drop(&mut self) {
        if self.writer.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// A CSV file begun only once its columns are known, for the callbacks of a streamed run
/// (`start` with the columns, `row` with each row): [`LazyCsv::start`] makes its folder and a
/// [`CsvStream`], [`LazyCsv::finish`] renames it into place. A run that fails before its first
/// row leaves no file and no folder made for it.
pub struct LazyCsv {
    path: PathBuf,
    stream: std::cell::RefCell<Option<CsvStream>>,
}

impl LazyCsv {
    /// The file `path`, not yet begun.
    pub fn new(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            stream: Default::default(),
        }
    }

    /// Makes the file's folder (the error names it) and begins the file with `columns`.
    pub fn start(&self, columns: &[String]) -> Result<()> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating the output folder {}", dir.display()))?;
        }
        *self.stream.borrow_mut() = Some(CsvStream::create(&self.path, columns)?);
        Ok(())
    }

    /// Appends one row.
    pub fn row(&self, row: &[f64]) -> Result<()> {
        self.stream
            .borrow_mut()
            .as_mut()
            .context("a row before the columns")?
            .row(row)
    }

    /// Renames the whole file into place; the rows it holds.
    pub fn finish(self) -> Result<u64> {
        let stream = self
            .stream
            .into_inner()
            .with_context(|| format!("{}: the run gave no columns", self.path.display()))?;
        let rows = stream.rows();
        stream.finish()?;
        Ok(rows)
    }
}

/// Writes `columns` and `rows` as CSV, whole: a header of quoted names, then plain numbers.
pub fn write_csv(path: &Path, columns: &[String], rows: &[Vec<f64>]) -> Result<()> {
    let mut w = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::NonNumeric)
        .from_writer(Vec::new());
    w.write_record(columns)?;
    for row in rows {
        w.write_record(row.iter().map(|v| format!("{v:?}")))?;
    }
    let bytes = w.into_inner().context("formatting the CSV")?;
    write_whole(path, &bytes)
}

/// Reads a CSV with a header row of names and numeric rows.
pub fn read_csv(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("opening {}", path.display()))?;
    let columns: Vec<String> = r.headers()?.iter().map(|s| s.trim().to_string()).collect();
    let mut rows = Vec::new();
    for (i, record) in r.records().enumerate() {
        let record = record?;
        let row = record
            .iter()
            .map(|s| s.trim().parse::<f64>())
            .collect::<Result<Vec<_>, _>>()
            .with_context(|| format!("{} line {}: not a number", path.display(), i + 2))?;
        if row.len() != columns.len() {
            anyhow::bail!(
                "{} line {}: {} values for {} columns",
                path.display(),
                i + 2,
                row.len(),
                columns.len()
            );
        }
        rows.push(row);
    }
    Ok((columns, rows))
}

const PLANT_COLORS: [RGBColor; 2] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40)];
const THETA_COLORS: [RGBColor; 3] = [
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

fn range_of(series: &[&[f64]], pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in series {
        for &v in s.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let span = (hi - lo).max(1e-3 * (1.0 + hi.abs().max(lo.abs())));
    (lo - pad * span, hi + pad * span)
}

/// One curve of a panel: label, values (one per time point) and style.
struct Curve {
    label: String,
    values: Vec<f64>,
    style: ShapeStyle,
}

/// Draws one panel of time series, with horizontal guide lines at `guides`.
fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    caption: &str,
    time: &[f64],
    curves: &[Curve],
    guides: &[f64],
) -> Result<()> {
    let t_end = time.last().copied().unwrap_or(1.0);
    let mut all: Vec<&[f64]> = curves.iter().map(|c| c.values.as_slice()).collect();
    all.push(guides);
    let (lo, hi) = range_of(&all, 0.06);
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .caption(caption, ("sans-serif", 18))
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart.configure_mesh().x_desc("t / s").draw()?;
    for &g in guides {
        chart.draw_series(LineSeries::new([(0.0, g), (t_end, g)], BLACK.mix(0.5)))?;
    }
    for c in curves {
        let style = c.style;
        chart
            .draw_series(LineSeries::new(
                time.iter().copied().zip(c.values.iter().copied()),
                style,
            ))?
            .label(c.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Draws the figure of one scenario: angle with reference, force with its bounds, phi, and the
/// estimates relative to the true values; the runs of several plants are overlaid.
pub fn plot(path: &Path, title: &str, runs: &[&RunResult]) -> Result<()> {
    write_whole_with(path, |tmp| draw(tmp, title, runs))
}

fn draw(path: &Path, title: &str, runs: &[&RunResult]) -> Result<()> {
    let root = BitMapBackend::new(path, (1100, 1300)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(50);
    header.titled(title, ("sans-serif", 24))?;
    let panels = body.split_evenly((4, 1));
    let time = runs[0].column("time").unwrap_or_default();
    let per_plant = |name: &str, column: &str| -> Vec<Curve> {
        runs.iter()
            .enumerate()
            .map(|(i, r)| Curve {
                label: format!("{name} ({})", r.plant.name()),
                values: r.column(column).unwrap_or_default(),
                style: PLANT_COLORS[i % 2].stroke_width(1),
            })
            .collect()
    };

    let mut angle = vec![Curve {
        label: "x1d".into(),
        values: runs[0].column("x1d").unwrap_or_default(),
        style: BLACK.stroke_width(1),
    }];
    angle.extend(per_plant("x1", "plant.x1"));
    panel(&panels[0], "pole angle x1 / rad", &time, &angle, &[])?;

    let (u_min, u_max) = runs[0].bounds;
    panel(
        &panels[1],
        "force u / N with bounds",
        &time,
        &per_plant("u", "u"),
        &[u_min, u_max],
    )?;
    panel(
        &panels[2],
        "network state phi",
        &time,
        &per_plant("phi", "phi"),
        &[],
    )?;

    let mut estimates = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        for (j, name) in ["theta1_hat", "theta2_hat", "theta3_hat"]
            .iter()
            .enumerate()
        {
            let color = THETA_COLORS[j];
            estimates.push(Curve {
                label: format!("{name} ({})", r.plant.name()),
                values: r
                    .column(name)
                    .unwrap_or_default()
                    .iter()
                    .map(|x| x / r.true_theta[j])
                    .collect(),
                style: if i == 0 {
                    color.stroke_width(2)
                } else {
                    color.mix(0.5).stroke_width(1)
                },
            });
        }
    }
    panel(
        &panels[3],
        "RLS estimates / true values (1 = exact)",
        &time,
        &estimates,
        &[1.0],
    )?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
