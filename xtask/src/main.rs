//! Project tasks. Each installs what a fresh Debian machine lacks before it needs it
//! (libclang for `fmi-sys`'s bindgen, zig and mingw-w64 for the FMUs' platforms, wine for the
//! win64 tests, a Python venv with the pinned test packages).
//!
//! - `cargo xtask fmus`  — package `target/fmu/Delphin2DepthPitch.fmu` and `MpcDepthPitch.fmu`,
//!   in FMI 2.0 and FMI 3.0, each with a linux64 (glibc 2.17) and a win64 binary, the FMI 3.0
//!   ones an aarch64-linux binary too (`--platforms` chooses)
//! - `cargo xtask test`  — every test: Rust (unit, integration, benches as tests) and pytest/fmpy
//! - `cargo xtask paper` — package the FMUs and regenerate the paper's figures through them
//! - `cargo xtask golden` — rewrite tests/golden/ from the in-process runs (deliberately)
//! - `cargo xtask lint`  — rustfmt and clippy, as `cargo xtask test` runs them first

#![forbid(unsafe_code)]

mod package;
mod platforms;
mod ssp;
mod wine;

use package::{fmus, fmus_into, platforms_of};

use platforms::Platform;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

// The build tool's one error is its message for the developer who ran it: every failure exits
// 1 with it, and nothing matches on a kind.
type Result<T = ()> = std::result::Result<T, String>;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Runs a command in the workspace root, echoing it; fails on a non-zero exit.
fn run(program: &str, args: &[&str]) -> Result {
    let mut command = Command::new(program);
    command.args(args).current_dir(root());
    status(&mut command, program, args)
}

/// Runs a prepared command, echoing `program args`; fails on a non-zero exit.
fn status<S: AsRef<str>>(command: &mut Command, program: &str, args: &[S]) -> Result {
    let shown: Vec<&str> = args.iter().map(AsRef::as_ref).collect();
    eprintln!("+ {program} {}", shown.join(" "));
    let status = command.status().map_err(|e| format!("cannot start {program}: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{program} {}` failed with {status}", shown.join(" ")))
    }
}

/// Runs a command in the workspace root and returns its standard output.
fn capture(program: &str, args: &[&str]) -> Result<Vec<u8>> {
    let out = Command::new(program)
        .args(args)
        .current_dir(root())
        .output()
        .map_err(|e| format!("cannot start {program}: {e}"))?;
    if out.status.success() {
        Ok(out.stdout)
    } else {
        Err(format!("`{program} {}` failed: {}", args.join(" "), String::from_utf8_lossy(&out.stderr)))
    }
}

fn apt_install(packages: &[&str]) -> Result {
    eprintln!("xtask: installing {} with apt-get", packages.join(" "));
    // Root runs apt-get itself; anyone else through sudo, which asks for a password if it must.
    let root = capture("id", &["-u"]).is_ok_and(|uid| uid.trim_ascii() == b"0");
    let apt = |args: &[&str]| -> Result {
        // No questions: CI has no terminal.
        let mut command = if root { Command::new("apt-get") } else { Command::new("sudo") };
        if !root {
            command.args(["env", "DEBIAN_FRONTEND=noninteractive", "apt-get"]);
        }
        let status = command
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map_err(|e| format!("cannot start apt-get{}: {e}", if root { "" } else { " through sudo" }))?;
        if status.success() {
            Ok(())
        } else {
            Err(format!("`apt-get {}` failed with {status}; install {} by hand", args.join(" "), packages.join(" ")))
        }
    };
    apt(&["update", "-qq"])?;
    let mut args = vec!["install", "-y", "-qq", "--no-install-recommends"];
    args.extend_from_slice(packages);
    apt(&args)
}

