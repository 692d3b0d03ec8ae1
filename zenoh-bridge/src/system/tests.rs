use super::*;

fn system(extra: &str) -> Result<System, BridgeError> {
    let text = format!("{extra}\n[nodes.plant]\nfmu = \"p.fmu\"\nlisten = [\"tcp/127.0.0.1:7447\"]\n");
    let s: System = toml::from_str(&text).map_err(|e| invalid!("{e}"))?;
    s.validate().map(|_| s)
}

#[test]
fn a_router_makes_every_node_its_client() {
    let e = system("router = \"tcp/10.200.0.1:7447\"").unwrap_err().to_string();
    assert!(e.contains("drop their `listen` and `connect`"), "{e}");
    assert!(system("router = \"10.200.0.1\"").unwrap_err().to_string().contains("expected an endpoint"));
    assert!(system("").is_ok());
}

#[test]
fn a_wire_is_split_where_it_is_read_and_written_back_whole() {
    let wired = |wire: &str| system(&format!("[nodes.controller]\nfmu = \"c.fmu\"\ninputs = {{ z = {wire} }}"));
    let s = wired("\"plant.z_meas\"").unwrap();
    let z = &s.nodes["controller"].inputs["z"];
    assert_eq!(z, &Wire::From(Source { node: "plant".into(), output: "z_meas".into() }));
    assert_eq!(toml::to_string(&s.nodes["controller"].inputs).unwrap(), "z = \"plant.z_meas\"\n");
    assert_eq!(wired("2").unwrap().nodes["controller"].inputs["z"], Wire::Constant(2.0));
    for bad in ["\"plantz_meas\"", "\"plant.\"", "\".z\""] {
        let e = wired(bad).unwrap_err().to_string();
        assert!(e.contains("expected \"node.output\""), "{bad}: {e}");
    }
    let e = wired("true").unwrap_err().to_string();
    assert!(e.contains("an input wired to \"node.output\" or held at a number"), "{e}");
    let e = wired("\"nobody.z\"").unwrap_err().to_string();
    assert!(e.contains("nodes.controller.inputs.z: the system has no node `nobody`"), "{e}");
}

#[test]
fn port_offsets_shift_the_router_too() {
    let mut s: System = toml::from_str("router = \"tcp/10.200.0.1:7447\"\n[nodes.plant]\nfmu = \"p.fmu\"\n").unwrap();
    shift_ports(&mut s, 3).unwrap();
    assert_eq!(s.router.as_deref(), Some("tcp/10.200.0.1:7450"));
}

#[test]
fn lock_step_refuses_real_time_conditions() {
    let e = system("").and_then(|mut s| {
        s.nodes.get_mut("plant").unwrap().receive.loss = 0.1;
        s.validate().map(|_| s)
    });
    assert!(e.unwrap_err().to_string().contains("real-time conditions"));
}

#[test]
fn a_node_waits_at_start_for_the_nodes_it_is_wired_with_and_the_recorder() {
    let text = "[nodes.plant]\nfmu = \"p.fmu\"\ninputs = { T = \"controller.T\" }\n\
                [nodes.controller]\nfmu = \"c.fmu\"\ninputs = { z = \"plant.z\" }\n\
                [nodes.sensor]\nfmu = \"s.fmu\"\n\
                [nodes.logger]\nfmu = \"l.fmu\"\ninputs = { x = \"sensor.x\", k = 1.0 }\n";
    let s: System = toml::from_str(text).unwrap();
    assert_eq!(s.waits_for("plant"), ["controller", "plant", "recorder"]);
    // Nobody feeds the sensor, but the logger reads it: it must not start before its reader.
    assert_eq!(s.waits_for("sensor"), ["logger", "recorder", "sensor"]);
    assert_eq!(s.waits_for("logger"), ["logger", "recorder", "sensor"]);
    assert_eq!(s.waits_for(RECORDER), ["controller", "logger", "plant", "sensor", "recorder"]);
}
