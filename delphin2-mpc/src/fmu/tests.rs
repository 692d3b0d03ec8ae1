use super::*;

#[test]
fn outputs_depend_on_every_input_and_variables_are_dense() {
    let xml = fmu_export::fmi2::description::model_description_xml::<ControllerFmu>();
    // Inputs are variables 29..=34 (1-based); every output lists them.
    assert_eq!(xml.matches("dependencies=\"29 30 31 32 33 34\"").count(), 7, "{xml}");
    assert_eq!(VARIABLES.iter().find(|v| v.name == "qp_converged").unwrap().value_reference, 42);
    assert_eq!(fmu_export::check_table(VARIABLES), Ok(()));
    // The choices are Enumerations whose items are the enums' own names, in index order.
    use fmu_export::Choice;
    for (variable, type_name, names) in [
        ("feedback", Feedback::TYPE_NAME, Feedback::ALL.iter().map(|c| c.name()).collect::<Vec<_>>()),
        ("qp_solver", QpSolver::TYPE_NAME, QpSolver::ALL.iter().map(|c| c.name()).collect()),
    ] {
        assert!(xml.contains(&format!("<Enumeration declaredType=\"{type_name}\"")), "{variable}");
        for (i, name) in names.iter().enumerate() {
            assert!(xml.contains(&format!("<Item name=\"{name}\" value=\"{i}\"")), "{variable}: {name}");
        }
    }
    let fmi3 = fmu_export::fmi3::description::model_description_xml::<ControllerFmu>();
    assert!(fmi3.contains("<Enumeration name=\"feedback\" valueReference=\"3\""), "{fmi3}");
    assert!(fmi3.contains("<Boolean name=\"qp_converged\" valueReference=\"42\""), "{fmi3}");
}

#[test]
fn do_step_commits_the_solve_behind_the_outputs_without_solving_again() {
    let params = ControllerParams { feedback: Feedback::Difference, ..Default::default() };
    let mut fmu = ControllerFmu::build(&params, 0.0).unwrap();
    let mut reference = Controller::new(params).unwrap();
    let measured = |k: usize, wobble: f64| ControllerInputs {
        z_meas: 0.01 * k as f64 + wobble * ((1 + k * 7 % 5) as f64),
        theta_meas: wobble * ((1 + k * 3 % 4) as f64),
        ..Default::default()
    };
    for k in 0..60 {
        let t = k as f64 * 0.1;
        let before = fmu.controller.evaluations();
        let read = fmu.outputs(&measured(k, 1e-3), t, true).unwrap();
        // Every third sample the master revises the inputs after reading: read again (a
        // second solve), or not at all, so doStep must solve the inputs it has.
        let (flown, solves) = match k % 3 {
            0 => (measured(k, 1e-3), 1),
            1 => (measured(k, 2e-3), 2),
            _ => (measured(k, 3e-3), 2),
        };
        let read = if k % 3 == 1 { fmu.outputs(&flown, t, true).unwrap() } else { read };
        fmu.do_step(&flown, t, 0.1).unwrap();
        assert_eq!(fmu.controller.evaluations() - before, solves, "sample {k}");
        let expected = reference.sample(&flown).unwrap();
        assert_eq!(fmu.held, expected, "sample {k}: the committed command is the in-process one");
        if k % 3 != 2 {
            assert_eq!(read, expected, "sample {k}: the command read is the one committed");
        }
    }
}

#[test]
fn grid_detection_tolerates_accumulated_time() {
    let fmu = ControllerFmu::build(&ControllerParams::default(), 0.0).unwrap();
    let mut t = 0.0;
    for _ in 0..1200 {
        t += 0.1;
    }
    assert_eq!(fmu.grid(t), (Some(1200), 1201));
    assert_eq!(fmu.grid(0.05), (None, 1));
    assert_eq!(fmu.grid(0.0), (Some(0), 1));
}
