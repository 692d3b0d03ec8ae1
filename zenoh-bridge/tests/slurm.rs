//! The cluster examples on a real Slurm: one node, its daemons (munged, slurmctld, slurmd)
//! started by this test in a temporary folder on loopback ports, the examples submitted as a
//! user would (`examples/cluster/submit.sh`, `sbatch --array`), their merges compared byte for
//! byte with the single-machine runs, a cancelled task submitted again as the merge's message
//! says and resumed from its journal. Every job is cancelled and every daemon stopped on every
//! exit path (the guard's Drop runs on panics too). Needs root: Slurm and munge are installed
//! with apt-get when absent; if they cannot be had or started, the test fails and says why.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn bridge() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_zenoh-bridge"))
}

fn cosim() -> PathBuf {
    bridge().with_file_name("cosim")
}

fn have(program: &str) -> bool {
    Command::new("sh").args(["-c", &format!("command -v {program}")]).output().is_ok_and(|o| o.status.success())
}

/// slurm-wlm and munge, installed when absent (as the namespace tests need root, so does this).
fn install() -> Result<(), String> {
    if ["slurmctld", "slurmd", "sbatch", "munged", "mungekey"].iter().all(|p| have(p)) {
        return Ok(());
    }
    for args in [vec!["update", "-q"], vec!["install", "-y", "-q", "slurm-wlm", "munge"]] {
        let o = Command::new("apt-get")
            .args(&args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .output()
            .map_err(|e| format!("cannot run apt-get: {e}"))?;
        if !o.status.success() {
            return Err(format!("apt-get {} failed: {}", args.join(" "), String::from_utf8_lossy(&o.stderr).trim()));
        }
    }
    Ok(())
}

/// A one-node Slurm of this test's own: its folder, its daemons, its configuration.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

/// Ports of this cluster's controller and node daemon (loopback only).
const CTLD_PORT: u16 = 16817;
const SLURMD_PORT: u16 = 16818;

impl Cluster {
    fn start() -> Cluster {
        if let Err(e) = install() {
            panic!("Slurm is not available (this test installs slurm-wlm and munge as root): {e}");
        }
        let dir = std::env::temp_dir().join(format!("zb-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["munge", "state", "spool", "log", "work/out"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let conf = dir.join("slurm.conf");
        let mut cluster = Cluster { dir, conf, daemons: Vec::new() };
        if let Err(e) = cluster.boot() {
            let logs = cluster.logs();
            drop(cluster);
            panic!("cannot start a one-node Slurm: {e}\n{logs}");
        }
        cluster
    }

    fn path(&self, p: &str) -> String {
        self.dir.join(p).display().to_string()
    }

    fn spawn(&mut self, name: &'static str, program: &str, args: &[String]) -> Result<(), String> {
        let log = std::fs::File::create(self.dir.join(format!("log/{name}.out"))).unwrap();
        let child = Command::new(program)
            .args(args)
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .map_err(|e| format!("cannot start {program}: {e}"))?;
        self.daemons.push((name, child));
        Ok(())
    }

    fn boot(&mut self) -> Result<(), String> {
        let key = self.path("munge/munge.key");
        let o = Command::new("mungekey").args(["--create", &format!("--keyfile={key}")]).output();
        if !o.as_ref().is_ok_and(|o| o.status.success()) {
            return Err(format!("mungekey failed: {o:?}"));
        }
        let socket = self.path("munge/munge.socket");
        let munge = [
            "-F".to_string(),
            "-f".into(),
            format!("--socket={socket}"),
            format!("--key-file={key}"),
            format!("--log-file={}", self.path("log/munged.log")),
            format!("--pid-file={}", self.path("munge/munged.pid")),
            format!("--seed-file={}", self.path("munge/seed")),
        ];
        self.spawn("munged", "munged", &munge)?;
        wait_for(Duration::from_secs(10), || Path::new(&socket).exists()).map_err(|_| "munged made no socket")?;
        let host =
            String::from_utf8_lossy(&Command::new("hostname").arg("-s").output().unwrap().stdout).trim().to_string();
        // Four CPUs declared on this node (config_overrides lets slurmd accept it on two
        // cores), so two 2-CPU tasks share it at once, as array tasks share a cluster's node.
        let text = format!(
            "ClusterName=zbtest\nSlurmctldHost={host}(127.0.0.1)\nSlurmctldPort={CTLD_PORT}\nSlurmdPort={SLURMD_PORT}\n\
             SlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nCredType=cred/munge\nAuthInfo=socket={socket}\n\
             StateSaveLocation={}\nSlurmdSpoolDir={}\nSlurmctldPidFile={}\nSlurmdPidFile={}\n\
             SlurmctldLogFile={}\nSlurmdLogFile={}\nProctrackType=proctrack/pgid\nTaskPlugin=task/none\n\
             SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nMpiDefault=none\nReturnToService=2\n\
             SlurmdParameters=config_overrides\nJobCompType=jobcomp/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobAcctGatherType=jobacct_gather/none\nSwitchType=switch/none\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs=4 State=UNKNOWN\n\
             PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            self.path("state"),
            self.path("spool"),
            self.path("slurmctld.pid"),
            self.path("slurmd.pid"),
            self.path("log/slurmctld.log"),
            self.path("log/slurmd.log"),
        );
        std::fs::write(&self.conf, text).unwrap();
        let conf = self.conf.display().to_string();
        self.spawn("slurmctld", "slurmctld", &["-D".into(), "-i".into(), "-f".into(), conf.clone()])?;
        self.spawn("slurmd", "slurmd", &["-D".into(), "-f".into(), conf])?;
        wait_for(Duration::from_secs(60), || {
            self.slurm("sinfo", &["-h", "-o", "%t"]).is_ok_and(|s| s.trim() == "idle")
        })
        .map_err(|_| "the node never became idle")?;
        Ok(())
    }

    fn logs(&self) -> String {
        ["log/slurmctld.log", "log/slurmd.log", "log/slurmctld.out", "log/slurmd.out", "log/munged.out"]
            .iter()
            .map(|f| format!("--- {f}\n{}", std::fs::read_to_string(self.dir.join(f)).unwrap_or_default()))
            .collect()
    }

    /// A Slurm command against this cluster, run where the examples expect to be run (a work
    /// folder holding the repository's `examples` and `target`): its stdout, or why it failed.
    fn slurm(&self, program: &str, args: &[&str]) -> Result<String, String> {
        self.command(program, args, &[])
    }

    fn command(&self, program: &str, args: &[&str], env: &[(&str, &str)]) -> Result<String, String> {
        let o = Command::new(program)
            .args(args)
            .envs(env.iter().copied())
            .env("SLURM_CONF", &self.conf)
            .current_dir(self.dir.join("work"))
            .output()
            .map_err(|e| format!("cannot run {program}: {e}"))?;
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).into_owned())
        } else {
            Err(format!("{program} {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr).trim()))
        }
    }

    /// Until no job of this cluster is pending or running.
    fn drain(&self, limit: Duration) {
        wait_for(limit, || self.slurm("squeue", &["-h"]).is_ok_and(|s| s.trim().is_empty()))
            .unwrap_or_else(|_| panic!("jobs still queued after {limit:?}:\n{}", self.logs()));
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs first (their steps are the node daemon's children), then the daemons.
        let _ = self.slurm("scancel", &["--user=root"]);
        let _ = wait_for(Duration::from_secs(20), || self.slurm("squeue", &["-h"]).is_ok_and(|s| s.trim().is_empty()));
        for (_, child) in self.daemons.iter_mut().rev() {
            let _ = Command::new("kill").arg(child.id().to_string()).status();
            let deadline = Instant::now() + Duration::from_secs(10);
            while child.try_wait().ok().flatten().is_none() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> Result<(), ()> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if done() {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Err(())
}

fn same(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a), std::fs::read(b));
    assert!(
        x.is_ok() && x.as_ref().ok() == y.as_ref().ok(),
        "{} and {} differ (or one is missing)",
        a.display(),
        b.display()
    );
}

fn single(program: &Path, args: &[&str], out: &Path) {
    let o = Command::new(program).args(args).arg("--out").arg(out).current_dir(root()).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
#[ignore = "installs Slurm and munge with apt-get, needs root and the packaged FMUs: run `cargo xtask test`"]
fn the_cluster_examples_run_as_written_on_a_real_slurm() {
    let cluster = Cluster::start();
    let started = Instant::now();
    let work = cluster.dir.join("work");
    // The repository as a user's checkout: the examples and the build, nothing else.
    for link in ["examples", "target"] {
        std::os::unix::fs::symlink(root().join(link), work.join(link)).unwrap();
    }
    let grid = "--feedback difference,polynomial --sigma 0,1e-3 --seeds 3 --duration 30";
    let sweep_out = cluster.path("work/out/sweep");
    let env = [("GRID", grid), ("OUT", sweep_out.as_str())];

    // 1. The sharded sweep and its merge, submitted by the helper script: byte for byte the
    //    single-machine sweep.
    let said = cluster.command("examples/cluster/submit.sh", &["sweep", "4"], &env).unwrap();
    assert!(said.starts_with("shards: job "), "{said}");
    cluster.drain(Duration::from_secs(300));
    let alone = cluster.dir.join("single-sweep");
    single(&cosim(), &std::iter::once("sweep").chain(grid.split(' ')).collect::<Vec<_>>(), &alone);
    for f in ["sweep.csv", "sweep.png"] {
        same(&alone.join(f), &Path::new(&sweep_out).join("merged").join(f));
    }
    let logs: Vec<String> = std::fs::read_dir(work.join("out/cluster"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        logs.iter().filter(|l| l.starts_with("delphin2-sweep-") && !l.ends_with("-merge.log")).count(),
        4,
        "{logs:?}"
    );

    // 2. A task cancelled while it runs: the merge (afterany) runs anyway, refuses, and names
    //    the task and the lines that submit it again; submitted so, it resumes from its journal
    //    and the merge gives the single run's bytes.
    let big = "--feedback difference --sigma 1e-3 --seeds 400";
    let out = cluster.path("work/out/cancelled");
    let env = [("GRID", big), ("OUT", out.as_str())];
    let said = cluster.command("examples/cluster/submit.sh", &["sweep", "2"], &env).unwrap();
    let array = said.trim_start_matches("shards: job ").split(' ').next().unwrap().to_string();
    let journal = Path::new(&out).join("shard-1/sweep.journal");
    wait_for(Duration::from_secs(120), || std::fs::read_to_string(&journal).is_ok_and(|j| j.lines().count() >= 2))
        .unwrap_or_else(|_| panic!("task 1 never journaled a run:\n{}", cluster.logs()));
    cluster.slurm("scancel", &[&format!("{array}_1")]).unwrap();
    cluster.drain(Duration::from_secs(120));
    let merge_log = std::fs::read_dir(work.join("out/cluster"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().ends_with("-merge.log") && std::fs::read_to_string(p).unwrap().contains(&out))
        .map(|p| std::fs::read_to_string(p).unwrap());
    let merge_log = merge_log.unwrap_or_else(|| panic!("no merge log names {out}"));
    assert!(merge_log.contains(&format!("shards of {out} not finished: 1.")), "{merge_log}");
    let again = merge_log.lines().find(|l| l.trim_start().starts_with("sbatch --parsable --array=1 ")).unwrap().trim();
    assert_eq!(again, "sbatch --parsable --array=1 --export=ALL,SHARDS=2 examples/cluster/sweep.slurm");
    let args: Vec<&str> = again.split(' ').skip(1).collect();
    let job = cluster.command("sbatch", &args, &env).unwrap();
    let dependency = format!("--dependency=afterany:{}", job.trim());
    cluster
        .command("sbatch", &[&dependency, "--export=ALL,MERGE=1,SHARDS=2", "examples/cluster/sweep.slurm"], &env)
        .unwrap();
    cluster.drain(Duration::from_secs(300));
    let resumed = std::fs::read_dir(work.join("out/cluster"))
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .any(|log| log.lines().any(|l| l.starts_with("resuming: ") && !l.starts_with("resuming: 0 ")));
    assert!(resumed, "the task submitted again did not resume from its journal");
    let alone = cluster.dir.join("single-cancelled");
    single(&cosim(), &std::iter::once("sweep").chain(big.split(' ')).collect::<Vec<_>>(), &alone);
    same(&alone.join("sweep.csv"), &Path::new(&out).join("merged/sweep.csv"));

    // 3. The study example: two lock-step tasks on the one node at once (each on its own
    //    ports), merged, byte for byte the single study.
    let study_grid = "--delay 0,0.05 --sigma 1e-3 --seeds 1 --duration 10";
    let study_out = cluster.path("work/out/study");
    let env = [("GRID", study_grid), ("OUT", study_out.as_str())];
    cluster.command("examples/cluster/submit.sh", &["study", "2"], &env).unwrap();
    cluster.drain(Duration::from_secs(300));
    let alone = cluster.dir.join("single-study");
    let mut args = vec!["study", "--system", "examples/closed_loop.toml"];
    args.extend(study_grid.split(' '));
    args.extend(["--port-offset", "60"]);
    single(&bridge(), &args, &alone);
    for f in ["study.csv", "study.png"] {
        same(&alone.join(f), &Path::new(&study_out).join("merged").join(f));
    }
    eprintln!("the cluster examples on Slurm: {:.0} s", started.elapsed().as_secs_f64());
}
