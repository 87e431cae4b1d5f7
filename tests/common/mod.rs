//! What the scenario tests share: the full-space floor a subspace method's
//! optimum is checked against.

use vmc::model::Unicycle;
use vmc::problem::Problem;
use vmc::transcribe::{Baseline, Guess, SolveOptions, solve_multistart};

/// Our own LGL baseline on the same problem, nodes, guesses and options (the
/// full space of which VMC, BVMC and sequential VMC optimize over a
/// subspace), and how far below it a subspace optimum may land: the
/// baseline's own discretization error, estimated as the change of its
/// optimum from `nodes` to `2 nodes` points (the subspace methods place the
/// same constraints at the same nodes, but their paths are not the
/// baseline's interpolants). Returns `(baseline t_f, floor)`.
pub fn full_space_floor(
    p: &Problem<Unicycle>,
    nodes: usize,
    guesses: &[Guess],
    options: &SolveOptions,
) -> (f64, f64) {
    let at = |n: usize| {
        let ms = solve_multistart(&Baseline::default(), p, n, guesses, options).unwrap();
        assert!(
            ms.best.converged_at_nodes(),
            "baseline at {n} nodes: {:?}",
            ms.best.status
        );
        ms.best.tf
    };
    let own = at(nodes);
    let fine = at(2 * nodes);
    (own, own - (own - fine).abs())
}
