//! The flags `zenoh-bridge` shares with `cosim`: a bad value is refused by its parser, exit
//! status 2 with the flag named, before any system file is read or anything is written; an old
//! spelling still parses, with a note. No FMU and no network is needed.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bridge(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_zenoh-bridge")).args(args).output().expect("zenoh-bridge starts")
}

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/closed_loop.toml")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("zb-flags-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn a_bad_value_of_each_shared_flag_exits_2_with_the_flag_named_and_writes_nothing() {
    let study = [
        ("--delay", "-0.1"),
        ("--delay", "0,3601"),
        ("--jitter", "nan"),
        ("--jitter-kind", "gaussian"),
        ("--loss", "1"),
        ("--burst", "0.5"),
        ("--sigma", "-1"),
        ("--sigma", "1:0:1"),
        ("--seeds", "0"),
        ("--duration", "0"),
        ("--compensation", "sometimes"),
        ("--mode", "fast"),
        ("--speed", "0"),
        ("--latency", "-1"),
    ];
    let sys = example();
    let sys = sys.to_str().unwrap();
    let cases = study
        .iter()
        .map(|f| ("study", f))
        .chain([("run", &("--duration", "-1")), ("run", &("--mode", "fast"))])
        .chain([("bench", &("--fleet", "0")), ("bench", &("--fleet", "1,x")), ("bench", &("--rates", "0"))]);
    for (i, (command, (flag, value))) in cases.enumerate() {
        let out = temp(&format!("bad-{i}"));
        let value_flag = format!("{flag}={value}");
        let mut args = vec![command, "--system", sys, &value_flag, "--out", out.to_str().unwrap()];
        if command == "study" && *flag != "--sigma" {
            args.extend(["--sigma", "0"]);
        }
        let o = bridge(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag), "{args:?} names {flag}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}

#[test]
fn the_old_spelling_of_delay_still_parses_with_a_note() {
    // The note comes before the system file is read: a missing one is the error, not the flag.
    let out = temp("latency");
    let o = bridge(&["study", "--system", "/nonexistent/s.toml", "--latency", "0,0.05", "--sigma", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`--latency` is deprecated") && err.contains("use `--delay`"), "{err}");
    assert!(err.contains("cannot read system file"), "{err}");
    // Both spellings together, and a network seed (each run's seed is its network's), are refused.
    let o = bridge(&["study", "--system", "/nonexistent/s.toml", "--latency", "0", "--delay", "0", "--sigma", "0"]);
    assert_eq!(o.status.code(), Some(2));
    let o = bridge(&["study", "--system", "/nonexistent/s.toml", "--network-seed", "3", "--sigma", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--network-seed"));
    assert!(!out.exists());
}

#[test]
fn the_help_of_both_programs_uses_the_same_names_for_the_shared_concepts() {
    let help = |program: &str, command: &str| {
        let exe = Path::new(env!("CARGO_BIN_EXE_zenoh-bridge")).with_file_name(program);
        let o = Command::new(exe).args([command, "--help"]).output().expect("starts");
        assert!(o.status.success());
        String::from_utf8(o.stdout).unwrap()
    };
    let (study, sweep) = (help("zenoh-bridge", "study"), help("cosim", "sweep"));
    for flag in [
        "--delay <LIST>",
        "--jitter <LIST>",
        "--jitter-kind <LAW>",
        "--loss <LIST>",
        "--burst <LIST>",
        "--sigma <LIST>",
        "--seeds <N>",
        "--duration <S>",
        "--compensation <COMPENSATION>",
        "--out <DIR>",
    ] {
        assert!(study.contains(flag), "zenoh-bridge study --help lacks {flag}");
        assert!(sweep.contains(flag), "cosim sweep --help lacks {flag}");
    }
    assert!(!study.contains("--latency"), "the old spelling is hidden");
}
