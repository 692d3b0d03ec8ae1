//! `zenoh-bridge bench --fleet 1,8,32,64 [--rates 10,100]`: fleets of N vehicles in real time
//! through one router on this machine (a `zenoh-bridge router` process on loopback, every node
//! its client), one run per N and rate; the pooled sensor-to-actuation latency, the late and
//! lost commands, and the CPU the nodes took per vehicle, in `bench.json`. A benchmark, not a
//! test: its figures depend on the machine and its load.

use std::path::Path;
use std::time::Duration;

use cosim::output::file;
use serde::Serialize;

use crate::error::{as_failed, failed, BridgeError};
use crate::system::{Fleet, Mode, System};

/// `bench.json` of the fleet bench: every fleet's figures under `fleet`.
#[derive(Serialize)]
struct FleetReport<'a> {
    fleet: &'a [FleetFigures],
}

/// One fleet run of the benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct FleetFigures {
    pub vehicles: usize,
    pub rate_hz: f64,
    /// Node processes (`run` hosts the plants in one and the controllers in another).
    pub processes: usize,
    pub samples: u64,
    pub p50_s: f64,
    pub p99_s: f64,
    pub max_s: f64,
    /// p99 over the p99 of the first fleet size given (`--fleet 1,…`: one vehicle) at the
    /// same rate, in this bench run.
    pub p99_over_first: f64,
    pub late: u64,
    pub lost: u64,
    pub missed_deadlines: u64,
    /// CPU time of the node processes over the run's wall time, per vehicle [% of one core].
    pub cpu_per_vehicle_percent: f64,
}

/// Children's CPU time so far \[s\] (user + system of the waited-for children), from
/// /proc/self/stat (fields 16 and 17, in clock ticks of 1/100 s on Linux).
fn children_cpu() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The command name (field 2) may hold spaces: count from the closing parenthesis.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| fields.get(i).and_then(|f| f.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 16 and 17 of the whole line are 13 and 14 after the command name.
    (tick(13) + tick(14)) / 100.0
}

/// The template of the fleets: the system file as written (a `[fleet]` table or the plain
/// loop), with `count` vehicles, real time at `rate` Hz, every node a client of `router`.
fn fleet_system(template: &System, count: usize, rate: f64, router: &str) -> Result<System, BridgeError> {
    let mut s = template.clone();
    let fleet = s.fleet.take().unwrap_or(Fleet { count, seed: 0, sigma: None });
    s.fleet = Some(Fleet { count, ..fleet });
    for n in s.nodes.values_mut() {
        n.listen.clear();
        n.connect.clear();
        n.zenoh_config = None;
    }
    s.recorder = Default::default();
    s.router = Some(router.to_string());
    s.mode = Mode::Realtime;
    s.speed = rate * s.step;
    crate::fleet::expand(&mut s)?;
    s.validate()?;
    Ok(s)
}

pub fn fleet_bench(
    template: &System,
    counts: &[usize],
    rates: &[f64],
    dir: &Path,
) -> Result<Vec<FleetFigures>, BridgeError> {
    cosim::output::create_dir(dir)?;
    let endpoint = crate::net::free_loopback_endpoint("tcp")?;
    let wall = template.duration / (rates.iter().copied().fold(f64::INFINITY, f64::min) * template.step);
    let runs = (counts.len() * rates.len()) as f64;
    let mut router = std::process::Command::new(std::env::current_exe().map_err(as_failed)?)
        .args(["router", "--listen", &endpoint, "--duration"])
        .arg(format!("{}", (wall + 30.0) * runs + 30.0))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map_err(|e| failed!("cannot start the router: {e}"))?;
    std::thread::sleep(Duration::from_millis(500));
    let result = (|| -> Result<Vec<FleetFigures>, BridgeError> {
        let mut out = Vec::new();
        for &rate in rates {
            let mut one_p99 = None;
            for &count in counts {
                let s = fleet_system(template, count, rate, &endpoint)?;
                eprintln!("bench: {count} vehicles at {rate} Hz for {} s of simulated time", s.duration);
                let cpu = children_cpu();
                let start = std::time::Instant::now();
                let r = crate::run::run(&s, &dir.join(format!("fleet-{count}-{rate}hz")))?;
                let (cpu, wall) = (children_cpu() - cpu, start.elapsed().as_secs_f64());
                let l = r.latency;
                let base = *one_p99.get_or_insert(l.p99);
                out.push(FleetFigures {
                    vehicles: count,
                    rate_hz: rate,
                    processes: crate::fleet::processes(&s).len(),
                    samples: l.samples,
                    p50_s: l.p50,
                    p99_s: l.p99,
                    max_s: l.max,
                    p99_over_first: l.p99 / base,
                    late: l.late,
                    lost: l.lost,
                    missed_deadlines: l.missed_deadlines,
                    cpu_per_vehicle_percent: 100.0 * cpu / wall / count as f64,
                });
                eprintln!("bench: {:?}", out.last().expect("pushed"));
            }
        }
        Ok(out)
    })();
    let _ = router.kill();
    let _ = router.wait();
    let figures = result?;
    cosim::output::write_json(&dir.join(file::BENCH), &FleetReport { fleet: &figures }).map_err(as_failed)?;
    Ok(figures)
}
