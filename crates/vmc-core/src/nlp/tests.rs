//! Validation of the SQP solver (Hock–Schittkowski set and robustness cases).

use super::hock_schittkowski::{self, HsProblem};
use super::*;
use std::sync::{Arc, Mutex};

fn settings(mode: HessianMode) -> SqpSettings {
    SqpSettings::builder().hessian(mode).build().unwrap()
}

fn check_hs(p: &mut dyn HsProblem, mode: HessianMode) -> SqpResult {
    let info = p.hs_info();
    let mut solver = SqpSolver::new(settings(mode));
    let r = solver.solve(p, &info.x0);
    eprintln!(
        "{} {:?}: {:?} f={:.10} it={} qp={} kkt={:?} {}",
        info.name, mode, r.status, r.f, r.iterations, r.qp_solves, r.kkt, r.message
    );
    r
}

fn assert_hs(mode: HessianMode) {
    let mut failures = Vec::new();
    for mut p in hock_schittkowski::all() {
        let info = p.hs_info();
        let r = check_hs(p.as_mut(), mode);
        let rel = (r.f - info.f_star).abs() / info.f_star.abs().max(1.0);
        let ok = r.status == Status::Solved && rel <= 1e-6 && r.kkt.feasibility <= 1e-8;
        if !ok {
            failures.push(format!(
                "{} {:?} f={} rel={rel:e}",
                info.name, r.status, r.f
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn hock_schittkowski_bfgs() {
    assert_hs(HessianMode::Bfgs);
}

#[test]
fn hock_schittkowski_exact() {
    assert_hs(HessianMode::Exact);
}

#[test]
fn hock_schittkowski_hybrid() {
    assert_hs(HessianMode::Hybrid);
}

/// A `Write` sink that keeps what the solver logs.
#[derive(Clone, Default)]
struct SharedLog(std::sync::Arc<std::sync::Mutex<Vec<u8>>>);

impl std::io::Write for SharedLog {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn iteration_log_has_one_line_per_iteration_and_is_off_by_default() {
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        let mut p = hock_schittkowski::all().remove(8); // HS071
        let info = p.hs_info();
        let log = SharedLog::default();
        let mut solver = SqpSolver::new(SqpSettings {
            verbose: true,
            ..settings(mode)
        });
        solver.set_log_sink(Box::new(log.clone()));
        let r = solver.solve(p.as_mut(), &info.x0);
        assert_eq!(r.status, Status::Solved);
        let text = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
        let numbered = text
            .lines()
            .filter(|l| {
                l.split_whitespace()
                    .next()
                    .is_some_and(|w| w.parse::<usize>().is_ok())
            })
            .count();
        assert!(
            numbered >= r.iterations,
            "{mode:?}: {numbered} lines for {} iterations:\n{text}",
            r.iterations
        );

        let quiet = SharedLog::default();
        let mut solver = SqpSolver::new(settings(mode));
        solver.set_log_sink(Box::new(quiet.clone()));
        solver.solve(p.as_mut(), &info.x0);
        assert!(quiet.0.lock().unwrap().is_empty());
    }
}

/// Collects the observer's records.
fn recording_solver(settings: SqpSettings) -> (SqpSolver, Arc<Mutex<Vec<IterationRecord>>>) {
    let records = Arc::new(Mutex::new(Vec::new()));
    let sink = Arc::clone(&records);
    let mut solver = SqpSolver::new(settings);
    solver.set_observer(Box::new(move |r: &IterationRecord| {
        sink.lock().unwrap().push(*r);
    }));
    (solver, records)
}

#[test]
fn observer_receives_one_record_per_iteration() {
    for mode in [HessianMode::Bfgs, HessianMode::Exact, HessianMode::Hybrid] {
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let (mut solver, records) = recording_solver(settings(mode));
            let r = solver.solve(p.as_mut(), &info.x0);
            let recs = records.lock().unwrap();
            let name = format!("{} {mode:?}", info.name);
            assert_eq!(recs.len(), r.iterations, "{name}");
            for (k, rec) in recs.iter().enumerate() {
                assert_eq!(rec.iteration, k + 1, "{name}");
                assert!(rec.penalty > 0.0 && rec.step_norm >= 0.0, "{name}: {rec:?}");
                assert!(
                    rec.step_length > 0.0 && rec.step_length <= 1.0,
                    "{name}: {rec:?}"
                );
            }
            // the last step's point is the result's: same objective and violation
            if let Some(last) = recs.last() {
                assert_eq!(last.objective, r.f, "{name}");
                assert_eq!(last.infeasibility, r.kkt.feasibility_unscaled, "{name}");
            }
            let predicted = recs
                .iter()
                .filter(|rec| rec.subproblem == Subproblem::ActiveSet)
                .count();
            assert!(predicted <= r.qp_predicted, "{name}");
        }
    }
}

#[test]
fn observer_records_match_the_iteration_log() {
    let mut p = hock_schittkowski::all().remove(8); // HS071
    let info = p.hs_info();
    let log = SharedLog::default();
    let (mut solver, records) = recording_solver(SqpSettings {
        verbose: true,
        ..settings(HessianMode::Exact)
    });
    solver.set_log_sink(Box::new(log.clone()));
    let r = solver.solve(p.as_mut(), &info.x0);
    assert_eq!(r.status, Status::Solved);
    let text = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
    // the lines of accepted steps: all 15 columns
    let steps: Vec<Vec<&str>> = text
        .lines()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .filter(|w| w.len() == 15 && w[0].parse::<usize>().is_ok())
        .collect();
    let recs = records.lock().unwrap();
    assert!(!recs.is_empty());
    assert_eq!(steps.len(), recs.len(), "{text}");
    for (w, rec) in steps.iter().zip(recs.iter()) {
        assert_eq!(w[0], rec.iteration.to_string());
        assert_eq!(w[1], format!("{:+.6e}", rec.objective));
        assert_eq!(w[2], format!("{:.2e}", rec.infeasibility));
        assert_eq!(w[3], format!("{:.2e}", rec.stationarity));
        assert_eq!(w[4], format!("{:.2e}", rec.step_norm));
        let alpha = if rec.second_order_correction {
            "soc".to_string()
        } else {
            format!("{:.2e}", rec.step_length)
        };
        assert_eq!(w[5], alpha);
        assert_eq!(w[6], format!("{:+.4e}", rec.merit));
        assert_eq!(w[7], format!("{:.2e}", rec.penalty));
        assert_eq!(w[8], rec.subproblem.tag());
        assert_eq!(w[9], rec.qp_iterations.to_string());
        assert_eq!(w[10], rec.working_set.to_string());
        assert_eq!(w[11], format!("{:.2e}", rec.rho_aug));
        assert_eq!(w[12], format!("{:.2e}", rec.hessian_shift));
        assert_eq!(w[13], rec.n_active.to_string());
        assert_eq!(w[14], format!("{:.2e}", rec.step_bound));
    }
    // an observer taken away receives nothing more
    assert!(solver.take_observer().is_some());
    let before = recs.len();
    drop(recs);
    solver.solve(p.as_mut(), &info.x0);
    assert_eq!(records.lock().unwrap().len(), before);
}

/// Unscaled KKT residual `||∇f + J_Eᵀλ + J_Iᵀμ - z_L + z_U||_inf` from the problem itself.
fn kkt_unscaled(p: &mut dyn NlpProblem, r: &SqpResult) -> f64 {
    let d = p.dims();
    let mut g = vec![0.0; d.n];
    p.gradient(&r.x, &mut g).unwrap();
    let (pe, pi) = p.jacobian_pattern();
    let mut je = vec![0.0; pe.len()];
    let mut ji = vec![0.0; pi.len()];
    p.jacobian_values(&r.x, &mut je, &mut ji).unwrap();
    for k in 0..pe.len() {
        g[pe.cols()[k]] += je[k] * r.lambda_eq[pe.rows()[k]];
    }
    for k in 0..pi.len() {
        g[pi.cols()[k]] += ji[k] * r.mu_ineq[pi.rows()[k]];
    }
    for j in 0..d.n {
        g[j] += r.z_upper[j] - r.z_lower[j];
    }
    g.iter().fold(0.0, |a: f64, b| a.max(b.abs()))
}

#[test]
fn multipliers_satisfy_kkt_with_documented_signs() {
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let r = SqpSolver::new(settings(mode)).solve(p.as_mut(), &info.x0);
            assert_eq!(r.status, Status::Solved, "{}", info.name);
            assert!(r.mu_ineq.iter().all(|&m| m >= 0.0));
            assert!(r.z_lower.iter().chain(&r.z_upper).all(|&z| z >= 0.0));
            let res = kkt_unscaled(p.as_mut(), &r);
            assert!(res < 1e-6, "{} {mode:?}: KKT residual {res:e}", info.name);
        }
    }
    // HS071: the product constraint x1x2x3x4 >= 25 is active with mu > 0 and
    // x1 = 1 sits at its lower bound with z_L > 0.
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs071, 4>::new();
    let r = SqpSolver::default().solve(&mut p, &[1.0, 5.0, 5.0, 1.0]);
    assert!(
        r.mu_ineq[0] > 0.1 && r.z_lower[0] > 0.1 && r.z_upper[0] < 1e-8,
        "{r:?}"
    );
}

#[test]
fn contradictory_constraints_are_locally_infeasible() {
    // Two disjoint discs: ||x||^2 <= 1 and ||x - (3, 0)||^2 <= 1. The l1 violation
    // is smooth between them and minimal at (1.5, 0).
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        let mut p = DenseProblem::new(2, |x: &[f64]| Ok(x[0] + x[1] * x[1]))
            .with_ineq(2, |x: &[f64], c: &mut [f64]| {
                c[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
                c[1] = (x[0] - 3.0).powi(2) + x[1] * x[1] - 1.0;
                Ok(())
            })
            .with_hessian(|_x, of, _le, li, h: &mut [f64]| {
                h[0] = 2.0 * (li[0] + li[1]);
                h[1] = 0.0;
                h[2] = 2.0 * of + 2.0 * (li[0] + li[1]);
                Ok(())
            });
        let r = SqpSolver::new(settings(mode)).solve(&mut p, &[0.5, 0.5]);
        assert_eq!(r.status, Status::LocallyInfeasible, "{mode:?}: {r:?}");
        assert!(r.infeasibility_stationarity < 1e-6, "{mode:?}: {r:?}");
        assert!(
            (r.x[0] - 1.5).abs() < 1e-4 && r.x[1].abs() < 1e-4,
            "{:?}",
            r.x
        );
    }
}

#[test]
fn unbounded_objective_ends_without_hanging() {
    let mut p = DenseProblem::new(2, |x: &[f64]| Ok(-x[0] - x[1])).with_eq(
        1,
        |x: &[f64], c: &mut [f64]| {
            c[0] = x[0] - x[1];
            Ok(())
        },
    );
    let r = SqpSolver::new(SqpSettings::builder().max_time(2.0).build().unwrap())
        .solve(&mut p, &[0.0, 0.0]);
    assert!(
        matches!(
            r.status,
            Status::Diverging | Status::MaxIterations | Status::MaxTime
        ),
        "{r:?}"
    );
    // bounded by the iteration limit, not by a wall clock (a loaded machine
    // must not fail the test)
    assert!(r.iterations <= SqpSettings::default().max_iter, "{r:?}");
}

#[test]
fn nan_outside_the_domain_leads_to_backtracking() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let nans = AtomicUsize::new(0);
    let f = |x: &[f64]| {
        let v = (x[0] - 1.0).powi(2) + x[1] * x[1] - 0.1 * x[0].ln();
        if v.is_nan() {
            nans.fetch_add(1, Ordering::Relaxed);
        }
        Ok(v)
    };
    let mut p = DenseProblem::new(2, f).with_gradient(|x: &[f64], g: &mut [f64]| {
        g[0] = 2.0 * (x[0] - 1.0) - 0.1 / x[0];
        g[1] = 2.0 * x[1];
        Ok(())
    });
    let r = SqpSolver::default().solve(&mut p, &[5.0, 1.0]);
    assert_eq!(r.status, Status::Solved, "{r:?}");
    let x1 = (2.0 + 4.8f64.sqrt()) / 4.0;
    assert!(
        (r.x[0] - x1).abs() < 1e-6 && r.x[1].abs() < 1e-6,
        "{:?}",
        r.x
    );
    drop(p);
    assert!(
        nans.load(Ordering::Relaxed) > 0,
        "the first step should leave the domain"
    );
}

/// A problem whose Jacobian pattern is configurable (for the validation tests).
struct Patterned {
    eq: Pattern,
    lb: f64,
}

impl NlpProblem for Patterned {
    fn dims(&self) -> Dims {
        Dims::new(2, 1, 0)
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(self.lb);
        ub.fill(1.0);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x[0] * x[0] + x[1] * x[1])
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64], _: &mut [f64]) -> Result<(), EvalError> {
        c[0] = x[0] + x[1] - 1.0;
        Ok(())
    }
    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        (self.eq.clone(), Pattern::empty())
    }
    fn jacobian_values(
        &mut self,
        _: &[f64],
        je: &mut [f64],
        _: &mut [f64],
    ) -> Result<(), EvalError> {
        // 0.5 + 0.5 on a duplicated entry sums to the true derivative 1
        let v = 1.0 / (je.len() as f64 / 2.0);
        je.fill(v);
        Ok(())
    }
}

