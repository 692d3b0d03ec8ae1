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

mod platforms;
mod wine;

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
    let apt = |args: &[&str]| -> Result {
        // No questions: CI has no terminal.
        let status = Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map_err(|e| format!("cannot start apt-get: {e}"))?;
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

/// The crates whose shared libraries are the FMUs' binaries, with their C API compiled in.
const FMU_BUILD: [&str; 6] =
    ["-p", "fmu-plant", "-p", "fmu-controller", "--features", "fmu-plant/fmi-export,fmu-controller/fmi-export"];

/// Builds the FMU binaries for each platform. linux64 is always built: its small programs
/// print the model descriptions, and this host runs them.
fn build_fmu_binaries(platforms: &[Platform]) -> Result {
    ensure_libclang()?;
    Platform::Linux64.build(&FMU_BUILD)?;
    for platform in platforms.iter().filter(|p| **p != Platform::Linux64) {
        platform.build(&FMU_BUILD)?;
    }
    Ok(())
}

struct Fmu {
    identifier: &'static str,
    /// The crate's library name (`lib_name` of its cdylib).
    library: &'static str,
    describer: &'static str,
    /// Golden files of tests/golden/ shipped as the model's own reference under
    /// `extra/reference/`, with what produced them.
    references: &'static [&'static str],
    reference_readme: &'static str,
}

const FMUS: [Fmu; 2] = [
    Fmu {
        identifier: "Delphin2DepthPitch",
        library: "fmu_plant",
        describer: "plant-model-description",
        references: &["thrust_table.csv", "plant_thrust_table.csv"],
        reference_readme: "Reference results of Delphin2DepthPitch.\n\nplant_thrust_table.csv: the plant alone, default parameters, sigma_z = sigma_theta = 1e-3, seed = 0,\nstepped every 0.1 s from 0 to 60 s with the thrusts of thrust_table.csv (each row held until the next).\nColumns: t, the thrusts applied over the step from t, and the outputs at t. Floats are written in the\nshortest form that reads back to the same bits: a master that reproduces this file exactly runs the FMU\nas its authors do.\n",
    },
    Fmu {
        identifier: "MpcDepthPitch",
        library: "fmu_controller",
        describer: "controller-model-description",
        references: &["full_state_noise_free.csv", "polynomial_sigma_1e-3_seed_0.csv"],
        reference_readme: "Reference results of MpcDepthPitch in closed loop with Delphin2DepthPitch (default parameters, 0.1 s,\n0 to 120 s, depth step to z_ref = 1 m, theta_ref = 0), Gauss-Seidel order: read the plant, set the\ncontroller's inputs, read its command, set it on the plant, step the plant, step the controller.\n\nfull_state_noise_free.csv: feedback = 0 (full state: the true z, w, theta, q), no measurement noise.\npolynomial_sigma_1e-3_seed_0.csv: feedback = 2 (polynomial filter on z_meas, theta_meas), plant\nsigma_z = sigma_theta = 1e-3, seed = 0.\n\nColumns: t, plant outputs at t, set-points, the controller's command computed at t (T_vf, T_vr, dT_vf,\ndT_vr) and qp_iterations. Floats are written in the shortest form that reads back to the same bits.\nA Jacobi master (every FMU steps, then outputs are passed on) gives the same loop with one sample of\ncommand delay instead.\n",
    },
];

/// The FMI versions each FMU is packaged in: FMI 2.0 at `target/fmu/`, FMI 3.0 at
/// `target/fmu/fmi3/`, with the same binaries (one library exports both APIs).
#[derive(Clone, Copy, PartialEq, Eq)]
enum FmiVersion {
    V2,
    V3,
}

impl FmiVersion {
    fn number(self) -> &'static str {
        match self {
            FmiVersion::V2 => "2",
            FmiVersion::V3 => "3",
        }
    }

    /// Where this version's FMUs go under `base`: FMI 2.0 in it, FMI 3.0 in `fmi3/`.
    fn dir(self, base: &Path) -> PathBuf {
        match self {
            FmiVersion::V2 => base.to_path_buf(),
            FmiVersion::V3 => base.join("fmi3"),
        }
    }

    /// The platform's folder under `binaries/`; None where the version names none.
    fn platform_folder(self, platform: Platform) -> Option<&'static str> {
        match self {
            FmiVersion::V2 => platform.folder(),
            FmiVersion::V3 => Some(platform.folder3()),
        }
    }
}

