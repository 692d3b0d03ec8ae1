//! The platforms an FMU carries a binary for: how each is cross-built here, and the checks
//! that the binary keeps its promises (the oldest glibc it needs, the DLLs it imports, no
//! debug sections, the FMI entry points exported).

use crate::{apt_install, capture, root, venv, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// An FMI 2.0 platform folder and the Rust target that builds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    /// `binaries/linux64/`: x86-64 Linux, linked against glibc 2.17 (manylinux2014's floor,
    /// the oldest Rust's standard library supports) by zig's linker.
    Linux64,
    /// `binaries/win64/`: x86-64 Windows, mingw-w64's linker, the C runtime linked statically
    /// so the DLL imports only Windows' own DLLs.
    Win64,
    /// `binaries/aarch64-linux/`, FMI 3.0 only (FMI 2.0 names no folder for it): 64-bit Arm
    /// Linux, glibc 2.17 (its first release for aarch64), zig's linker as for linux64.
    Aarch64Linux,
}

pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Aarch64Linux];

/// The newest glibc symbol version a Linux binary may need.
pub const GLIBC_FLOOR: (u32, u32) = (2, 17);

/// The DLLs every Windows 10 or later has, which a DLL of ours may import. `api-ms-win-*`
/// API sets are Windows' own too.
const WINDOWS_SYSTEM_DLLS: [&str; 9] = [
    "kernel32.dll",
    "ntdll.dll",
    "msvcrt.dll",
    "userenv.dll",
    "ws2_32.dll",
    "bcryptprimitives.dll",
    "advapi32.dll",
    "bcrypt.dll",
    "shell32.dll",
];

/// C library functions whose last bits differ between C libraries (glibc, mingw-w64's
/// libmingwex, msvcrt.dll): the models compute them with the `libm` crate, so no binary may
/// take one from its platform.
const PLATFORM_MATH: [&str; 56] = [
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh", "atanh", "exp",
    "exp2", "exp10", "expm1", "log", "log2", "log10", "log1p", "pow", "hypot", "cbrt", "sincos", "fma", "erf", "erfc",
    "lgamma", "tgamma", "sinf", "cosf", "tanf", "asinf", "acosf", "atanf", "atan2f", "sinhf", "coshf", "tanhf", "expf",
    "exp2f", "expm1f", "logf", "log2f", "log10f", "log1pf", "powf", "hypotf", "cbrtf", "sincosf", "fmaf", "erff",
    "lgammaf", "tgammaf", "exp10f",
];

/// The C functions of FMI 2.0 co-simulation (34) and of all of FMI 3.0 (75), as the standards'
/// headers declare them: every binary must export each (`export_fmi2!` and `export_fmi3!`
/// check each against the header's type; this checks that none is missing).
const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2CancelStep",
    "fmi2DeSerializeFMUstate",
    "fmi2DoStep",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2FreeFMUstate",
    "fmi2FreeInstance",
    "fmi2GetBoolean",
    "fmi2GetBooleanStatus",
    "fmi2GetDirectionalDerivative",
    "fmi2GetFMUstate",
    "fmi2GetInteger",
    "fmi2GetIntegerStatus",
    "fmi2GetReal",
    "fmi2GetRealOutputDerivatives",
    "fmi2GetRealStatus",
    "fmi2GetStatus",
    "fmi2GetString",
    "fmi2GetStringStatus",
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2Instantiate",
    "fmi2Reset",
    "fmi2SerializeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SetBoolean",
    "fmi2SetDebugLogging",
    "fmi2SetFMUstate",
    "fmi2SetInteger",
    "fmi2SetReal",
    "fmi2SetRealInputDerivatives",
    "fmi2SetString",
    "fmi2SetupExperiment",
    "fmi2Terminate",
];
const FMI3_FUNCTIONS: [&str; 75] = [
    "fmi3ActivateModelPartition",
    "fmi3CompletedIntegratorStep",
    "fmi3DeserializeFMUState",
    "fmi3DoStep",
    "fmi3EnterConfigurationMode",
    "fmi3EnterContinuousTimeMode",
    "fmi3EnterEventMode",
    "fmi3EnterInitializationMode",
    "fmi3EnterStepMode",
    "fmi3EvaluateDiscreteStates",
    "fmi3ExitConfigurationMode",
    "fmi3ExitInitializationMode",
    "fmi3FreeFMUState",
    "fmi3FreeInstance",
    "fmi3GetAdjointDerivative",
    "fmi3GetBinary",
    "fmi3GetBoolean",
    "fmi3GetClock",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetContinuousStates",
    "fmi3GetDirectionalDerivative",
    "fmi3GetEventIndicators",
    "fmi3GetFMUState",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt16",
    "fmi3GetInt32",
    "fmi3GetInt64",
    "fmi3GetInt8",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetOutputDerivatives",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3GetString",
    "fmi3GetUInt16",
    "fmi3GetUInt32",
    "fmi3GetUInt64",
    "fmi3GetUInt8",
    "fmi3GetVariableDependencies",
    "fmi3GetVersion",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateScheduledExecution",
    "fmi3Reset",
    "fmi3SerializeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SetBinary",
    "fmi3SetBoolean",
    "fmi3SetClock",
    "fmi3SetContinuousStates",
    "fmi3SetDebugLogging",
    "fmi3SetFMUState",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt16",
    "fmi3SetInt32",
    "fmi3SetInt64",
    "fmi3SetInt8",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3SetString",
    "fmi3SetTime",
    "fmi3SetUInt16",
    "fmi3SetUInt32",
    "fmi3SetUInt64",
    "fmi3SetUInt8",
    "fmi3Terminate",
    "fmi3UpdateDiscreteStates",
];