#[test]
fn malformed_problems_are_invalid_not_panics() {
    let solve = |p: &mut Patterned, x0: &[f64]| SqpSolver::default().solve(p, x0);
    let cases = [
        (
            Pattern::new(vec![1, 0], vec![0, 1]),
            "jacobian_pattern (equalities)",
        ),
        (
            Pattern::new(vec![0, 0], vec![0, 2]),
            "jacobian_pattern (equalities)",
        ),
        (
            Pattern::new(vec![0, 0, 0], vec![0, 1]),
            "jacobian_pattern (equalities)",
        ),
    ];
    for (pat, field) in cases {
        let r = solve(&mut Patterned { eq: pat, lb: -1.0 }, &[0.0, 0.0]);
        assert_eq!(r.status, Status::InvalidProblem);
        assert!(r.message.contains(field), "{}", r.message);
    }
    let ok = Pattern::new(vec![0, 0], vec![0, 1]);
    let r = solve(
        &mut Patterned {
            eq: ok.clone(),
            lb: 2.0,
        },
        &[0.0, 0.0],
    );
    assert!(
        r.status == Status::InvalidProblem && r.message.contains("bounds"),
        "{}",
        r.message
    );
    let r = solve(
        &mut Patterned {
            eq: ok.clone(),
            lb: -1.0,
        },
        &[0.0],
    );
    assert!(
        r.status == Status::InvalidProblem && r.message.contains("x0"),
        "{}",
        r.message
    );
    let r = solve(
        &mut Patterned {
            eq: ok.clone(),
            lb: -1.0,
        },
        &[f64::NAN, 0.0],
    );
    assert!(
        r.status == Status::InvalidProblem && r.message.contains("x0"),
        "{}",
        r.message
    );
    let r = SqpSolver::new(settings(HessianMode::Exact))
        .solve(&mut Patterned { eq: ok, lb: -1.0 }, &[0.0, 0.0]);
    assert!(
        r.status == Status::InvalidProblem && r.message.contains("hessian_pattern"),
        "{}",
        r.message
    );
    // duplicated triplets are summed; x0 outside the bounds is clipped
    let dup = Pattern::new(vec![0, 0, 0, 0], vec![0, 1, 0, 1]);
    let r = solve(&mut Patterned { eq: dup, lb: -1.0 }, &[3.0, -7.0]);
    assert_eq!(r.status, Status::Solved, "{r:?}");
    assert!((r.x[0] - 0.5).abs() < 1e-7 && (r.x[1] - 0.5).abs() < 1e-7);
}

