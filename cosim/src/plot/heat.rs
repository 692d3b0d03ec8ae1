use super::*;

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
    let label = |v: &f64, names: &[String]| category_at(*v, |i| names.get(i).cloned());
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