/// The checked binaries of an FMU, one per platform: (platform, bytes).
fn checked_binaries(fmu: &Fmu, platforms: &[Platform]) -> Result<Vec<(Platform, Vec<u8>)>> {
    let mut binaries = Vec::new();
    for platform in platforms {
        let library = platform.shipped(fmu.library)?;
        let facts = platform.check(&library)?;
        eprintln!("xtask: {} {}: {facts}", fmu.identifier, platform.name());
        binaries.push((*platform, std::fs::read(&library).map_err(|e| format!("{}: {e}", library.display()))?));
    }
    Ok(binaries)
}

fn package(fmu: &Fmu, version: FmiVersion, binaries: &[(Platform, Vec<u8>)], base: &Path) -> Result<PathBuf> {
    let describer = Platform::Linux64.release_dir().join(fmu.describer);
    let describer = describer.to_str().ok_or("non-UTF-8 path")?;
    let xml = capture(describer, &["--fmi", version.number()])?;
    let html = capture(describer, &["--html"])?;
    let dir = version.dir(base);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let path = dir.join(format!("{}.fmu", fmu.identifier));
    let mut entries: Vec<(String, Vec<u8>)> = vec![("modelDescription.xml".into(), xml)];
    for (platform, bytes) in binaries {
        // aarch64 goes into the FMI 3.0 archives only.
        let Some(folder) = version.platform_folder(*platform) else { continue };
        entries.push((format!("binaries/{folder}/{}.{}", fmu.identifier, platform.extension()), bytes.clone()));
    }
    entries.push(("documentation/index.html".into(), html));
    entries.push(("extra/reference/README.txt".into(), fmu.reference_readme.as_bytes().to_vec()));
    for name in fmu.references {
        let golden = root().join("tests/golden").join(name);
        let bytes = std::fs::read(&golden).map_err(|e| format!("{}: {e}", golden.display()))?;
        entries.push((format!("extra/reference/{name}"), bytes));
    }
    write_zip(&path, entries)?;
    Ok(path)
}