#[test]
fn settings_are_validated_and_serializable() {
    let e = SqpSettings::builder().tol(-1.0).build().unwrap_err();
    assert!(e.to_string().contains("`tol`"), "{e}");
    let e = SqpSettings::builder().backtrack(1.5).build().unwrap_err();
    assert!(e.to_string().contains("backtrack"));
    let s = SqpSettings::builder()
        .max_iter(7)
        .hessian(HessianMode::Exact)
        .build()
        .unwrap();
    let json = serde_json::to_string(&s).unwrap();
    let back: SqpSettings = serde_json::from_str(&json).unwrap();
    assert_eq!(back, s);
    // a misspelt field is an error that names it, not a silent default
    let e = serde_json::from_str::<SqpSettings>(r#"{"max_iterations": 5}"#).unwrap_err();
    assert!(e.to_string().contains("max_iterations"), "{e}");
    // invalid settings handed to the solver become a status
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs028, 3>::new();
    let bad = SqpSettings {
        armijo: 2.0,
        ..SqpSettings::default()
    };
    let r = SqpSolver::new(bad).solve(&mut p, &[-4.0, 1.0, 1.0]);
    assert!(r.status == Status::InvalidProblem && r.message.contains("armijo"));
}

#[test]
fn a_result_no_solve_filled_in_is_unsolved() {
    let r = SqpResult::default();
    assert_eq!(r.status, Status::Unsolved);
    assert!(!r.status.is_success() && !r.status.converged_at_nodes());
    let stats = crate::solution::SolveStats::default();
    assert_eq!(stats.sqp_status, Status::Unsolved);
    // its name is the one the bindings see, and the list of every status has it once
    assert_eq!(
        serde_json::to_string(&Status::Unsolved).unwrap(),
        r#""Unsolved""#
    );
    let unsolved = Status::ALL.iter().filter(|&&s| s == Status::Unsolved);
    assert_eq!(unsolved.count(), 1);
    let distinct: std::collections::HashSet<_> = Status::ALL.iter().collect();
    assert_eq!(distinct.len(), Status::ALL.len());
    // a solve never returns it: a malformed problem is still `InvalidProblem`
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs028, 3>::new();
    let r = SqpSolver::new(SqpSettings::default()).solve(&mut p, &[-4.0, 1.0]);
    assert_eq!(r.status, Status::InvalidProblem, "{}", r.message);
    assert!(r.message.contains("x0"), "{}", r.message);
    let r = SqpSolver::new(SqpSettings::default()).solve(&mut p, &[-4.0, 1.0, 1.0]);
    assert_eq!(r.status, Status::Solved, "{}", r.message);
}

#[test]
fn warm_start_from_a_solution_converges_at_once() {
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let mut solver = SqpSolver::new(settings(mode));
            let r = solver.solve(p.as_mut(), &info.x0);
            let w = solver.solve_warm(p.as_mut(), WarmStart::from(&r));
            assert_eq!(w.status, Status::Solved, "{} {mode:?}", info.name);
            assert!(
                w.iterations <= 2,
                "{} {mode:?}: {} iterations",
                info.name,
                w.iterations
            );
            assert!((w.f - info.f_star).abs() <= 1e-6 * info.f_star.abs().max(1.0));
        }
    }
}

