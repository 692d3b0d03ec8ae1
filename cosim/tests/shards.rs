//! Sweeps that outgrow one machine, through the real `cosim` binary: shards merged equal the
//! single run byte for byte; a sweep killed with SIGKILL and resumed equals the uninterrupted
//! one; a merge with a shard missing fails naming the cells.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn cosim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cosim")).args(args).output().expect("cosim starts")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cosim-shards-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn ok(o: Output) -> Output {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const GRID: [&str; 8] =
    ["--feedback", "difference,polynomial,kalman", "--sigma", "0,5e-4,1e-3", "--seeds", "2", "--duration", "20"];

fn sweep(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["sweep"];
    args.extend(GRID);
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    cosim(&args)
}

#[test]
fn three_shards_merged_equal_the_single_run_byte_for_byte() {
    let dir = temp_dir("merge");
    ok(sweep(&dir.join("single"), &[]));
    let shards: Vec<PathBuf> = (0..3).map(|i| dir.join(format!("shard{i}"))).collect();
    let mut cells = 0;
    for (i, d) in shards.iter().enumerate() {
        ok(sweep(d, &["--shard", &format!("{i}/3")]));
        let text = std::fs::read_to_string(d.join("sweep.csv")).unwrap();
        assert!(text.lines().next().unwrap().ends_with(",cell"));
        cells += text.lines().count() - 1;
    }
    assert_eq!(cells, 18, "every cell in exactly one shard");
    let merged = dir.join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", merged.to_str().unwrap()]);
    ok(cosim(&args));
    for f in ["sweep.csv", "sweep.png"] {
        assert!(bytes(&merged.join(f)) == bytes(&dir.join("single").join(f)), "{f} differs");
    }
    // A shard left out: an error naming the missing cells, and nothing written.
    let partial = dir.join("partial");
    let o =
        cosim(&["merge", shards[0].to_str().unwrap(), shards[2].to_str().unwrap(), "--out", partial.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    let left_out = std::fs::read_to_string(shards[1].join("sweep.csv")).unwrap().lines().count() - 1;
    assert!(err.contains(&format!("{left_out} of 18 cells are missing")) && err.contains("σ_n ="), "{err}");
    assert!(!partial.join("sweep.csv").exists());
    // A shard of another grid is refused.
    let other = dir.join("other");
    ok(cosim(&[
        "sweep",
        "--feedback",
        "difference",
        "--sigma",
        "0",
        "--seeds",
        "1",
        "--duration",
        "10",
        "--shard",
        "0/3",
        "--out",
        other.to_str().unwrap(),
    ]));
    let o = cosim(&["merge", shards[0].to_str().unwrap(), other.to_str().unwrap(), "--out", partial.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("another grid"), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sweep_killed_mid_run_and_resumed_equals_the_uninterrupted_one() {
    let dir = temp_dir("resume");
    // Long enough to be caught mid-run: 330 noisy runs of 120 s.
    let grid = ["--feedback", "difference,polynomial,kalman", "--sigma", "0:1e-3:1e-4", "--seeds", "10"];
    let run = |out: &Path, resume: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_cosim"));
        c.arg("sweep").args(grid).arg("--out").arg(out).stdout(Stdio::null()).stderr(Stdio::piped());
        if resume {
            c.arg("--resume");
        }
        c
    };
    ok(run(&dir.join("whole"), false).output().unwrap());
    let out = dir.join("killed");
    let journal = out.join("sweep.journal");
    let mut child = run(&out, false).spawn().unwrap();
    let start = Instant::now();
    loop {
        let lines = std::fs::read_to_string(&journal).map(|t| t.lines().count()).unwrap_or(0);
        if lines > 20 {
            break;
        }
        assert!(child.try_wait().unwrap().is_none(), "the sweep finished before it could be killed");
        assert!(start.elapsed() < Duration::from_secs(120), "no journal rows");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!out.join("sweep.csv").exists(), "a killed sweep writes no sweep.csv");
    let kept = std::fs::read_to_string(&journal).unwrap().lines().count() - 1;
    assert!(kept < 330, "killed mid-run");
    // A row torn by the kill (as a power loss would leave it) is never read back.
    let mut f = std::fs::OpenOptions::new().append(true).open(&journal).unwrap();
    std::io::Write::write_all(&mut f, b"{\"cell\":329,\"row\":{\"feedback\":\"kal").unwrap();
    drop(f);
    let o = ok(run(&out, true).output().unwrap());
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("resuming:") && said.contains(&format!("{} to go", 330 - kept)), "{said}");
    for f in ["sweep.csv", "sweep.png"] {
        assert!(bytes(&out.join(f)) == bytes(&dir.join("whole").join(f)), "{f} differs after the resume");
    }
    // Nothing was written twice: one journal row per cell.
    assert_eq!(std::fs::read_to_string(&journal).unwrap().lines().count() - 1, 330);
    let _ = std::fs::remove_dir_all(&dir);
}
