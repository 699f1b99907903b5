//! Run output: CSV files in the style of fmpy's (quoted header names, one row per communication
//! point) and PNG figures with plotters.

use crate::run::RunResult;
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::path::Path;

/// Writes `columns` and `rows` as CSV: a header of quoted names, then plain numbers.
pub fn write_csv(path: &Path, columns: &[String], rows: &[Vec<f64>]) -> Result<()> {
    let mut w = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::NonNumeric)
        .from_path(path)
        .with_context(|| format!("creating {}", path.display()))?;
    w.write_record(columns)?;
    for row in rows {
        w.write_record(row.iter().map(|v| format!("{v:?}")))?;
    }
    w.flush()?;
    Ok(())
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

/// Draws the figure of one scenario: angle with reference, force with its bounds, phi, and the
/// estimates relative to the true values; the runs of several plants are overlaid.
pub fn plot(path: &Path, title: &str, runs: &[&RunResult]) -> Result<()> {
    let root = BitMapBackend::new(path, (1100, 1300)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(50);
    header.titled(title, ("sans-serif", 24))?;
    let panels = body.split_evenly((4, 1));
    let time = runs[0].column("time").unwrap_or_default();
    let t_end = time.last().copied().unwrap_or(1.0);
    let col = |r: &RunResult, n: &str| r.column(n).unwrap_or_default();

    // 1. Angle and reference.
    let angles: Vec<Vec<f64>> = runs.iter().map(|r| col(r, "plant.x1")).collect();
    let reference = col(runs[0], "x1d");
    let mut all: Vec<&[f64]> = angles.iter().map(|v| v.as_slice()).collect();
    all.push(&reference);
    let (lo, hi) = range_of(&all, 0.05);
    let mut chart = ChartBuilder::on(&panels[0])
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .caption("pole angle x1 / rad", ("sans-serif", 18))
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart.configure_mesh().x_desc("t / s").draw()?;
    chart
        .draw_series(LineSeries::new(
            time.iter().copied().zip(reference.iter().copied()),
            &BLACK,
        ))?
        .label("x1d")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    for (i, (r, a)) in runs.iter().zip(&angles).enumerate() {
        let c = PLANT_COLORS[i % 2];
        chart
            .draw_series(LineSeries::new(
                time.iter().copied().zip(a.iter().copied()),
                c,
            ))?
            .label(format!("x1 ({})", r.plant.name()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    // 2. Force and bounds.
    let forces: Vec<Vec<f64>> = runs.iter().map(|r| col(r, "u")).collect();
    let (u_min, u_max) = runs[0].bounds;
    let bounds = [u_min, u_max];
    let mut all: Vec<&[f64]> = forces.iter().map(|v| v.as_slice()).collect();
    all.push(&bounds);
    let (lo, hi) = range_of(&all, 0.08);
    let mut chart = ChartBuilder::on(&panels[1])
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .caption("force u / N with bounds", ("sans-serif", 18))
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart.configure_mesh().x_desc("t / s").draw()?;
    for b in bounds {
        chart.draw_series(LineSeries::new([(0.0, b), (t_end, b)], BLACK.mix(0.5)))?;
    }
    for (i, (r, f)) in runs.iter().zip(&forces).enumerate() {
        let c = PLANT_COLORS[i % 2];
        chart
            .draw_series(LineSeries::new(
                time.iter().copied().zip(f.iter().copied()),
                c,
            ))?
            .label(format!("u ({})", r.plant.name()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    // 3. Network state.
    let phis: Vec<Vec<f64>> = runs.iter().map(|r| col(r, "phi")).collect();
    let all: Vec<&[f64]> = phis.iter().map(|v| v.as_slice()).collect();
    let (lo, hi) = range_of(&all, 0.05);
    let mut chart = ChartBuilder::on(&panels[2])
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .caption("network state phi", ("sans-serif", 18))
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart.configure_mesh().x_desc("t / s").draw()?;
    for (i, (r, p)) in runs.iter().zip(&phis).enumerate() {
        let c = PLANT_COLORS[i % 2];
        chart
            .draw_series(LineSeries::new(
                time.iter().copied().zip(p.iter().copied()),
                c,
            ))?
            .label(format!("phi ({})", r.plant.name()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    // 4. Estimates relative to the plant's true values.
    let mut ratios = Vec::new();
    for r in runs {
        for (j, name) in ["theta1_hat", "theta2_hat", "theta3_hat"]
            .iter()
            .enumerate()
        {
            let v: Vec<f64> = col(r, name).iter().map(|x| x / r.true_theta[j]).collect();
            ratios.push((r.plant, j, v));
        }
    }
    let mut all: Vec<&[f64]> = ratios.iter().map(|(_, _, v)| v.as_slice()).collect();
    let one = [1.0];
    all.push(&one);
    let (lo, hi) = range_of(&all, 0.05);
    let mut chart = ChartBuilder::on(&panels[3])
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .caption(
            "RLS estimates / true values (1 = exact)",
            ("sans-serif", 18),
        )
        .build_cartesian_2d(0.0..t_end, lo..hi)?;
    chart.configure_mesh().x_desc("t / s").draw()?;
    chart.draw_series(LineSeries::new([(0.0, 1.0), (t_end, 1.0)], BLACK.mix(0.5)))?;
    for (plant, j, v) in &ratios {
        let c = THETA_COLORS[*j];
        let style = if *plant == runs[0].plant {
            c.stroke_width(2)
        } else {
            c.mix(0.5).stroke_width(1)
        };
        chart
            .draw_series(LineSeries::new(
                time.iter().copied().zip(v.iter().copied()),
                style,
            ))?
            .label(format!("theta{}_hat ({})", j + 1, plant.name()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
