//! The SSP system of the closed loop (DepthPitchLoop.ssp): both FMUs, their wiring and the paper's parameters.

use super::*;
use crate::package::{write_zip, FMUS};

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

/// A parameter's SSV type (its element name in the parameter set).
#[derive(Clone, Copy)]
enum Ssv {
    Real,
    Integer,
}

/// The paper's Fig. 7 scenario as each component's parameter set: (component, name, SSV type,
/// value); the controller's set-points follow (see [`parameters`]).
const SSP_PARAMETERS: [(&str, &str, Ssv, &str); 6] = [
    ("plant", "sigma_z", Ssv::Real, "0.001"),
    ("plant", "sigma_theta", Ssv::Real, "0.001"),
    ("plant", "seed", Ssv::Integer, "0"),
    // The parameter itself (its index), not its Integer view: the view is a calculated
    // parameter. libcosim 0.11 reads no FMI 2.0 Enumeration and skips this binding with a
    // warning; `examples/libcosim_cosim.py` applies it through the view.
    ("controller", "feedback", Ssv::Integer, "2"),
    ("controller", "sigma_z_model", Ssv::Real, "0.001"),
    ("controller", "sigma_theta_model", Ssv::Real, "0.001"),
];

/// Every parameter of the system: the table, then the paper's set-points, controller inputs
/// that nothing is connected to.
fn parameters() -> Vec<(&'static str, &'static str, Ssv, String)> {
    let run = delphin2_facts::RUN;
    let set_points = [("z_ref", run.z_ref), ("theta_ref", run.theta_ref)];
    SSP_PARAMETERS
        .iter()
        .map(|&(component, name, kind, value)| (component, name, kind, value.to_string()))
        .chain(set_points.map(|(name, value)| ("controller", name, Ssv::Real, value.to_string())))
        .collect()
}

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
        "    xmlns:osp=\"http://opensimulationplatform.com/SSP/OSPAnnotations\"\n",
        "    xmlns:oms=\"https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd\">\n",
        "  <ssd:System name=\"DepthPitchLoop\" description=\"Delphin2 depth/pitch plant and MPC controller in closed \
         loop; parameters of the paper's Fig. 7 (polynomial feedback, sigma_n = 1e-3, seed 0)\">\n",
        "    <ssd:Elements>\n",
    ));
    for (name, identifier) in components {
        xml.push_str(&format!(
            "      <ssd:Component name=\"{name}\" type=\"application/x-fmu-sharedlibrary\" \
                               source=\"resources/{identifier}.fmu\">\n        <ssd:Connectors>\n"
        ));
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
        xml.push_str(
            "        </ssd:Connectors>\n        <ssd:ParameterBindings>\n          \
                      <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n              <ssv:ParameterSet \
                      version=\"1.0\" name=\"paper-fig7\">\n                <ssv:Parameters>\n",
        );
        for (component, parameter, kind, value) in parameters() {
            if component == name {
                let kind = match kind {
                    Ssv::Real => "Real",
                    Ssv::Integer => "Integer",
                };
                xml.push_str(&format!(
                    "                  <ssv:Parameter name=\"{parameter}\"><ssv:{kind} \
                                       value=\"{value}\"/></ssv:Parameter>\n"
                ));
            }
        }
        xml.push_str(
            "                </ssv:Parameters>\n              </ssv:ParameterSet>\n            \
                      </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        \
                      </ssd:ParameterBindings>\n      </ssd:Component>\n",
        );
    }
    xml.push_str("    </ssd:Elements>\n    <ssd:Connections>\n");
    for (from, out, to, input) in SSP_CONNECTIONS {
        xml.push_str(&format!(
            "      <ssd:Connection startElement=\"{from}\" startConnector=\"{out}\" \
                               endElement=\"{to}\" endConnector=\"{input}\"/>\n"
        ));
    }
    let run = delphin2_facts::RUN;
    xml.push_str(&format!(
        concat!(
            "    </ssd:Connections>\n",
            // OMSimulator builds no system without its own master in this annotation; libcosim
            // and Ecos skip an annotation they do not know.
            "    <ssd:Annotations>\n",
            "      <ssc:Annotation type=\"org.openmodelica\">\n",
            "        <oms:Annotations>\n",
            "          <oms:SimulationInformation>\n",
            "            <oms:FixedStepMaster description=\"oms-ma\" stepSize=\"{step}\" absoluteTolerance=\"0.0001\" \
                          relativeTolerance=\"0.0001\"/>\n",
            "          </oms:SimulationInformation>\n",
            "        </oms:Annotations>\n",
            "      </ssc:Annotation>\n",
            "    </ssd:Annotations>\n",
            "  </ssd:System>\n",
            "  <ssd:DefaultExperiment startTime=\"{start}\" stopTime=\"{stop}\">\n",
            "    <ssd:Annotations>\n",
            "      <ssc:Annotation type=\"com.opensimulationplatform\">\n",
            "        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize=\"{step}\"/></osp:Algorithm>\n",
            "      </ssc:Annotation>\n",
            "    </ssd:Annotations>\n",
            "  </ssd:DefaultExperiment>\n",
            "</ssd:SystemStructureDescription>\n",
        ),
        start = run.start,
        stop = run.stop,
        step = run.step,
    ));
    xml
}

/// `target/fmu/DepthPitchLoop.ssp`: the SSD at the root, both FMUs under resources/.
pub(crate) fn ssp(fmus: &[PathBuf]) -> Result {
    let mut entries: Vec<(String, Vec<u8>)> = vec![("SystemStructure.ssd".into(), system_structure().into_bytes())];
    for path in fmus {
        let name = path.file_name().and_then(|n| n.to_str()).ok_or("non-UTF-8 path")?;
        entries
            .push((format!("resources/{name}"), std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?));
    }
    write_zip(&root().join("target/fmu/DepthPitchLoop.ssp"), entries)
}