/// bindgen (through `fmi-sys`) needs libclang at build time.
fn ensure_libclang() -> Result {
    if std::env::var_os("LIBCLANG_PATH").is_some() {
        return Ok(());
    }
    let found =
        ["/usr/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/local/lib"].iter().any(|dir| {
            let Ok(entries) = std::fs::read_dir(dir) else { return false };
            entries.flatten().any(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                // libclang.so, libclang-14.so.1, llvm-14/lib/libclang.so; not libclang-cpp (a
                // different library that some images ship without libclang itself).
                let is_libclang =
                    name.starts_with("libclang") && !name.starts_with("libclang-cpp") && name.contains(".so");
                is_libclang || (name.starts_with("llvm-") && e.path().join("lib/libclang.so").exists())
            })
        });
    if found {
        Ok(())
    } else {
        apt_install(&["libclang-dev"])
    }
}

/// target/venv with the pinned packages of `requirements` (a file of the workspace). Each list
/// is installed once, and again when it changes; the lists share the venv.
fn venv(requirements: &str) -> Result<PathBuf> {
    let venv = root().join("target/venv");
    let python = venv.join("bin/python");
    let pins = std::fs::read_to_string(root().join(requirements)).map_err(|e| format!("{requirements}: {e}"))?;
    let stamp = venv.join(format!(".installed-{}", requirements.replace('/', "-")));
    if python.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(pins.as_str()) {
        return Ok(python);
    }
    let venv_str = venv.to_str().ok_or("non-UTF-8 path")?;
    if !python.exists() && run("python3", &["-m", "venv", "--clear", venv_str]).is_err() {
        // Debian's python3 has no ensurepip without python3-venv.
        apt_install(&["python3-venv"])?;
        run("python3", &["-m", "venv", "--clear", venv_str])?;
    }
    eprintln!("xtask: installing the pinned packages of {requirements} into target/venv");
    let python_str = python.to_str().ok_or("non-UTF-8 path")?;
    run(python_str, &["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r", requirements])?;
    std::fs::write(&stamp, pins).map_err(|e| e.to_string())?;
    Ok(python)
}

/// `cargo fmt --check`, clippy with warnings as errors over every target, and the API docs
/// with warnings as errors (a broken intra-doc link, a unit in brackets read as one).
fn lint() -> Result {
    ensure_libclang()?;
    // A minimal toolchain profile has neither; rustup brings them.
    let has = |tool: &str| Command::new(cargo()).args([tool, "--version"]).output().is_ok_and(|o| o.status.success());
    if !has("fmt") || !has("clippy") {
        run("rustup", &["component", "add", "rustfmt", "clippy"])?;
    }
    run(&cargo(), &["fmt", "--all", "--", "--check"]).map_err(|e| format!("{e}: run `cargo fmt --all`"))?;
    run(&cargo(), &["clippy", "--release", "--workspace", "--all-targets", "--", "-D", "warnings"])?;
    // The dependencies' metadata is the one clippy just checked, so this documents our crates.
    let mut doc = Command::new(cargo());
    doc.args(["doc", "--no-deps", "--workspace", "--release"]).env("RUSTDOCFLAGS", "-D warnings");
    status(&mut doc, "cargo", &["doc", "--no-deps", "--workspace", "--release"])
}

/// Says which phase of a task starts, so no minute of a long task passes in silence.
fn phase(k: usize, of: usize, what: &str, started: std::time::Instant) {
    eprintln!("xtask: [{k}/{of}] {what} ({:.0} s so far)", started.elapsed().as_secs_f64());
}

