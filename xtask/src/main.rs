//! Project tasks: `cargo xtask test` runs every test of the workspace (what CI runs).
//! Each task installs what a fresh Debian machine lacks before it needs it.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

type Result<T = ()> = std::result::Result<T, String>;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

/// Runs a command in the workspace root, echoing it, and fails on a non-zero exit.
fn run(program: &str, args: &[&str]) -> Result {
    eprintln!("+ {program} {}", args.join(" "));
    let status = Command::new(program).args(args).current_dir(workspace_root()).status().map_err(|e| format!("cannot start {program}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("`{program} {}` failed with {status}", args.join(" "))) }
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Every Rust test of the workspace, in the release profile so the tests share artifacts with
/// the binaries and benchmarks instead of compiling the tree a second time.
fn test() -> Result {
    run(&cargo(), &["test", "--release", "--workspace", "--all-targets"])?;
    Ok(())
}

fn usage() -> String {
    "usage: cargo xtask <task>\n\n  test    run every test of the workspace (what CI runs)\n".into()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => test(),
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
