//! A real-time study against its prediction: each setting's σ in real time beside the same
//! settings and draws run in virtual time (validation.csv and validation.png).

use super::*;

/// A setting of a real-time study against its virtual-time prediction, over its seeds: means
/// and spreads (two population standard deviations, run to run); `within` when the real-time
/// mean is within its own spread of the prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationRow {
    pub latency: f64,
    pub jitter: f64,
    pub loss: f64,
    pub burst: f64,
    pub sigma_noise: f64,
    pub compensated: bool,
    pub runs: usize,
    pub realtime_sigma_z: f64,
    pub realtime_spread_z: f64,
    pub virtual_sigma_z: f64,
    pub virtual_spread_z: f64,
    /// Whether the real-time mean is within the larger spread (real time's or the
    /// prediction's) of the prediction; empty with a single run (no spread to be within).
    pub within_z: Option<bool>,
    pub realtime_sigma_du: f64,
    pub realtime_spread_du: f64,
    pub virtual_sigma_du: f64,
    pub virtual_spread_du: f64,
    pub within_du: Option<bool>,
}

pub(super) fn rows_of(rows: &[StudyRow]) -> Vec<ValidationRow> {
    let key = |r: &StudyRow| (r.latency, r.jitter, r.loss, r.burst, r.sigma_noise, r.compensated);
    let mut keys = Vec::new();
    for r in rows.iter().filter(|r| r.virtual_sigma_z.is_some()) {
        if !keys.contains(&key(r)) {
            keys.push(key(r));
        }
    }
    let mean_spread = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        (mean, 2.0 * cosim::stats::population_std(v.iter().copied()))
    };
    keys.into_iter()
        .map(|k| {
            let group: Vec<&StudyRow> = rows.iter().filter(|r| key(r) == k && r.virtual_sigma_z.is_some()).collect();
            let pick = |f: fn(&StudyRow) -> f64| mean_spread(&group.iter().map(|r| f(r)).collect::<Vec<f64>>());
            let (rz, sz) = pick(|r| r.sigma_z);
            let (vz, vsz) = pick(|r| r.virtual_sigma_z.unwrap_or(f64::NAN));
            let (ru, su) = pick(|r| r.sigma_du);
            let (vu, vsu) = pick(|r| r.virtual_sigma_du.unwrap_or(f64::NAN));
            ValidationRow {
                latency: k.0,
                jitter: k.1,
                loss: k.2,
                burst: k.3,
                sigma_noise: k.4,
                compensated: k.5,
                runs: group.len(),
                realtime_sigma_z: rz,
                realtime_spread_z: sz,
                virtual_sigma_z: vz,
                virtual_spread_z: vsz,
                within_z: (group.len() > 1).then_some((rz - vz).abs() <= sz.max(vsz)),
                realtime_sigma_du: ru,
                realtime_spread_du: su,
                virtual_sigma_du: vu,
                virtual_spread_du: vsu,
                within_du: (group.len() > 1).then_some((ru - vu).abs() <= su.max(vsu)),
            }
        })
        .collect()
}

pub(super) fn figure(path: &Path, rows: &[ValidationRow]) -> Result<(), BridgeError> {
    let label = |r: &ValidationRow| {
        format!(
            "{}+{}, {}, {:.0e}{}",
            r.latency,
            r.jitter,
            r.loss,
            r.sigma_noise,
            if r.compensated { " c" } else { "" }
        )
    };
    let panel = |pick: fn(&ValidationRow) -> cosim::plot::Comparison| rows.iter().map(pick).collect::<Vec<_>>();
    let z = panel(|r| cosim::plot::Comparison {
        label: String::new(),
        realtime: (r.realtime_sigma_z, r.realtime_spread_z),
        predicted: (r.virtual_sigma_z, r.virtual_spread_z),
    });
    let du = panel(|r| cosim::plot::Comparison {
        label: String::new(),
        realtime: (r.realtime_sigma_du, r.realtime_spread_du),
        predicted: (r.virtual_sigma_du, r.virtual_spread_du),
    });
    let named = |mut v: Vec<cosim::plot::Comparison>| {
        for (c, r) in v.iter_mut().zip(rows) {
            c.label = label(r);
        }
        v
    };
    cosim::plot::validation(
        path,
        "Real time against the virtual-time prediction (same settings and seeds; bars: 2 s.d. over the runs)",
        &[("σ_z [m]", named(z)), ("σ_Δu [N]", named(du))],
    )
    .map_err(as_failed)
}
