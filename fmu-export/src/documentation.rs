//! `documentation/index.html`, the same page in both versions' archives.

use crate::{xml_escape, Access, Model};

/// `documentation/index.html`: the model's own text (`ModelInfo::documentation_html`) followed
/// by a table of every variable, generated from the same declarations as the XML.
pub fn documentation_html<M: Model>() -> String {
    let intro_html = M::INFO.documentation_html;
    let info = M::INFO;
    let params = M::Params::default();
    let mut rows = String::new();
    for (vr, v) in crate::numbered::<M>() {
        let causality = v.causality();
        let start = match &v.access {
            Access::EnumerationParameter { get, enumeration, .. } => {
                let value = get(&params);
                let name = enumeration.items().find(|(i, _, _)| *i == value).map_or("", |(_, n, _)| n);
                format!("{value} ({name})")
            }
            _ => v.start_text().unwrap_or_default(),
        };
        let kind = format!("{} / {}", crate::fmi2::type_of(v.value_type()), crate::fmi3::type_of(v.value_type()));
        let unit = v.quantity.map_or(String::new(), |q| match (q.display, q.unit.display) {
            (true, Some((d, _))) => format!("{} (shown in {d})", q.unit.name),
            _ => q.unit.name.to_string(),
        });
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{causality}</td><td>{kind}</td><td>{}</td><td>{}</td><td>{}\
             </td></tr>\n",
            xml_escape(v.name),
            vr,
            xml_escape(&unit),
            xml_escape(&start),
            xml_escape(v.description)
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta \
            charset=\"utf-8\"><title>{name}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:2em \
            auto;line-height:1.4}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.2em \
            .5em;text-align:left;vertical-align:top}}</style></head>\n<body><h1>{name}</h1>\n<p>{desc}\
            </p>\n{intro_html}\n<h2>Variables</h2>\n<table><tr><th>name</th><th>value \
            reference</th><th>causality</th><th>type (FMI 2.0 / \
            3.0)</th><th>unit</th><th>start</th><th>description</th></tr>\n{rows}</table>\n<h2>Co-simulation</h2>\
            <p>FMI \
            2.0 and FMI 3.0 co-simulation (one archive each, the same binaries); default experiment {start}–{stop} s \
            with a step of {step} s. canHandleVariableCommunicationStepSize = {var}, FMU state get/set/serialise, \
            canBeInstantiatedOnlyOncePerProcess = false. GUID and instantiationToken {guid}.</p>\n</body></html>\n",
        name = xml_escape(info.model_name),
        desc = xml_escape(info.description),
        start = info.default_start,
        stop = info.default_stop,
        step = info.default_step,
        var = info.can_handle_variable_communication_step_size,
        guid = crate::token::<M>(),
    )
}