fn standard_functions() -> Vec<&'static str> {
    FMI2_FUNCTIONS.into_iter().chain(FMI3_FUNCTIONS).collect()
}

/// Debug information is what made the binaries 6–8 MB. The Windows linker strips it and keeps
/// the symbol table; zig's linker, asked to strip debug information, drops the symbol table
/// too, so the Linux binaries are linked whole and stripped by [`Platform::shipped`].
fn no_debug_info(platform: Platform) -> [(&'static str, &'static str); 2] {
    let strip = match platform {
        Platform::Linux64 | Platform::Aarch64Linux => "none",
        Platform::Win64 => "debuginfo",
    };
    [("CARGO_PROFILE_RELEASE_DEBUG", "false"), ("CARGO_PROFILE_RELEASE_STRIP", strip)]
}

impl Platform {
    pub fn parse(name: &str) -> Result<Self> {
        ALL.into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| format!("unknown platform `{name}`: one of {}", ALL.map(Platform::name).join(", ")))
    }

    /// What `--platforms` calls it: the FMI 2.0 folder, or FMI 3.0's tuple where FMI 2.0 has none.
    pub fn name(self) -> &'static str {
        self.folder().unwrap_or_else(|| self.folder3())
    }

    /// The folder under `binaries/` in FMI 2.0, if it names one.
    pub fn folder(self) -> Option<&'static str> {
        match self {
            Platform::Linux64 => Some("linux64"),
            Platform::Win64 => Some("win64"),
            Platform::Aarch64Linux => None,
        }
    }

    /// The folder under `binaries/` in FMI 3.0 (its platform tuple).
    pub fn folder3(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-linux",
            Platform::Win64 => "x86_64-windows",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    /// The Rust target triple, which names the folder under `target/`.
    pub fn triple(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Aarch64Linux => "aarch64-unknown-linux-gnu",
        }
    }

    fn is_linux(self) -> bool {
        matches!(self, Platform::Linux64 | Platform::Aarch64Linux)
    }

    /// The binutils of this platform's binaries (`objdump`, `nm`, `objcopy`).
    fn binutils(self, tool: &str) -> String {
        match self {
            Platform::Linux64 => tool.to_string(),
            Platform::Win64 => format!("x86_64-w64-mingw32-{tool}"),
            Platform::Aarch64Linux => format!("aarch64-linux-gnu-{tool}"),
        }
    }

    pub fn extension(self) -> &'static str {
        if self.is_linux() {
            "so"
        } else {
            "dll"
        }
    }

    /// Where cargo puts the shared library of crate `lib_name` (underscores) for this platform.
    pub fn library(self, lib_name: &str) -> PathBuf {
        let file = if self.is_linux() { format!("lib{lib_name}.so") } else { format!("{lib_name}.dll") };
        self.release_dir().join(file)
    }

    /// The library of crate `lib_name` as it goes into the FMU: on Linux a copy with the debug
    /// sections stripped (`objcopy --strip-debug`, the symbol table kept), on Windows the
    /// linker's output.
    pub fn shipped(self, lib_name: &str) -> Result<PathBuf> {
        let built = self.library(lib_name);
        match self {
            Platform::Win64 => Ok(built),
            Platform::Linux64 | Platform::Aarch64Linux => {
                let dir = self.release_dir().join("shipped");
                std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
                let stripped = dir.join(built.file_name().ok_or("library without a file name")?);
                let from = built.to_str().ok_or("non-UTF-8 path")?;
                let to = stripped.to_str().ok_or("non-UTF-8 path")?;
                capture(&self.binutils("objcopy"), &["--strip-debug", from, to])?;
                Ok(stripped)
            }
        }
    }

    /// Where cargo puts a program of this platform.
    pub fn release_dir(self) -> PathBuf {
        root().join("target").join(self.triple()).join("release")
    }

    /// Installs what the platform's build needs and is missing, and says so.
    fn ensure_tools(self) -> Result<Vec<(String, String)>> {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => {
                if self == Platform::Aarch64Linux {
                    ensure_rust_target(self.triple())?;
                    if !has_program(&self.binutils("objdump")) {
                        apt_install(&["binutils-aarch64-linux-gnu"])?;
                    }
                }
                // cargo-zigbuild drives zig as the linker (and gives bindgen zig's glibc
                // headers); both are pinned Python packages.
                let python = venv("xtask/build-tools.txt")?;
                let bin = python.parent().ok_or("venv without bin/")?.to_path_buf();
                let path = std::env::var("PATH").unwrap_or_default();
                Ok(vec![("PATH".into(), format!("{}:{path}", bin.display()))])
            }
            Platform::Win64 => {
                ensure_rust_target(self.triple())?;
                if !has_program("x86_64-w64-mingw32-gcc") {
                    apt_install(&["gcc-mingw-w64-x86-64"])?;
                }
                // bindgen (fmi-sys) parses mingw's headers with the host's libclang, which then
                // does not find clang's own headers (mm_malloc.h) by itself.
                // libclang may be there without its headers (LIBCLANG_PATH, libclang1 alone).
                let include = match clang_include_dir() {
                    Ok(dir) => dir,
                    Err(_) => {
                        apt_install(&["libclang-dev"])?;
                        clang_include_dir()?
                    }
                };
                Ok(vec![
                    ("BINDGEN_EXTRA_CLANG_ARGS_x86_64_pc_windows_gnu".into(), format!("-I{}", include.display())),
                    ("CARGO_TARGET_X86_64_PC_WINDOWS_GNU_LINKER".into(), "x86_64-w64-mingw32-gcc".into()),
                ])
            }
        }
    }

    /// `cargo build --release` of `packages` with `features` for this platform, without debug
    /// information. `cargo_args` comes after the target.
    pub fn build(self, cargo_args: &[&str]) -> Result {
        let env = self.ensure_tools()?;
        let (program, mut args): (String, Vec<String>) = match self {
            Platform::Linux64 | Platform::Aarch64Linux => {
                let zigbuild = root().join("target/venv/bin/cargo-zigbuild");
                // The `.2.17` suffix tells zig which glibc to link against.
                (
                    zigbuild.display().to_string(),
                    vec!["zigbuild".into(), "--target".into(), format!("{}.2.17", self.triple())],
                )
            }
            Platform::Win64 => (crate::cargo(), vec!["build".into(), "--target".into(), self.triple().into()]),
        };
        args.push("--release".into());
        args.extend(cargo_args.iter().map(|a| a.to_string()));
        eprintln!("xtask: building for {} ({})", self.name(), self.triple());
        // zig prints its include directories relative to the working directory when they lie
        // below it (target/venv/… from the workspace root), and bindgen, which runs elsewhere,
        // then finds no stddef.h: from xtask/ they are absolute, and cargo still finds the
        // workspace.
        let cwd = if self.is_linux() { root().join("xtask") } else { root() };
        let mut command = Command::new(&program);
        command.args(&args).current_dir(cwd);
        for (key, value) in env.iter().map(|(k, v)| (k.as_str(), v.as_str())).chain(no_debug_info(self)) {
            command.env(key, value);
        }
        crate::status(&mut command, &program, &args)
    }

    /// Checks the promises of a binary built for this platform and returns one line that
    /// states them: size, what it needs of the system, no debug sections, the FMI exports.
    pub fn check(self, binary: &Path) -> Result<String> {
        let path = binary.to_str().ok_or("non-UTF-8 path")?;
        let size = std::fs::metadata(binary).map_err(|e| format!("{path}: {e}"))?.len();
        let objdump = &self.binutils("objdump");
        let headers = String::from_utf8_lossy(&capture(objdump, &["-h", path])?).into_owned();
        if let Some(section) = headers.split_whitespace().find(|w| w.starts_with(".debug")) {
            return Err(format!("{path} still has the debug section {section}"));
        }
        let needs = match self {
            Platform::Linux64 | Platform::Aarch64Linux => {
                let symbols = String::from_utf8_lossy(&capture(objdump, &["-T", path])?).into_owned();
                let private = String::from_utf8_lossy(&capture(objdump, &["-p", path])?).into_owned();
                // Version needs are listed as references even without a symbol; a tag that is
                // not a version (GLIBC_PRIVATE) is no interface any glibc release promises.
                let tags = format!("{symbols}\n{private}");
                if let Some(tag) = glibc_tags(&tags).into_iter().find(|t| parse_version(t).is_none()) {
                    return Err(format!("{path} needs GLIBC_{tag}, which no glibc release promises"));
                }
                let newest =
                    glibc_versions(&tags).into_iter().max().ok_or_else(|| format!("{path} needs no glibc at all?"))?;
                if newest > GLIBC_FLOOR {
                    return Err(format!(
                        "{path} needs GLIBC_{}.{}, newer than the {}.{} floor",
                        newest.0, newest.1, GLIBC_FLOOR.0, GLIBC_FLOOR.1
                    ));
                }
                let undefined =
                    symbols.lines().filter(|l| l.contains("*UND*")).filter_map(|l| l.split_whitespace().last());
                if let Some(f) = undefined.into_iter().find(|f| PLATFORM_MATH.contains(f)) {
                    return Err(format!(
                        "{path} takes `{f}` from the C library: its last bits differ between C libraries"
                    ));
                }
                // zig links its own compiler-rt, which defines some of them.
                defined_math(&capture(&self.binutils("nm"), &[path])?, path, "zig's compiler-rt")?;
                exported_fmi_functions(&symbols, self)?;
                format!("needs glibc {}.{} at most", newest.0, newest.1)
            }
            Platform::Win64 => {
                let private = String::from_utf8_lossy(&capture(objdump, &["-p", path])?).into_owned();
                let imports = imported_dlls(&private);
                if let Some(foreign) = imports.iter().find(|d| !is_windows_system_dll(d)) {
                    return Err(format!("{path} imports {foreign}, which Windows does not ship"));
                }
                for dll in &imports {
                    let functions = imported_functions(&private, dll);
                    if let Some(f) = functions.iter().find(|f| PLATFORM_MATH.contains(&f.as_str())) {
                        return Err(format!("{path} takes `{f}` from {dll}: its last bits differ from glibc's"));
                    }
                }
                // mingw-w64 links some of them in from its own libmingwex instead.
                defined_math(&capture(&self.binutils("nm"), &[path])?, path, "mingw-w64's libmingwex")?;
                exported_fmi_functions(&private, self)?;
                format!("imports {}", imports.join(", "))
            }
        };
        Ok(format!("{} KiB, {needs}, no debug sections", size.div_ceil(1024)))
    }
}

