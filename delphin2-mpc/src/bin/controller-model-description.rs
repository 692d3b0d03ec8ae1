//! Prints the controller FMU's `modelDescription.xml` (FMI 2.0, or `--fmi 3`), or with `--html`
//! its documentation page (used by `cargo xtask fmus` to package the FMUs).
fn main() -> std::process::ExitCode {
    fmu_export::describe::main::<delphin2_mpc::fmu::ControllerFmu>()
}
