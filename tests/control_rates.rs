//! Bounds on the controls' rates, imposed at the nodes through the
//! differentiation matrix (the aircraft's `Ṫ`, `ṅ`, `μ̇` of Sec. 8.3).
//!
//! A 1-D double integrator from rest at 0 to `x(1) = 1` with a free final
//! velocity and `J = ∫ ½ u² dt`. Unconstrained, the optimum is
//! `u = 3 (1 − t)` with `J* = 3/2`: its rate is −3 everywhere. With
//! `|u̇| ≤ 2` it is `u = 8/3 − 2 t` with `J* = 14/9`: the bound is active on
//! the whole interval (the first variation of `J − λ (∫ (1 − t) u − 1)`
//! along a feasible increase of `u̇` on `[τ, 1]` is `2τ (1 − τ)/3 ≥ 0`, with
//! `λ = 10/3`). Both optima are polynomials of low degree, so the
//! collocation holds them exactly at any node count. Polynomial VMC spans
//! every nodal path in one dimension (`x_k = r_ref + v_k (p_k − r_ref)` with
//! the `v_k` free), so it must find them too. So must the baseline on a mesh
//! of several intervals, where the controls could jump at a boundary unless
//! a bounded rate keeps them continuous.

use vmc::collocation::Lgl;
use vmc::mesh::Mesh;
use vmc::model::{Bound, DoubleIntegrator};
use vmc::problem::{Cost, FinalTime, Problem};
use vmc::solution::Solution;
use vmc::transcribe::{
    Baseline, Bvmc, Guess, SolveOptions, Transcription, Vmc, solve, solve_on_mesh,
};

fn problem(rate: f64) -> Problem<DoubleIntegrator> {
    Problem::builder(DoubleIntegrator::new(1).unwrap())
        .final_time(FinalTime::Fixed(1.0))
        .cost(Cost::control_effort(vec![1.0]))
        .initial_position(vec![0.0])
        .initial_velocity(vec![0.0])
        .final_position(vec![1.0])
        .control_rate_bounds(vec![Bound {
            lower: -rate,
            upper: rate,
        }])
        .build()
        .unwrap()
}

fn run<T: Transcription<DoubleIntegrator>>(method: &T, rate: f64, nodes: usize) -> Solution {
    let sol = solve(
        method,
        &problem(rate),
        nodes,
        &Guess::default(),
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(
        sol.stats.sqp_status.is_success(),
        "{} at {nodes} nodes: {}",
        sol.method,
        sol.message
    );
    sol
}

/// The largest `|du/dt|` at the nodes, from the returned controls through
/// an independently built differentiation matrix.
fn max_rate(sol: &Solution) -> f64 {
    let n = sol.times.len();
    let d = Lgl::new(n - 1).unwrap().differentiation_matrix().clone();
    let scale = 2.0 / (sol.tf - sol.t0);
    (0..n)
        .map(|k| {
            let du: f64 = (0..n).map(|l| d[(k, l)] * sol.controls[l][0]).sum();
            (scale * du).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn an_inactive_rate_bound_leaves_the_analytic_optimum() {
    for nodes in [8, 14] {
        for sol in [
            run(&Baseline::new(), 5.0, nodes),
            run(&Vmc::default(), 5.0, nodes),
        ] {
            let label = format!("{} at {nodes} nodes", sol.method);
            assert!((sol.cost - 1.5).abs() < 1e-7, "{label}: {}", sol.cost);
            // a third derivative of the path, free here: as accurate as the
            // SQP's optimality tolerance leaves it
            assert!(
                (max_rate(&sol) - 3.0).abs() < 1e-4,
                "{label}: {}",
                max_rate(&sol)
            );
        }
    }
}

#[test]
fn an_active_rate_bound_gives_the_analytic_optimum() {
    for nodes in [8, 14] {
        for sol in [
            run(&Baseline::new(), 2.0, nodes),
            run(&Vmc::default(), 2.0, nodes),
        ] {
            let label = format!("{} at {nodes} nodes", sol.method);
            assert!(
                (sol.cost - 14.0 / 9.0).abs() < 1e-6,
                "{label}: {}",
                sol.cost
            );
            let r = max_rate(&sol);
            assert!((r - 2.0).abs() < 1e-6, "{label}: rate {r}");
        }
    }
}

#[test]
fn bvmc_keeps_the_rate_bound_at_the_nodes() {
    let sol = run(&Bvmc::default(), 2.0, 12);
    let r = max_rate(&sol);
    assert!(r < 2.0 * (1.0 + 1e-6), "rate {r}");
    // the optimum is a cubic path, which BVMC's cubic spline holds
    assert!((sol.cost - 14.0 / 9.0).abs() < 1e-6, "{}", sol.cost);
}

/// The largest `|du/dt|` at the nodes of each interval of a mesh solution,
/// through each interval's own differentiation matrix, and the largest jump
/// of the control at an interval boundary.
fn max_rate_on_mesh(sol: &Solution) -> (f64, f64) {
    let (mut rate, mut jump, mut off) = (0.0_f64, 0.0_f64, 0);
    for &n in &sol.intervals {
        let d = Lgl::new(n - 1).unwrap().differentiation_matrix().clone();
        let scale = 2.0 / (sol.times[off + n - 1] - sol.times[off]);
        for k in 0..n {
            let du: f64 = (0..n).map(|l| d[(k, l)] * sol.controls[off + l][0]).sum();
            rate = rate.max((scale * du).abs());
        }
        if off > 0 {
            jump = jump.max((sol.controls[off][0] - sol.controls[off - 1][0]).abs());
        }
        off += n;
    }
    (rate, jump)
}

#[test]
fn a_mesh_of_intervals_reaches_the_same_optima() {
    for mesh in [
        Mesh::new(vec![0.0, 0.45, 1.0], vec![4, 5]).unwrap(),
        Mesh::new(vec![0.0, 0.2, 0.7, 1.0], vec![3, 5, 4]).unwrap(),
    ] {
        for (rate, optimum, active) in [(5.0, 1.5, 3.0), (2.0, 14.0 / 9.0, 2.0)] {
            let sol = solve_on_mesh(
                &problem(rate),
                &mesh,
                &Guess::default(),
                &SolveOptions::default(),
            )
            .unwrap();
            let label = format!("{:?} nodes, |u̇| ≤ {rate}", mesh.interval_nodes());
            assert!(
                sol.stats.sqp_status.is_success(),
                "{label}: {}",
                sol.message
            );
            assert_eq!(sol.intervals, mesh.interval_nodes(), "{label}");
            assert!(
                (sol.cost - optimum).abs() < 1e-6,
                "{label}: J = {}",
                sol.cost
            );
            let (r, jump) = max_rate_on_mesh(&sol);
            assert!((r - active).abs() < 1e-4, "{label}: rate {r}");
            assert!(jump < 1e-8, "{label}: jump {jump}");
        }
    }
}
