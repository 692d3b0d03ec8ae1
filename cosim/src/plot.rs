//! PNG figures: a trajectory in four panels (as the paper's Figs. 3, 4 and 7) and a σ-vs-noise
//! sweep in three panels on log axes (Figs. 5 and 6). Text uses the embedded DejaVu Sans, so
//! no system font is needed.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use crate::closed_loop::Row;
use crate::sweep::SweepSeries;
use crate::Error;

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

pub type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The drawing area below a figure's title.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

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
    figure(path, (1100, 1200), title, |body| {
        let areas = body.split_evenly((3, 1));
        let metrics: [(&str, &str, crate::sweep::Metric); 3] = [
            ("Depth", "σ_z [m]", |r| r.sigma_z),
            ("Pitch", "σ_θ [rad]", |r| r.sigma_theta),
            ("Thrust change", "σ_Δu [N]", |r| r.sigma_du),
        ];
        let all = || series.iter().flat_map(|s| s.rows.iter());
        let x_max = all().map(|r| r.sigma_noise).fold(0.0f64, f64::max).max(1e-12) * 1e3;
        for (area, (name, y_desc, metric)) in areas.iter().zip(metrics) {
            let (lo, hi) = positive_span(all().map(|r| metric(r)), 2.0);
            // Headroom above the data for the legend (upper right), so it never hides a line:
            // the legend's share of the plot's height, added on top of the log span.
            let legend_px = 22.0 * series.len() as f64 + 14.0;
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
            legend(&mut chart)?;
        }
        Ok(())
    })
}

/// The heat maps' colour at `f` in [0, 1] of the log scale: blue (low) to red (high).
fn heat_colour(f: f64) -> RGBColor {
    RGBColor((40.0 + 200.0 * f) as u8, (90.0 + 60.0 * (1.0 - f)) as u8, (220.0 - 180.0 * f) as u8)
}

/// The colour bar of a heat panel: the log scale from `lo` to `hi` (log10 of the values),
/// labelled in the values themselves.
fn colour_bar(area: &Area, lo: f64, hi: f64) -> DrawResult {
    let (lo_axis, hi_axis) = if hi > lo { (lo, hi) } else { (lo - 0.5, hi + 0.5) };
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(52)
        .margin_right(8)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..1.0, lo_axis..hi_axis)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .y_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
        .label_style((FONT, 13))
        .draw()?;
    const BANDS: usize = 64;
    let band = (hi_axis - lo_axis) / BANDS as f64;
    chart.draw_series((0..BANDS).map(|i| {
        let y = lo_axis + band * i as f64;
        let f = if hi > lo { (y + 0.5 * band - lo) / (hi - lo) } else { 0.5 };
        Rectangle::new([(0.0, y), (1.0, y + band)], heat_colour(f.clamp(0.0, 1.0)).filled())
    }))?;
    Ok(())
}

/// One panel of cells coloured by log₁₀ of their values (`values[xi · ny + yi]`), each value
/// written in its cell when there is room for it; `mark` outlines one cell in black. A value
/// that is missing (not finite, or not > 0 on the log scale) is a grey cell. A colour bar on the right gives the scale.
pub fn heat_panel(
    area: &Area,
    caption: &str,
    (x_names, x_desc): (&[String], &str),
    (y_names, y_desc): (&[String], &str),
    values: &[f64],
    mark: Option<(usize, usize)>,
) -> DrawResult {
    let (nx, ny) = (x_names.len(), y_names.len());
    if nx == 0 || ny == 0 {
        return Ok(());
    }
    if values.len() != nx * ny {
        return Err(format!("{} values for {nx} × {ny} cells", values.len()).into());
    }
    let logs: Vec<Option<f64>> = values.iter().map(|v| (v.is_finite() && *v > 0.0).then(|| v.log10())).collect();
    let (lo, hi) = logs.iter().flatten().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    let (area, bar) = area.split_horizontally(area.dim_in_pixel().0.saturating_sub(110));
    if lo.is_finite() {
        colour_bar(&bar, lo, hi)?;
    }
    // Cell i spans i ± 0.5, so the integer ticks fall on the cells' centres.
    let mut chart = ChartBuilder::on(&area)
        .caption(caption, (FONT, 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5..nx as f64 - 0.5, -0.5..ny as f64 - 0.5)?;
    let label = |v: &f64, names: &[String]| {
        let i = v.round();
        if (v - i).abs() < 1e-9 && i >= 0.0 {
            names.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nx.min(12))
        .y_labels(ny.min(12))
        .x_label_formatter(&|v| label(v, x_names))
        .y_label_formatter(&|v| label(v, y_names))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, 14))
        .draw()?;
    let cell = |x: usize, y: usize| [(x as f64 - 0.5, y as f64 - 0.5), (x as f64 + 0.5, y as f64 + 0.5)];
    for xi in 0..nx {
        for yi in 0..ny {
            let k = xi * ny + yi;
            let color = match logs[k] {
                Some(l) => heat_colour(if hi > lo { (l - lo) / (hi - lo) } else { 0.5 }),
                None => RGBColor(200, 200, 200),
            };
            chart.draw_series(std::iter::once(Rectangle::new(cell(xi, yi), color.filled())))?;
            if nx * ny <= 64 {
                let text = if logs[k].is_some() { format!("{:.2e}", values[k]) } else { "–".to_string() };
                let style = (FONT, 16).into_font().color(&WHITE).pos(Pos::new(HPos::Center, VPos::Center));
                chart.draw_series(std::iter::once(Text::new(text, (xi as f64, yi as f64), style)))?;
            }
        }
    }
    if let Some((xi, yi)) = mark {
        chart.draw_series(std::iter::once(Rectangle::new(cell(xi, yi), BLACK.stroke_width(3))))?;
    }
    Ok(())
}

