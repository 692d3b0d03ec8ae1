//! `zenoh-bridge study`: real multi-process runs over a grid of latency and noise, with and
//! without delay compensation; `study.csv` and a heat map of σ_z and σ_Δu.

use std::path::Path;

use cosim::output;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;

use crate::system::{Mode, System, CONTROLLER, PLANT};

#[derive(Debug, Clone, Serialize)]
pub struct StudyRow {
    pub latency: f64,
    pub delay_steps: usize,
    pub sigma_noise: f64,
    pub seed: u64,
    pub compensated: bool,
    pub sigma_z: f64,
    pub sigma_theta: f64,
    pub sigma_du: f64,
    pub lost: u64,
}

/// The system for one case: plant sensor σ and seed, command latency on the plant's
/// receive side, the controller told the σ (Kalman) and, if asked, the delay.
fn case(base: &System, latency: f64, sigma: f64, seed: u64, compensate: bool, index: usize) -> Result<System, String> {
    let mut s = base.clone();
    s.compensate_delay = compensate;
    let plant = s.nodes.get_mut(PLANT).ok_or("the study needs a `plant` node")?;
    plant.parameters.insert("sigma_z".into(), toml::Value::Float(sigma));
    plant.parameters.insert("sigma_theta".into(), toml::Value::Float(sigma));
    plant.parameters.insert("seed".into(), toml::Value::Integer(seed as i64));
    match s.mode {
        Mode::Lockstep => plant.receive.delay_steps = (latency / s.step).round() as usize,
        Mode::Realtime => plant.receive.delay = latency / s.speed,
    }
    let floor = cosim::scenario::KALMAN_SIGMA_FLOOR;
    let controller = s.nodes.get_mut(CONTROLLER).ok_or("the study needs a `controller` node")?;
    controller.parameters.insert("sigma_z_model".into(), toml::Value::Float(sigma.max(floor)));
    controller.parameters.insert("sigma_theta_model".into(), toml::Value::Float(sigma.max(floor)));
    // A fresh port per run, so a run never meets the sockets of the previous one.
    crate::system::shift_ports(&mut s, index as u16 % 500)?;
    s.validate()?;
    Ok(s)
}

pub fn study(
    base: &System,
    latencies: &[f64],
    sigmas: &[f64],
    seeds: u64,
    dir: &Path,
) -> Result<Vec<StudyRow>, String> {
    output::create_dir(dir).map_err(|e| e.to_string())?;
    let mut cases = Vec::new();
    for &latency in latencies {
        for &sigma in sigmas {
            for compensate in [false, true] {
                for seed in 0..seeds {
                    cases.push((latency, sigma, seed, compensate));
                }
            }
        }
    }
    for (i, &(l, s, seed, c)) in cases.iter().enumerate() {
        case(base, l, s, seed, c, i)?; // validate every case before running any
    }
    let mut rows = Vec::new();
    for (i, &(latency, sigma, seed, compensate)) in cases.iter().enumerate() {
        let s = case(base, latency, sigma, seed, compensate, i)?;
        let run_dir = dir.join(format!("run-{i:03}"));
        eprintln!(
            "study {}/{}: latency {latency} s, σ_n {sigma}, seed {seed}, compensation {compensate}",
            i + 1,
            cases.len()
        );
        let r = crate::run::run(&s, &run_dir)?;
        let summary = r.summary.ok_or("the study needs the plant and controller nodes")?;
        rows.push(StudyRow {
            latency,
            delay_steps: s.delay_into(PLANT),
            sigma_noise: sigma,
            seed,
            compensated: compensate,
            sigma_z: summary.sigma_z,
            sigma_theta: summary.sigma_theta,
            sigma_du: summary.sigma_du,
            lost: r.latency.lost,
        });
    }
    output::write_csv(&dir.join("study.csv"), &rows).map_err(|e| e.to_string())?;
    heatmap(&dir.join("study.png"), &rows, latencies, sigmas)?;
    Ok(rows)
}

fn mean(rows: &[StudyRow], latency: f64, sigma: f64, compensated: bool, metric: fn(&StudyRow) -> f64) -> f64 {
    let v: Vec<f64> = rows
        .iter()
        .filter(|r| r.latency == latency && r.sigma_noise == sigma && r.compensated == compensated)
        .map(metric)
        .collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

type StudyMetric = fn(&StudyRow) -> f64;

/// Four panels (σ_z, σ_Δu) × (without, with compensation): cells coloured by log10 of the
/// mean over seeds, value written in each.
fn heatmap(path: &Path, rows: &[StudyRow], latencies: &[f64], sigmas: &[f64]) -> Result<(), String> {
    cosim::plot::figure(path, (1200, 900), "Latency and noise study (mean of seeds, log colour scale)", |body| {
        let panels = body.split_evenly((2, 2));
        let metrics: [(&str, StudyMetric); 2] = [("σ_z [m]", |r| r.sigma_z), ("σ_Δu [N]", |r| r.sigma_du)];
        for (i, area) in panels.iter().enumerate() {
            let (name, metric) = metrics[i / 2];
            let compensated = i % 2 == 1;
            let values: Vec<f64> = latencies
                .iter()
                .flat_map(|&l| sigmas.iter().map(move |&s| (l, s)))
                .map(|(l, s)| mean(rows, l, s, compensated, metric))
                .collect();
            let logs: Vec<f64> = values.iter().map(|v| v.max(1e-12).log10()).collect();
            let (lo, hi) = logs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("{name}, {}", if compensated { "with delay compensation" } else { "without compensation" }),
                    ("sans-serif", 18),
                )
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(
                    (0..latencies.len() - 1).into_segmented(),
                    (0..sigmas.len() - 1).into_segmented(),
                )?;
            let label = |v: &SegmentValue<usize>, names: &[String]| match v {
                SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            };
            let x_names: Vec<String> = latencies.iter().map(|l| format!("{l} s")).collect();
            let y_names: Vec<String> = sigmas.iter().map(|s| format!("{s:.0e}")).collect();
            chart
                .configure_mesh()
                .disable_mesh()
                .x_label_formatter(&|v| label(v, &x_names))
                .y_label_formatter(&|v| label(v, &y_names))
                .x_desc("command latency (simulated time)")
                .y_desc("σ_n")
                .label_style(("sans-serif", 14))
                .draw()?;
            for li in 0..latencies.len() {
                for si in 0..sigmas.len() {
                    let k = li * sigmas.len() + si;
                    let f = if hi > lo { (logs[k] - lo) / (hi - lo) } else { 0.5 };
                    let color =
                        RGBColor((40.0 + 200.0 * f) as u8, (90.0 + 60.0 * (1.0 - f)) as u8, (220.0 - 180.0 * f) as u8);
                    let (x0, y0, x1, y1) = (
                        SegmentValue::Exact(li),
                        SegmentValue::Exact(si),
                        SegmentValue::Exact(li + 1),
                        SegmentValue::Exact(si + 1),
                    );
                    chart.draw_series(std::iter::once(Rectangle::new([(x0, y0), (x1, y1)], color.filled())))?;
                    let text = Text::new(
                        format!("{:.2e}", values[k]),
                        (SegmentValue::CenterOf(li), SegmentValue::CenterOf(si)),
                        ("sans-serif", 16).into_font().color(&WHITE).pos(Pos::new(HPos::Center, VPos::Center)),
                    );
                    chart.draw_series(std::iter::once(text))?;
                }
            }
        }
        Ok(())
    })
    .map_err(|e| e.to_string())
}
