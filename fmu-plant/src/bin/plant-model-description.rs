//! Prints the plant FMU's `modelDescription.xml`, or with `--html` its documentation page
//! (used by `cargo xtask fmus` to package the FMU).
fn main() {
    if std::env::args().any(|a| a == "--html") {
        print!("{}", fmi2_export::description::documentation_html::<fmu_plant::fmu::PlantFmu>());
    } else {
        print!("{}", fmi2_export::description::model_description_xml::<fmu_plant::fmu::PlantFmu>());
    }
}