/// Writes a zip archive to a temporary name beside `path`, then renames it into place.
fn write_zip(path: &Path, entries: Vec<(String, Vec<u8>)>) -> Result {
    let name = path.file_name().and_then(|n| n.to_str()).ok_or("non-UTF-8 path")?;
    let tmp = path.with_file_name(format!(".{name}.partial"));
    let file = std::fs::File::create(&tmp).map_err(|e| format!("{}: {e}", tmp.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let deflated = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    // The binaries are stored (the standard allows store and deflate): every importer unpacks
    // the binary each time it loads the FMU, and inflating it was most of the cost of a load
    // (a `cosim sweep --via-fmu` pays it per process, fmpy per simulation).
    let stored = deflated.compression_method(zip::CompressionMethod::Stored);
    for (name, bytes) in entries {
        let options = if name.starts_with("binaries/") { stored } else { deflated };
        zip.start_file(name.as_str(), options).map_err(|e| e.to_string())?;
        zip.write_all(&bytes).map_err(|e| e.to_string())?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display()))?;
    eprintln!("xtask: wrote {}", path.display());
    Ok(())
}

/// `cargo xtask fmus [--platforms linux64,win64,aarch64-linux]`: both FMUs in FMI 2.0 and FMI 3.0 with a
/// binary for each platform (default: all), and the SSP system that holds the FMI 2.0 pair.
fn fmus(platforms: &[Platform]) -> Result {
    let packaged = fmus_into(platforms, &root().join("target/fmu"))?;
    // The SSP system holds the FMI 2.0 pair, which every SSP tool reads.
    ssp(&packaged)
}

/// Both FMUs in both versions with a binary for each of `platforms`, under `base`; the FMI
/// 2.0 pair's paths.
fn fmus_into(platforms: &[Platform], base: &Path) -> Result<Vec<PathBuf>> {
    build_fmu_binaries(platforms)?;
    let mut packaged = Vec::new();
    for fmu in &FMUS {
        let binaries = checked_binaries(fmu, platforms)?;
        packaged.push(package(fmu, FmiVersion::V2, &binaries, base)?);
        package(fmu, FmiVersion::V3, &binaries, base)?;
    }
    Ok(packaged)
}

/// The value of `--platforms` in `args`, or every platform.
fn platforms_of(args: &[String]) -> Result<Vec<Platform>> {
    let mut list = None;
    let mut words = args.iter();
    while let Some(a) = words.next() {
        if a == "--platforms" {
            list = Some(words.next().ok_or("--platforms needs a list, e.g. linux64,win64,aarch64-linux")?.as_str());
        } else if let Some(l) = a.strip_prefix("--platforms=") {
            list = Some(l);
        } else {
            return Err(format!("`cargo xtask fmus`: unknown argument `{a}`\n\n{}", usage()));
        }
    }
    list.map_or(Ok(platforms::ALL.to_vec()), platforms::parse_list)
}

/// The closed loop as wired in the SSP system: (from component, connector, to component,
/// connector). The paper scenario feeds the controller the measured depth and pitch; the rates
/// are the true ones (only full-state feedback uses them).
const SSP_CONNECTIONS: [(&str, &str, &str, &str); 6] = [
    ("plant", "z_meas", "controller", "z_meas"),
    ("plant", "theta_meas", "controller", "theta_meas"),
    ("plant", "w", "controller", "w_meas"),
    ("plant", "q", "controller", "q_meas"),
    ("controller", "T_vf", "plant", "T_vf"),
    ("controller", "T_vr", "plant", "T_vr"),
];

/// The paper's Fig. 7 scenario as each component's parameter set: (component, name, SSV type,
/// value). The set-points are controller inputs that nothing is connected to.
const SSP_PARAMETERS: [(&str, &str, &str, &str); 8] = [
    ("plant", "sigma_z", "Real", "0.001"),
    ("plant", "sigma_theta", "Real", "0.001"),
    ("plant", "seed", "Integer", "0"),
    // libcosim 0.11 reads no FMI 2.0 Enumeration: the mode goes to its Integer view (an alias).
    ("controller", "feedback_index", "Integer", "2"),
    ("controller", "sigma_z_model", "Real", "0.001"),
    ("controller", "sigma_theta_model", "Real", "0.001"),
    ("controller", "z_ref", "Real", "1"),
    ("controller", "theta_ref", "Real", "0"),
];

/// `SystemStructure.ssd` (SSP 1.0) of the closed loop, with libcosim's fixed-step annotation
/// (libcosim matches the prefixes `ssd:`, `ssc:`, `ssv:`, `osp:` literally).
fn system_structure() -> String {
    let components = [("plant", FMUS[0].identifier), ("controller", FMUS[1].identifier)];
    let mut xml = String::from(concat!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n",
        "<ssd:SystemStructureDescription name=\"DepthPitchLoop\" version=\"1.0\"\n",
        "    xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\"\n",
        "    xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\"\n",
        "    xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"\n",
        "    xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\">\n",
        "  <ssd:System name=\"DepthPitchLoop\" description=\"Delphin2 depth/pitch plant and MPC controller in closed loop; parameters of the paper's Fig. 7 (polynomial feedback, sigma_n = 1e-3, seed 0)\">\n",
        "    <ssd:Elements>\n",
    ));
    for (name, identifier) in components {
        xml.push_str(&format!("      <ssd:Component name=\"{name}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{identifier}.fmu\">\n        <ssd:Connectors>\n"));
        for (from, out, to, input) in SSP_CONNECTIONS {
            if from == name {
                xml.push_str(&format!(
                    "          <ssd:Connector name=\"{out}\" kind=\"output\"><ssc:Real/></ssd:Connector>\n"
                ));
            }
            if to == name {
                xml.push_str(&format!(
                    "          <ssd:Connector name=\"{input}\" kind=\"input\"><ssc:Real/></ssd:Connector>\n"
                ));
            }
        }
        xml.push_str("        </ssd:Connectors>\n        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n              <ssv:ParameterSet version=\"1.0\" name=\"paper-fig7\">\n                <ssv:Parameters>\n");
        for (component, parameter, kind, value) in SSP_PARAMETERS {
            if component == name {
                xml.push_str(&format!("                  <ssv:Parameter name=\"{parameter}\"><ssv:{kind} value=\"{value}\"/></ssv:Parameter>\n"));
            }
        }
        xml.push_str("                </ssv:Parameters>\n              </ssv:ParameterSet>\n            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n      </ssd:Component>\n");
    }
    xml.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, out, to, input) in SSP_CONNECTIONS {
        xml.push_str(&format!("      <ssd:Connection startElement=\"{from}\" startConnector=\"{out}\" endElement=\"{to}\" endConnector=\"{input}\"/>\n"));
    }
    xml.push_str(concat!(
        "    </ssd:Connections>\n",
        "  </ssd:System>\n",
        "  <ssd:DefaultExperiment startTime=\"0\" stopTime=\"120\">\n",
        "    <ssd:Annotations>\n",
        "      <ssc:Annotation type=\"com.opensimulationplatform\">\n",
        "        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=\"0.1\"/></osp:Algorithm>\n",
        "      </ssc:Annotation>\n",
        "    </ssd:Annotations>\n",
        "  </ssd:DefaultExperiment>\n",
        "</ssd:SystemStructureDescription>\n",
    ));
    xml
}

