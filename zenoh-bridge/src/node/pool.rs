//! The pool a process's nodes run on, its main thread keeping their precise clock
//! (`clock.rs`), and what the process used while they ran: its threads at their most, its CPU
//! time and its peak memory. The figures come from /proc (Linux); they
//! are zero where there is none.

use std::future::Future;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use super::clock::clock;
use super::{NodeOutcome, NodeReport};
use crate::error::{failed, BridgeError};

/// The name of the pool's threads, as /proc shows them.
pub const POOL_THREAD: &str = "node-pool";
/// How often the process counts its threads while its nodes run.
const SAMPLE: Duration = Duration::from_millis(50);

/// What one process of nodes used.
#[derive(Debug, Default, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProcessUse {
    /// The process's threads at their most while its nodes ran.
    pub threads: usize,
    /// Zenoh's runtime threads at their most (named `app-`, `acc-`, `net-`, `rx-` or `tx-` and a number).
    pub zenoh_threads: usize,
    /// The pool's threads at their most: one a core.
    pub pool_threads: usize,
    /// The cores this machine has: the size of the pool.
    pub cores: usize,
    /// CPU time of the process, user and system, when its nodes ended \[s\].
    pub cpu_s: f64,
    /// The process's peak resident memory \[bytes\].
    pub peak_rss: u64,
}

/// The threads of this process, by who runs them.
#[derive(Debug, Default, Clone, Copy)]
struct ThreadCount {
    total: usize,
    zenoh: usize,
    pool: usize,
}

impl ThreadCount {
    fn now() -> Self {
        let mut count = Self::default();
        let Ok(tasks) = std::fs::read_dir("/proc/self/task") else { return count };
        for task in tasks.flatten() {
            let name = std::fs::read_to_string(task.path().join("comm")).unwrap_or_default();
            let name = name.trim_end();
            count.total += 1;
            if name.starts_with(POOL_THREAD) {
                count.pool += 1;
            } else if is_zenoh_thread(name) {
                count.zenoh += 1;
            }
        }
        count
    }
}

/// Whether a thread is one of Zenoh's runtimes: `app-0`, `rx-1` and the like.
fn is_zenoh_thread(name: &str) -> bool {
    name.split_once('-').is_some_and(|(runtime, n)| {
        ["app", "acc", "net", "rx", "tx"].contains(&runtime) && !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit())
    })
}

/// CPU time of this process so far \[s\], user and system.
pub fn cpu_seconds() -> f64 {
    proc_stat_seconds("self", 11)
}

/// CPU time of this process's children that ended and were waited for \[s\], user and system.
pub fn children_cpu_seconds() -> f64 {
    proc_stat_seconds("self", 13)
}

/// CPU time of the running process `pid` so far \[s\], user and system.
pub fn cpu_seconds_of(pid: u32) -> f64 {
    proc_stat_seconds(&pid.to_string(), 11)
}

/// Fields `first` and `first + 1` of /proc/PROCESS/stat after the command's name, in seconds:
/// Linux counts them in ticks of 1/100 s.
fn proc_stat_seconds(process: &str, first: usize) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{process}/stat")).unwrap_or_default();
    // The command's name is in parentheses and may hold spaces: count from the last one.
    let fields: Vec<&str> = stat.rsplit_once(')').map_or(vec![], |(_, rest)| rest.split_whitespace().collect());
    let ticks = |i: usize| fields.get(i).and_then(|f| f.parse::<u64>().ok()).unwrap_or(0);
    (ticks(first) + ticks(first + 1)) as f64 / 100.0
}

/// The peak resident memory of this process \[bytes\] (VmHWM).
fn peak_rss() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb = status.lines().find_map(|l| l.strip_prefix("VmHWM:")).and_then(|v| v.split_whitespace().next());
    kb.and_then(|k| k.parse::<u64>().ok()).map_or(0, |k| k * 1024)
}

/// Tells the main thread, when dropped, that the nodes are done.
struct Done(Arc<AtomicBool>);

