//! `zenoh-bridge bench`: the closed loop's round trip on loopback against a bare Zenoh
//! ping-pong measured in the same run, and a 1 kHz real-time loop held for 10 s.

use std::path::Path;
use std::time::{Duration, Instant};

use cosim::output::file;
use serde::Serialize;
use zenoh::Wait;

use crate::error::{as_failed, failed, BridgeError};
use crate::flown::Flown;
use crate::system::{Mode, System};
use crate::vehicle::Vehicle;

#[derive(Debug, Serialize)]
struct Bench {
    ping_pong_rtt_median_s: f64,
    ping_pong_rtt_p99_s: f64,
    closed_loop_round_trip_median_s: f64,
    closed_loop_round_trip_p99_s: f64,
    ratio_median: f64,
    realtime_1khz_p99_latency_s: f64,
    realtime_1khz_p50_latency_s: f64,
    realtime_1khz_missed_deadlines: u64,
    realtime_1khz_ticks: u64,
    realtime_1khz_lost: u64,
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(((v.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(f64::NAN)
}

/// Echoes `bench/ping` on `bench/pong` from its callback, as Zenoh's z_pong does; the
/// other end of the bare ping-pong, in a process of its own.
pub fn pong(listen: &str, seconds: f64) -> Result<(), BridgeError> {
    let session = crate::net::open(crate::net::Endpoints::Peer { listen: &[listen.to_string()], connect: &[] })?;
    let publisher = session
        .declare_publisher("bench/pong")
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .wait()
        .map_err(as_failed)?;
    let _echo = session
        .declare_subscriber("bench/ping")
        .callback(move |s| {
            let _ = publisher.put(s.payload().clone()).wait();
        })
        .wait()
        .map_err(as_failed)?;
    std::thread::sleep(Duration::from_secs_f64(seconds));
    Ok(())
}

/// A bare Zenoh ping-pong across two processes on loopback TCP: 2000 round trips of a
/// payload the size of a plant sample, answered from the pong's callback.
fn ping_pong(port: u16) -> Result<Vec<f64>, BridgeError> {
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut pong = std::process::Command::new(std::env::current_exe().map_err(as_failed)?)
        .args(["pong", "--listen", &endpoint, "--seconds", "30"])
        .spawn()
        .map_err(as_failed)?;
    std::thread::sleep(Duration::from_millis(500));
    let result = (|| -> Result<Vec<f64>, BridgeError> {
        let a =
            crate::net::open(crate::net::Endpoints::Peer { listen: &[], connect: std::slice::from_ref(&endpoint) })?;
        let ping_pub = a
            .declare_publisher("bench/ping")
            .congestion_control(zenoh::qos::CongestionControl::Block)
            .wait()
            .map_err(as_failed)?;
        let pong_sub = a.declare_subscriber("bench/pong").wait().map_err(as_failed)?;
        std::thread::sleep(Duration::from_millis(500));
        let payload = vec![b'x'; 200];
        let mut rtts = Vec::new();
        for i in 0..2200 {
            let start = Instant::now();
            ping_pub.put(payload.clone()).wait().map_err(as_failed)?;
            match pong_sub.recv_timeout(Duration::from_secs(2)).map_err(as_failed)? {
                Some(_) if i >= 200 => rtts.push(start.elapsed().as_secs_f64()),
                Some(_) => {}
                None => return Err(failed!("ping-pong: no answer within 2 s")),
            }
        }
        Ok(rtts)
    })();
    let _ = pong.kill();
    let _ = pong.wait();
    result
}

pub fn bench(system: &System, dir: &Path) -> Result<(), BridgeError> {
    cosim::output::create_dir(dir)?;
    let base_port = system
        .nodes
        .values()
        .flat_map(|n| n.listen.iter())
        .find_map(|ep| ep.rsplit_once(':')?.1.parse::<u16>().ok())
        .unwrap_or(7447);
    let pp = ping_pong(base_port + 900)?;

    // The closed loop in lock-step: the plant's sample k+1 follows its sample k by one round
    // trip plant → controller → plant plus the two FMU steps.
    let mut ls = system.clone();
    ls.mode = Mode::Lockstep;
    ls.duration = 60.0;
    crate::run::run(&ls, &dir.join("lockstep"))?;
    let samples = std::fs::read_to_string(dir.join("lockstep").join(file::SAMPLES)).map_err(as_failed)?;
    // By column name, so a new column in samples.csv cannot shift what is read.
    let mut lines = samples.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| {
        header.iter().position(|h| *h == name).ok_or_else(|| failed!("samples.csv has no `{name}` column"))
    };
    let (node, seq, stamp) = (col("node")?, col("seq")?, col("stamp_ns")?);
    let mut plant_stamps: Vec<(u64, u64)> = lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f.get(node) == Some(&Flown::PLANT))
                .then(|| Some((f.get(seq)?.parse().ok()?, f.get(stamp)?.parse().ok()?)))
                .flatten()
        })
        .collect();
    plant_stamps.sort();
    let loop_rtt: Vec<f64> =
        plant_stamps.windows(2).skip(10).map(|w| (w[1].1.saturating_sub(w[0].1)) as f64 * 1e-9).collect();