/// Parses `--platforms linux64,win64`.
pub fn parse_list(list: &str) -> Result<Vec<Platform>> {
    let mut platforms = Vec::new();
    for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
        let p = Platform::parse(name)?;
        if !platforms.contains(&p) {
            platforms.push(p);
        }
    }
    if platforms.is_empty() {
        return Err("--platforms names no platform".into());
    }
    Ok(platforms)
}

fn has_program(program: &str) -> bool {
    Command::new(program).arg("--version").output().is_ok_and(|o| o.status.success())
}

fn ensure_rust_target(triple: &str) -> Result {
    let installed = capture("rustup", &["target", "list", "--installed"]).unwrap_or_default();
    if String::from_utf8_lossy(&installed).lines().any(|l| l.trim() == triple) {
        return Ok(());
    }
    eprintln!("xtask: adding the Rust target {triple} with rustup");
    crate::run("rustup", &["target", "add", triple])
}

/// clang's resource include directory (`…/lib/clang/<version>/include`) of an installed LLVM.
fn clang_include_dir() -> Result<PathBuf> {
    let mut found = Vec::new();
    for llvm in std::fs::read_dir("/usr/lib").map_err(|e| format!("/usr/lib: {e}"))?.flatten() {
        if !llvm.file_name().to_string_lossy().starts_with("llvm-") {
            continue;
        }
        let Ok(versions) = std::fs::read_dir(llvm.path().join("lib/clang")) else { continue };
        for version in versions.flatten() {
            let include = version.path().join("include");
            if include.join("mm_malloc.h").exists() {
                found.push(include);
            }
        }
    }
    // The newest LLVM: llvm-14 after llvm-9.
    let version = |p: &PathBuf| -> Vec<u32> {
        p.components()
            .filter_map(|c| c.as_os_str().to_str())
            .flat_map(|c| c.trim_start_matches("llvm-").split('.').map(|n| n.parse().unwrap_or(0)).collect::<Vec<_>>())
            .collect()
    };
    found.sort_by_key(version);
    found.pop().ok_or_else(|| "no clang include directory (…/lib/clang/*/include) under /usr/lib/llvm-*".into())
}

