//! Prints the controller FMU's `modelDescription.xml`, or with `--html` its documentation
//! page (used by `cargo xtask fmus` to package the FMU).
fn main() {
    if std::env::args().any(|a| a == "--html") {
        print!("{}", fmu_controller::fmu::documentation_html());
    } else {
        print!("{}", fmu_controller::fmu::model_description_xml());
    }
}
