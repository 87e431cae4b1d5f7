//! The full-space optimality check of Lemma 3.7 on solutions whose answer is
//! known: Breakwell by VMC (one position state, so VMC is full-space optimal,
//! Sec. 3.4) and by the baseline; a robot case where polynomial VMC is clearly
//! worse than the baseline; a baseline solution perturbed off its optimum.

use vmc::nlp::HessianMode;
use vmc::scenarios::{RobotCase, breakwell, robot};
use vmc::solution::Solution;
use vmc::transcribe::{
    ActiveKind, Baseline, Certificate, CertifySettings, Guess, ReferencePoint, SolveOptions,
    TranscribeError, Verdict, Vmc, certify, detour_guesses, solve, solve_multistart,
};

fn show(label: &str, c: &Certificate) {
    eprintln!(
        "{label}: {:?}, residual LS {:.2e} NNLS {:.2e}, min LS multiplier {:?}, {} active, \
         defect rate {:.1e}, boundary {:.1e}, inequality {:.1e}",
        c.verdict,
        c.residual_ls,
        c.residual_nnls,
        c.min_multiplier_ls,
        c.active.len(),
        c.defect_violation,
        c.boundary_violation,
        c.inequality_violation
    );
}

fn exact() -> SolveOptions {
    let mut o = SolveOptions::default();
    o.sqp.hessian = HessianMode::Exact;
    o
}

/// Breakwell with `l = 1/9`: VMC and the baseline both pass, with the state
/// bound `x ≤ l` the only active inequalities, all on the boundary arc
/// `[1/3, 2/3]` (give or take a node) with positive multipliers.
#[test]
fn breakwell_vmc_and_baseline_are_full_space_optimal() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let settings = CertifySettings::default();
    for nodes in [10, 25] {
        let v = solve(&Vmc::default(), &p, nodes, &Guess::StraightLine, &exact()).unwrap();
        let b = solve(
            &Baseline::new(),
            &p,
            nodes,
            &Guess::StraightLine,
            &SolveOptions::default(),
        )
        .unwrap();
        assert!(v.is_success() && b.is_success());
        for (label, sol, tol) in [("vmc", &v, 1e-3), ("baseline", &b, 1e-6)] {
            let c = certify(&p, sol, &settings).unwrap();
            show(&format!("breakwell {nodes} {label}"), &c);
            assert_eq!(c.verdict, Verdict::Optimal, "{nodes} {label}");
            assert!(
                c.residual_nnls <= tol,
                "{nodes} {label}: {}",
                c.residual_nnls
            );
            assert!(c.residual_ls <= tol, "{nodes} {label}: {}", c.residual_ls);
            assert_eq!((c.nodes, c.method.as_str()), (nodes, label));
            assert!(!c.active.is_empty());
            for a in &c.active {
                assert_eq!((a.kind, a.index), (ActiveKind::StateUpper, 0), "{a:?}");
                // the discrete arc may reach the node just outside the analytic one
                let t = sol.times[a.node.unwrap()];
                let slack = sol
                    .times
                    .windows(2)
                    .map(|w| w[1] - w[0])
                    .fold(0.0, f64::max);
                assert!(
                    (1.0 / 3.0 - slack..=2.0 / 3.0 + slack).contains(&t),
                    "{nodes} {label}: {t}"
                );
                assert!(a.multiplier_nnls >= 0.0 && a.multiplier_ls > 0.0, "{a:?}");
            }
        }
    }
}

fn robot_vmc(case: RobotCase, nodes: usize) -> Solution {
    let p = robot(case).unwrap();
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
        ..Vmc::default()
    };
    let ms = solve_multistart(
        &vmc,
        &p,
        nodes,
        &detour_guesses(&p, 4),
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(ms.best.converged_at_nodes());
    ms.best
}

