//! The FMUs built and packaged: both models in FMI 2.0 and 3.0, a binary for each platform.

use super::*;

/// The crates whose shared libraries are the FMUs' binaries, with their C API compiled in.
const FMU_BUILD: [&str; 6] =
    ["-p", "delphin2-plant", "-p", "delphin2-mpc", "--features", "delphin2-plant/c-api,delphin2-mpc/c-api"];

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

pub(crate) struct Fmu {
    pub(crate) identifier: &'static str,
    /// The crate's library name (`lib_name` of its cdylib).
    library: &'static str,
    describer: &'static str,
    /// Golden files of tests/golden/ shipped as the model's own reference under
    /// `extra/reference/`, with what produced them.
    references: &'static [&'static str],
    reference_readme: &'static str,
}

pub(crate) const FMUS: [Fmu; 2] = [
    Fmu {
        identifier: "Delphin2DepthPitch",
        library: "delphin2_plant",
        describer: "plant-model-description",
        references: &["thrust_table.csv", "plant_thrust_table.csv"],
        reference_readme: "Reference results of Delphin2DepthPitch.\n\nplant_thrust_table.csv: the plant alone, \
                           default parameters, sigma_z = sigma_theta = 1e-3, seed = 0,\nstepped every 0.1 s from 0 to \
                           60 s with the thrusts of thrust_table.csv (each row held until the next).\nColumns: t, the \
                           thrusts applied over the step from t, and the outputs at t. Floats are written in \
                           the\nshortest form that reads back to the same bits: a master that reproduces this file \
                           exactly runs the FMU\nas its authors do.\n",
    },
    Fmu {
        identifier: "MpcDepthPitch",
        library: "delphin2_mpc",
        describer: "controller-model-description",
        references: &["full_state_noise_free.csv", "polynomial_sigma_1e-3_seed_0.csv"],
        reference_readme: "Reference results of MpcDepthPitch in closed loop with Delphin2DepthPitch (default \
                           parameters, 0.1 s,\n0 to 120 s, depth step to z_ref = 1 m, theta_ref = 0), Gauss-Seidel \
                           order: read the plant, set the\ncontroller's inputs, read its command, set it on the plant, \
                           step the plant, step the controller.\n\nfull_state_noise_free.csv: feedback = 0 (full \
                           state: the true z, w, theta, q), no measurement noise.\npolynomial_sigma_1e-3_seed_0.csv: \
                           feedback = 2 (polynomial filter on z_meas, theta_meas), plant\nsigma_z = sigma_theta = \
                           1e-3, seed = 0.\n\nColumns: t, plant outputs at t, set-points, the controller's command \
                           computed at t (T_vf, T_vr, dT_vf,\ndT_vr) and qp_iterations. Floats are written in the \
                           shortest form that reads back to the same bits.\nA Jacobi master (every FMU steps, then \
                           outputs are passed on) gives the same loop with one sample of\ncommand delay instead.\n",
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
pub(crate) fn write_zip(path: &Path, entries: Vec<(String, Vec<u8>)>) -> Result {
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
pub(crate) fn fmus(platforms: &[Platform]) -> Result {
    let packaged = fmus_into(platforms, &root().join("target/fmu"))?;
    // The SSP system holds the FMI 2.0 pair, which every SSP tool reads.
    ssp::ssp(&packaged)
}

/// Both FMUs in both versions with a binary for each of `platforms`, under `base`; the FMI
/// 2.0 pair's paths.
pub(crate) fn fmus_into(platforms: &[Platform], base: &Path) -> Result<Vec<PathBuf>> {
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
pub(crate) fn platforms_of(args: &[String]) -> Result<Vec<Platform>> {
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
    list.map_or_else(|| Ok(platforms::ALL.to_vec()), platforms::parse_list)
}