/// Every test. Everything is built in the release profile, so tests, binaries, benchmarks and
/// FMUs share one set of artifacts instead of compiling the tree twice.
fn test() -> Result {
    const PHASES: usize = 5;
    let started = std::time::Instant::now();
    phase(1, PHASES, "rustfmt and clippy", started);
    lint()?;
    // The FMUs first: the FMU benchmark (run once as a test) and pytest load them.
    phase(2, PHASES, "the FMUs for every platform", started);
    fmus(&platforms::ALL)?;
    phase(3, PHASES, "the Rust tests (unit, integration, benches as tests), the ignored ones included", started);
    // `cargo test` alone skips the tests marked #[ignore] (they need root, apt-get, network
    // namespaces or the packaged FMUs); here everything runs. The benchmarks run once as
    // tests, without the flag (criterion's harness does not take it).
    run(
        &cargo(),
        &["test", "--release", "--workspace", "--lib", "--bins", "--tests", "--examples", "--", "--include-ignored"],
    )?;
    run(&cargo(), &["test", "--release", "--workspace", "--bench", "*"])?;
    phase(4, PHASES, "the win64 masters and the wine prefix", started);
    let platform_masters = wine::prepare()?;
    phase(5, PHASES, "pytest: fmpy, libcosim, the fuzzer, every platform", started);
    let python = venv("tests/requirements.txt")?;
    let python = python.to_str().ok_or("non-UTF-8 path")?;
    let args = ["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"];
    let mut pytest = Command::new(python);
    pytest.args(args).current_dir(root()).envs(platform_masters);
    status(&mut pytest, python, &args)
}

/// Where `cargo xtask paper` packages the FMUs it runs (this host's binary only).
const PAPER_FMUS: &str = "target/fmu-paper";

/// The main job: the paper's figures through the FMUs.
fn paper(args: &[String]) -> Result {
    let started = std::time::Instant::now();
    // The runs need this host's binary only: the other platforms' builds (each compiles every
    // dependency again) are `cargo xtask fmus`'s, and its target/fmu is left as it is.
    phase(1, 3, "the FMUs with this host's binary, in target/fmu-paper", started);
    fmus_into(&[Platform::Linux64], &root().join(PAPER_FMUS))?;
    phase(2, 3, "the cosim program", started);
    run(&cargo(), &["build", "--release", "-p", "cosim"])?;
    phase(3, 3, "the paper's runs through the FMUs, figures and report", started);
    let mut cosim =
        vec!["run", "--release", "--quiet", "-p", "cosim", "--", "paper", "--via-fmu", "--fmu-dir", PAPER_FMUS];
    let out =
        args.iter().position(|a| a == "--out").and_then(|i| args.get(i + 1)).map(String::as_str).unwrap_or("out/paper");
    cosim.extend(["--out", out]);
    run(&cargo(), &cosim)
}

/// Rewrites the golden files of tests/golden/cases.txt from the in-process runs. Only for a
/// deliberate change of behaviour: the commit that does it says why. The golden test does the
/// writing (it alone reads cases.txt and knows which file each subcommand writes), and then
/// holds the FMUs of this host to the new files as always.
fn golden() -> Result {
    // The test then holds this host's FMUs to the new files: target/fmu gets this host's binary.
    fmus(&[Platform::Linux64])?;
    let rewrite = [
        "test",
        "--release",
        "-p",
        "cosim",
        "--test",
        "golden",
        "--",
        "--exact",
        "every_golden_file_in_process",
        "the_value_references_are_the_shipped_ones",
    ];
    let mut test = Command::new(cargo());
    test.args(rewrite).current_dir(root()).env("COSIM_REWRITE_GOLDEN", "1"); // golden.rs's REWRITE
    status(&mut test, "cargo", &rewrite)?;
    // Then every path, the FMUs' included, against the new files.
    run(&cargo(), &["test", "--release", "-p", "cosim", "--test", "golden", "--", "--include-ignored"])
}

/// Rewrites docs/cli.md from the two programs' flag definitions: each program's reference test
/// writes its part when `WRITE_CLI_REFERENCE` is set (`cosim::cli::reference::WRITE`).
fn docs() -> Result {
    for (package, bin) in [("cosim", "cosim"), ("zenoh-bridge", "zenoh-bridge")] {
        let args = [
            "test",
            "--release",
            "-p",
            package,
            "--bin",
            bin,
            "--",
            "--exact",
            "docs::the_docs_show_this_program_as_it_is",
        ];
        let mut test = Command::new(cargo());
        test.args(args).current_dir(root()).env("WRITE_CLI_REFERENCE", "1");
        status(&mut test, "cargo", &args)?;
    }
    eprintln!("xtask: wrote docs/cli.md");
    Ok(())
}

