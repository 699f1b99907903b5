//! The report's figures (PNG, plotters): every controller's trajectories, the regions of
//! attraction, the network's lag, settling time against effort and the effort front, each
//! controller in its own colour, dash pattern and marker.

use super::citations::fmt_num;
use super::collect::TUNED;
use super::data::{ControllerStats, LagPoint, Tuning, TuningPoint};
use crate::baselines::{ControllerKind, Knowledge};
use crate::studies::roa::{RecoverableSet, RoaMap};
use anyhow::{Context, Result};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// The file name of a region map's figure.
pub(super) fn roa_file(m: &RoaMap) -> String {
    let mut name = format!("region-of-attraction-{}", m.controller);
    if m.model_error != 0.0 {
        let _ = write!(name, "-model-error-{:+.0}", m.model_error * 100.0);
    }
    if m.disturbance != 0.0 {
        let _ = write!(name, "-disturbance-{}", m.disturbance);
    }
    name + ".png"
}

/// A distinct style per controller: colour, dash pattern and marker, so that coinciding curves
/// stay distinguishable (with the difference panel of [`plot_traces`]).
fn style_of(kind: ControllerKind) -> (RGBColor, Option<(u32, u32)>, usize) {
    let i = ControllerKind::ALL
        .iter()
        .position(|&k| k == kind)
        .unwrap_or(0);
    if let ControllerKind::LqrAdaptive = kind {
        return (RGBColor(255, 187, 120), Some((12, 3)), i);
    }
    const COLORS: [RGBColor; 12] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(0, 0, 0),
        RGBColor(23, 190, 207),
        RGBColor(174, 199, 232),
    ];
    let dash = match kind.knowledge() {
        Knowledge::FixedModel => None,
        Knowledge::DisturbanceEstimate => Some((8, 4)),
        Knowledge::ParameterAdaptation => Some((2, 3)),
    };
    (COLORS[i % COLORS.len()], dash, i)
}

/// Draws one controller's curve in its style, with a marker every `every` points, labelled with
/// its line and marker.
fn draw_curve<'a, Y>(
    chart: &mut ChartContext<
        'a,
        BitMapBackend<'a>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, Y>,
    >,
    kind: ControllerKind,
    points: Vec<(f64, f64)>,
    every: usize,
) -> Result<()>
where
    Y: Ranged<ValueType = f64>,
{
    let (color, dash, marker) = style_of(kind);
    let style = color.stroke_width(2);
    let series = match dash {
        None => chart.draw_series(LineSeries::new(points.clone(), style))?,
        Some((on, off)) => {
            chart.draw_series(DashedLineSeries::new(points.clone(), on, off, style))?
        }
    };
    let mark = glyph(marker);
    let shifted: Vec<(i32, i32)> = mark.iter().map(|&(x, y)| (x + 10, y)).collect();
    let thin = color.stroke_width(2);
    series.label(kind.name()).legend(move |(x, y)| {
        EmptyElement::at((x, y))
            + PathElement::new([(0, 0), (20, 0)], style)
            + PathElement::new(shifted.clone(), thin)
    });
    let offset = marker * every.max(1) / ControllerKind::ALL.len();
    chart.draw_series(
        points
            .iter()
            .skip(offset)
            .step_by(every.max(1))
            .map(|&p| EmptyElement::at(p) + PathElement::new(mark.clone(), thin)),
    )?;
    Ok(())
}

/// The marker of style `k` as a path in pixels around its point: a circle (octagon), a
/// triangle, a cross, a square, a diamond or a star, in turn.
fn glyph(k: usize) -> Vec<(i32, i32)> {
    match k % 6 {
        0 => vec![
            (4, 0),
            (3, 3),
            (0, 4),
            (-3, 3),
            (-4, 0),
            (-3, -3),
            (0, -4),
            (3, -3),
            (4, 0),
        ],
        1 => vec![(-4, 3), (4, 3), (0, -4), (-4, 3)],
        2 => vec![(-4, -4), (4, 4), (0, 0), (-4, 4), (4, -4)],
        3 => vec![(-3, -3), (3, -3), (3, 3), (-3, 3), (-3, -3)],
        4 => vec![(0, -5), (4, 0), (0, 5), (-4, 0), (0, -5)],
        _ => vec![
            (-4, 0),
            (4, 0),
            (0, 0),
            (0, -4),
            (0, 4),
            (0, 0),
            (-3, -3),
            (3, 3),
        ],
    }
}

