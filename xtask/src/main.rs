//! Project tasks. Each installs what a fresh Debian machine lacks before it needs it
//! (libclang for `fmi-sys`'s bindgen, a Python venv with the pinned test packages).
//!
//! - `cargo xtask fmus`  — package `target/fmu/Delphin2DepthPitch.fmu` and `MpcDepthPitch.fmu`
//! - `cargo xtask test`  — every test: Rust (unit, integration, benches as tests) and pytest/fmpy
//! - `cargo xtask paper` — package the FMUs and regenerate the paper's figures through them

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

type Result<T = ()> = std::result::Result<T, String>;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("xtask lives in the workspace").to_path_buf()
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())
}

/// Runs a command in the workspace root, echoing it; fails on a non-zero exit.
fn run(program: &str, args: &[&str]) -> Result {
    eprintln!("+ {program} {}", args.join(" "));
    let status = Command::new(program).args(args).current_dir(root()).status().map_err(|e| format!("cannot start {program}: {e}"))?;
    if status.success() { Ok(()) } else { Err(format!("`{program} {}` failed with {status}", args.join(" "))) }
}

fn output(program: &str, args: &[&str]) -> Result<Vec<u8>> {
    let out = Command::new(program).args(args).current_dir(root()).output().map_err(|e| format!("cannot start {program}: {e}"))?;
    if out.status.success() { Ok(out.stdout) } else { Err(format!("`{program} {}` failed: {}", args.join(" "), String::from_utf8_lossy(&out.stderr))) }
}

fn apt_install(packages: &[&str]) -> Result {
    eprintln!("xtask: installing {} with apt-get", packages.join(" "));
    let apt = |args: &[&str]| -> Result {
        // No questions: CI has no terminal.
        let status = Command::new("apt-get").args(args).env("DEBIAN_FRONTEND", "noninteractive").status().map_err(|e| format!("cannot start apt-get: {e}"))?;
        if status.success() { Ok(()) } else { Err(format!("`apt-get {}` failed with {status}; install {} by hand", args.join(" "), packages.join(" "))) }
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
    let found = ["/usr/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/local/lib"].iter().any(|dir| {
        let Ok(entries) = std::fs::read_dir(dir) else { return false };
        entries.flatten().any(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            // libclang.so, libclang-14.so.1, llvm-14/lib/libclang.so; not libclang-cpp (a
            // different library that some images ship without libclang itself).
            let is_libclang = name.starts_with("libclang") && !name.starts_with("libclang-cpp") && name.contains(".so");
            is_libclang || (name.starts_with("llvm-") && e.path().join("lib/libclang.so").exists())
        })
    });
    if found { Ok(()) } else { apt_install(&["libclang-dev"]) }
}

/// The release build of everything the FMUs need: the two shared libraries with their C API,
/// and the small programs that print their model descriptions.
fn build_fmu_crates() -> Result {
    ensure_libclang()?;
    run(&cargo(), &["build", "--release", "-p", "fmu-plant", "-p", "fmu-controller", "--features", "fmu-plant/fmi-export,fmu-controller/fmi-export"])
}

struct Fmu {
    identifier: &'static str,
    library: &'static str,
    describer: &'static str,
}

const FMUS: [Fmu; 2] = [
    Fmu { identifier: "Delphin2DepthPitch", library: "libfmu_plant.so", describer: "plant-model-description" },
    Fmu { identifier: "MpcDepthPitch", library: "libfmu_controller.so", describer: "controller-model-description" },
];

fn package(fmu: &Fmu) -> Result<PathBuf> {
    let release = root().join("target/release");
    let describer = release.join(fmu.describer);
    let describer = describer.to_str().ok_or("non-UTF-8 path")?;
    let xml = output(describer, &[])?;
    let html = output(describer, &["--html"])?;
    let library = std::fs::read(release.join(fmu.library)).map_err(|e| format!("{}: {e}", fmu.library))?;
    let dir = root().join("target/fmu");
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.fmu", fmu.identifier));
    let tmp = dir.join(format!(".{}.fmu.partial", fmu.identifier));
    let file = std::fs::File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated).unix_permissions(0o644);
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), &xml),
        (format!("binaries/linux64/{}.so", fmu.identifier), &library),
        ("documentation/index.html".into(), &html),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options).map_err(|e| e.to_string())?;
        zip.write_all(bytes).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, &path).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("xtask: wrote {}", path.display());
    Ok(path)
}

fn fmus() -> Result {
    build_fmu_crates()?;
    for fmu in &FMUS {
        package(fmu)?;
    }
    Ok(())
}

/// A venv under target/ with the pinned packages of tests/requirements.txt.
fn python_venv() -> Result<PathBuf> {
    let venv = root().join("target/venv");
    let python = venv.join("bin/python");
    let stamp = venv.join(".requirements");
    let requirements = std::fs::read_to_string(root().join("tests/requirements.txt")).map_err(|e| format!("tests/requirements.txt: {e}"))?;
    if python.exists() && std::fs::read_to_string(&stamp).ok().as_deref() == Some(requirements.as_str()) {
        return Ok(python);
    }
    let venv_str = venv.to_str().ok_or("non-UTF-8 path")?;
    if run("python3", &["-m", "venv", "--clear", venv_str]).is_err() {
        // Debian's python3 has no ensurepip without python3-venv.
        apt_install(&["python3-venv"])?;
        run("python3", &["-m", "venv", "--clear", venv_str])?;
    }
    let python_str = python.to_str().ok_or("non-UTF-8 path")?;
    run(python_str, &["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "-r", "tests/requirements.txt"])?;
    std::fs::write(&stamp, requirements).map_err(|e| e.to_string())?;
    Ok(python)
}

/// Every test. Everything is built in the release profile, so tests, binaries, benchmarks and
/// FMUs share one set of artifacts instead of compiling the tree twice.
fn test() -> Result {
    // The FMUs first: the FMU benchmark (run once as a test) and pytest load them.
    fmus()?;
    run(&cargo(), &["test", "--release", "--workspace", "--all-targets"])?;
    let python = python_venv()?;
    run(python.to_str().ok_or("non-UTF-8 path")?, &["-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"])
}

/// The main job: the paper's figures through the FMUs.
fn paper(args: &[String]) -> Result {
    fmus()?;
    let mut cosim = vec!["run", "--release", "--quiet", "-p", "cosim", "--", "paper", "--via-fmu"];
    let out = args.iter().position(|a| a == "--out").and_then(|i| args.get(i + 1)).map(String::as_str).unwrap_or("out/paper");
    cosim.extend(["--out", out]);
    run(&cargo(), &cosim)
}

fn usage() -> String {
    "usage: cargo xtask <task>\n\n  fmus                 package target/fmu/Delphin2DepthPitch.fmu and MpcDepthPitch.fmu\n  test                 run every test (what CI runs)\n  paper [--out DIR]    package the FMUs and reproduce the paper through them (default out/paper)\n".into()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("fmus") => fmus(),
        Some("test") => test(),
        Some("paper") => paper(&args[1..]),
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
