//! Breakwell by polynomial VMC: one position state, so the VMC subspace is the
//! full space (Sec. 3.4) and VMC must reach the analytic optimum and agree with
//! the LGL baseline at the same nodes up to round-off and SQP tolerance.
//!
//! With a fixed `t_f` and reference point the nodal `(r, ṙ, r̈)` are affine in
//! the free PCPs, so VMC's Lagrangian Hessian is exact and the solves use
//! [`HessianMode::Exact`].

use vmc::nlp::HessianMode;
use vmc::scenarios::{breakwell, breakwell_optimum};
use vmc::solution::{MethodData, Solution, VariableKind};
use vmc::transcribe::vmc_lemmas::LemmaError;
use vmc::transcribe::{
    Baseline, Bvmc, Guess, Prey, ReferencePoint, SolveOptions, TranscribeError, TranscribedNlp,
    Transcription, Vmc, solve,
};

fn exact() -> SolveOptions {
    let mut o = SolveOptions::default();
    o.sqp.hessian = HessianMode::Exact;
    o
}

fn solve_vmc(l: f64, nodes: usize) -> Solution {
    let p = breakwell(l).unwrap();
    let s = solve(&Vmc::default(), &p, nodes, &Guess::StraightLine, &exact()).unwrap();
    assert!(
        s.is_success(),
        "l = {l}, {nodes} nodes: {:?} {}",
        s.status,
        s.message
    );
    s
}

fn solve_baseline(l: f64, nodes: usize) -> Solution {
    let p = breakwell(l).unwrap();
    let opts = SolveOptions::default();
    let s = solve(&Baseline::new(), &p, nodes, &Guess::StraightLine, &opts).unwrap();
    assert!(
        s.is_success(),
        "baseline l = {l}, {nodes} nodes: {:?}",
        s.status
    );
    s
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The three regimes at 25 nodes (1e-3), and the boundary arc at 30 and 60
/// nodes (1e-3, 1e-4).
#[test]
fn reaches_the_analytic_optimum() {
    for (l, nodes, tol) in [
        (1.0 / 9.0, 25, 1e-3),
        (1.0 / 9.0, 30, 1e-3),
        (1.0 / 9.0, 60, 1e-4),
        (0.2, 25, 1e-3),
        (1.0 / 3.0, 25, 1e-3),
    ] {
        let s = solve_vmc(l, nodes);
        let j = breakwell_optimum(l);
        let e = rel(s.cost, j);
        eprintln!(
            "l = {l:.4}, {nodes} nodes: J = {:.8}, rel. error {e:.2e}, {} iterations",
            s.cost, s.stats.iterations
        );
        assert!(e < tol, "l = {l}, {nodes} nodes: J = {} vs {j}", s.cost);
        assert!(
            s.states.iter().all(|x| x[0] <= l + 1e-7),
            "x <= l at the nodes"
        );
    }
}

/// Cross-method agreement: VMC and the baseline on the same nodes.
#[test]
fn agrees_with_the_baseline() {
    for (l, nodes) in [(1.0 / 9.0, 25), (1.0 / 9.0, 60), (0.2, 25), (1.0 / 3.0, 25)] {
        let (v, b) = (solve_vmc(l, nodes), solve_baseline(l, nodes));
        let e = rel(v.cost, b.cost);
        eprintln!(
            "l = {l:.4}, {nodes} nodes: VMC {:.8}, baseline {:.8}, rel. difference {e:.2e}",
            v.cost, b.cost
        );
        // the same NLP in other coordinates: only the SQP's tolerance apart
        // (measured 6.9e-13 at most)
        assert!(e < 1e-8, "l = {l}, {nodes} nodes: {} vs {}", v.cost, b.cost);
    }
}

/// BVMC on Breakwell: with one position component its nodal PCPs span
/// every nodal path whatever the B-spline prey, so it must reach the
/// baseline's optimum at the same nodes on every regime. Not to round-off:
/// BVMC differentiates `v (p − r_ref)` by the product rule with the
/// prey's exact derivatives where the baseline applies `D` to the nodal
/// path, and the two differ by the collocation's error (largest on the
/// boundary arc of `l = 1/9`, whose kinks no polynomial follows). Both are
/// solved to a tight tolerance, so that what is left is that difference.
#[test]
fn bvmc_agrees_with_the_baseline() {
    let mut tight = exact();
    tight.sqp.tol = 1e-12;
    tight.sqp.tol_feasibility = 1e-12;
    // l = 1/3: the bound is inactive and the optimum a cubic, which both
    // differentiate exactly (measured 2.4e-12); with a touch point or an
    // arc, 1.5e-8 to 7e-8
    for (l, nodes, tol) in [
        (1.0 / 9.0, 25, 1e-6),
        (0.2, 25, 1e-6),
        (1.0 / 3.0, 25, 1e-10),
        (1.0 / 9.0, 40, 1e-6),
    ] {
        let p = breakwell(l).unwrap();
        let s = solve(&Bvmc::default(), &p, nodes, &Guess::StraightLine, &tight).unwrap();
        let b = solve(&Baseline::new(), &p, nodes, &Guess::StraightLine, &tight).unwrap();
        for sol in [&s, &b] {
            assert!(
                sol.stats.sqp_status.is_success(),
                "{} l = {l}, {nodes} nodes: {:?} {}",
                sol.method,
                sol.status,
                sol.message
            );
        }
        let e = rel(s.cost, b.cost);
        eprintln!(
            "l = {l:.4}, {nodes} nodes: BVMC {:.10}, baseline {:.10}, rel. difference {e:.2e}",
            s.cost, b.cost
        );
        assert!(e < tol, "l = {l}, {nodes} nodes: {} vs {}", s.cost, b.cost);
    }
}

/// The bound holds at the nodes only: the dense check reports the overshoot of
/// the interpolant between them, on the boundary arc `[3l, 1 − 3l]`, and it
/// is the baseline's overshoot at the same nodes (the same interpolant of
/// the same nodal optimum), at the same time or its mirror.
#[test]
fn dense_check_reports_the_state_bound_between_nodes() {
    let l = 1.0 / 9.0;
    let s = solve_vmc(l, 25);
    let b = solve_baseline(l, 25);
    let overshoot = |sol: &Solution| {
        sol.check
            .bounds
            .iter()
            .find(|b| b.kind == VariableKind::State && b.index == 0)
            .cloned()
            .expect("x exceeds l between the nodes")
    };
    let (v, vb) = (overshoot(&s), overshoot(&b));
    eprintln!(
        "25 nodes: x - l = {:.6e} at t = {:.4} (baseline {:.6e} at {:.4})",
        v.amount, v.time, vb.amount, vb.time
    );
    let nodal = s.states.iter().map(|x| x[0] - l).fold(f64::MIN, f64::max);
    assert!(nodal < 1e-7, "{nodal}");
    assert!(v.amount > 1e-7 && v.value > l, "{}", v.amount);
    assert!(
        v.time > 3.0 * l && v.time < 1.0 - 3.0 * l,
        "on the arc: t = {}",
        v.time
    );
    assert!(
        (v.amount - vb.amount).abs() <= 1e-4 * vb.amount,
        "{} vs {}",
        v.amount,
        vb.amount
    );
    // the optimum is symmetric about t = 1/2, so the two largest overshoots
    // tie and either method may report the mirror one
    assert!(
        (v.time - vb.time).abs() < 1e-9 || (v.time - (1.0 - vb.time)).abs() < 1e-9,
        "{} vs {}",
        v.time,
        vb.time
    );
}

/// The solution carries the VMC data; Table 3.1's counts come from the NLP.
#[test]
fn dimensions_and_vmc_data() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let nlp = Vmc::default()
        .transcribe(&p, 25, &Guess::StraightLine)
        .unwrap();
    let d = nlp.dimensions();
    // BC3: v_0, v_1, v_23, v_24 computed; no equalities; x <= l at the 23 interior nodes
    assert_eq!((d.parameters, d.equalities, d.inequalities), (21, 0, 23));
    let s = solve_vmc(1.0 / 9.0, 25);
    let MethodData::Vmc {
        pcps,
        prey,
        reference,
        free_pcps,
        computed_pcps,
        component,
        ..
    } = &s.extras
    else {
        panic!("no VMC data: {:?}", s.extras);
    };
    assert_eq!((pcps.len(), prey.len()), (25, 25));
    assert_eq!((*free_pcps, *computed_pcps, *component), (21, 4, Some(0)));
    // Eq. 2.1 reproduces the positions.
    for k in 0..25 {
        let r = reference[0] + pcps[k] * (prey[k][0] - reference[0]);
        assert!((r - s.positions[k][0]).abs() < 1e-12, "node {k}");
    }
    assert_eq!(s.method, "vmc");
}

