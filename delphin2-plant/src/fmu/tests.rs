use super::*;

#[test]
fn model_description_declares_every_variable_with_unit_and_no_feedthrough() {
    let xml = fmu_export::fmi2::description::model_description_xml::<PlantFmu>();
    for v in VARIABLES.iter() {
        assert!(xml.contains(&format!("name=\"{}\"", v.name)), "{} missing", v.name);
    }
    // Every Real variable has a declared type, and every declared type a unit.
    for block in xml.split("<ScalarVariable ").skip(1) {
        let block = &block[..block.find("</ScalarVariable>").unwrap()];
        if block.contains("<Real") {
            let ty = block.split("declaredType=\"").nth(1).unwrap_or_else(|| panic!("no declared type in {block}"));
            let ty = &ty[..ty.find('"').unwrap()];
            let def = xml
                .split(&format!("<SimpleType name=\"{ty}\""))
                .nth(1)
                .unwrap_or_else(|| panic!("type {ty} undefined"));
            let def = &def[..def.find("</SimpleType>").unwrap()];
            assert!(def.contains("unit=\""), "type {ty} has no unit: {def}");
        }
    }
    assert!(xml.contains("displayUnit=\"deg\""));
    assert!(xml.contains("canHandleVariableCommunicationStepSize=\"true\""));
    assert!(xml.contains("dependencies=\"\""));
    assert_eq!(VARIABLES.iter().find(|v| v.name == "theta_meas").unwrap().value_reference, 26);
    assert_eq!(fmu_export::check_table(VARIABLES), Ok(()));
    if std::env::var_os("PRINT_XML").is_some() {
        println!("{xml}");
    }
}