#[test]
fn user_abort_stops_at_once_with_the_best_iterate() {
    let mut calls = 0usize;
    let mut p = DenseProblem::new(2, move |x: &[f64]| {
        calls += 1;
        if calls > 5 {
            return Err(EvalError::Abort("stop requested".into()));
        }
        Ok((x[0] - 1.0).powi(4) + (x[0] - x[1]).powi(2))
    })
    .with_gradient(|x: &[f64], g: &mut [f64]| {
        g[0] = 4.0 * (x[0] - 1.0).powi(3) + 2.0 * (x[0] - x[1]);
        g[1] = -2.0 * (x[0] - x[1]);
        Ok(())
    });
    let r = SqpSolver::default().solve(&mut p, &[-1.0, 2.0]);
    assert_eq!(r.status, Status::UserAbort);
    assert!(r.message.contains("stop requested"));
    assert!(r.x.iter().all(|v| v.is_finite()) && r.f.is_finite());
    assert!(r.evals.objective == 6, "{:?}", r.evals);
}

/// `(x0 - 1)^4 + (x0 - x1)^2` from (-1, 2): a quartic valley that takes
/// the SQP a few dozen iterations, so an interrupt lands mid-solve.
fn quartic_valley() -> DenseProblem<'static> {
    DenseProblem::new(2, |x: &[f64]| {
        Ok((x[0] - 1.0).powi(4) + (x[0] - x[1]).powi(2))
    })
    .with_gradient(|x: &[f64], g: &mut [f64]| {
        g[0] = 4.0 * (x[0] - 1.0).powi(3) + 2.0 * (x[0] - x[1]);
        g[1] = -2.0 * (x[0] - x[1]);
        Ok(())
    })
}

#[test]
fn an_interrupt_stops_the_solve_with_its_best_iterate() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let f0 = 16.0 + 9.0;
    let full = SqpSolver::default().solve(&mut quartic_valley(), &[-1.0, 2.0]);
    assert!(full.status.is_success() && full.iterations > 6, "{full:?}");
    // raised by its poll at the fourth iteration
    let polls = std::sync::Arc::new(AtomicUsize::new(0));
    let counted = std::sync::Arc::clone(&polls);
    let settings = SqpSettings::builder()
        .interrupt(Interrupt::with_poll(move || {
            counted.fetch_add(1, Ordering::SeqCst) >= 3
        }))
        .build()
        .unwrap();
    let r = SqpSolver::new(settings).solve(&mut quartic_valley(), &[-1.0, 2.0]);
    assert_eq!(r.status, Status::Interrupted, "{}", r.message);
    assert_eq!(r.iterations, 3);
    assert_eq!(polls.load(Ordering::SeqCst), 4, "one poll per iteration");
    assert!(r.x.iter().all(|v| v.is_finite()) && r.f < f0, "{r:?}");
    // cancelled from another thread before the solve starts: no iteration
    let token = Interrupt::new();
    let settings = SqpSettings {
        interrupt: token.clone(),
        ..SqpSettings::default()
    };
    std::thread::spawn(move || token.cancel()).join().unwrap();
    let r = SqpSolver::new(settings).solve(&mut quartic_valley(), &[-1.0, 2.0]);
    assert_eq!((r.status, r.iterations), (Status::Interrupted, 0));
    assert_eq!(r.x, vec![-1.0, 2.0]);
}

#[test]
fn qp_reuse_and_working_set_do_not_change_the_solution() {
    for (reuse, ws) in [(false, false), (true, false), (false, true), (true, true)] {
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let s = SqpSettings::builder()
                .qp_reuse(reuse)
                .working_set(ws)
                .build()
                .unwrap();
            let r = SqpSolver::new(s).solve(p.as_mut(), &info.x0);
            assert_eq!(
                r.status,
                Status::Solved,
                "{} reuse={reuse} ws={ws}",
                info.name
            );
            assert!((r.f - info.f_star).abs() <= 1e-6 * info.f_star.abs().max(1.0));
        }
    }
}