/// A previous solution as the guess reproduces its PCPs: the starting point has
/// the solution's cost.
#[test]
fn warm_start_from_a_solution() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let s = solve_vmc(1.0 / 9.0, 25);
    let mut nlp = Vmc::default()
        .transcribe(&p, 25, &Guess::Solution(Box::new(s.clone())))
        .unwrap();
    let x0 = nlp.initial_point().to_vec();
    let j0 = vmc::nlp::NlpProblem::objective(&mut nlp, &x0).unwrap();
    assert!(rel(j0, s.cost) < 1e-10, "{j0} vs {}", s.cost);
}

#[test]
fn invalid_input_names_the_field() {
    let p = breakwell(1.0 / 9.0).unwrap();
    // The reference point on the prey (x = 0 throughout): Remark 3.3's degenerate case.
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(vec![0.0]),
        ..Vmc::default()
    };
    let e = vmc.transcribe(&p, 25, &Guess::StraightLine).err().unwrap();
    assert!(
        matches!(e, TranscribeError::Lemma(LemmaError::Degenerate { .. })),
        "{e:?}"
    );
    assert!(e.to_string().contains("Remark 3.3"), "{e}");
    let vmc = Vmc {
        prey: Prey::Polynomial {
            coefficients: vec![vec![0.0], vec![1.0]],
        },
        ..Vmc::default()
    };
    let e = vmc.transcribe(&p, 25, &Guess::StraightLine).err().unwrap();
    assert!(
        matches!(&e, TranscribeError::Unsupported { field, .. } if field == "prey.coefficients"),
        "{e:?}"
    );
    let guess = Guess::Polyline(vec![vec![0.1, 0.2]]);
    let e = Vmc::default().transcribe(&p, 25, &guess).err().unwrap();
    assert!(
        matches!(&e, TranscribeError::Guess { field, .. } if field == "waypoints[0]"),
        "{e:?}"
    );
    let e = Vmc::default()
        .transcribe(&p, 3, &Guess::StraightLine)
        .err()
        .unwrap();
    assert!(
        matches!(e, TranscribeError::TooFewNodes { nodes: 3, .. }),
        "{e:?}"
    );
}
