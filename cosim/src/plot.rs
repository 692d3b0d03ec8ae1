//! PNG figures: a trajectory in four panels (as the paper's Figs. 3, 4 and 7) and a σ-vs-noise
//! sweep in three panels on log axes (Figs. 5 and 6); the heat maps (`heat`) and the other
//! figures (`figures`: Fig. 5's fit, the delay margin, the delay sweep, the real-time
//! validation). Text uses the embedded DejaVu Sans, so no system font is needed.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use crate::closed_loop::Row;
use crate::sweep::SweepSeries;
use crate::Error;

pub use figures::{fig5_fit, margin, sweep_delay, validation, Comparison};
pub use heat::heat_panel;

const FONT: &str = "sans-serif";
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];
const REF_COLOR: RGBColor = RGBColor(90, 90, 90);

fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid TrueType; a failure here would only lose text.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold());
    });
}

pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The drawing area below a figure's title.
pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// A PNG figure of `size` pixels with a bold `title` on top: `body` draws into the area below.
/// Fonts are registered once; the file is written whole or not at all.
pub fn figure(path: &Path, size: (u32, u32), title: &str, body: impl FnOnce(&Area) -> DrawResult) -> Result<(), Error> {
    register_fonts();
    crate::output::write_with(path, |tmp| {
        let draw = || -> DrawResult {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            root.fill(&WHITE)?;
            let (head, rest) = root.split_vertically(50);
            head.titled(title, (FONT, 24).into_font().style(FontStyle::Bold))?;
            body(&rest)?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| Error::Io { path: path.display().to_string(), why: format!("cannot draw: {e}") })
    })
}

/// A line to draw in a panel.
struct Line<'a> {
    label: &'a str,
    color: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
}

fn y_range(lines: &[Line], min_span: f64) -> std::ops::Range<f64> {
    let (lo, hi) = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return -1.0..1.0;
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(0.5 * min_span) * 1.08;
    (mid - half)..(mid + half)
}

/// The y range raised at the top by the legend's share of the plot's height (upper right), so
/// the legend never hides a line.
fn with_legend_room(area: &Area, y: std::ops::Range<f64>, entries: usize) -> std::ops::Range<f64> {
    let legend_px = 22.0 * entries as f64 + 14.0;
    let plot_px = (area.dim_in_pixel().1 as f64 - 90.0).max(2.0 * legend_px);
    y.start..y.end + (y.end - y.start) * legend_px / (plot_px - legend_px)
}

fn panel(
    area: &Area,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    x: std::ops::Range<f64>,
    lines: &[Line],
    min_span: f64,
) -> DrawResult {
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 20))
        .margin(12)
        // Room for the last time label, which is centred on the panel's right edge.
        .margin_right(30)
        .x_label_area_size(38)
        .y_label_area_size(70)
        .build_cartesian_2d(x, with_legend_room(area, y_range(lines, min_span), lines.len()))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for l in lines {
        let style = ShapeStyle::from(&l.color).stroke_width(2);
        let color = l.color;
        if l.dashed {
            chart
                .draw_series(DashedLineSeries::new(l.points.iter().copied(), 8, 6, style))?
                .label(l.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
        } else {
            // Segment by segment: a 2-pixel polyline joins its segments with mitres, and on a
            // noisy signal (a sharp turn every sample) the mitres spike far outside the panel.
            chart
                .draw_series(l.points.windows(2).map(|w| PathElement::new(vec![w[0], w[1]], style)))?
                .label(l.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
        }
    }
    legend(&mut chart)
}

/// The legend of a panel, upper right on a light box.
fn legend<'a, X: Ranged, Y: Ranged>(chart: &mut ChartContext<'a, BitMapBackend<'a>, Cartesian2d<X, Y>>) -> DrawResult {
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    Ok(())
}

/// Depth, pitch, thrust and thrust change against time, with the set-points dashed.
pub fn trajectory(path: &Path, title: &str, rows: &[Row]) -> Result<(), Error> {
    figure(path, (1100, 1300), title, |body| {
        let areas = body.split_evenly((4, 1));
        let t_end = rows.last().map_or(1.0, |r| r.t).max(1e-9);
        let x = 0.0..t_end;
        let series = |f: fn(&Row) -> f64| rows.iter().map(|r| (r.t, f(r))).collect::<Vec<_>>();
        let deg = 180.0 / std::f64::consts::PI;
        let line = |label, color, dashed, points| Line { label, color, dashed, points };
        panel(
            &areas[0],
            "Depth",
            "t [s]",
            "z [m] (positive down)",
            x.clone(),
            &[line("z", COLORS[0], false, series(|r| r.z)), line("z_ref", REF_COLOR, true, series(|r| r.z_ref))],
            0.1,
        )?;
        panel(
            &areas[1],
            "Pitch",
            "t [s]",
            "θ [deg] (nose up)",
            x.clone(),
            &[
                line("θ", COLORS[1], false, rows.iter().map(|r| (r.t, r.theta * deg)).collect()),
                line("θ_ref", REF_COLOR, true, rows.iter().map(|r| (r.t, r.theta_ref * deg)).collect()),
            ],
            0.1,
        )?;
        panel(
            &areas[2],
            "Thrust u",
            "t [s]",
            "u [N] (positive down)",
            x.clone(),
            &[
                line("T_vf (front)", COLORS[0], false, series(|r| r.T_vf)),
                line("T_vr (rear)", COLORS[2], false, series(|r| r.T_vr)),
            ],
            1.0,
        )?;
        panel(
            &areas[3],
            "Thrust change Δu per sample",
            "t [s]",
            "Δu [N]",
            x,
            &[
                line("ΔT_vf", COLORS[0], false, series(|r| r.dT_vf)),
                line("ΔT_vr", COLORS[2], false, series(|r| r.dT_vr)),
            ],
            0.1,
        )?;
        Ok(())
    })
}