impl Drop for Done {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Release);
        clock().stop();
    }
}

/// A fixed pool of one thread a core, with one timer wheel, that runs a process's nodes.
pub struct Pool {
    runtime: tokio::runtime::Runtime,
    cores: usize,
}

impl Pool {
    pub fn new() -> Result<Self, BridgeError> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(cores)
            .thread_name(POOL_THREAD)
            .enable_time()
            .build()
            .map_err(|e| failed!("cannot start the nodes' pool: {e}"))?;
        Ok(Self { runtime, cores })
    }

    /// Runs every node's task to its end. Their outcomes in the order given, and what the
    /// process used meanwhile.
    pub fn run<F>(&self, tasks: impl IntoIterator<Item = (String, F)>) -> (Vec<NodeOutcome>, ProcessUse)
    where
        F: Future<Output = Result<NodeReport, BridgeError>> + Send + 'static,
    {
        let peak = Arc::new(Mutex::new(ThreadCount::default()));
        let done = Arc::new(AtomicBool::new(false));
        let tasks: Vec<(String, F)> = tasks.into_iter().collect();
        let all = {
            let (peak, done) = (peak.clone(), done.clone());
            self.runtime.spawn(async move {
                // Set however this task ends, a panic included: the main thread stops then.
                let _done = Done(done);
                let sampler = tokio::spawn(async move {
                    loop {
                        let now = ThreadCount::now();
                        if let Ok(mut p) = peak.lock() {
                            p.total = p.total.max(now.total);
                            p.zenoh = p.zenoh.max(now.zenoh);
                            p.pool = p.pool.max(now.pool);
                        }
                        tokio::time::sleep(SAMPLE).await;
                    }
                });
                let running: Vec<_> = tasks.into_iter().map(|(name, task)| (name, tokio::spawn(task))).collect();
                let mut outcomes = Vec::with_capacity(running.len());
                for (name, task) in running {
                    let outcome = task.await.unwrap_or_else(|e| Err(failed!("the node's task failed: {e}")));
                    outcomes.push((name, outcome));
                }
                sampler.abort();
                outcomes
            })
        };
        // The main thread keeps the real-time nodes' clock meanwhile.
        clock().drive(&done);
        let outcomes = self
            .runtime
            .block_on(all)
            .unwrap_or_else(|e| vec![("?".into(), Err(failed!("the nodes' pool failed: {e}")))]);
        let threads = peak.lock().map_or_else(|p| *p.into_inner(), |p| *p);
        let usage = ProcessUse {
            threads: threads.total,
            zenoh_threads: threads.zenoh,
            pool_threads: threads.pool,
            cores: self.cores,
            cpu_s: cpu_seconds(),
            peak_rss: peak_rss(),
        };
        (outcomes, usage)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zenoh_threads_are_told_by_their_names() {
        for name in ["app-0", "rx-1", "tx-0", "net-12", "acc-3"] {
            assert!(is_zenoh_thread(name), "{name}");
        }
        for name in ["node-pool", "plant3", "rx-", "zenoh-bridge", "app-x"] {
            assert!(!is_zenoh_thread(name), "{name}");
        }
    }

    #[test]
    fn the_pool_runs_many_waiting_tasks_on_one_thread_a_core() {
        let pool = Pool::new().unwrap();
        let tasks = (0..200).map(|i| {
            (format!("n{i}"), async move {
                tokio::time::sleep(Duration::from_millis(120)).await;
                Ok(NodeReport { published: i, ..Default::default() })
            })
        });
        let (outcomes, usage) = pool.run(tasks);
        assert_eq!(outcomes.len(), 200);
        assert_eq!(outcomes[199].0, "n199");
        assert_eq!(outcomes[199].1.as_ref().unwrap().published, 199);
        if std::path::Path::new("/proc/self/task").exists() {
            // Other tests of this binary may run a pool at the same time.
            assert!(usage.pool_threads >= usage.cores);
            assert!(usage.threads > usage.pool_threads);
            assert!(usage.peak_rss > 0);
        }
    }
}