/// Every `GLIBC_…` tag in `objdump` output, without the prefix.
fn glibc_tags(listing: &str) -> Vec<&str> {
    listing
        .split(|c: char| c.is_whitespace() || c == '(' || c == ')')
        .filter_map(|w| w.strip_prefix("GLIBC_"))
        .collect()
}

/// `(major, minor)` of a tag such as `2.2.5`; `None` for one that is not a version.
fn parse_version(tag: &str) -> Option<(u32, u32)> {
    let mut parts = tag.split('.').map(|p| p.parse::<u32>().ok());
    let major = parts.next()??;
    let minor = parts.next().unwrap_or(Some(0))?;
    parts.all(|p| p.is_some()).then_some((major, minor))
}

/// `(major, minor)` of every `GLIBC_x.y` version in `objdump` output.
fn glibc_versions(listing: &str) -> Vec<(u32, u32)> {
    glibc_tags(listing).into_iter().filter_map(parse_version).collect()
}

/// Fails if `nm`'s listing defines a function of [`PLATFORM_MATH`] (linked in from `origin`).
fn defined_math(nm: &[u8], path: &str, origin: &str) -> Result {
    let listing = String::from_utf8_lossy(nm);
    let defined = listing.lines().filter_map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
        [_, "T" | "t" | "W" | "w", name] => Some(name.to_string()),
        _ => None,
    });
    match defined.into_iter().find(|f| PLATFORM_MATH.contains(&f.as_str())) {
        Some(f) => Err(format!("{path} links {origin}'s `{f}`: its last bits differ from glibc's")),
        None => Ok(()),
    }
}