fn range_of(points: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in points.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || hi - lo < 1e-12 {
        (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
    } else {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    }
}

/// Writes the figure at `path` whole: drawn to a temporary file beside it, renamed into place.
pub(super) fn plot_traces(
    path: &Path,
    title: &str,
    traces: &[(ControllerKind, Vec<[f64; 4]>)],
    bounds: (f64, f64),
) -> Result<()> {
    crate::master::output::write_whole_with(path, |tmp| draw_traces(tmp, title, traces, bounds))
}

fn draw_traces(
    path: &Path,
    title: &str,
    traces: &[(ControllerKind, Vec<[f64; 4]>)],
    bounds: (f64, f64),
) -> Result<()> {
    let root = BitMapBackend::new(path, (1200, 1150)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(40);
    header.titled(
        &format!("{title}: every controller, analytic plant (solid: fixed model, dashed: + disturbance estimate, dotted: adapted parameters)"),
        ("sans-serif", 17),
    )?;
    let panels = body.split_evenly((3, 1));
    let t_end = traces
        .iter()
        .filter_map(|(_, t)| t.last().map(|p| p[0]))
        .fold(0.0, f64::max)
        .max(1e-3);
    let every = traces.iter().map(|(_, t)| t.len()).max().unwrap_or(1) / 8;
    for (pi, caption) in [("pole angle x1 / rad", 1usize), ("force u / N", 3)]
        .into_iter()
        .enumerate()
    {
        let (lo, hi) = range_of(
            traces
                .iter()
                .flat_map(|(_, t)| t.iter().map(move |p| p[caption.1]))
                .chain(if pi == 1 {
                    vec![bounds.0, bounds.1]
                } else {
                    vec![]
                }),
        );
        let mut chart = ChartBuilder::on(&panels[pi])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .caption(caption.0, ("sans-serif", 16))
            .build_cartesian_2d(0.0..t_end, lo..hi)?;
        chart.configure_mesh().x_desc("t / s").draw()?;
        for (kind, t) in traces {
            let points = t.iter().map(|p| (p[0], p[caption.1])).collect();
            draw_curve(&mut chart, *kind, points, every)?;
        }
        if pi == 0 {
            chart
                .draw_series(LineSeries::new(
                    traces[0].1.iter().map(|p| (p[0], p[2])),
                    BLACK.mix(0.5).stroke_width(1),
                ))?
                .label("reference x1d")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.5)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        } else {
            for (b, label) in [(bounds.1, "bound u_max"), (bounds.0, "bound u_min")] {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, b), (t_end, b)],
                        6,
                        6,
                        RED.stroke_width(1),
                    ))?
                    .label(label)
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
            }
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .draw()?;
        }
    }
    // The curves that coincide above, apart: |x1 - x1 of prnn-abc| on a log axis (1e-12 rad at
    // the bottom stands for "equal").
    if let Some((_, reference)) = traces.iter().find(|(k, _)| *k == ControllerKind::PrnnAbc) {
        let floor = 1e-12;
        let diff = |t: &[[f64; 4]]| -> Vec<(f64, f64)> {
            t.iter()
                .zip(reference)
                .map(|(p, r)| (p[0], (p[1] - r[1]).abs().max(floor)))
                .collect()
        };
        let top = traces
            .iter()
            .flat_map(|(_, t)| diff(t))
            .map(|p| p.1)
            .fold(1e-9, f64::max)
            * 2.0;
        let mut chart = ChartBuilder::on(&panels[2])
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .caption(
                "|x1 - x1 of prnn-abc| / rad, log axis: the curves that coincide above",
                ("sans-serif", 16),
            )
            .build_cartesian_2d(0.0..t_end, (floor..top).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("t / s")
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        for (kind, t) in traces.iter().filter(|(k, _)| *k != ControllerKind::PrnnAbc) {
            draw_curve(&mut chart, *kind, diff(t), every)?;
        }
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the figure at `path` whole: drawn to a temporary file beside it, renamed into place.
pub(super) fn plot_roa(path: &Path, m: &RoaMap, set: &RecoverableSet) -> Result<()> {
    crate::master::output::write_whole_with(path, |tmp| draw_roa(tmp, m, set))
}

fn draw_roa(path: &Path, m: &RoaMap, set: &RecoverableSet) -> Result<()> {
    let root = BitMapBackend::new(path, (700, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (dx, dy) = ((m.x1[1] - m.x1[0]) / 2.0, (m.x2[1] - m.x2[0]) / 2.0);
    let title = format!(
        "{}, 10 N, model error {:+.0} %, d = {} rad/s^2: {:.1} % of the recoverable set",
        m.controller,
        m.model_error * 100.0,
        m.disturbance,
        100.0 * m.share_of_recoverable
    );
    let (x0, x1) = (m.x1[0] - dx, m.x1[m.x1.len() - 1] + dx);
    let (y0, y1) = (m.x2[0] - dy, m.x2[m.x2.len() - 1] + dy);
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .caption(title, ("sans-serif", 14))
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc("x1(0) / rad")
        .y_desc("x2(0) / (rad/s)")
        .draw()?;
    let ok = RGBColor(44, 160, 44);
    let bad = RGBColor(225, 225, 225);
    chart
        .draw_series(m.balanced.iter().enumerate().flat_map(|(r, cells)| {
            cells
                .iter()
                .enumerate()
                .filter(|(_, &b)| b)
                .map(move |(c, _)| {
                    let (x, y) = (m.x1[c], m.x2[r]);
                    Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], ok.filled())
                })
        }))?
        .label("balanced within 5 s")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], ok.filled()));
    chart
        .draw_series(m.balanced.iter().enumerate().flat_map(|(r, cells)| {
            cells
                .iter()
                .enumerate()
                .filter(|(_, &b)| !b)
                .map(move |(c, _)| {
                    let (x, y) = (m.x1[c], m.x2[r]);
                    Rectangle::new([(x - dx, y - dy), (x + dx, y + dy)], bad.filled())
                })
        }))?
        .label("not balanced")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], bad.filled()));
    for (i, curve) in [&set.upper, &set.lower].into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = curve
            .iter()
            .copied()
            .filter(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1)
            .collect();
        let s = chart.draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))?;
        if i == 0 {
            s.label("recoverable set's boundary")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the figure at `path` whole: drawn to a temporary file beside it, renamed into place.
pub(super) fn plot_lag(path: &Path, by_rate: &[LagPoint], by_step: &[LagPoint]) -> Result<()> {
    crate::master::output::write_whole_with(path, |tmp| draw_lag(tmp, by_rate, by_step))
}

fn draw_lag(path: &Path, by_rate: &[LagPoint], by_step: &[LagPoint]) -> Result<()> {
    let root = BitMapBackend::new(path, (1100, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    let series =
        |points: &[LagPoint], c: &str, key: &dyn Fn(&LagPoint) -> f64| -> Vec<(f64, f64)> {
            let mut v: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| p.controller == c && p.outcome.settling_time.is_finite())
                .map(|p| (key(p), p.outcome.settling_time))
                .collect();
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v
        };
    for (i, (points, caption, key, xdesc)) in [
        (
            by_rate,
            "settling time over the network rate (h = 1 ms)",
            (&|p: &LagPoint| p.prnn_rate) as &dyn Fn(&LagPoint) -> f64,
            "rate / (1/s), log axis",
        ),
        (
            by_step,
            "settling time over the step size (rate 1000 1/s)",
            &|p: &LagPoint| p.step_size * 1e3,
            "step / ms, log axis",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let a = series(points, "prnn-abc-no-rls", key);
        let b = series(points, "exact-qp", key);
        let all: Vec<&(f64, f64)> = a.iter().chain(&b).collect();
        let (x0, x1) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.0), h.max(p.0))
            });
        let y1 = all.iter().map(|p| p.1).fold(0.0, f64::max).max(0.1) * 1.1;
        let (x0, x1) = if x0.is_finite() && x0 > 0.0 {
            (x0 / 1.5, x1 * 1.5)
        } else {
            (1.0, 10.0)
        };
        let mut chart = ChartBuilder::on(&panels[i])
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .caption(caption, ("sans-serif", 16))
            .build_cartesian_2d((x0..x1).log_scale(), 0.0..y1)?;
        chart
            .configure_mesh()
            .x_desc(xdesc)
            .y_desc("2 % settling time / s")
            .x_label_formatter(&|v| fmt_num(*v))
            .draw()?;
        for (kind, pts) in [
            (ControllerKind::PrnnAbcNoRls, &a),
            (ControllerKind::ExactQp, &b),
        ] {
            let (color, _, _) = style_of(kind);
            let style = color.stroke_width(2);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Writes the figure at `path` whole: drawn to a temporary file beside it, renamed into place.
pub(super) fn plot_pareto(path: &Path, tuning: &Tuning) -> Result<()> {
    crate::master::output::write_whole_with(path, |tmp| draw_pareto(tmp, tuning))
}

fn draw_pareto(path: &Path, tuning: &Tuning) -> Result<()> {
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let ok: Vec<&TuningPoint> = tuning
        .points
        .iter()
        .filter(|p| !p.fell && p.settling_time.is_finite() && p.integral_u2 > 0.0)
        .collect();
    let (x0, x1) = range_of(ok.iter().map(|p| p.settling_time));
    let (ylo, yhi) = ok
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.integral_u2), h.max(p.integral_u2))
        });
    let (ylo, yhi) = if ylo.is_finite() {
        (ylo / 1.3, yhi * 1.3)
    } else {
        (0.1, 10.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .caption(
            "regulation-0.2: settling time against effort over each controller's gain",
            ("sans-serif", 16),
        )
        .build_cartesian_2d(x0.max(0.0)..x1, (ylo..yhi).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("2 % settling time / s")
        .y_desc("integral of u^2 / N^2 s, log axis")
        .y_labels(12)
        .y_label_formatter(&|v| fmt_num(*v))
        .draw()?;
    for kind in TUNED {
        let (color, _, marker) = style_of(kind);
        let mut pts: Vec<(f64, f64)> = ok
            .iter()
            .filter(|p| p.controller == kind.name())
            .map(|p| (p.settling_time, p.integral_u2))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let style = color.stroke_width(2);
        chart
            .draw_series(LineSeries::new(pts.clone(), style))?
            .label(kind.name())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style));
        match marker % 3 {
            0 => chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?,
            1 => chart.draw_series(
                pts.into_iter()
                    .map(|p| TriangleMarker::new(p, 5, color.filled())),
            )?,
            _ => chart.draw_series(
                pts.into_iter()
                    .map(|p| Cross::new(p, 5, color.stroke_width(2))),
            )?,
        };
    }
    if tuning.target_settling_time.is_finite() {
        let t = tuning.target_settling_time;
        chart
            .draw_series(DashedLineSeries::new(
                [(t, ylo), (t, yhi)],
                6,
                6,
                BLACK.stroke_width(1),
            ))?
            .label("matched settling time")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// The effort front: each controller's mean RMS error after 5 s over every run (falls at the
/// penalty) against its mean integral of u^2, one point per gain of [`FRONT_GAINS`].
/// Writes the figure at `path` whole: drawn to a temporary file beside it, renamed into place.
pub(super) fn plot_front(path: &Path, front: &[ControllerStats]) -> Result<()> {
    crate::master::output::write_whole_with(path, |tmp| draw_front(tmp, front))
}

fn draw_front(path: &Path, front: &[ControllerStats]) -> Result<()> {
    let root = BitMapBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE)?;
    let ok: Vec<&ControllerStats> = front
        .iter()
        .filter(|p| p.mean_integral_u2 > 0.0 && p.mean_rms_all > 0.0)
        .collect();
    let bounds = |v: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
            (l.min(x), h.max(x))
        });
        if lo.is_finite() {
            (lo / 1.3, hi * 1.3)
        } else {
            (0.1, 10.0)
        }
    };
    let (x0, x1) = bounds(&mut ok.iter().map(|p| p.mean_integral_u2));
    let (y0, y1) = bounds(&mut ok.iter().map(|p| p.mean_rms_all));
    let mut chart = ChartBuilder::on(&root)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .caption(
            "robustness sample: tracking against effort over each controller's gain",
            ("sans-serif", 16),
        )
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("mean integral of u^2 / N^2 s (runs that stayed up), log axis")
        .y_desc("mean RMS error after 5 s / rad (falls at pi/2), log axis")
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| fmt_num(*v))
        .draw()?;
    for kind in ControllerKind::ALL {
        let (color, dash, marker) = style_of(kind);
        let mut pts: Vec<(f64, f64)> = ok
            .iter()
            .filter(|p| p.controller == kind.name())
            .map(|p| (p.mean_integral_u2, p.mean_rms_all))
            .collect();
        if pts.is_empty() {
            continue;
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let style = color.stroke_width(2);
        match dash {
            Some((on, off)) => chart
                .draw_series(DashedLineSeries::new(pts.clone(), on, off, style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style)),
            None => chart
                .draw_series(LineSeries::new(pts.clone(), style))?
                .label(kind.name())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], style)),
        };
        match marker % 3 {
            0 => chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))?,
            1 => chart.draw_series(
                pts.into_iter()
                    .map(|p| TriangleMarker::new(p, 5, color.filled())),
            )?,
            _ => chart.draw_series(
                pts.into_iter()
                    .map(|p| Cross::new(p, 5, color.stroke_width(2))),
            )?,
        };
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
