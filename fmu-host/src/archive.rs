//! What an FMU file holds, read without the importer: its model description and the archive of
//! what simulating it on this host needs.

use std::path::Path;

use fmi::fmi3;

use crate::{FmiVersion, HostError};

/// The modelDescription.xml of an FMU archive.
pub(crate) fn model_description_text(path: &Path) -> Result<String, HostError> {
    let io = |e: &dyn std::fmt::Display| HostError::Load(format!("{}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| io(&e))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| io(&e))?;
    let mut entry = zip.by_name("modelDescription.xml").map_err(|e| io(&e))?;
    let mut text = String::new();
    std::io::Read::read_to_string(&mut entry, &mut text).map_err(|e| io(&e))?;
    Ok(text)
}

/// The version from the root element's `fmiVersion`.
/// The version from the root element's `fmiVersion`, or the attribute's value that is neither.
pub(crate) fn fmi_version(xml: &str) -> Result<FmiVersion, Option<String>> {
    let value = attribute(xml.split("<fmiModelDescription").nth(1).unwrap_or(""), "fmiVersion");
    match value.as_deref() {
        Some(v) if v.starts_with("2.") => Ok(FmiVersion::V2),
        Some(v) if v.starts_with("3.") => Ok(FmiVersion::V3),
        _ => Err(value),
    }
}

/// The value of attribute `name` in the first tag of `tag_text` (quoted either way).
pub(crate) fn attribute(tag_text: &str, name: &str) -> Option<String> {
    let tag = &tag_text[..tag_text.find('>').unwrap_or(tag_text.len())];
    let at =
        tag.match_indices(&format!("{name}=")).find(|(i, _)| *i == 0 || tag[..*i].ends_with(char::is_whitespace))?.0;
    let quoted = &tag[at + name.len() + 1..];
    let quote = quoted.chars().next()?;
    let close = quoted[1..].find(quote)?;
    Some(quoted[1..1 + close].to_string())
}

/// Whether an output of `<ModelStructure>` lists dependencies or has no `dependencies`
/// attribute at all (which means every input): FMI 2.0's `<Outputs><Unknown …/>`, FMI 3.0's
/// `<Output …/>`.
pub(crate) fn outputs_depend_on_inputs(xml: &str) -> bool {
    let (start, end, tag) = match xml.find("<Outputs>") {
        Some(start) => (start, xml[start..].find("</Outputs>").map_or(xml.len(), |e| start + e), "<Unknown"),
        None => match xml.find("<ModelStructure") {
            Some(start) => (start, xml[start..].find("</ModelStructure>").map_or(xml.len(), |e| start + e), "<Output "),
            None => return false,
        },
    };
    xml[start..end].split(tag).skip(1).any(|rest| match attribute(rest, "dependencies") {
        None => true,
        Some(deps) => !deps.trim().is_empty(),
    })
}

/// The `binaries/` folder this host loads libraries from, in each version's naming.
pub(crate) fn host_platform(version: FmiVersion) -> &'static str {
    match version {
        FmiVersion::V2 if cfg!(windows) => "win64",
        FmiVersion::V2 if cfg!(target_os = "macos") => "darwin64",
        FmiVersion::V2 => "linux64",
        FmiVersion::V3 => fmi3::platform_folder(std::env::consts::OS, std::env::consts::ARCH).unwrap_or("x86_64-linux"),
    }
}

/// The FMU at `path` as an archive of what simulating it on this host needs, the compressed
/// bytes copied as they are: the importer unpacks every entry, and the other platforms'
/// binaries are most of an FMU's bytes, unpacked for every sweep and never loaded here.
pub(crate) fn archive_for_this_host(path: &Path, platform: &str) -> Result<Vec<u8>, HostError> {
    let io = |e: &dyn std::fmt::Display| HostError::Load(format!("{}: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(|e| io(&e))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| io(&e))?;
    let mut out = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| io(&e))?;
        // What a simulation reads: the model description, this platform's binary and the
        // resources. Documentation, sources, other platforms and `extra/` (our reference
        // trajectories, half a megabyte) would only be inflated and written to be ignored.
        let name = entry.name();
        let needed = name == "modelDescription.xml"
            || name.strip_prefix("binaries/").is_some_and(|rest| rest.starts_with(&format!("{platform}/")))
            || name.starts_with("resources/");
        if needed {
            out.raw_copy_file(entry).map_err(|e| io(&e))?;
        }
    }
    Ok(out.finish().map_err(|e| io(&e))?.into_inner())
}

/// FMI 3.0 Enumeration variables, read from the XML: `fmi-schema` 0.8 has no such element and
/// leaves them out of its model variables.
pub(crate) fn fmi3_enumerations(xml: &str) -> Vec<(String, u32, String)> {
    xml.split("<Enumeration ")
        .skip(1)
        .filter_map(|tag| {
            let name = attribute(tag, "name")?;
            let vr = attribute(tag, "valueReference")?.parse().ok()?;
            Some((name, vr, attribute(tag, "causality").unwrap_or_else(|| "local".into())))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{archive_for_this_host, fmi3_enumerations, host_platform, outputs_depend_on_inputs, FmiVersion};
    use std::io::{Read, Write};

    #[test]
    fn the_archive_for_this_host_leaves_out_only_the_other_platforms_binaries() {
        let path = std::env::temp_dir().join(format!("fmu-host-platforms-{}.fmu", std::process::id()));
        let entries = [
            ("modelDescription.xml", "<fmiModelDescription/>"),
            ("binaries/linux64/M.so", "linux"),
            ("binaries/win64/M.dll", "windows"),
            ("binaries/darwin64/M.dylib", "mac"),
            ("resources/table.csv", "t,u"),
        ];
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        for (name, text) in entries {
            zip.start_file(name, zip::write::SimpleFileOptions::default()).unwrap();
            zip.write_all(text.as_bytes()).unwrap();
        }
        zip.finish().unwrap();
        let kept = zip::ZipArchive::new(std::io::Cursor::new(
            archive_for_this_host(&path, host_platform(FmiVersion::V2)).unwrap(),
        ))
        .unwrap();
        let _ = std::fs::remove_file(&path);
        let mut names: Vec<&str> = kept.file_names().collect();
        names.sort();
        let binary = entries
            .iter()
            .find(|(n, _)| n.starts_with(&format!("binaries/{}/", host_platform(FmiVersion::V2))))
            .unwrap()
            .0;
        assert_eq!(names, {
            let mut want = vec!["modelDescription.xml", "resources/table.csv", binary];
            want.sort();
            want
        });
        // The copied entries still read back (their compressed bytes were copied as they are).
        let mut kept = kept;
        let mut text = String::new();
        kept.by_name("resources/table.csv").unwrap().read_to_string(&mut text).unwrap();
        assert_eq!(text, "t,u");
    }

    #[test]
    fn an_absent_dependencies_attribute_means_every_input() {
        let md = |unknowns: &str| {
            format!(
                "<fmiModelDescription><ModelStructure><Outputs>{unknowns}</Outputs></ModelStructure>\
                 </fmiModelDescription>"
            )
        };
        assert!(!outputs_depend_on_inputs(&md(r#"<Unknown index="3" dependencies=""/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="3"/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="3" dependencies="1 2"/>"#)));
        assert!(outputs_depend_on_inputs(&md(r#"<Unknown index="2" dependencies=''/><Unknown index="3" />"#)));
        assert!(!outputs_depend_on_inputs("<fmiModelDescription/>"));
        // FMI 3.0: <Output> elements, dependencies by value reference.
        let md3 = |outputs: &str| {
            format!(
                "<fmiModelDescription><ModelStructure>{outputs}<InitialUnknown \
                valueReference=\"3\"/></ModelStructure></fmiModelDescription>"
            )
        };
        assert!(!outputs_depend_on_inputs(&md3(r#"<Output valueReference="3" dependencies=""/>"#)));
        assert!(outputs_depend_on_inputs(&md3(r#"<Output valueReference="3"/>"#)));
        assert!(outputs_depend_on_inputs(&md3(r#"<Output valueReference="3" dependencies="0 1"/>"#)));
    }

    #[test]
    fn fmi3_enumeration_variables_are_read_from_the_xml() {
        let xml = r#"<ModelVariables><Float64 name="x" valueReference="0"/>
<Enumeration name="feedback" valueReference="3" causality="parameter" variability="fixed"
 declaredType="FeedbackMode" start="0"/>
<Enumeration name='mode' valueReference='7'/></ModelVariables>"#;
        assert_eq!(
            fmi3_enumerations(xml),
            [("feedback".to_string(), 3, "parameter".to_string()), ("mode".to_string(), 7, "local".to_string())]
        );
    }
}
