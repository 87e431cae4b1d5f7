//! Derivatives of the baseline NLP against central differences.

use super::*;
use crate::geometry::ConstraintForm;
use crate::mesh::Mesh;
use crate::scenarios::{RobotCase, breakwell, robot};
use crate::transcribe::Guess;

fn dense(p: &Pattern, vals: &[f64], nrows: usize, ncols: usize) -> Vec<f64> {
    let mut m = vec![0.0; nrows * ncols];
    for ((&i, &j), v) in p.rows().iter().zip(p.cols()).zip(vals) {
        m[i * ncols + j] += v;
    }
    m
}

fn check<N: NlpProblem>(nlp: &mut N, x: &[f64]) {
    let Dims { n, m_eq, m_ineq } = nlp.dims();
    let (pe, pi) = nlp.jacobian_pattern();
    let (mut je, mut ji) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
    nlp.jacobian_values(x, &mut je, &mut ji).unwrap();
    let (je, ji) = (dense(&pe, &je, m_eq, n), dense(&pi, &ji, m_ineq, n));
    let mut g = vec![0.0; n];
    nlp.gradient(x, &mut g).unwrap();
    let lam: Vec<f64> = (0..m_eq)
        .map(|i| ((i * 7 % 11) as f64 - 5.0) / 3.0)
        .collect();
    let mu: Vec<f64> = (0..m_ineq).map(|i| (i % 5) as f64 * 0.3).collect();
    let ph = nlp.hessian_pattern().unwrap();
    let mut hv = vec![0.0; ph.len()];
    nlp.hessian_values(x, 0.7, &lam, &mu, &mut hv).unwrap();
    let hd = dense(&ph, &hv, n, n);
    let mut xp = x.to_vec();
    let (mut ce_p, mut ci_p, mut ce_m, mut ci_m) = (
        vec![0.0; m_eq],
        vec![0.0; m_ineq],
        vec![0.0; m_eq],
        vec![0.0; m_ineq],
    );
    // Lagrangian gradient for the Hessian check.
    let lag_grad = |nlp: &mut N, x: &[f64]| -> Vec<f64> {
        let mut g = vec![0.0; n];
        nlp.gradient(x, &mut g).unwrap();
        let (mut je, mut ji) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
        nlp.jacobian_values(x, &mut je, &mut ji).unwrap();
        let (je, ji) = (dense(&pe, &je, m_eq, n), dense(&pi, &ji, m_ineq, n));
        (0..n)
            .map(|j| {
                0.7 * g[j]
                    + (0..m_eq).map(|i| lam[i] * je[i * n + j]).sum::<f64>()
                    + (0..m_ineq).map(|i| mu[i] * ji[i * n + j]).sum::<f64>()
            })
            .collect()
    };
    for j in 0..n {
        let h = 1e-6 * x[j].abs().max(1.0);
        xp[j] = x[j] + h;
        let fp = nlp.objective(&xp).unwrap();
        nlp.constraints(&xp, &mut ce_p, &mut ci_p).unwrap();
        let lp = lag_grad(nlp, &xp);
        xp[j] = x[j] - h;
        let fm = nlp.objective(&xp).unwrap();
        nlp.constraints(&xp, &mut ce_m, &mut ci_m).unwrap();
        let lm = lag_grad(nlp, &xp);
        xp[j] = x[j];
        let tol = |a: f64| 1e-5 * (1.0 + a.abs());
        let fd = (fp - fm) / (2.0 * h);
        assert!(
            (fd - g[j]).abs() < tol(fd),
            "gradient {j}: {fd} vs {}",
            g[j]
        );
        for i in 0..m_eq {
            let fd = (ce_p[i] - ce_m[i]) / (2.0 * h);
            assert!(
                (fd - je[i * n + j]).abs() < tol(fd),
                "J_E[{i},{j}]: {fd} vs {}",
                je[i * n + j]
            );
        }
        for i in 0..m_ineq {
            let fd = (ci_p[i] - ci_m[i]) / (2.0 * h);
            assert!(
                (fd - ji[i * n + j]).abs() < tol(fd),
                "J_I[{i},{j}]: {fd} vs {}",
                ji[i * n + j]
            );
        }
        for i in j..n {
            let fd = (lp[i] - lm[i]) / (2.0 * h);
            let ex = hd[i * n + j];
            assert!(
                (fd - ex).abs() < 1e-4 * (1.0 + fd.abs()),
                "H[{i},{j}]: {fd} vs {ex}"
            );
        }
    }
}

fn perturbed(x0: &[f64]) -> Vec<f64> {
    x0.iter()
        .enumerate()
        .map(|(i, v)| v + 0.05 * (((i * 13) % 7) as f64 - 3.0) / 3.0)
        .collect()
}

