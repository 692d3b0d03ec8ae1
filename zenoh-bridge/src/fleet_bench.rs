//! `zenoh-bridge bench --fleet 1,8,32,64 [--rates 10,100]`: fleets of N vehicles in real time
//! through one router on this machine (a `zenoh-bridge router` process on loopback, every node
//! its client), one run per N and rate; the pooled sensor-to-actuation latency, the late and
//! lost commands, the CPU the nodes took per vehicle and per vehicle-sample, the threads and
//! the memory of the node processes, and the knee at each rate, in `bench.json`. A benchmark, not a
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
    knees: Vec<Knee>,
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
    /// CPU time of the node processes per vehicle-sample \[µs\]: one plant's and one
    /// controller's step, their samples and their share of the sessions.
    pub cpu_per_vehicle_sample_us: f64,
    /// CPU time of the router per vehicle-sample \[µs\]: it forwards every sample to its
    /// reader and to the recorder.
    pub router_cpu_per_vehicle_sample_us: f64,
    /// CPU time of the bench's own process per vehicle-sample \[µs\]: the recorder, which
    /// takes in every sample, and the files it writes at the end.
    pub recorder_cpu_per_vehicle_sample_us: f64,
    /// The CPU time of the node processes, the router and the recorder over the run's wall
    /// time, as a share of the machine's cores: near 1, samples queue for a core.
    pub machine_load: f64,
    /// Threads of the busiest node process at their most, and of those Zenoh's runtime's.
    pub threads_per_process: usize,
    pub zenoh_threads_per_process: usize,
    /// The node processes' peak resident memory, summed, per vehicle \[bytes\].
    pub rss_per_vehicle: u64,
}

/// Where the latency stops holding at one rate: the first fleet whose p99 is over twice the
/// first fleet's, or that had a late or lost command, and the last one before it that held.
#[derive(Debug, Clone, Serialize)]
pub struct Knee {
    pub rate_hz: f64,
    /// The largest fleet that held (None: not even the first).
    pub held: Option<usize>,
    /// The smallest fleet that did not (None: every fleet held).
    pub broke: Option<usize>,
}

/// The knee at each rate, from the figures in bench order.
pub fn knees(figures: &[FleetFigures]) -> Vec<Knee> {
    let mut rates: Vec<f64> = Vec::new();
    for f in figures {
        if !rates.contains(&f.rate_hz) {
            rates.push(f.rate_hz);
        }
    }
    rates
        .into_iter()
        .map(|rate| {
            let at: Vec<&FleetFigures> = figures.iter().filter(|f| f.rate_hz == rate).collect();
            let broke = at.iter().position(|f| f.p99_over_first > 2.0 || f.late > 0 || f.lost > 0);
            let held = match broke {
                Some(0) => None,
                Some(i) => Some(at[i - 1].vehicles),
                None => at.last().map(|f| f.vehicles),
            };
            Knee { rate_hz: rate, held, broke: broke.map(|i| at[i].vehicles) }
        })
        .collect()
}

/// CPU time so far \[s\] of the node processes (this process's children that ended), the
/// router and this process (the recorder).
#[derive(Clone, Copy)]
struct CpuNow([f64; 3]);

fn cpu_now(router: u32) -> CpuNow {
    CpuNow([crate::node::children_cpu_seconds(), crate::node::cpu_seconds_of(router), crate::node::cpu_seconds()])
}

impl CpuNow {
    fn sub(self, before: CpuNow) -> [f64; 3] {
        std::array::from_fn(|i| self.0[i] - before.0[i])
    }
}

/// What each node process of a run used, from the report of its first node.
fn processes_used(system: &System, dir: &Path) -> Vec<crate::node::ProcessUse> {
    crate::fleet::processes(system)
        .iter()
        .filter_map(|(_, nodes)| crate::run::read_report(&dir.join(file::node_report(nodes.first()?))))
        .map(|r| r.process)
        .collect()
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
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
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
                let cpu_before = cpu_now(router.id());
                let start = std::time::Instant::now();
                let run_dir = dir.join(format!("fleet-{count}-{rate}hz"));
                let r = crate::run::run(&s, &run_dir)?;
                let wall = start.elapsed().as_secs_f64();
                let [cpu, router_cpu, recorder_cpu] = cpu_now(router.id()).sub(cpu_before);
                let used = processes_used(&s, &run_dir);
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
                    cpu_per_vehicle_sample_us: 1e6 * cpu / l.samples.max(1) as f64,
                    router_cpu_per_vehicle_sample_us: 1e6 * router_cpu / l.samples.max(1) as f64,
                    recorder_cpu_per_vehicle_sample_us: 1e6 * recorder_cpu / l.samples.max(1) as f64,
                    machine_load: (cpu + router_cpu + recorder_cpu) / wall / cores as f64,
                    threads_per_process: used.iter().map(|u| u.threads).max().unwrap_or(0),
                    zenoh_threads_per_process: used.iter().map(|u| u.zenoh_threads).max().unwrap_or(0),
                    rss_per_vehicle: used.iter().map(|u| u.peak_rss).sum::<u64>() / count as u64,
                });
                eprintln!("bench: {:?}", out.last().expect("pushed"));
            }
        }
        Ok(out)
    })();
    let _ = router.kill();
    let _ = router.wait();
    let figures = result?;
    let report = FleetReport { fleet: &figures, knees: knees(&figures) };
    cosim::output::write_json(&dir.join(file::BENCH), &report).map_err(as_failed)?;
    Ok(figures)
}
