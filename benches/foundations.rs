//! Benchmarks of the numerical foundations: LGL rules (built once per mesh),
//! B-spline bases (evaluated at every node of every SQP iteration when the
//! knots move) and barycentric dense sampling of a finished trajectory.
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use vmc::bspline::BSplineBasis;
use vmc::collocation::Lgl;

fn lgl(c: &mut Criterion) {
    let mut group = c.benchmark_group("lgl_new");
    for n in [10, 25, 100] {
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, &n| {
            b.iter(|| Lgl::new(black_box(n)).unwrap())
        });
    }
    group.finish();
}

fn bspline(c: &mut Criterion) {
    let mut group = c.benchmark_group("bspline");
    for n_control in [4, 10] {
        let basis = BSplineBasis::uniform(3, n_control, 0.0, 10.0).unwrap();
        let mut values = [0.0; 4];
        group.bench_function(BenchmarkId::new("cubic_nonzero", n_control), |b| {
            b.iter(|| basis.nonzero(black_box(3.7), &mut values).unwrap())
        });
        let mut ders = [0.0; 12];
        group.bench_function(BenchmarkId::new("cubic_nonzero_d2", n_control), |b| {
            b.iter(|| {
                basis
                    .nonzero_derivatives(black_box(3.7), 2, &mut ders)
                    .unwrap()
            })
        });
    }
    let basis = BSplineBasis::uniform(3, 10, 0.0, 10.0).unwrap();
    let nodes = Lgl::new(25).unwrap().times(0.0, 10.0).unwrap();
    group.bench_function("cubic_10cp_matrices_d2_at_26_lgl_nodes", |b| {
        b.iter(|| basis.matrices(black_box(&nodes), 2).unwrap())
    });
    group.finish();
}

fn dense_sampling(c: &mut Criterion) {
    let lgl = Lgl::new(25).unwrap();
    let interp = lgl.interpolator(0.0, 10.0).unwrap();
    let values: Vec<f64> = interp.nodes().iter().map(|t| t.sin()).collect();
    let points: Vec<f64> = (0..1000).map(|k| 10.0 * k as f64 / 999.0).collect();
    c.bench_function("barycentric_n25_1000_points_with_derivatives", |b| {
        b.iter(|| {
            points
                .iter()
                .map(|&t| {
                    interp
                        .eval_with_derivatives(black_box(&values), t)
                        .unwrap()
                        .2
                })
                .sum::<f64>()
        })
    });
    c.bench_function("barycentric_n25_matrix_1000x26", |b| {
        b.iter(|| interp.matrix(black_box(&points), 0).unwrap())
    });
}

criterion_group!(benches, lgl, bspline, dense_sampling);
criterion_main!(benches);