/// The tasks and what each does, one line a task: the usage text, and what the docs' check holds
/// every `cargo xtask …` line of the docs to.
const TASKS: [(&str, &str); 6] = [
    ("fmus [--platforms linux64,win64,aarch64-linux]", "package both FMUs in FMI 2.0 (target/fmu) and 3.0 (target/fmu/fmi3), a binary a platform (default: all)"),
    ("test", "run every test, the ignored ones included (what CI runs)"),
    ("paper [--out DIR]", "package the FMUs with this host's binary in target/fmu-paper and reproduce the paper through them (default out/paper)"),
    ("golden", "rewrite tests/golden/ from the in-process runs (a deliberate change only)"),
    ("docs", "rewrite docs/cli.md from the programs' flag definitions"),
    ("lint", "cargo fmt --check, clippy -D warnings and cargo doc -D warnings (cargo xtask test runs it first)"),
];

fn usage() -> String {
    let mut text = String::from("usage: cargo xtask <task>\n\n");
    for (task, what) in TASKS {
        text.push_str(&format!("  {task}\n      {what}\n"));
    }
    text
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("fmus") => platforms_of(&args[1..]).and_then(|p| fmus(&p)),
        Some("test") => test(),
        Some("paper") => paper(&args[1..]),
        Some("golden") => golden(),
        Some("lint") => lint(),
        Some("docs") => docs(),
        _ => Err(usage()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod docs_tests {
    use super::*;

    /// Every `cargo xtask …` line of the docs' code blocks: (file and line, its words after `xtask`).
    fn xtask_lines() -> Vec<(String, Vec<String>)> {
        let mut files = vec![root().join("README.md"), root().join("CONTRIBUTING.md")];
        let docs = std::fs::read_dir(root().join("docs")).expect("docs/").flatten().map(|e| e.path());
        files.extend(docs.filter(|p| p.extension().is_some_and(|x| x == "md")));
        let mut lines = Vec::new();
        for file in files {
            let text = std::fs::read_to_string(&file).unwrap_or_default();
            let mut in_block = false;
            for (i, line) in text.lines().enumerate() {
                if line.trim_start().starts_with("```") {
                    in_block = !in_block;
                    continue;
                }
                let line = line.split(" #").next().unwrap_or("");
                for command in line.split("&&").filter(|_| in_block) {
                    let words: Vec<String> = command.split_whitespace().map(String::from).collect();
                    if words.len() >= 2 && words[0] == "cargo" && words[1] == "xtask" {
                        lines.push((format!("{}:{}", file.display(), i + 1), words[2..].to_vec()));
                    }
                }
            }
        }
        lines
    }

    #[test]
    fn every_cargo_xtask_line_of_the_docs_is_a_task_with_its_arguments() {
        let lines = xtask_lines();
        assert!(lines.len() >= 2, "the README shows the two commands");
        for (place, words) in lines {
            let task = words.first().map(String::as_str).unwrap_or("");
            assert!(TASKS.iter().any(|(t, _)| t.split(' ').next() == Some(task)), "{place}: no task `{task}`");
            let rest = &words[1..];
            match task {
                "fmus" => assert!(platforms_of(rest).is_ok(), "{place}: {rest:?}"),
                "paper" => assert!(rest.is_empty() || (rest.len() == 2 && rest[0] == "--out"), "{place}: {rest:?}"),
                _ => assert!(rest.is_empty(), "{place}: `{task}` takes no arguments, got {rest:?}"),
            }
        }
    }
}
