use super::*;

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
        let y_max =
            rows.iter().flat_map(|r| [r.margin, r.linear_margin.unwrap_or(0.0)]).fold(0.0f64, f64::max).max(0.1) * 1.35;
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
        let mut modes: Vec<delphin2_mpc::Feedback> = Vec::new();
        for r in rows {
            if !modes.contains(&r.feedback) {
                modes.push(r.feedback);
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
                // The linear margin, a triangle at each noise level (hollow when compensated).
                let linear: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(|r| r.feedback == *mode && r.compensated == compensated)
                    .filter_map(|r| r.linear_margin.map(|m| (r.sigma_noise * 1e3, m)))
                    .collect();
                let style = if compensated { color.stroke_width(1) } else { color.filled() };
                let series = chart.draw_series(linear.iter().map(|p| TriangleMarker::new(*p, 6, style)))?;
                if !compensated && !linear.is_empty() {
                    series
                        .label(format!("{mode}, linear"))
                        .legend(move |(x, y)| TriangleMarker::new((x + 11, y), 6, color.filled()));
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
    type Key = (crate::sweep::Series, u64, bool);
    let mut keys: Vec<Key> = Vec::new();
    for r in rows {
        let key = (r.feedback, r.sigma_noise.to_bits(), r.compensated);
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
                let in_series: Vec<&crate::sweep::SweepRow> = rows
                    .iter()
                    .filter(|r| {
                        &r.feedback == mode && r.sigma_noise.to_bits() == *sigma && r.compensated == *compensated
                    })
                    .collect();
                let mut by_delay: Vec<(f64, Vec<f64>)> = Vec::new();
                for r in &in_series {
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
                    in_series
                        .iter()
                        .map(|r| Circle::new((r.network().0, metric(r).max(lo)), 3, color.mix(0.6).filled())),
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
            let label = |v: &f64| category_at(*v, |i| items.get(i).map(|c| c.label.clone()));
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
