use super::linear_fit;

#[test]
fn the_fit_recovers_a_line_and_measures_its_quality() {
    let line: Vec<(f64, f64)> = (0..7).map(|i| (i as f64 * 1e-4, 0.05 + 900.0 * i as f64 * 1e-4)).collect();
    let (slope, intercept, r2) = linear_fit(&line);
    assert!((slope - 900.0).abs() < 1e-9 && (intercept - 0.05).abs() < 1e-12 && (r2 - 1.0).abs() < 1e-12);
    let bent: Vec<(f64, f64)> = (0..7).map(|i| (i as f64, (i as f64).sqrt())).collect();
    assert!(linear_fit(&bent).2 < 0.99);
}