/// The predicted active set's equality-constrained QP and the step bound
/// change the path, not the answer: every HS problem reaches the same optimum
/// and multipliers with each of them off, and the prediction does answer QPs.
#[test]
fn active_set_prediction_and_step_bound_keep_the_solution() {
    let mut predicted = 0;
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let reference = SqpSolver::new(
                SqpSettings::builder()
                    .hessian(mode)
                    .active_set_prediction(false)
                    .step_bound(false)
                    .build()
                    .unwrap(),
            )
            .solve(p.as_mut(), &info.x0);
            assert_eq!(reference.status, Status::Solved, "{} {mode:?}", info.name);
            for (asp, bound) in [(true, false), (false, true), (true, true)] {
                let s = SqpSettings::builder()
                    .hessian(mode)
                    .active_set_prediction(asp)
                    .step_bound(bound)
                    .build()
                    .unwrap();
                let r = SqpSolver::new(s).solve(p.as_mut(), &info.x0);
                let tag = format!("{} {mode:?} prediction={asp} bound={bound}", info.name);
                assert_eq!(r.status, Status::Solved, "{tag}");
                assert!(
                    (r.f - info.f_star).abs() <= 1e-6 * info.f_star.abs().max(1.0),
                    "{tag}: f = {}",
                    r.f
                );
                for (a, b) in r.mu_ineq.iter().zip(&reference.mu_ineq) {
                    assert!(
                        (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                        "{tag}: mu {a} vs {b}"
                    );
                }
                if !asp {
                    assert_eq!(r.qp_predicted, 0, "{tag}");
                }
                predicted += r.qp_predicted;
            }
        }
    }
    assert!(
        predicted > 0,
        "no QP was answered by the predicted active set"
    );
}

/// Minimum-energy double integrator, `x' = v, v' = u`, `x(0) = v(0) = 0`,
/// `x(1) = 1, v(1) = 0`, `min Σ h u_k^2`, with the nonlinear path constraint
/// `u_k^2 <= u_max^2` (active near both ends since the unconstrained optimum is
/// `u = 6 - 12 t`). Trapezoidal position, Euler velocity; sparse Jacobian.
struct DoubleIntegrator {
    n_int: usize,
    u_max: f64,
}

impl DoubleIntegrator {
    fn ix(&self, k: usize) -> usize {
        k
    }
    fn iv(&self, k: usize) -> usize {
        self.n_int + 1 + k
    }
    fn iu(&self, k: usize) -> usize {
        2 * (self.n_int + 1) + k
    }
    fn h(&self) -> f64 {
        1.0 / self.n_int as f64
    }
}

impl NlpProblem for DoubleIntegrator {
    fn dims(&self) -> Dims {
        Dims::new(3 * self.n_int + 2, 2 * self.n_int + 4, self.n_int)
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((0..self.n_int)
            .map(|k| self.h() * x[self.iu(k)].powi(2))
            .sum())
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g.fill(0.0);
        for k in 0..self.n_int {
            g[self.iu(k)] = 2.0 * self.h() * x[self.iu(k)];
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], ce: &mut [f64], ci: &mut [f64]) -> Result<(), EvalError> {
        let (n, h) = (self.n_int, self.h());
        for k in 0..n {
            ce[2 * k] =
                x[self.ix(k + 1)] - x[self.ix(k)] - 0.5 * h * (x[self.iv(k)] + x[self.iv(k + 1)]);
            ce[2 * k + 1] = x[self.iv(k + 1)] - x[self.iv(k)] - h * x[self.iu(k)];
            ci[k] = x[self.iu(k)].powi(2) - self.u_max.powi(2);
        }
        ce[2 * n] = x[self.ix(0)];
        ce[2 * n + 1] = x[self.iv(0)];
        ce[2 * n + 2] = x[self.ix(n)] - 1.0;
        ce[2 * n + 3] = x[self.iv(n)];
        Ok(())
    }
    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let n = self.n_int;
        let (mut r, mut c) = (Vec::new(), Vec::new());
        for k in 0..n {
            for j in [self.ix(k + 1), self.ix(k), self.iv(k), self.iv(k + 1)] {
                r.push(2 * k);
                c.push(j);
            }
            for j in [self.iv(k + 1), self.iv(k), self.iu(k)] {
                r.push(2 * k + 1);
                c.push(j);
            }
        }
        for (i, j) in [self.ix(0), self.iv(0), self.ix(n), self.iv(n)]
            .into_iter()
            .enumerate()
        {
            r.push(2 * n + i);
            c.push(j);
        }
        let eq = Pattern::new(r, c);
        let ineq = Pattern::new((0..n).collect(), (0..n).map(|k| self.iu(k)).collect());
        (eq, ineq)
    }
    fn jacobian_values(
        &mut self,
        x: &[f64],
        je: &mut [f64],
        ji: &mut [f64],
    ) -> Result<(), EvalError> {
        let (n, h) = (self.n_int, self.h());
        let mut t = 0;
        for k in 0..n {
            for v in [1.0, -1.0, -0.5 * h, -0.5 * h, 1.0, -1.0, -h] {
                je[t] = v;
                t += 1;
            }
            ji[k] = 2.0 * x[self.iu(k)];
        }
        je[t..t + 4].fill(1.0);
        Ok(())
    }
    fn hessian_pattern(&self) -> Option<Pattern> {
        let u: Vec<usize> = (0..self.n_int).map(|k| self.iu(k)).collect();
        Some(Pattern::new(u.clone(), u))
    }
    fn hessian_values(
        &mut self,
        _x: &[f64],
        obj_factor: f64,
        _le: &[f64],
        li: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        for k in 0..self.n_int {
            out[k] = 2.0 * self.h() * obj_factor + 2.0 * li[k];
        }
        Ok(())
    }
}

/// The same problem with `|u| <= u_max` as bounds, solved directly as one Clarabel QP.
fn double_integrator_reference(p: &DoubleIntegrator) -> Vec<f64> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
    let d = p.dims();
    let (pe, _) = p.jacobian_pattern();
    let mut q = DoubleIntegrator { ..*p };
    let x0 = vec![0.0; d.n];
    let mut je = vec![0.0; pe.len()];
    let mut ji = vec![0.0; p.n_int];
    q.jacobian_values(&x0, &mut je, &mut ji).unwrap();
    let mut ce = vec![0.0; d.m_eq];
    let mut ci = vec![0.0; d.m_ineq];
    q.constraints(&x0, &mut ce, &mut ci).unwrap();
    let mut e: Vec<(usize, usize, f64)> = (0..pe.len())
        .map(|k| (pe.rows()[k], pe.cols()[k], je[k]))
        .collect();
    let mut b: Vec<f64> = ce.iter().map(|v| -v).collect();
    for k in 0..p.n_int {
        e.push((d.m_eq + 2 * k, p.iu(k), 1.0));
        e.push((d.m_eq + 2 * k + 1, p.iu(k), -1.0));
        b.push(p.u_max);
        b.push(p.u_max);
    }
    let a = super::lp::csc_from_entries(d.m_eq + 2 * p.n_int, d.n, e);
    let pm = super::lp::csc_from_entries(
        d.n,
        d.n,
        (0..p.n_int)
            .map(|k| (p.iu(k), p.iu(k), 2.0 * p.h()))
            .collect(),
    );
    let cones = [
        SupportedConeT::ZeroConeT(d.m_eq),
        SupportedConeT::NonnegativeConeT(2 * p.n_int),
    ];
    let st = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let _ = CscMatrix::<f64>::zeros((0, 0));
    let mut s = DefaultSolver::new(&pm, &vec![0.0; d.n], &a, &b, &cones, st).unwrap();
    s.solve();
    s.solution.x.clone()
}

