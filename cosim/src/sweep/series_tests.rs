use super::*;
use crate::scenario::Scenario;

#[test]
fn a_compensated_sweep_draws_no_empty_series() {
    let grid = Grid {
        feedback: vec![Feedback::Polynomial],
        sigma: vec![0.0],
        seeds: vec![0],
        delay_steps: vec![0, 2],
        compensation: vec![false, true],
        delay: vec![],
        jitter: vec![],
        loss: vec![],
        burst: vec![],
    };
    let mut base = Scenario::default();
    base.run.duration = 1.0;
    let cases = grid.scenarios(&base).unwrap();
    let summaries = run_all(&cases, crate::run_in_process, &|| {}).unwrap();
    let rows: Vec<SweepRow> = summaries.iter().map(SweepRow::from).collect();
    let series = series(&grid, &rows);
    assert!(
        series.iter().all(|s| !s.rows.is_empty()),
        "{:?}",
        series.iter().map(|s| (&s.label, s.rows.len())).collect::<Vec<_>>()
    );
    assert_eq!(series.len(), 3, "delay 0 once, delay 2 with and without compensation");
}
