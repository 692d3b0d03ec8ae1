use super::*;

/// The files of a run from what the recorder took in.
pub(super) fn write_files(system: &System, record: &Record, dir: &Path) -> Result<RunResult, BridgeError> {
    if let Some(e) = record.errors.first() {
        return Err(failed!("recorder: {e}"));
    }
    let samples = &record.samples;
    // Every sample with its sequence number.
    let recorded: Vec<Recorded> = samples
        .iter()
        .map(|(n, p, r)| Recorded { node: n.clone(), seq: p.seq, t: p.t, stamp_ns: p.stamp_ns, received_ns: *r })
        .collect();
    output::write_csv(&dir.join(file::SAMPLES), &recorded)?;
    let by_node = record.by_node();
    write_node_records(&by_node, system, dir)?;
    let gaps = gaps(system, &by_node);
    for g in &gaps {
        eprintln!("[recorder] gap: {} samples {}..={} are missing from the record", g.node, g.first, g.last);
    }
    let n = system.samples() as u64;
    // Index the record once: (node, seq) → the last sample with that number.
    let index: std::collections::HashMap<(&str, u64), &Payload> =
        samples.iter().map(|(n, p, _)| ((n.as_str(), p.seq), p)).collect();
    let find = |node: &str, seq: u64| index.get(&(node, seq)).copied();
    // A vehicle gets the files of `cosim run`, a fleet those of each vehicle under
    // vehicles/<name>/ and summary.csv; any other system its per-node records.
    let vehicles = Flown::vehicles(system);
    let figures = |plants: &[&str]| vehicle_latency(record, plants, system.mode == Mode::Lockstep);
    let mut summary = None;
    let mut per_vehicle = BTreeMap::new();
    match vehicles.as_slice() {
        [v] if v.name.is_empty() => summary = Some(Flown::files(system, v, &find, dir)?),
        _ => {
            let mut rows = Vec::new();
            for v in &vehicles {
                let s = Flown::files(system, v, &find, &dir.join("vehicles").join(&v.name))?;
                let l = figures(&[v.plant.as_str()]);
                rows.push(FleetRow::new(&v.name, &s, &l));
                per_vehicle.insert(v.name.clone(), l);
            }
            if !rows.is_empty() {
                output::write_csv(&dir.join(file::FLEET_SUMMARY), &rows)?;
            }
        }
    }
    // Latency on one clock, the plant's: from its publication of sample k to the arrival of
    // the command computed from it (its own report), so it holds across hosts; a fleet's
    // pooled over its plants.
    let plants: Vec<&str> = match vehicles.is_empty() {
        true => vec![Flown::PLANT],
        false => vehicles.iter().map(|v| v.plant.as_str()).collect(),
    };
    let pooled = figures(&plants);
    let missing = |node: &str| gaps.iter().filter(|g| g.node == node).map(|g| g.last - g.first + 1).sum::<u64>();
    let latency = Latency {
        mode: system.mode,
        speed: system.speed,
        p50: pooled.p50,
        p90: pooled.p90,
        p99: pooled.p99,
        max: pooled.max,
        samples: n * plants.len() as u64,
        lost: pooled.lost,
        late: pooled.late,
        dropped: pooled.dropped,
        missed_deadlines: pooled.missed_deadlines,
        missing_samples: system.nodes.keys().map(|k| (k.clone(), missing(k))).collect(),
        gaps,
        reports_missing: system.nodes.keys().filter(|k| !record.reports.contains_key(*k)).cloned().collect(),
        vehicles: per_vehicle,
        refused: record.refused.clone(),
    };
    output::write_json(&dir.join(file::LATENCY), &latency)?;
    Ok(RunResult { summary, latency })
}

/// The latency figures of the plants `plants` from their own reports (pooled if several).
fn vehicle_latency(record: &Record, plants: &[&str], lockstep: bool) -> VehicleLatency {
    let reports: Vec<NodeReport> = plants.iter().map(|p| record.reports.get(*p).cloned().unwrap_or_default()).collect();
    let mut lat: Vec<f64> = reports.iter().flat_map(|r| r.answered.iter().map(|(_, l)| *l)).collect();
    lat.sort_by(f64::total_cmp);
    let sum = |f: fn(&NodeReport) -> u64| reports.iter().map(f).sum::<u64>();
    VehicleLatency {
        p50: percentile(&lat, 0.5),
        p90: percentile(&lat, 0.9),
        p99: percentile(&lat, 0.99),
        max: lat.last().copied().unwrap_or(f64::NAN),
        lost: if lockstep { 0 } else { sum(|r| r.lost) },
        late: sum(|r| r.late),
        dropped: sum(|r| r.dropped.len() as u64),
        missed_deadlines: sum(|r| r.missed_deadlines),
    }
}

/// `<node>.csv` for every node: seq, t, stamps and every output it published, one row a sample.
fn write_node_records(by_node: &SamplesByNode, system: &System, dir: &Path) -> Result<(), BridgeError> {
    for node in system.nodes.keys() {
        let of_node = samples_of(by_node, node);
        let names: Vec<String> =
            of_node.first().map(|(_, p, _)| p.values.keys().cloned().collect()).unwrap_or_default();
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["seq".to_string(), "t".into(), "stamp_ns".into(), "received_ns".into()];
        header.extend(names.iter().cloned());
        w.write_record(&header).map_err(as_failed)?;
        for (_, p, received) in of_node {
            let mut record = vec![p.seq.to_string(), p.t.to_string(), p.stamp_ns.to_string(), received.to_string()];
            record.extend(names.iter().map(|k| p.values.get(k).map_or(String::new(), |v| v.to_string())));
            w.write_record(&record).map_err(as_failed)?;
        }
        let bytes = w.into_inner().map_err(as_failed)?;
        output::write_bytes(&dir.join(file::node_samples(node)), &bytes)?;
    }
    Ok(())
}

pub(crate) fn read_report(path: &Path) -> Option<NodeReport> {
    serde_json::from_slice(&std::fs::read(path).ok()?).ok()
}