#[test]
fn sparse_optimal_control_problem_in_both_modes() {
    let mut p = DoubleIntegrator {
        n_int: 50,
        u_max: 5.0,
    };
    let d = p.dims();
    assert_eq!((d.n, d.m_eq, d.m_ineq), (152, 104, 50));
    let reference = double_integrator_reference(&p);
    // start: straight line in x, zero velocity and control
    let mut x0 = vec![0.0; d.n];
    for k in 0..=p.n_int {
        x0[p.ix(k)] = k as f64 * p.h();
    }
    for mode in [HessianMode::Exact, HessianMode::Bfgs] {
        let mut solver = SqpSolver::new(settings(mode));
        let r = solver.solve(&mut p, &x0);
        assert_eq!(r.status, Status::Solved, "{mode:?}: {}", r.message);
        let err =
            r.x.iter()
                .zip(&reference)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(
            err < 1e-5,
            "{mode:?}: max deviation {err:e} from the reference"
        );
        assert!(kkt_unscaled(&mut p, &r) < 1e-6);
        assert!(
            r.mu_ineq[0] > 1e-3 && r.mu_ineq[p.n_int / 2] < 1e-8,
            "{:?}",
            r.mu_ineq
        );
        eprintln!(
            "double integrator {mode:?}: {} it, {} QPs, {:.2} ms (qp {:.2} ms)",
            r.iterations,
            r.qp_solves,
            r.timings.total * 1e3,
            r.timings.qp * 1e3
        );
    }
}

#[test]
fn linprog_known_solutions() {
    use nalgebra::DMatrix;
    let none = DMatrix::<f64>::zeros(0, 2);
    // max 3x + 2y s.t. x + y <= 4, x + 3y <= 6, x <= 3  ->  (3, 1), value 11
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 3.0]);
    let r = linprog(
        &[-3.0, -2.0],
        &none,
        &[],
        &a,
        &[4.0, 6.0],
        &[0.0, 0.0],
        &[3.0, f64::INFINITY],
    );
    assert_eq!(r.status, LinprogStatus::Optimal);
    assert!(
        (r.x[0] - 3.0).abs() < 1e-7
            && (r.x[1] - 1.0).abs() < 1e-7
            && (r.objective + 11.0).abs() < 1e-7
    );
    // (3, 1) is a degenerate vertex (x + y <= 4, x + 3y <= 6 and x <= 3 all
    // active), so its duals are not unique: any y >= 0 with y1 + 3 y2 = 2 and
    // y1 + y2 <= 3 (the rest taken by the bound) is optimal.
    assert!(r.y_in.iter().all(|&y| y >= 0.0));
    assert!(
        (r.y_in[0] + 3.0 * r.y_in[1] - 2.0).abs() < 1e-6 && r.y_in[0] + r.y_in[1] <= 3.0 + 1e-6
    );
    // Without x <= 3 the optimum (4, 0) is non-degenerate and the dual is unique:
    // (3, 2) = y1 (1, 1) + y2 (1, 3) - z_y (0, 1) with y2 = 0 gives y = (3, 0).
    let r = linprog(
        &[-3.0, -2.0],
        &none,
        &[],
        &a,
        &[4.0, 6.0],
        &[0.0, 0.0],
        &[f64::INFINITY; 2],
    );
    assert_eq!(r.status, LinprogStatus::Optimal);
    assert!(
        (r.x[0] - 4.0).abs() < 1e-7 && r.x[1].abs() < 1e-7 && (r.objective + 12.0).abs() < 1e-7
    );
    assert!(
        (r.y_in[0] - 3.0).abs() < 1e-6 && r.y_in[1].abs() < 1e-6,
        "{:?}",
        r.y_in
    );
    // equality: min x + y s.t. x - y = 1, x, y >= 0 -> (1, 0)
    let e = DMatrix::from_row_slice(1, 2, &[1.0, -1.0]);
    let r = linprog(
        &[1.0, 1.0],
        &e,
        &[1.0],
        &none,
        &[],
        &[0.0, 0.0],
        &[f64::INFINITY; 2],
    );
    assert_eq!(r.status, LinprogStatus::Optimal);
    assert!((r.x[0] - 1.0).abs() < 1e-7 && r.x[1].abs() < 1e-7);
    // infeasible and unbounded
    let r = linprog(
        &[1.0, 1.0],
        &none,
        &[],
        &DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        &[-1.0],
        &[0.0, 0.0],
        &[f64::INFINITY; 2],
    );
    assert_eq!(r.status, LinprogStatus::Infeasible);
    let r = linprog(
        &[-1.0, 0.0],
        &none,
        &[],
        &none,
        &[],
        &[0.0, 0.0],
        &[f64::INFINITY; 2],
    );
    assert_eq!(r.status, LinprogStatus::Unbounded);
    let r = linprog(&[1.0, 1.0], &none, &[], &none, &[], &[0.0], &[1.0, 1.0]);
    assert_eq!(r.status, LinprogStatus::InvalidProblem);
}