/// The `DLL Name:` lines of `objdump -p`.
fn imported_dlls(private_headers: &str) -> Vec<String> {
    let mut dlls: Vec<String> = private_headers
        .lines()
        .filter_map(|l| l.trim().strip_prefix("DLL Name:"))
        .map(|n| n.trim().to_string())
        .collect();
    dlls.sort_by_key(|d| d.to_ascii_lowercase());
    dlls.dedup_by_key(|d| d.to_ascii_lowercase());
    dlls
}

fn is_windows_system_dll(dll: &str) -> bool {
    let lower = dll.to_ascii_lowercase();
    lower.starts_with("api-ms-win-") || WINDOWS_SYSTEM_DLLS.contains(&lower.as_str())
}

/// The functions imported from `dll`: `objdump -p` lists them after its `DLL Name:` line as
/// `vma hint name` rows, up to the next blank line.
fn imported_functions(private_headers: &str, dll: &str) -> Vec<String> {
    let mut functions = Vec::new();
    let mut inside = false;
    for line in private_headers.lines() {
        let line = line.trim();
        if let Some(name) = line.strip_prefix("DLL Name:") {
            inside = name.trim().eq_ignore_ascii_case(dll);
        } else if line.is_empty() {
            inside = false;
        } else if inside {
            // `vma hint name`; the column header and the bound-to column are not.
            let words: Vec<&str> = line.split_whitespace().collect();
            if let [vma, hint, name] = words[..] {
                if vma.chars().all(|c| c.is_ascii_hexdigit()) && hint.chars().all(|c| c.is_ascii_digit()) {
                    functions.push(name.to_string());
                }
            }
        }
    }
    functions
}

/// Every function of both versions' APIs must be exported.
fn exported_fmi_functions(listing: &str, platform: Platform) -> Result {
    let exported: Vec<&str> = listing
        .split_whitespace()
        .filter(|w| w.starts_with("fmi") && w.chars().all(|c| c.is_ascii_alphanumeric()))
        .collect();
    match standard_functions().into_iter().find(|f| !exported.contains(f)) {
        Some(missing) => Err(format!("the {} binary does not export {missing}", platform.name())),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests;
