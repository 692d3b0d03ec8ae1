//! The describer program of a model, which `cargo xtask fmus` runs to package its FMUs.

use crate::{check_table, documentation, fmi2, fmi3, Model};

/// The `main` of a model's describer program, which `cargo xtask fmus` runs to package the
/// FMUs: prints `modelDescription.xml` for FMI 2.0, or with `--fmi 3` for FMI 3.0, or with
/// `--html` the documentation page. A table that [`check_table`] refuses is packaged in no form.
pub fn main<M: Model>() -> std::process::ExitCode {
    if let Err(e) = check_table(M::variables()) {
        eprintln!("{}: {e}", M::INFO.model_identifier);
        return std::process::ExitCode::FAILURE;
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let text = match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        [] | ["--fmi", "2"] => fmi2::description::model_description_xml::<M>(),
        ["--fmi", "3"] => fmi3::description::model_description_xml::<M>(),
        ["--html"] => documentation::documentation_html::<M>(),
        other => {
            eprintln!("usage: [--fmi 2|3 | --html] (got {other:?})");
            return std::process::ExitCode::from(2);
        }
    };
    print!("{text}");
    std::process::ExitCode::SUCCESS
}