/// A sweep panel's chart: `name`'s caption, x over 0 … `x_max` with 2% margins, a log y axis
/// over `(lo, hi)`, the mesh drawn with its axis descriptions. A macro, not a function: the
/// chart borrows the panel for the backend's own lifetime, which a function's signature
/// cannot name for a panel split off inside the figure's closure.
macro_rules! log_sweep_panel {
    ($area:expr, $name:expr, $x_max:expr, ($lo:expr, $hi:expr), $x_desc:expr, $y_desc:expr) => {{
        let mut chart = ChartBuilder::on($area)
            .caption(format!("{}: final 75% of each run", $name), (FONT, 20))
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(80)
            .build_cartesian_2d(-0.02 * $x_max..$x_max * 1.02, ($lo..$hi).log_scale())?;
        chart
            .configure_mesh()
            .x_desc($x_desc)
            .y_desc($y_desc)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .draw()?;
        chart
    }};
}

/// The name of the category at axis position `v` of a categorical axis (categories at 0, 1,
/// 2, …), or nothing between them.
fn category_at(v: f64, name: impl Fn(usize) -> Option<String>) -> String {
    let i = v.round();
    if (v - i).abs() < 1e-9 && i >= 0.0 {
        name(i as usize).unwrap_or_default()
    } else {
        String::new()
    }
}

/// The log axis span of a metric's positive, finite values: half the smallest to `up` times
/// the largest (1e-9 … 1 when there are none).
fn positive_span(values: impl Iterator<Item = f64>, up: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo.is_finite() {
        (lo / 2.0, hi * up)
    } else {
        (1e-9, 1.0)
    }
}

/// σ_z, σ_θ and σ_Δu against σ_n on log y axes.
pub fn sweep(path: &Path, title: &str, series: &[SweepSeries]) -> Result<(), Error> {
    sweep_with_prediction(path, title, series, &[])
}

/// A linear prediction of one sweep series: (σ_n, [σ_z, σ_θ, σ_Δu]) at each noise level.
pub type Predicted = Vec<(f64, [f64; 3])>;

/// [`sweep`], with `predicted[i]` drawn dashed in the colour of `series[i]`.
pub fn sweep_with_prediction(
    path: &Path,
    title: &str,
    series: &[SweepSeries],
    predicted: &[Predicted],
) -> Result<(), Error> {
    figure(path, (1100, 1200), title, |body| {
        let areas = body.split_evenly((3, 1));
        let metrics: [(&str, &str, crate::sweep::Metric); 3] = [
            ("Depth", "σ_z [m]", |r| r.sigma_z),
            ("Pitch", "σ_θ [rad]", |r| r.sigma_theta),
            ("Thrust change", "σ_Δu [N]", |r| r.sigma_du),
        ];
        let all = || series.iter().flat_map(|s| s.rows.iter());
        let x_max = all().map(|r| r.sigma_noise).fold(0.0f64, f64::max).max(1e-12) * 1e3;
        for (k, (area, (name, y_desc, metric))) in areas.iter().zip(metrics).enumerate() {
            let predictions = predicted.iter().flat_map(|p| p.iter().map(move |(_, v)| v[k]));
            let (lo, hi) = positive_span(all().map(|r| metric(r)).chain(predictions), 2.0);
            // Headroom above the data for the legend (upper right), so it never hides a line:
            // the legend's share of the plot's height, added on top of the log span.
            let entries = series.len() + usize::from(!predicted.is_empty());
            let legend_px = 22.0 * entries as f64 + 14.0;
            let plot_px = (area.dim_in_pixel().1 as f64 - 110.0).max(2.0 * legend_px);
            let hi = hi * (hi / lo).powf(legend_px / (plot_px - legend_px));
            let mut chart = log_sweep_panel!(area, name, x_max, (lo, hi), "σ_n, measurement noise [×10⁻³]", y_desc);
            for (i, s) in series.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let mut by_sigma: Vec<(f64, Vec<f64>)> = Vec::new();
                for r in &s.rows {
                    let v = metric(r);
                    match by_sigma.iter_mut().find(|(x, _)| *x == r.sigma_noise) {
                        Some((_, vs)) => vs.push(v),
                        None => by_sigma.push((r.sigma_noise, vec![v])),
                    }
                }
                by_sigma.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mean: Vec<(f64, f64)> = by_sigma
                    .iter()
                    .map(|(x, vs)| (x * 1e3, (vs.iter().sum::<f64>() / vs.len() as f64).max(lo)))
                    .collect();
                chart
                    .draw_series(LineSeries::new(mean.iter().copied(), color.stroke_width(2)))?
                    .label(format!("{} (mean of seeds)", s.label))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
                chart.draw_series(
                    s.rows
                        .iter()
                        .map(|r| Circle::new((r.sigma_noise * 1e3, metric(r).max(lo)), 3, color.mix(0.6).filled())),
                )?;
            }
            for (i, p) in predicted.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let points: Vec<(f64, f64)> = p.iter().map(|(s, v)| (s * 1e3, v[k].clamp(lo, hi))).collect();
                let dashed = chart.draw_series(DashedLineSeries::new(points, 7, 5, color.stroke_width(2)))?;
                if i == 0 {
                    dashed.label("linear prediction (dashed)").legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], BLACK.mix(0.7).stroke_width(2))
                    });
                }
            }
            legend(&mut chart)?;
        }
        Ok(())
    })
}

// Declared below `log_sweep_panel!`, which a module sees only if declared after the macro.
mod figures;
mod heat;
