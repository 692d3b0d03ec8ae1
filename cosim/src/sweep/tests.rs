use super::*;

#[test]
fn the_spread_order_is_a_permutation_that_mixes_the_grid() {
    for n in [0, 1, 2, 3, 4, 10, 220, 4594, 4595, 10_000] {
        let mut order = spread(n);
        // The first tenth of the runs reaches into every tenth of the grid.
        if n >= 100 {
            let tenths: std::collections::BTreeSet<usize> = order[..n / 10].iter().map(|i| i * 10 / n).collect();
            assert_eq!(tenths.len(), 10, "n = {n}");
        }
        order.sort_unstable();
        assert_eq!(order, (0..n).collect::<Vec<_>>(), "n = {n}");
    }
    let squares = in_spread_order(50, |i| Ok(i * i)).unwrap();
    assert_eq!(squares, (0..50).map(|i| i * i).collect::<Vec<_>>());
}