/// Robot Case 2 at 10 nodes: polynomial VMC ends ≈ 5 % above the baseline. Its
/// point is no full-space KKT point (large residual, not `Optimal`); the
/// baseline's solution from the same side is one, and the check's least-squares
/// obstacle multipliers agree with the SQP's own.
#[test]
fn robot_vmc_worse_than_the_baseline_fails_the_check() {
    let (case, nodes) = (RobotCase::Two, 10);
    let p = robot(case).unwrap();
    let v = robot_vmc(case, nodes);
    // certify checks the nodal NLP: no obstacle rows between the nodes,
    // whose multipliers it would miss
    let nodal = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let b = solve(
        &Baseline::new(),
        &p,
        nodes,
        &Guess::Solution(Box::new(v.clone())),
        &nodal,
    )
    .unwrap();
    assert!(b.converged_at_nodes(), "{:?}", b.status);
    eprintln!("VMC t_f {:.4}, baseline t_f {:.4}", v.tf, b.tf);
    assert!(v.tf > 1.02 * b.tf);
    let settings = CertifySettings::default();
    let cv = certify(&p, &v, &settings).unwrap();
    show("robot VMC", &cv);
    assert_ne!(cv.verdict, Verdict::Optimal);
    assert!(cv.residual_nnls > 1e-2 && cv.residual_ls > 1e-2, "{cv:?}");
    let cb = certify(&p, &b, &settings).unwrap();
    show("robot baseline", &cb);
    assert_eq!(cb.verdict, Verdict::Optimal);
    assert!(cb.residual_nnls < 1e-6 && cb.residual_ls < 1e-6);
    let obstacles: Vec<_> = cb
        .active
        .iter()
        .filter(|a| a.kind == ActiveKind::Obstacle)
        .collect();
    assert!(!obstacles.is_empty());
    for a in obstacles {
        let mu = b.multipliers.path[a.node.unwrap()][a.index];
        assert!(
            (a.multiplier_ls - mu).abs() <= 1e-4 * (1.0 + mu.abs()),
            "{a:?} vs SQP {mu}"
        );
    }
    // speed at its bound (a control bound) somewhere on a minimum-time path
    assert!(
        cb.active
            .iter()
            .any(|a| matches!(a.kind, ActiveKind::ControlUpper | ActiveKind::ControlLower))
    );
}

/// A converged baseline solution moved off its optimum (one control node
/// changed) is still feasible in the bounds but no longer stationary.
#[test]
fn a_perturbed_optimum_is_not_stationary() {
    let p = breakwell(0.3).unwrap();
    let b = solve(
        &Baseline::new(),
        &p,
        12,
        &Guess::StraightLine,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(b.is_success());
    let settings = CertifySettings {
        feasibility_tol: 1.0,
        ..CertifySettings::default()
    };
    assert_eq!(
        certify(&p, &b, &settings).unwrap().verdict,
        Verdict::Optimal
    );
    let mut moved = b.clone();
    moved.controls[5][0] += 0.5;
    let c = certify(&p, &moved, &settings).unwrap();
    show("perturbed", &c);
    assert_eq!(c.verdict, Verdict::NotStationary);
    assert!(c.residual_nnls > 1e-2);
    // with the default feasibility tolerance the broken defect is reported
    let c = certify(&p, &moved, &CertifySettings::default()).unwrap();
    assert_eq!(c.verdict, Verdict::Infeasible);
    assert!(c.defect_violation > 0.1);
}

#[test]
fn bad_input_names_the_field() {
    let p = breakwell(0.3).unwrap();
    let b = solve(
        &Baseline::new(),
        &p,
        8,
        &Guess::StraightLine,
        &SolveOptions::default(),
    )
    .unwrap();
    let bad = CertifySettings {
        active_tol: -1.0,
        ..CertifySettings::default()
    };
    match certify(&p, &b, &bad) {
        Err(TranscribeError::Unsupported { field, .. }) => assert_eq!(field, "certify.active_tol"),
        other => panic!("{other:?}"),
    }
    let bad = CertifySettings {
        rcond: 2.0,
        ..CertifySettings::default()
    };
    assert!(
        matches!(certify(&p, &b, &bad), Err(TranscribeError::Unsupported { field, .. }) if field == "certify.rcond")
    );
    // a Breakwell solution does not fit the robot (3 states, 2 controls)
    let r = robot(RobotCase::One).unwrap();
    match certify(&r, &b, &CertifySettings::default()) {
        Err(TranscribeError::Guess { field, .. }) => assert_eq!(field, "solution"),
        other => panic!("{other:?}"),
    }
    let mut broken = b.clone();
    broken.controls.pop();
    assert!(matches!(
        certify(&p, &broken, &CertifySettings::default()),
        Err(TranscribeError::Guess { .. })
    ));
}
