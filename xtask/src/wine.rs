//! The masters of the platform tests (tests/test_platforms.py): `cosim` built for win64, run
//! under wine so that `fmu-host` loads each FMU's `.dll`, and a plain-C master built natively,
//! for win64 (run under wine) and for aarch64 (run under qemu-aarch64 with Debian's aarch64 C
//! library). Returns the environment that tells pytest where they are.

use crate::platforms::Platform;
use crate::{apt_install, root, run, status, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Wine's variables for every run: our own prefix under target/, no debug chatter, and no
/// offer to install Mono or Gecko (which would wait for a click).
fn wine_env(prefix: &Path) -> [(&'static str, String); 3] {
    [
        ("WINEPREFIX", prefix.display().to_string()),
        ("WINEDEBUG", "-all".into()),
        ("WINEDLLOVERRIDES", "mscoree,mshtml=".into()),
    ]
}

/// Debian's wine64 package puts the loader in /usr/lib/wine (the `wine` package adds the
/// wrapper on PATH).
fn find_wine() -> Option<PathBuf> {
    let on_path = ["wine64", "wine"]
        .into_iter()
        .find(|w| Command::new(w).arg("--version").output().is_ok_and(|o| o.status.success()));
    on_path.map(PathBuf::from).or_else(|| Some(PathBuf::from("/usr/lib/wine/wine64")).filter(|p| p.exists()))
}

fn ensure_wine() -> Result<PathBuf> {
    if let Some(wine) = find_wine() {
        return Ok(wine);
    }
    apt_install(&["wine64"])?;
    find_wine().ok_or_else(|| "wine64 is installed but no wine loader was found".into())
}

fn path_str(path: &Path) -> Result<&str> {
    path.to_str().ok_or_else(|| format!("non-UTF-8 path {}", path.display()))
}

/// Builds the masters and the wine prefix; returns the environment for pytest.
pub fn prepare() -> Result<Vec<(String, String)>> {
    eprintln!("xtask: preparing the win64 tests (cosim.exe and a C master under wine)");
    let wine = ensure_wine()?;
    // cosim as a Windows program: the same loop and the same fmu-host that loads the FMUs.
    Platform::Win64.build(&["-p", "cosim", "--bin", "cosim"])?;
    let cosim_exe = Platform::Win64.release_dir().join("cosim.exe");

    let masters = root().join("target/c-master");
    std::fs::create_dir_all(&masters).map_err(|e| format!("{}: {e}", masters.display()))?;
    let source = "tests/c_master/master.c";
    let native = masters.join("master");
    let windows = masters.join("master.exe");
    let flags = ["-O2", "-std=c99", "-Wall", "-Wextra", "-Werror"];
    run("gcc", &[&flags[..], &["-o", path_str(&native)?, source, "-ldl", "-lm"]].concat())?;
    run("x86_64-w64-mingw32-gcc", &[&flags[..], &["-o", path_str(&windows)?, source]].concat())?;
    let (aarch64, qemu, sysroot) = prepare_aarch64(&masters, source, &flags)?;

    let prefix = root().join("target/wine");
    let system32 = prefix.join("drive_c/windows/system32");
    if !system32.join("kernel32.dll").exists() {
        eprintln!("xtask: creating the wine prefix {}", prefix.display());
        let mut boot = Command::new(&wine);
        boot.args(["wineboot", "--init"]).envs(wine_env(&prefix));
        status(&mut boot, path_str(&wine)?, &["wineboot", "--init"])?;
        // wineboot returns before the prefix's server has written everything.
        let server = wine.with_file_name("wineserver");
        let mut wait = Command::new(if server.exists() { server } else { PathBuf::from("wineserver") });
        wait.arg("--wait").envs(wine_env(&prefix));
        let _ = wait.status();
    }
    // Rust's standard library imports ProcessPrng from bcryptprimitives.dll, which wine 8
    // lacks (Windows 10 and later have it): a stand-in, for this prefix only.
    run(
        "x86_64-w64-mingw32-gcc",
        &[
            "-O2",
            "-shared",
            "-s",
            "-o",
            path_str(&system32.join("bcryptprimitives.dll"))?,
            "tests/wine/bcryptprimitives.c",
            "tests/wine/bcryptprimitives.def",
            "-ladvapi32",
        ],
    )?;

    let mut env: Vec<(String, String)> = wine_env(&prefix).into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    env.extend([
        ("WINE".into(), path_str(&wine)?.to_string()),
        ("COSIM_WIN64".into(), path_str(&cosim_exe)?.to_string()),
        ("C_MASTER".into(), path_str(&native)?.to_string()),
        ("C_MASTER_WIN64".into(), path_str(&windows)?.to_string()),
        ("C_MASTER_AARCH64".into(), path_str(&aarch64)?.to_string()),
        ("QEMU_AARCH64".into(), qemu),
        ("AARCH64_SYSROOT".into(), sysroot.into()),
        // Missing masters fail the platform tests instead of skipping them.
        ("PLATFORM_TESTS".into(), "required".into()),
    ]);
    Ok(env)
}

/// Debian's aarch64 C library (the loader and libc that qemu-aarch64 runs the master with).
const AARCH64_SYSROOT: &str = "/usr/aarch64-linux-gnu";

/// The C master for aarch64, linked by zig against glibc 2.17 like the FMUs' binaries, and
/// qemu-user with the aarch64 C library to run it: (master, qemu, sysroot).
fn prepare_aarch64(masters: &Path, source: &str, flags: &[&str]) -> Result<(PathBuf, String, &'static str)> {
    let qemu = "qemu-aarch64";
    let loader = Path::new(AARCH64_SYSROOT).join("lib/ld-linux-aarch64.so.1");
    let has_qemu = Command::new(qemu).arg("--version").output().is_ok_and(|o| o.status.success());
    if !has_qemu || !loader.exists() {
        apt_install(&["qemu-user", "libc6-arm64-cross"])?;
    }
    let master = masters.join("master-aarch64");
    let python = crate::venv("xtask/build-tools.txt")?;
    let zig_cc = [&["-m", "ziglang", "cc", "-target", "aarch64-linux-gnu.2.17"][..], flags].concat();
    run(path_str(&python)?, &[&zig_cc[..], &["-o", path_str(&master)?, source, "-ldl", "-lm"]].concat())?;
    Ok((master, qemu.into(), AARCH64_SYSROOT))
}
