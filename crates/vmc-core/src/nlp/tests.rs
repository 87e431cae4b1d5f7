//! Validation of the SQP solver (Hock–Schittkowski set and robustness cases).

use super::hock_schittkowski::{self, HsProblem};
use super::*;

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
#[ignore]
fn debug_hs() {
    let idx: usize = std::env::var("HS").map_or(8, |v| v.parse().unwrap());
    let mode = if std::env::var("EXACT").is_ok() {
        HessianMode::Exact
    } else {
        HessianMode::Bfgs
    };
    let mut p = hock_schittkowski::all().remove(idx);
    let info = p.hs_info();
    let mut solver = SqpSolver::new(SqpSettings {
        verbose: true,
        ..settings(mode)
    });
    let r = solver.solve(p.as_mut(), &info.x0);
    eprintln!("{r:?}");
}
