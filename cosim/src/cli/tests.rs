use super::*;
use delphin2_mpc::Feedback;

#[test]
fn a_number_range_is_exact_decimals_and_mixes_with_values() {
    let sigma = list_in::<f64>(&interval::SIGMA);
    let v = sigma.parse("0:1e-3:1e-4").unwrap();
    assert_eq!(v.len(), 11);
    assert_eq!((v[3], v[10]), (3e-4, 1e-3));
    assert_eq!(sigma.parse("0,5e-4").unwrap(), vec![0.0, 5e-4]);
    assert_eq!(sigma.parse("0, 1e-4:3e-4:1e-4").unwrap(), vec![0.0, 1e-4, 2e-4, 3e-4]);
    assert!(sigma.parse("1:0:1").unwrap_err().contains("start <= stop"));
    assert!(sigma.parse("0:1").unwrap_err().contains("start:stop:step"));
    assert_eq!(sigma.parse("-1").unwrap_err(), "-1 must be finite and >= 0");
    assert!(sigma.parse("x").unwrap_err().contains("`x`"));
    assert!(sigma.parse("1,,2").unwrap_err().contains("empty"));
    assert!(sigma.parse("0:1:1e-9").unwrap_err().contains("more than"));
    assert!(sigma.parse("nan").is_err() && sigma.parse("inf").is_err());
}

#[test]
fn each_network_list_holds_its_range() {
    assert!(list_in::<f64>(&network::LOSS).parse("0,0.5").is_ok());
    assert!(list_in::<f64>(&network::LOSS).parse("0,1").unwrap_err().contains("in [0, 1)"));
    assert!(list_in::<f64>(&network::BURST).parse("0.5").unwrap_err().contains("in [1, 1000000] commands"));
    assert!(list_in::<f64>(&network::DELAY).parse("-0.1").is_err());
    assert_eq!(list_in::<f64>(&network::DELAY).parse("0:0.1:0.05").unwrap(), vec![0.0, 0.05, 0.1]);
}

#[test]
fn whole_number_ranges_may_leave_out_the_step() {
    const WINDOW: Interval = Interval::closed(1.0, 1000.0, "samples");
    let lengths = list_in::<usize>(&WINDOW);
    assert_eq!(lengths.parse("3:6").unwrap(), vec![3, 4, 5, 6]);
    assert_eq!(lengths.parse("3:9:3").unwrap(), vec![3, 6, 9]);
    assert_eq!(lengths.parse("5").unwrap(), vec![5]);
    assert_eq!(lengths.parse("2,5:6").unwrap(), vec![2, 5, 6]);
    assert!(lengths.parse("6:3").is_err() && lengths.parse("x").is_err() && lengths.parse("1:2:0").is_err());
    assert!(lengths.parse("1001").is_err() && lengths.parse("0").is_err() && lengths.parse("1.5").is_err());
}

#[test]
fn a_list_of_names_takes_the_choice_tables_names_and_no_range() {
    let modes = list::<Feedback>();
    assert_eq!(modes.parse("difference, polynomial").unwrap(), vec![Feedback::Difference, Feedback::Polynomial]);
    assert!(modes.parse("difference,magic").unwrap_err().contains("`magic`"));
    assert!(modes.parse("difference:kalman").unwrap_err().contains("no range"));
    let help: Vec<String> = <Feedback as Item>::possible_values().iter().map(|p| p.get_name().to_string()).collect();
    assert_eq!(help, Feedback::ALL.iter().map(|f| f.name()).collect::<Vec<_>>());
}

/// A little program with every shared struct, parsed as a user would type it.
#[derive(clap::Parser, Debug)]
struct Both {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    noise: NoiseArgs,
    #[command(flatten)]
    network: NetworkArgs,
    #[arg(long, value_parser = named::<Compensation>())]
    compensation: Option<Compensation>,
}

#[derive(clap::Parser, Debug)]
struct Grid {
    #[command(flatten)]
    network: NetworkAxes,
}

#[test]
fn clap_refuses_a_bad_value_with_the_flag_named() {
    use clap::Parser;
    for (flag, value) in [
        ("--delay", "-0.1"),
        ("--jitter", "4000"),
        ("--loss", "1"),
        ("--burst", "0.5"),
        ("--duration", "0"),
        ("--sigma", "-1"),
        ("--qp-solver", "simplex"),
        ("--jitter-kind", "gaussian"),
        ("--network-seed", "-1"),
        ("--compensation", "sometimes"),
    ] {
        let e = Both::try_parse_from(["both", &format!("{flag}={value}")]).unwrap_err();
        assert_eq!(e.exit_code(), 2, "{flag} {value}");
        let text = e.to_string();
        assert!(text.contains(flag) && text.contains(value), "{flag} {value}: {text}");
    }
    let ok = Both::try_parse_from(["both", "--delay", "0.05", "--loss", "0.1", "--compensation", "both"]).unwrap();
    let mut n = Network::default();
    ok.network.apply(&mut n);
    assert_eq!((n.delay, n.loss, n.burst), (0.05, 0.1, 1.0));
    assert_eq!(ok.compensation.map(Compensation::runs), Some(vec![false, true]));
    let e = Grid::try_parse_from(["grid", "--loss", "0,1"]).unwrap_err();
    assert!(e.to_string().contains("--loss"), "{e}");
}

#[test]
fn the_help_lists_a_choices_names_from_its_table() {
    use clap::CommandFactory;
    let help = Both::command().render_long_help().to_string();
    for name in ["hildreth", "active-set", "uniform", "exponential", "off", "on", "both"] {
        assert!(help.contains(name), "{name} in {help}");
    }
}

#[test]
fn a_left_out_axis_is_the_bases_value() {
    use clap::Parser;
    let axes = Grid::try_parse_from(["grid", "--delay", "0,0.1", "--jitter-kind", "exponential"]).unwrap().network;
    let mut base = Network { loss: 0.2, ..Default::default() };
    let g = axes.grid(&mut base);
    assert_eq!((g.delay, g.jitter, g.loss, g.burst), (vec![0.0, 0.1], vec![0.0], vec![0.2], vec![1.0]));
    assert_eq!(base.jitter_kind, JitterKind::Exponential);
}