#[test]
fn nnls_known_solutions() {
    use nalgebra::DMatrix;
    // Lawson & Hanson style: unconstrained LS solution has a negative entry
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 0.0, 1.0]);
    let b = [2.0, 1.0, -1.0];
    // LS solution is (5/3, -4/3); with x >= 0: x2 = 0, x1 = argmin (x-2)^2 + (x-1)^2 = 1.5
    let r = nnls(&a, &b);
    assert!(r.solved, "{}", r.message);
    assert!(
        (r.x[0] - 1.5).abs() < 1e-7 && r.x[1].abs() < 1e-7,
        "{:?}",
        r.x
    );
    assert!((r.residual_norm - (0.25f64 + 0.25 + 1.0).sqrt()).abs() < 1e-7);
    // consistent system with positive solution is recovered exactly
    let a = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 4.0]);
    let x = [1.0, 2.0, 0.5];
    let b: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| a[(i, j)] * x[j]).sum())
        .collect();
    let r = nnls(&a, &b);
    assert!(r.solved && r.residual_norm < 1e-7);
    assert!(!nnls(&a, &[1.0]).solved);
}

/// Rosenbrock's function with its exact Hessian and a declared preference.
struct Rosenbrock {
    preferred: HessianMode,
    with_hessian: bool,
}

impl NlpProblem for Rosenbrock {
    fn dims(&self) -> Dims {
        Dims {
            n: 2,
            m_eq: 0,
            m_ineq: 0,
        }
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2))
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]);
        Ok(())
    }
    fn constraints(&mut self, _: &[f64], _: &mut [f64], _: &mut [f64]) -> Result<(), EvalError> {
        Ok(())
    }
    fn jacobian_values(
        &mut self,
        _: &[f64],
        _: &mut [f64],
        _: &mut [f64],
    ) -> Result<(), EvalError> {
        Ok(())
    }
    fn hessian_pattern(&self) -> Option<Pattern> {
        self.with_hessian.then(|| Pattern::dense_lower(2))
    }
    fn preferred_hessian(&self) -> HessianMode {
        self.preferred
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        _: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        // lower triangle, row-major: (0,0), (1,0), (1,1)
        out[0] = obj_factor * (1200.0 * x[0] * x[0] - 400.0 * x[1] + 2.0);
        out[1] = obj_factor * (-400.0 * x[0]);
        out[2] = obj_factor * 200.0;
        Ok(())
    }
}

#[test]
fn auto_hessian_follows_the_problems_preference() {
    use HessianMode::{Bfgs, Exact, Hybrid};
    for (preferred, with_hessian, want) in [
        (Exact, true, Exact),
        (Bfgs, true, Bfgs),
        (Hybrid, true, Hybrid),
        (Exact, false, Bfgs),
        (Hybrid, false, Bfgs),
    ] {
        let mut p = Rosenbrock {
            preferred,
            with_hessian,
        };
        let r = SqpSolver::new(SqpSettings::default()).solve(&mut p, &[-1.2, 1.0]);
        assert_eq!(r.status, Status::Solved, "{preferred:?} {with_hessian}");
        assert_eq!(r.hessian, want, "{preferred:?} {with_hessian}");
        // the minimizer of Rosenbrock's function is (1, 1)
        assert!((r.x[0] - 1.0).abs() < 1e-6 && (r.x[1] - 1.0).abs() < 1e-6);
    }
}

/// The hybrid mode's settling test counts the members two sorted active
/// sets do not share.
#[test]
fn symmetric_difference_of_sorted_sets() {
    use super::sqp::sorted_symmetric_difference as diff;
    assert_eq!(diff(&[], &[]), 0);
    assert_eq!(diff(&[1, 2, 3], &[1, 2, 3]), 0);
    assert_eq!(diff(&[1, 2, 3], &[]), 3);
    assert_eq!(diff(&[1, 4, 7, 9], &[2, 4, 9, 10, 11]), 5);
}

/// The largest violation of the constraints and bounds of `p` at `x`
/// (unscaled, evaluated afresh).
fn unscaled_violation(p: &mut dyn HsProblem, x: &[f64]) -> f64 {
    let dims = p.dims();
    let (mut ce, mut ci) = (vec![0.0; dims.m_eq], vec![0.0; dims.m_ineq]);
    p.constraints(x, &mut ce, &mut ci).unwrap();
    let (mut lb, mut ub) = (vec![0.0; dims.n], vec![0.0; dims.n]);
    p.bounds(&mut lb, &mut ub);
    let mut worst = ce.iter().map(|v| v.abs()).fold(0.0, f64::max);
    worst = ci.iter().fold(worst, |w, &v| w.max(v));
    for j in 0..dims.n {
        worst = worst.max(lb[j] - x[j]).max(x[j] - ub[j]);
    }
    worst
}

#[test]
fn badly_scaled_problems_reach_their_published_optima() {
    // HS106 and HS116: variables from 1e-4 to 1e4, multipliers to 1e3
    let problems: Vec<Box<dyn HsProblem>> = vec![
        Box::new(hock_schittkowski::Hs::<hock_schittkowski::Hs106, 8>::new()),
        Box::new(hock_schittkowski::Hs::<hock_schittkowski::Hs116, 13>::new()),
    ];
    for (mut p, modes) in problems.into_iter().zip([
        &[HessianMode::Bfgs, HessianMode::Exact][..],
        // with the exact Hessian HS116 ends `LocallyInfeasible` (open)
        &[HessianMode::Bfgs][..],
    ]) {
        let info = p.hs_info();
        for &mode in modes {
            // `vmc.minimize`'s settings: rows brought to unit gradients, and
            // the iterations of a general NLP
            let st = SqpSettings {
                scaling_target_gradient: 1.0,
                max_iter: 1000,
                ..settings(mode)
            };
            let r = SqpSolver::new(st).solve(p.as_mut(), &info.x0);
            let name = format!("{} {mode:?}", info.name);
            eprintln!(
                "{name}: {:?} f = {} after {} iterations",
                r.status, r.f, r.iterations
            );
            assert!(
                r.status.is_success(),
                "{name}: {:?} {}",
                r.status,
                r.message
            );
            // the Python harness's criterion: HS116's published 97.588409
            // lies 9e-6 above the 97.587510 that IPOPT and SLSQP reach too
            let rel = (r.f - info.f_star).abs() / info.f_star.abs();
            assert!(rel <= 1e-5, "{name}: f = {} (f* = {})", r.f, info.f_star);
            assert!(unscaled_violation(p.as_mut(), &r.x) <= 1e-6, "{name}");
            for (j, (x, xs)) in r.x.iter().zip(&info.x_star).enumerate() {
                assert!(
                    (x - xs).abs() <= 1e-3 * xs.abs().max(1.0),
                    "{name}: x[{j}] = {x}, x* = {xs}"
                );
            }
        }
    }
}

