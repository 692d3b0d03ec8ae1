//! The golden files (tests/golden/): every path through the real `cosim` binary, in process
//! and through the FMUs, must reproduce them byte for byte. `cargo xtask golden` rewrites them
//! deliberately; a change here that nobody meant is a regression.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("cosim lives in the workspace").to_path_buf()
}

fn golden(name: &str) -> String {
    let path = root().join("tests/golden").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Runs `cosim` with `args` (plus `--out DIR`, and `--via-fmu` when asked) and returns the
/// text of `file` in DIR.
fn cosim_output(args: &[&str], via_fmu: bool, file: &str) -> String {
    let tag = format!("{}-{}", args.join("_").replace(['/', '.'], "_"), via_fmu);
    let out = std::env::temp_dir().join(format!("cosim-golden-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_cosim"));
    cmd.current_dir(root()).args(args).arg("--out").arg(&out);
    if via_fmu {
        cmd.arg("--via-fmu");
    }
    let o = cmd.output().expect("cosim starts");
    assert!(o.status.success(), "cosim {args:?} (via_fmu = {via_fmu}): {}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join(file)).expect("cosim wrote its file");
    let _ = std::fs::remove_dir_all(&out);
    text
}

fn assert_same(what: &str, actual: &str, expected: &str) {
    if actual != expected {
        let line = actual.lines().zip(expected.lines()).position(|(a, e)| a != e);
        match line {
            Some(i) => panic!(
                "{what} differs from its golden file at line {}:\n  got      {}\n  expected {}",
                i + 1,
                actual.lines().nth(i).unwrap_or(""),
                expected.lines().nth(i).unwrap_or("")
            ),
            None => panic!(
                "{what} differs from its golden file in length: {} against {} lines",
                actual.lines().count(),
                expected.lines().count()
            ),
        }
    }
}

/// The cases of tests/golden/cases.txt: golden file name and the `cosim` arguments.
fn cases() -> Vec<(String, Vec<String>)> {
    golden("cases.txt")
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (file, command) = l.split_once(':').expect("`file: command`");
            (file.trim().to_string(), command.split_whitespace().map(String::from).collect())
        })
        .collect()
}

/// Set by `cargo xtask golden`: the in-process test then first rewrites each golden file, and
/// `cargo xtask golden` runs the FMUs' test against the new files after it.
const REWRITE: &str = "COSIM_REWRITE_GOLDEN";

/// Each case with the file `cosim` writes for it.
fn golden_cases() -> Vec<(String, Vec<String>, &'static str)> {
    let cases: Vec<(String, Vec<String>, &str)> = cases()
        .into_iter()
        .map(|(file, args)| {
            let written = cosim::output::file::samples_of(&args[0])
                .unwrap_or_else(|| panic!("{file}: `cosim {}` writes no golden file", args[0]));
            (file, args, written)
        })
        .collect();
    assert_eq!(cases.len(), 4, "the plant alone, two closed loops and the tuner");
    cases
}

/// Holds the `cosim` runs (in process, or through the FMUs) to every golden file.
fn every_golden_file(via_fmu: bool) {
    for (file, args, written) in &golden_cases() {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let expected = golden(file);
        // Samples, or for the tuner 4 designs, each without noise and at one σ_n.
        let rows = match args[0] {
            "plant" => 601,
            "tune-filter" => 8,
            _ => 1201,
        };
        assert_eq!(expected.lines().count(), rows + 1, "{file}: header + {rows} rows");
        let actual = cosim_output(&args, via_fmu, written);
        assert_same(&format!("{file} (via_fmu = {via_fmu})"), &actual, &expected);
    }
}

#[test]
fn every_golden_file_in_process() {
    if std::env::var_os(REWRITE).is_some() {
        // Every file first, so that a comparison failing below leaves none half rewritten.
        for (file, args, written) in &golden_cases() {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            let path = root().join("tests/golden").join(file);
            std::fs::write(&path, cosim_output(&args, false, written)).unwrap();
            eprintln!("rewrote {}", path.display());
        }
    }
    every_golden_file(false);
}

#[test]
#[ignore = "needs the packaged FMUs: run `cargo xtask test`"]
fn every_golden_file_through_the_fmus() {
    every_golden_file(true);
}

#[test]
fn a_bad_thrust_table_is_refused_and_nothing_is_written() {
    let dir = std::env::temp_dir().join(format!("cosim-golden-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let table = dir.join("table.csv");
    std::fs::write(&table, "t,T_vf,T_vr\n0,1,1\n5,2,2\n5,3,3\n").unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_cosim"))
        .args(["plant", "--thrust"])
        .arg(&table)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("row 3: t = 5 does not increase"), "{err}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every variable's value reference, as the FMUs ship them. A value reference is the line's
/// position in its model's table, so a line moved or put in the middle renumbers the ones
/// after it, and a master that kept a reference would address another variable: a new
/// variable goes at the end. `cargo xtask golden` rewrites the file with the others.
#[test]
fn the_value_references_are_the_shipped_ones() {
    fn rows<M: fmu_export::Model>(text: &mut String) {
        for (vr, v) in fmu_export::numbered::<M>() {
            text.push_str(&format!("{},{},{vr},{}\n", M::INFO.model_identifier, v.name, v.causality()));
        }
    }
    let mut text = String::from("model,variable,value_reference,causality\n");
    rows::<delphin2_plant::fmu::PlantFmu>(&mut text);
    rows::<delphin2_mpc::fmu::ControllerFmu>(&mut text);
    let file = "value_references.csv";
    if std::env::var_os(REWRITE).is_some() {
        std::fs::write(root().join("tests/golden").join(file), &text).unwrap();
    }
    assert_same(file, &text, &golden(file));
}
