//! Meshes of several LGL intervals and hp mesh refinement: Breakwell against
//! its analytic optimum.

use vmc::mesh::Mesh;
use vmc::nlp::Status;
use vmc::scenarios::{breakwell, breakwell_optimum, breakwell_state};
use vmc::transcribe::{Baseline, Guess, Refine, SolveOptions, solve, solve_on_mesh};

#[test]
fn breakwell_on_a_mesh_at_the_arc_junctions_is_exact() {
    // l = 1/9: x is a cubic on [0, 1/3], l on [1/3, 2/3], a cubic on [2/3, 1]
    // and u is linear on each; with boundaries at the junctions each interval
    // of degree 4 holds the optimum exactly, which no single interval does.
    let l = 1.0 / 9.0;
    let p = breakwell(l).unwrap();
    let mesh = Mesh::new(vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0], vec![4, 4, 4]).unwrap();
    let sol = solve_on_mesh(&p, &mesh, &Guess::StraightLine, &SolveOptions::default()).unwrap();
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    let e = (sol.cost - breakwell_optimum(l)).abs();
    eprintln!(
        "3 intervals of degree 4: J = {:.12}, |J − J*| = {e:.2e}",
        sol.cost
    );
    assert!(e < 1e-8, "J = {}", sol.cost);
    assert_eq!(sol.intervals, vec![5, 5, 5]);
    for s in 0..=200 {
        let t = s as f64 / 200.0;
        let (x, v, _) = breakwell_state(l, t).unwrap();
        let at = sol.interpolate(t).unwrap();
        assert!(
            (at.state[0] - x).abs() < 1e-8,
            "t = {t}: {} vs {x}",
            at.state[0]
        );
        assert!(
            (at.state[1] - v).abs() < 1e-7,
            "t = {t}: {} vs {v}",
            at.state[1]
        );
    }
    assert!(sol.check.max_bound_violation() < 1e-8);
    // A single interval with more nodes than the whole mesh is far worse.
    let one = solve(
        &Baseline::new(),
        &p,
        15,
        &Guess::StraightLine,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!((one.cost - breakwell_optimum(l)).abs() > 1e3 * e.max(1e-12));
}

#[test]
fn a_polynomial_optimum_is_exact_on_any_mesh() {
    // l = 1/3 leaves the bound inactive: x = t(1 − t), u = −2 on uneven
    // intervals of different degrees, the interpolant exact between the nodes.
    let p = breakwell(1.0 / 3.0).unwrap();
    let mesh = Mesh::new(vec![0.0, 0.3, 0.55, 1.0], vec![3, 5, 2]).unwrap();
    let sol = solve_on_mesh(&p, &mesh, &Guess::StraightLine, &SolveOptions::default()).unwrap();
    assert_eq!(sol.status, Status::Solved, "{}", sol.message);
    assert!((sol.cost - 2.0).abs() < 1e-10, "J = {}", sol.cost);
    for s in 0..=97 {
        let t = s as f64 / 97.0;
        let at = sol.interpolate(t).unwrap();
        assert!((at.state[0] - t * (1.0 - t)).abs() < 1e-10);
        assert!((at.state[1] - (1.0 - 2.0 * t)).abs() < 1e-9);
        assert!((at.control[0] + 2.0).abs() < 1e-8);
    }
}

#[test]
fn refinement_clears_breakwell_bound_between_nodes() {
    let l = 1.0 / 9.0;
    let p = breakwell(l).unwrap();
    let plain = solve(
        &Baseline::new(),
        &p,
        15,
        &Guess::StraightLine,
        &SolveOptions::default(),
    )
    .unwrap();
    let options = SolveOptions {
        refine: Some(Refine::default()),
        ..Default::default()
    };
    let sol = solve(&Baseline::new(), &p, 15, &Guess::StraightLine, &options).unwrap();
    for pass in &sol.refinement {
        eprintln!(
            "{:?} nodes, J = {:.10}, violation {:.2e}, residual {:.2e}, {} it, {:.3} s",
            pass.mesh.interval_nodes(),
            pass.cost,
            pass.violation,
            pass.residual,
            pass.iterations,
            pass.wall_time
        );
    }
    assert!(sol.is_success(), "{:?}: {}", sol.status, sol.message);
    let last = sol.refinement.last().unwrap();
    assert!(sol.refinement.len() >= 2);
    assert!(last.violation <= 1.0 && last.residual <= Refine::default().residual_tolerance);
    assert!(sol.refinement[0].violation > 1.0);
    let (e, e0) = (
        (sol.cost - breakwell_optimum(l)).abs(),
        (plain.cost - breakwell_optimum(l)).abs(),
    );
    eprintln!("plain 15 nodes |J − J*| = {e0:.2e}, refined {e:.2e}");
    assert!(e < 0.1 * e0);
}