#[test]
fn results_of_a_scaled_solve_are_unscaled() {
    // HS106's bilinear rows have gradients of 5e3 at x0 and are scaled by
    // 2e-4: the reported constraints, multipliers and violation are the
    // problem's own, and with them the Lagrangian is stationary unscaled
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs106, 8>::new();
    let info = p.info();
    let (log, records) = (SharedLog::default(), Arc::new(Mutex::new(Vec::new())));
    let mut solver = SqpSolver::new(SqpSettings {
        verbose: true,
        scaling_target_gradient: 1.0,
        ..settings(HessianMode::Exact)
    });
    solver.set_log_sink(Box::new(log.clone()));
    let sink = records.clone();
    solver.set_observer(Box::new(move |rec: &IterationRecord| {
        sink.lock().unwrap().push(*rec);
    }));
    let r = solver.solve(&mut p, &info.x0);
    assert_eq!(r.status, Status::Solved, "{}", r.message);
    let (mut ce, mut ci) = (vec![], vec![0.0; 6]);
    p.constraints(&r.x, &mut ce, &mut ci).unwrap();
    for i in 0..6 {
        assert!(
            (ci[i] - r.c_ineq[i]).abs() <= 1e-9 * ci[i].abs().max(1.0),
            "c[{i}]"
        );
    }
    let mut g = vec![0.0; 8];
    p.gradient(&r.x, &mut g).unwrap();
    let pat = p.jacobian_pattern().1;
    let mut jac = vec![0.0; pat.rows().len()];
    p.jacobian_values(&r.x, &mut [], &mut jac).unwrap();
    for (k, (&row, &col)) in pat.rows().iter().zip(pat.cols()).enumerate() {
        g[col] += jac[k] * r.mu_ineq[row];
    }
    for j in 0..8 {
        g[j] += r.z_upper[j] - r.z_lower[j];
    }
    // the multipliers reach 1.7e3 (x2's row), the objective's gradient is 1
    assert!(inf_norm_of(&r.mu_ineq) > 100.0, "{:?}", r.mu_ineq);
    assert!(inf_norm_of(&g) <= 1e-6 * inf_norm_of(&r.mu_ineq), "{g:?}");
    // the log's and the observer's violation are the unscaled one
    let last = *records.lock().unwrap().last().unwrap();
    assert_eq!(last.infeasibility, r.kkt.feasibility_unscaled);
    assert!(r.kkt.feasibility_unscaled <= 1e-6);
    let text = String::from_utf8(log.0.lock().unwrap().clone()).unwrap();
    let line = text
        .lines()
        .rev()
        .find(|l| l.split_whitespace().next() == Some(&last.iteration.to_string()))
        .unwrap();
    assert_eq!(
        line.split_whitespace().nth(2).unwrap(),
        format!("{:.2e}", r.kkt.feasibility_unscaled)
    );
}

fn inf_norm_of(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn rows_scaled_only_below_the_threshold_leave_hs106_far_from_its_optimum() {
    // IPOPT's rule (the default: rows that exceed 100 brought to 100)
    // leaves HS106's bilinear rows 100 times the objective's size, and the
    // solve stalls
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs106, 8>::new();
    let info = p.info();
    let ipopt_rule = settings(HessianMode::Bfgs);
    assert_eq!(ipopt_rule.scaling_target_gradient, 100.0);
    let r = SqpSolver::new(ipopt_rule).solve(&mut p, &info.x0);
    assert!(!r.status.is_success(), "{:?} f = {}", r.status, r.f);
    assert!(r.f > info.f_star * 1.01, "f = {}", r.f);
    // the target is validated against the threshold
    let e = SqpSettings::builder()
        .scaling_target_gradient(200.0)
        .build()
        .unwrap_err();
    assert!(e.to_string().contains("`scaling_target_gradient`"), "{e}");
    for bad in [0.0, f64::NAN, f64::INFINITY] {
        let e = SqpSettings::builder()
            .scaling_target_gradient(bad)
            .build()
            .unwrap_err();
        assert!(e.to_string().contains("scaling_target_gradient"), "{e}");
    }
}

#[test]
fn the_degenerate_hs013_ends_feasible_near_its_optimum() {
    // at HS013's optimum (1, 0) no KKT multipliers exist: the constraint's
    // multiplier grows like 1/(1 - x1)^2 on the way, so the strict
    // stationarity test cannot be met; the exact Hessian's Newton steps reach
    // the acceptable level at the optimum, BFGS stops short of it
    let mut p = hock_schittkowski::Hs::<hock_schittkowski::Hs013, 2>::new();
    let info = p.info();
    for (mode, tol) in [(HessianMode::Bfgs, 2e-3), (HessianMode::Exact, 1e-6)] {
        let r = SqpSolver::new(settings(mode)).solve(&mut p, &info.x0);
        let name = format!("HS013 {mode:?}");
        eprintln!(
            "{name}: {:?} f = {} after {} iterations",
            r.status, r.f, r.iterations
        );
        assert_ne!(r.status, Status::Solved, "{name}");
        if mode == HessianMode::Exact {
            assert_eq!(r.status, Status::SolvedAcceptable, "{name}");
        }
        assert!(unscaled_violation(&mut p, &r.x) <= 1e-6, "{name}");
        assert!((r.f - info.f_star).abs() <= tol, "{name}: f = {}", r.f);
    }
}