/// `target/fmu/DepthPitchLoop.ssp`: the SSD at the root, both FMUs under resources/.
fn ssp(fmus: &[PathBuf]) -> Result {
    let mut entries: Vec<(String, Vec<u8>)> = vec![("SystemStructure.ssd".into(), system_structure().into_bytes())];
    for path in fmus {
        let name = path.file_name().and_then(|n| n.to_str()).ok_or("non-UTF-8 path")?;
        entries
            .push((format!("resources/{name}"), std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?));
    }
    write_zip(&root().join("target/fmu/DepthPitchLoop.ssp"), entries)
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
    phase(3, PHASES, "the Rust tests (unit, integration, benches as tests)", started);
    run(&cargo(), &["test", "--release", "--workspace", "--all-targets"])?;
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
/// deliberate change of behaviour: the commit that does it says why.
fn golden() -> Result {
    run(&cargo(), &["build", "--release", "-p", "cosim"])?;
    let dir = root().join("tests/golden");
    let cases = std::fs::read_to_string(dir.join("cases.txt")).map_err(|e| format!("tests/golden/cases.txt: {e}"))?;
    let scratch = root().join("target/golden");
    let cosim = root().join("target/release/cosim");
    let cosim = cosim.to_str().ok_or("non-UTF-8 path")?;
    for line in cases.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')) {
        let (file, command) =
            line.split_once(':').ok_or_else(|| format!("tests/golden/cases.txt: `{line}` is not `file: command`"))?;
        let mut args: Vec<&str> = command.split_whitespace().collect();
        let written = match args.first() {
            Some(&"run") => "trajectory.csv",
            Some(&"plant") => "plant.csv",
            Some(&"tune-filter") => "tune.csv",
            _ => {
                return Err(format!(
                    "tests/golden/cases.txt: `{line}`: only `run`, `plant` and `tune-filter` write golden files"
                ))
            }
        };
        let out = scratch.join(file.trim());
        let out_str = out.to_str().ok_or("non-UTF-8 path")?.to_string();
        args.extend(["--out", &out_str]);
        capture(cosim, &args)?;
        std::fs::copy(out.join(written), dir.join(file.trim())).map_err(|e| format!("{}: {e}", file.trim()))?;
        eprintln!("xtask: wrote tests/golden/{}", file.trim());
    }
    Ok(())
}

fn usage() -> String {
    "usage: cargo xtask <task>\n\n  fmus [--platforms linux64,win64,aarch64-linux]\n                       package target/fmu/Delphin2DepthPitch.fmu and MpcDepthPitch.fmu (FMI 2.0)\n                       and target/fmu/fmi3/ (FMI 3.0) with a binary for each platform (default:\n                       all; aarch64-linux in FMI 3.0 only)\n  test                 run every test (what CI runs)\n  paper [--out DIR]    package the FMUs with this host's binary in target/fmu-paper and reproduce\n                       the paper through them (default out/paper)\n  golden               rewrite tests/golden/ from the in-process runs (a deliberate change only)\n  lint                 cargo fmt --check and clippy -D warnings (cargo xtask test runs it first)\n".into()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("fmus") => platforms_of(&args[1..]).and_then(|p| fmus(&p)),
        Some("test") => test(),
        Some("paper") => paper(&args[1..]),
        Some("golden") => golden(),
        Some("lint") => lint(),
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