/// Fig. 5's two questions on linear axes: σ_Δu against σ_n with the straight line fitted where
/// the paper calls it linear, and the share of samples with an active constraint.
pub fn fig5_fit(
    path: &Path,
    title: &str,
    means: &[(f64, f64, f64)],
    fit: (f64, f64),
    fit_to: f64,
) -> Result<(), Error> {
    figure(path, (1100, 900), title, |body| {
        let areas = body.split_evenly((2, 1));
        let x_max = means.iter().map(|m| m.0).fold(0.0f64, f64::max).max(1e-12) * 1e3;
        let x = -0.02 * x_max..x_max * 1.02;
        let (slope, intercept) = fit;
        let line = |label, color, dashed, points| Line { label, color, dashed, points };
        let fitted: Vec<(f64, f64)> = [0.0, x_max].iter().map(|&s| (s, intercept + slope * s * 1e-3)).collect();
        let fit_label = format!("linear fit on σ_n ≤ {:.1}e-3", fit_to * 1e3);
        panel(
            &areas[0],
            "Thrust change: σ_Δu (difference feedback, mean of seeds)",
            "σ_n, measurement noise [×10⁻³]",
            "σ_Δu [N]",
            x.clone(),
            &[
                line("σ_Δu", COLORS[0], false, means.iter().map(|m| (m.0 * 1e3, m.1)).collect()),
                line(&fit_label, REF_COLOR, true, fitted),
            ],
            0.1,
        )?;
        panel(
            &areas[1],
            "Share of samples with an active thrust constraint",
            "σ_n, measurement noise [×10⁻³]",
            "fraction of samples",
            x,
            &[line("constrained", COLORS[1], false, means.iter().map(|m| (m.0 * 1e3, m.2)).collect())],
            1.0,
        )?;
        Ok(())
    })
}

/// The delay margin against σ_n: a line per feedback mode, solid without and thin with
/// compensation (crosses), from `margin.csv`'s rows.
pub fn margin(path: &Path, title: &str, rows: &[crate::margin::MarginRow]) -> Result<(), Error> {
    figure(path, (1100, 700), title, |body| {
        let x_max = rows.iter().map(|r| r.sigma_noise).fold(0.0f64, f64::max).max(1e-12) * 1e3;
        let y_max = rows.iter().map(|r| r.margin).fold(0.0f64, f64::max).max(0.1) * 1.35;
        let mut chart = ChartBuilder::on(body)
            .margin(16)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.03 * x_max..x_max * 1.03, 0.0..y_max)?;
        chart
            .configure_mesh()
            .x_desc("σ_n, measurement noise [×10⁻³]")
            .y_desc("delay margin τ_max [s]")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()?;
        let mut modes: Vec<&str> = Vec::new();
        for r in rows {
            if !modes.contains(&r.feedback.as_str()) {
                modes.push(&r.feedback);
            }
        }
        for (i, mode) in modes.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            for compensated in [false, true] {
                let mut points: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| r.feedback == *mode && r.compensated == compensated)
                    .map(|r| (r.sigma_noise * 1e3, r.margin))
                    .collect();
                if points.is_empty() {
                    continue;
                }
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                let (width, label) =
                    if compensated { (1, format!("{mode}, compensated")) } else { (3, mode.to_string()) };
                chart
                    .draw_series(LineSeries::new(points.iter().copied(), color.stroke_width(width)))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(width)));
                if compensated {
                    chart.draw_series(points.iter().map(|p| Cross::new(*p, 5, color.stroke_width(2))))?;
                } else {
                    chart.draw_series(points.iter().map(|p| Circle::new(*p, 4, color.filled())))?;
                }
            }
        }
        legend(&mut chart)?;
        Ok(())
    })
}

