//! The region-of-attraction map's orientation: every cell against a run from that very initial
//! state, on a grid whose axes differ in length and values, so a transposed map fails.

use prnn_cosim::baselines::ControllerKind;
use prnn_cosim::master::evaluate::evaluate;
use prnn_cosim::scenario::PlantKind;
use prnn_cosim::studies::roa::grid_map;
use prnn_cosim::studies::sweep::Sweep;

#[test]
fn every_cell_of_the_map_is_the_run_from_its_own_initial_state() {
    let x1s = [-0.9, -0.3, 0.5, 1.0];
    let x2s = [-3.0, 2.5, 3.5];
    let map = grid_map(
        ControllerKind::Lqr,
        0.0,
        0.0,
        10.0,
        &x1s,
        &x2s,
        6.0,
        None,
        None,
    )
    .unwrap();
    assert_eq!(map.balanced.len(), x2s.len());
    let (mut yes, mut no) = (0, 0);
    for (row, &x2) in x2s.iter().enumerate() {
        assert_eq!(map.balanced[row].len(), x1s.len());
        for (col, &x1) in x1s.iter().enumerate() {
            let text = format!(
                "[parameters]\ncontroller = \"lqr\"\nu_max = 10.0\nstop_time = 6.0\nx1 = {x1:?}\nx2 = {x2:?}\n"
            );
            let (kind, _, scenario) = Sweep::parse(&text).unwrap().scenario(0).unwrap();
            let o = evaluate(
                kind,
                None,
                &scenario,
                PlantKind::Analytic,
                true,
                &mut |_| {},
            )
            .unwrap();
            let balanced = !o.fell && o.balance_time <= 5.0;
            assert_eq!(map.balanced[row][col], balanced, "({x1}, {x2})");
            if balanced {
                yes += 1;
            } else {
                no += 1;
            }
        }
    }
    // Both kinds of cell occur, and not symmetrically: (1.0, -3.0) is saved, (-0.9, -3.0) not.
    assert!(yes > 0 && no > 0, "{yes} balanced, {no} not");
    assert!(map.balanced[0][3] && !map.balanced[0][0]);
}