#[test]
fn robot_derivatives_match_finite_differences() {
    let p = robot(RobotCase::Three).unwrap();
    let mut nlp = BaselineNlp::new(&p, 6, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    let x = perturbed(nlp.initial_point());
    check(&mut nlp, &x);
}

#[test]
fn breakwell_derivatives_match_finite_differences() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let mut nlp = BaselineNlp::new(&p, 7, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    let x = perturbed(nlp.initial_point());
    check(&mut nlp, &x);
}

#[test]
fn dimensions_follow_table_3_1() {
    // Robot Case 3 at 25 nodes: (n + m) N + 1 parameters, n N + l equalities
    // (l = 2 + 1 + 2 boundary conditions), p N obstacle inequalities.
    let p = robot(RobotCase::Three).unwrap();
    let nlp = BaselineNlp::new(&p, 25, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    let d = nlp.dimensions();
    assert_eq!(
        (d.parameters, d.equalities, d.inequalities),
        (5 * 25 + 1, 3 * 25 + 5, 4 * 25)
    );
    let e = BaselineNlp::new(
        &breakwell(0.1).unwrap(),
        3,
        &Guess::StraightLine,
        ConstraintForm::default(),
    )
    .unwrap_err();
    assert!(matches!(
        e,
        TranscribeError::TooFewNodes {
            nodes: 3,
            min: 4,
            ..
        }
    ));
}

/// The one-interval mesh evaluates the global rule's formulas to the bit:
/// `h = (t_f − t_0)/2`, `t_k = h (τ_k + 1) + t_0`, defects `D x − h f`, cost
/// `h Σ w_k L_k + Φ`, computed here directly from the LGL rule.
#[test]
fn one_interval_mesh_is_the_global_rule_to_the_bit() {
    global_rule_to_the_bit(robot(RobotCase::Three).unwrap(), 9);
    global_rule_to_the_bit(breakwell(1.0 / 9.0).unwrap(), 11);
}

fn global_rule_to_the_bit<M: Model + Clone>(p: Problem<M>, nodes: usize) {
    let mut nlp = BaselineNlp::on_mesh(
        &p,
        &Mesh::single(nodes).unwrap(),
        &Guess::StraightLine,
        ConstraintForm::default(),
    )
    .unwrap();
    let y = perturbed(nlp.initial_point());
    let x: Vec<f64> = y.iter().zip(&nlp.scale).map(|(y, s)| y * s).collect();
    let Dims { m_eq, m_ineq, .. } = nlp.dims();
    let (mut ce, mut ci) = (vec![0.0; m_eq], vec![0.0; m_ineq]);
    nlp.constraints(&y, &mut ce, &mut ci).unwrap();
    let f_nlp = nlp.objective(&y).unwrap();

    let lgl = Lgl::new(nodes - 1).unwrap();
    let dm = lgl.differentiation_matrix();
    let (n_x, n_z) = (nlp.n_x, nlp.n_z);
    let (t0, tf) = (
        p.t0(),
        if nlp.free_tf {
            x[x.len() - 1]
        } else {
            nlp.tf_fixed
        },
    );
    let h = (tf - t0) * 0.5;
    let mut f = vec![0.0; n_x];
    let mut cost = 0.0;
    for k in 0..nodes {
        let t = h * (lgl.nodes()[k] + 1.0) + t0;
        let z = &x[k * n_z..(k + 1) * n_z];
        p.model().dynamics(&z[..n_x], &z[n_x..], t, &mut f);
        for i in 0..n_x {
            let dx: f64 = (0..nodes).map(|j| dm[(k, j)] * x[j * n_z + i]).sum();
            assert_eq!(ce[k * n_x + i], dx - h * f[i], "defect {k}, {i}");
        }
        if nlp.has_lagrange {
            cost += h * lgl.weights()[k] * p.cost().lagrange_value(&z[..n_x], &z[n_x..], t);
        }
        if k + 1 == nodes {
            cost += p.cost().mayer_value(&z[..n_x], tf, t0);
        }
    }
    assert_eq!(f_nlp, cost);
    // the guess's node times, as the rule gives them
    let times = lgl.times(t0, p.final_time().guess()).unwrap();
    let (xs, _) = crate::transcribe::guess_at(&p, &Guess::StraightLine, &times).unwrap();
    for (k, xk) in xs.iter().enumerate() {
        for (i, v) in xk.iter().enumerate() {
            assert_eq!(nlp.x0[k * n_z + i], v / nlp.scale[k * n_z + i]);
        }
    }
}

#[test]
fn multi_interval_derivatives_match_finite_differences() {
    let mesh = Mesh::new(vec![0.0, 0.4, 0.7, 1.0], vec![3, 2, 3]).unwrap();
    let p = robot(RobotCase::Three).unwrap();
    let mut nlp =
        BaselineNlp::on_mesh(&p, &mesh, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    // 3 intervals: 11 nodes, 2 boundaries of 3 continuity rows, the two
    // repeated boundary nodes without obstacle rows
    let d = nlp.dimensions();
    assert_eq!(d.nodes, 11);
    assert_eq!((d.equalities, d.inequalities), (3 * 11 + 2 * 3 + 5, 4 * 9));
    let x = perturbed(nlp.initial_point());
    check(&mut nlp, &x);
    let p = breakwell(1.0 / 9.0).unwrap();
    let mut nlp =
        BaselineNlp::on_mesh(&p, &mesh, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    let x = perturbed(nlp.initial_point());
    check(&mut nlp, &x);
}

/// Robot Case 3's unicycle with bounded rates of both controls.
fn rate_robot(tf: crate::problem::FinalTime) -> Problem<crate::model::Unicycle> {
    use crate::model::{Bound, Unicycle};
    Problem::builder(Unicycle::default())
        .final_time(tf)
        .initial_position(vec![1.0, 1.0])
        .initial_heading(0.7)
        .final_position(vec![9.0, 9.0])
        .control_bounds(Unicycle::control_bounds(0.1, 2.0).unwrap().to_vec())
        .control_rate_bounds(vec![
            Bound::new("v_dot", -0.01, 0.01).unwrap(),
            Bound::new("omega_dot", -0.5, 0.5).unwrap(),
        ])
        .build()
        .unwrap()
}

#[test]
fn multi_interval_rate_rows_match_finite_differences() {
    use crate::problem::FinalTime;
    let mesh = Mesh::new(vec![0.0, 0.35, 0.6, 1.0], vec![3, 4, 3]).unwrap();
    for tf in [FinalTime::Fixed(130.0), FinalTime::free(130.0)] {
        let p = rate_robot(tf);
        let mut nlp =
            BaselineNlp::on_mesh(&p, &mesh, &Guess::StraightLine, ConstraintForm::default())
                .unwrap();
        // 13 nodes with a row per bound end and control at each (both nodes
        // of a boundary), continuity of 3 states and 2 controls at 2
        // boundaries, 2 + 1 + 2 boundary conditions
        let d = nlp.dimensions();
        assert_eq!(d.nodes, 13);
        assert_eq!(
            (d.equalities, d.inequalities),
            (3 * 13 + 2 * (3 + 2) + 5, 2 * 2 * 13)
        );
        let x = perturbed(nlp.initial_point());
        check(&mut nlp, &x);
    }
}

#[test]
fn rate_rows_use_their_own_interval() {
    // u(t) = t² on [0, 10] split at t = 4: each interval's rows give 2t at
    // its nodes, the boundary's two nodes both 8 (a global D could not).
    use crate::model::{Bound, DoubleIntegrator};
    use crate::problem::{Cost, FinalTime};
    let p = Problem::builder(DoubleIntegrator::new(1).unwrap())
        .final_time(FinalTime::Fixed(10.0))
        .cost(Cost::control_effort(vec![1.0]))
        .initial_position(vec![0.0])
        .final_position(vec![1.0])
        .control_rate_bounds(vec![Bound::new("u_dot", -100.0, 100.0).unwrap()])
        .build()
        .unwrap();
    let mesh = Mesh::new(vec![0.0, 0.4, 1.0], vec![3, 4]).unwrap();
    let mut nlp =
        BaselineNlp::on_mesh(&p, &mesh, &Guess::StraightLine, ConstraintForm::default()).unwrap();
    let times = mesh_times(&nlp.c, 0.0, 10.0);
    let mut y = nlp.initial_point().to_vec();
    for (k, t) in times.iter().enumerate() {
        y[k * nlp.n_z + nlp.n_x] = t * t / nlp.scale[k * nlp.n_z + nlp.n_x];
    }
    let Dims { m_eq, m_ineq, .. } = nlp.dims();
    let (mut ce, mut ci) = (vec![0.0; m_eq], vec![0.0; m_ineq]);
    nlp.constraints(&y, &mut ce, &mut ci).unwrap();
    // rows: lower then upper end at each node, after nothing else
    assert_eq!(m_ineq, 2 * times.len());
    for (k, t) in times.iter().enumerate() {
        let rate = ci[2 * k + 1] + 100.0;
        assert!(
            (rate - 2.0 * t).abs() < 1e-10,
            "node {k}: {rate} vs {}",
            2.0 * t
        );
    }
    assert_eq!((times[3], times[4]), (4.0, 4.0));
    // the control's continuity row at the boundary, after the states'
    let (m_def, u4) = (times.len() * nlp.n_x, 4 * nlp.n_z + nlp.n_x);
    assert_eq!(ce[m_def + nlp.n_x], 0.0);
    y[u4] += 1.0 / nlp.scale[u4];
    nlp.constraints(&y, &mut ce, &mut ci).unwrap();
    assert!((ce[m_def + nlp.n_x] + 1.0).abs() < 1e-12);
}