    // 1 kHz in real time for 10 s.
    let mut rt = system.clone();
    rt.mode = Mode::Realtime;
    Flown::set_step(&mut rt, 0.001);
    rt.speed = 1.0;
    rt.duration = 10.0;
    crate::system::shift_ports(&mut rt, 50)?;
    let fast = crate::run::run(&rt, &dir.join("realtime-1khz"))?;

    let (pp_median, loop_median) = (quantile(pp.clone(), 0.5), quantile(loop_rtt.clone(), 0.5));
    let b = Bench {
        ping_pong_rtt_median_s: pp_median,
        ping_pong_rtt_p99_s: quantile(pp, 0.99),
        closed_loop_round_trip_median_s: loop_median,
        closed_loop_round_trip_p99_s: quantile(loop_rtt, 0.99),
        ratio_median: loop_median / pp_median,
        realtime_1khz_p99_latency_s: fast.latency.p99,
        realtime_1khz_p50_latency_s: fast.latency.p50,
        realtime_1khz_missed_deadlines: fast.latency.missed_deadlines,
        realtime_1khz_ticks: fast.latency.samples,
        realtime_1khz_lost: fast.latency.lost,
    };
    cosim::output::write_json(&dir.join(file::BENCH), &b)?;
    println!("{}", serde_json::to_string_pretty(&b).expect("serialises"));
    Ok(())
}

/// Rounds of `bench --keystore`: each round runs the three cases once, one after the other, so
/// a slow spell of the machine falls on all three alike.
const SECURITY_ROUNDS: usize = 5;

#[derive(Debug, Serialize)]
struct SecurityBench {
    /// What each case ran: the lock-step closed loop, its nodes and recorder clients of one
    /// router in the bench's process, on loopback.
    #[serde(rename = "loop")]
    loop_: &'static str,
    rounds: usize,
    cases: Vec<SecurityCase>,
}

#[derive(Debug, Serialize)]
struct SecurityCase {
    case: &'static str,
    /// Sensor-to-actuation latency \[s\]: from the plant's publication of a sample to the
    /// arrival of the command computed from it, pooled over the rounds.
    p50_s: f64,
    p99_s: f64,
    max_s: f64,
    samples: usize,
    /// This case's p50 and p99 over plain TCP's.
    p50_ratio: f64,
    p99_ratio: f64,
}

/// `bench --keystore`: the closed loop's latency through a router in plain TCP, in mutual TLS
/// over QUIC without rules, and with the rules derived from the wiring, side by side in one run.
pub fn security(system: &System, dir: &Path) -> Result<(), BridgeError> {
    if !system.nodes.contains_key(Flown::PLANT) {
        return Err(crate::error::invalid!(
            "bench --keystore measures the loop of one `{}` node: the system has none (a fleet?)",
            Flown::PLANT
        ));
    }
    cosim::output::create_dir(dir)?;
    let mut secured = system.clone();
    secured.mode = Mode::Lockstep;
    secured.duration = 60.0;
    // Every node and the recorder a client of the bench's own router.
    secured.router = None;
    for n in secured.nodes.values_mut() {
        n.listen.clear();
        n.connect.clear();
    }
    secured.recorder = Default::default();
    let mut plain = secured.clone();
    plain.security = None;
    let names = ["plain TCP", "mutual TLS over QUIC", "mutual TLS over QUIC and the rules"];
    let mut latencies: [Vec<f64>; 3] = Default::default();
    for round in 0..SECURITY_ROUNDS {
        for (case, pooled) in latencies.iter_mut().enumerate() {
            let out = dir.join(format!("{}-{round}", ["tcp", "quic", "quic-rules"][case]));
            match case {
                0 => {
                    let endpoint = crate::net::free_loopback_endpoint("tcp")?;
                    plain.router = Some(endpoint.clone());
                    let _router = crate::net::open(crate::net::Endpoints::Serve { listen: &[endpoint] })?;
                    crate::run::run(&plain, &out)?;
                }
                _ => {
                    crate::run::run_with(&secured, &out, case == 2)?;
                }
            }
            let report = crate::run::read_report(&out.join(file::node_report(Flown::PLANT)))
                .ok_or_else(|| failed!("{}: no report of the plant", out.display()))?;
            pooled.extend(report.answered.iter().map(|(_, l)| *l));
        }
    }
    let stats = |v: &[f64]| (quantile(v.to_vec(), 0.5), quantile(v.to_vec(), 0.99), quantile(v.to_vec(), 1.0));
    let (base50, base99, _) = stats(&latencies[0]);
    let cases = names
        .iter()
        .zip(&latencies)
        .map(|(case, v)| {
            let (p50, p99, max) = stats(v);
            SecurityCase {
                case,
                p50_s: p50,
                p99_s: p99,
                max_s: max,
                samples: v.len(),
                p50_ratio: p50 / base50,
                p99_ratio: p99 / base99,
            }
        })
        .collect();
    let b = SecurityBench {
        loop_: "lock-step closed loop, 60 s (600 samples) a run, through one router on loopback",
        rounds: SECURITY_ROUNDS,
        cases,
    };
    cosim::output::write_json(&dir.join(file::SECURITY_BENCH), &b)?;
    println!("{}", serde_json::to_string_pretty(&b).expect("serialises"));
    Ok(())
}
