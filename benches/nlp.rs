//! SQP benchmarks: the Hock–Schittkowski set (BFGS and exact Hessian), the
//! effect of Clarabel solver reuse inside the SQP, and a micro-measurement of
//! Clarabel reuse (`update_*` + solve) against rebuild (`new` + solve) on the
//! dense QP size quoted in issue #3 (35 variables, 60 inequalities).
//!
//! Run: `cargo bench --bench nlp` (or `-- --quick`).

use std::hint::black_box;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use criterion::{Criterion, criterion_group, criterion_main};
use vmc::nlp::hock_schittkowski;
use vmc::nlp::{HessianMode, SqpSettings, SqpSolver};

fn hs_set(c: &mut Criterion) {
    for mode in [HessianMode::Bfgs, HessianMode::Exact] {
        let mut group = c.benchmark_group(format!("hs_{mode:?}").to_lowercase());
        for mut p in hock_schittkowski::all() {
            let info = p.hs_info();
            let settings = SqpSettings {
                hessian: mode,
                ..SqpSettings::default()
            };
            let mut solver = SqpSolver::new(settings);
            let r = solver.solve(p.as_mut(), &info.x0);
            eprintln!(
                "{} {mode:?}: {:?} it={} qp={} qp_it={} f={:.9} | t={:.1} us (eval {:.1}, qp {:.1}, other {:.1})",
                info.name,
                r.status,
                r.iterations,
                r.qp_solves,
                r.qp_iterations,
                r.f,
                r.timings.total * 1e6,
                r.timings.evaluation * 1e6,
                r.timings.qp * 1e6,
                r.timings.other * 1e6
            );
            group.bench_function(info.name, |b| {
                b.iter(|| black_box(solver.solve(p.as_mut(), &info.x0).f));
            });
        }
        group.finish();
    }
}

fn sqp_qp_reuse(c: &mut Criterion) {
    let mut group = c.benchmark_group("sqp_qp_reuse");
    for (name, idx) in [("HS071", 8usize), ("HS044", 7), ("HS076", 9)] {
        for reuse in [false, true] {
            let mut p = hock_schittkowski::all().remove(idx);
            let x0 = p.hs_info().x0;
            let settings = SqpSettings {
                qp_reuse: reuse,
                ..SqpSettings::default()
            };
            let mut solver = SqpSolver::new(settings);
            group.bench_function(format!("{name}/reuse={reuse}"), |b| {
                b.iter(|| black_box(solver.solve(p.as_mut(), &x0).f));
            });
        }
    }
    group.finish();
}

/// Seeded linear congruential generator in [-1, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn dense_qp(n: usize, m: usize, seed: u64) -> (CscMatrix<f64>, Vec<f64>, CscMatrix<f64>, Vec<f64>) {
    let mut rng = Lcg(seed);
    // P = M Mᵀ + I (upper triangle), A dense, b > 0 so x = 0 is feasible
    let mm: Vec<f64> = (0..n * n).map(|_| rng.next()).collect();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            let mut v: f64 = (0..n).map(|k| mm[i * n + k] * mm[j * n + k]).sum();
            if i == j {
                v += 1.0;
            }
            rowval.push(i);
            nzval.push(v);
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let q: Vec<f64> = (0..n).map(|_| 10.0 * rng.next()).collect();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for _ in 0..n {
        for i in 0..m {
            rowval.push(i);
            nzval.push(rng.next());
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, n, colptr, rowval, nzval);
    let b: Vec<f64> = (0..m).map(|_| 0.5 + rng.next().abs()).collect();
    (p, q, a, b)
}

fn clarabel_reuse(c: &mut Criterion) {
    let mut group = c.benchmark_group("clarabel_dense_qp");
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    for (n, m) in [(35usize, 60usize), (35, 200), (8, 12)] {
        let (p, q, a, b) = dense_qp(n, m, 7);
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        group.bench_function(format!("{n}x{m}/rebuild"), |bch| {
            bch.iter(|| {
                let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, settings.clone()).unwrap();
                s.solve();
                black_box(s.solution.obj_val)
            });
        });
        let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, settings.clone()).unwrap();
        s.solve();
        eprintln!("dense QP {n}x{m}: {} IPM iterations", s.solution.iterations);
        group.bench_function(format!("{n}x{m}/update"), |bch| {
            bch.iter(|| {
                s.update_P(&p.nzval).unwrap();
                s.update_A(&a.nzval).unwrap();
                s.update_q(&q).unwrap();
                s.update_b(&b).unwrap();
                s.solve();
                black_box(s.solution.obj_val)
            });
        });
        let loose = DefaultSettings {
            tol_gap_abs: 1e-6,
            tol_gap_rel: 1e-6,
            tol_feas: 1e-6,
            ..settings.clone()
        };
        group.bench_function(format!("{n}x{m}/rebuild_tol1e-6"), |bch| {
            bch.iter(|| {
                let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, loose.clone()).unwrap();
                s.solve();
                black_box(s.solution.obj_val)
            });
        });
        let noeq = DefaultSettings {
            equilibrate_enable: false,
            ..settings.clone()
        };
        group.bench_function(format!("{n}x{m}/rebuild_no_equilibration"), |bch| {
            bch.iter(|| {
                let mut s = DefaultSolver::new(&p, &q, &a, &b, &cones, noeq.clone()).unwrap();
                s.solve();
                black_box(s.solution.obj_val)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, hs_set, sqp_qp_reuse, clarabel_reuse);
criterion_main!(benches);