/// σ_z and σ_Δu against the network delay: a line per feedback mode, σ_n and compensation
/// (the mean of the seeds; each seed a dot), from a sweep with a delay axis.
pub fn sweep_delay(path: &Path, title: &str, rows: &[crate::sweep::SweepRow]) -> Result<(), Error> {
    type Key = (String, u64, bool);
    let mut keys: Vec<Key> = Vec::new();
    for r in rows {
        let key = (r.feedback.clone(), r.sigma_noise.to_bits(), r.compensated);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    figure(path, (1100, 900), title, |body| {
        let areas = body.split_evenly((2, 1));
        let metrics: [(&str, &str, crate::sweep::Metric); 2] =
            [("Depth", "σ_z [m]", |r| r.sigma_z), ("Thrust change", "σ_Δu [N]", |r| r.sigma_du)];
        let x_max = rows.iter().map(|r| r.network().0).fold(0.0f64, f64::max).max(1e-3);
        for (area, (name, y_desc, metric)) in areas.iter().zip(metrics) {
            let (lo, hi) = positive_span(rows.iter().map(metric), 4.0);
            let mut chart = log_sweep_panel!(area, name, x_max, (lo, hi), "network delay τ [s]", y_desc);
            for (i, (mode, sigma, compensated)) in keys.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let mine: Vec<&crate::sweep::SweepRow> = rows
                    .iter()
                    .filter(|r| {
                        &r.feedback == mode && r.sigma_noise.to_bits() == *sigma && r.compensated == *compensated
                    })
                    .collect();
                let mut by_delay: Vec<(f64, Vec<f64>)> = Vec::new();
                for r in &mine {
                    match by_delay.iter_mut().find(|(d, _)| *d == r.network().0) {
                        Some((_, vs)) => vs.push(metric(r)),
                        None => by_delay.push((r.network().0, vec![metric(r)])),
                    }
                }
                by_delay.sort_by(|a, b| a.0.total_cmp(&b.0));
                let mean = by_delay.iter().map(|(d, vs)| (*d, (vs.iter().sum::<f64>() / vs.len() as f64).max(lo)));
                let label = format!(
                    "{mode}, σ_n = {:e}{}",
                    f64::from_bits(*sigma),
                    if *compensated { ", compensated" } else { "" }
                );
                chart
                    .draw_series(LineSeries::new(mean, color.stroke_width(2)))?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
                chart.draw_series(
                    mine.iter().map(|r| Circle::new((r.network().0, metric(r).max(lo)), 3, color.mix(0.6).filled())),
                )?;
            }
            legend(&mut chart)?;
        }
        Ok(())
    })
}

/// One setting of a real-time study beside its virtual-time prediction: the means over runs
/// and their spreads (half-widths of the bars).
pub struct Comparison {
    pub label: String,
    pub realtime: (f64, f64),
    pub predicted: (f64, f64),
}

/// Real time against the virtual-time prediction, a panel per quantity: per setting, the
/// real-time mean with its run-to-run spread and the prediction's, side by side.
pub fn validation(path: &Path, title: &str, panels: &[(&str, Vec<Comparison>)]) -> Result<(), Error> {
    figure(path, (1200, 500 * panels.len().max(1) as u32), title, |body| {
        let areas = body.split_evenly((panels.len().max(1), 1));
        for ((y_desc, items), area) in panels.iter().zip(areas.iter()) {
            let n = items.len().max(1);
            let (lo, hi) = items
                .iter()
                .flat_map(|c| [c.realtime, c.predicted])
                .flat_map(|(m, s)| [m - s, m + s])
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            let pad = ((hi - lo) * 0.1).max(hi.abs() * 0.02).max(1e-12);
            let y = with_legend_room(area, (lo - pad)..(hi + pad), 2);
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .x_label_area_size(60)
                .y_label_area_size(80)
                .build_cartesian_2d(-0.5..n as f64 - 0.5, y)?;
            let label = |v: &f64| {
                let i = v.round();
                if (v - i).abs() < 1e-9 && i >= 0.0 {
                    items.get(i as usize).map(|c| c.label.clone()).unwrap_or_default()
                } else {
                    String::new()
                }
            };
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(n.min(16))
                .x_label_formatter(&label)
                .x_desc("delay + jitter [s], loss, σ_n (c: compensated)")
                .y_desc(*y_desc)
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .draw()?;
            let sides = [("real time (mean ± spread)", COLORS[0], -0.12), ("virtual-time prediction", COLORS[1], 0.12)];
            for (side, (name, color, dx)) in sides.into_iter().enumerate() {
                let at = |i: usize, c: &Comparison| {
                    let (m, s) = if side == 0 { c.realtime } else { c.predicted };
                    (i as f64 + dx, m, s)
                };
                let style = color.stroke_width(2);
                // A bar from mean − spread to mean + spread, with caps 0.06 wide.
                chart
                    .draw_series(items.iter().enumerate().flat_map(|(i, c)| {
                        let (x, m, s) = at(i, c);
                        [
                            vec![(x, m - s), (x, m + s)],
                            vec![(x - 0.03, m - s), (x + 0.03, m - s)],
                            vec![(x - 0.03, m + s), (x + 0.03, m + s)],
                        ]
                        .map(|p| PathElement::new(p, style))
                    }))?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(2)));
                chart.draw_series(items.iter().enumerate().map(|(i, c)| {
                    let (x, m, _) = at(i, c);
                    Circle::new((x, m), 4, color.filled())
                }))?;
            }
            legend(&mut chart)?;
        }
        Ok(())
    })
}
