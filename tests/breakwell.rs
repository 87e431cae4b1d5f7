//! Breakwell with the LGL baseline: the analytic optimum in all three regimes,
//! the analytic x(t), and the dense check of the state bound between the nodes.

use vmc::nlp::Status;
use vmc::scenarios::{breakwell, breakwell_optimum, breakwell_state};
use vmc::solution::{Solution, VariableKind};
use vmc::transcribe::{Baseline, Guess, SolveOptions, solve};

fn solve_at(l: f64, nodes: usize) -> Solution {
    let p = breakwell(l).unwrap();
    let sol = solve(
        &Baseline::new(),
        &p,
        nodes,
        &Guess::StraightLine,
        &SolveOptions::default(),
    )
    .unwrap();
    assert_eq!(
        sol.status,
        Status::Solved,
        "l = {l}, {nodes} nodes: {}",
        sol.message
    );
    sol
}

fn rel(sol: &Solution, l: f64) -> f64 {
    (sol.cost - breakwell_optimum(l)).abs() / breakwell_optimum(l)
}

#[test]
fn boundary_arc_l_one_ninth() {
    let l = 1.0 / 9.0;
    // Algebraic, non-monotone convergence: every N from 25 up is within 1e-3.
    for nodes in [25, 30, 35, 40] {
        let sol = solve_at(l, nodes);
        let e = rel(&sol, l);
        eprintln!(
            "l = 1/9, {nodes} nodes: J = {:.8}, rel. error {e:.2e}, {} iterations",
            sol.cost, sol.stats.iterations
        );
        assert!(e < 1e-3, "{nodes} nodes: J = {}", sol.cost);
    }
    let sol = solve_at(l, 60);
    eprintln!(
        "l = 1/9, 60 nodes: J = {:.8}, rel. error {:.2e}",
        sol.cost,
        rel(&sol, l)
    );
    assert!(rel(&sol, l) < 1e-4, "60 nodes: J = {}", sol.cost);
    // The nodal states follow the analytic optimum.
    let mut worst: f64 = 0.0;
    for (t, x) in sol.times.iter().zip(&sol.states) {
        let (xa, va, _) = breakwell_state(l, *t).unwrap();
        worst = worst.max((x[0] - xa).abs()).max((x[1] - va).abs() / 10.0);
    }
    eprintln!("60 nodes: max nodal |x − x*| (and |ẋ − ẋ*|/10) = {worst:.2e}");
    assert!(worst < 2e-3, "{worst}");
    // x ≤ l holds at the nodes but the interpolant overshoots between them.
    let nodal = sol.states.iter().map(|x| x[0] - l).fold(f64::MIN, f64::max);
    assert!(nodal < 1e-7, "{nodal}");
    let v = sol
        .check
        .bounds
        .iter()
        .find(|b| b.kind == VariableKind::State && b.index == 0);
    let v = v.expect("the dense check reports x > l between nodes");
    eprintln!(
        "dense check: x exceeds l by {:.2e} at t = {:.4}",
        v.amount, v.time
    );
    assert!(v.amount > 1e-7 && v.time > 1.0 / 3.0 - 0.05 && v.time < 2.0 / 3.0 + 0.05);
}

#[test]
fn touching_and_unconstrained_regimes() {
    // l = 1/5 touches the bound at t = 1/2 only, which is a node only for an odd
    // number of points: with 60 points the interpolant may cross l between the
    // two middle nodes and J falls below J* by 3e-4 (checked below); with 61
    // points (N = 60) the touch point is a node.
    for (l, nodes) in [(0.2, 25), (0.2, 61), (1.0 / 3.0, 25), (1.0 / 3.0, 60)] {
        let sol = solve_at(l, nodes);
        let e = rel(&sol, l);
        eprintln!(
            "l = {l:.4}, {nodes} nodes: J = {:.8} (J* = {}), rel. error {e:.2e}",
            sol.cost,
            breakwell_optimum(l)
        );
        let tol = if nodes >= 60 { 1e-4 } else { 1e-3 };
        assert!(e < tol, "l = {l}, {nodes} nodes: J = {}", sol.cost);
    }
    let sol = solve_at(0.2, 60);
    eprintln!(
        "l = 0.2, 60 nodes: J = {:.8}, rel. error {:.2e}",
        sol.cost,
        rel(&sol, 0.2)
    );
    assert!(rel(&sol, 0.2) < 1e-3 && sol.cost < breakwell_optimum(0.2));
    assert!(sol.check.max_bound_violation() > 0.0);
    // Unconstrained: x = t(1 − t) is a polynomial, reproduced to round-off.
    let sol = solve_at(1.0 / 3.0, 10);
    assert!(rel(&sol, 1.0 / 3.0) < 1e-8);
    for (t, x) in sol.times.iter().zip(&sol.states) {
        assert!((x[0] - t * (1.0 - t)).abs() < 1e-8);
    }
    assert!(sol.check.bounds.is_empty());
}

#[test]
fn solution_round_trips_through_json_and_interpolates_nodes() {
    let sol = solve_at(1.0 / 9.0, 12);
    let back = Solution::from_json(&sol.to_json().unwrap()).unwrap();
    assert_eq!(back, sol);
    for (k, &t) in sol.times.iter().enumerate() {
        let s = sol.interpolate(t).unwrap();
        assert_eq!(s.state, sol.states[k]);
        assert_eq!(s.control, sol.controls[k]);
    }
    assert_eq!(sol.dimensions.parameters, 3 * 12);
    assert_eq!(sol.dimensions.equalities, 2 * 12 + 4);
    assert_eq!(sol.method, "baseline");
}
