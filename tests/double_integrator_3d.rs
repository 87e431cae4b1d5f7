//! A three-dimensional double integrator, rest to rest in fixed time, solved
//! by the LGL baseline, polynomial VMC and BVMC.
//!
//! Unconstrained, the minimum of `J = ∫ ½ Σ w_i u_i² dt` is the cubic
//! `r(t) = r_0 + Δr (3s² − 2s³)`, `s = t/T`, with `J* = 6 Σ w_i Δr_i² / T³`.
//! The baseline's collocation holds the cubic exactly; so does BVMC's cubic
//! prey with `v ≡ 1` (one Bézier segment), and polynomial VMC with the
//! cubic as its prey. With VMC's default prey, the straight line traversed
//! uniformly, the end velocities are met only by bending the path (Lemma 3.4
//! moves the prey at the second and second-to-last nodes off the line), and
//! it lands far above `J*`: the prey is what VMC's subspace hinges on. With
//! a velocity bound that cuts the cubic's peak, the baseline is the reference
//! and the VMC methods stay above it, BVMC with more control points close.

use vmc::model::{Bound, DoubleIntegrator};
use vmc::nlp::HessianMode;
use vmc::problem::{Cost, FinalTime, Problem};
use vmc::solution::Solution;
use vmc::transcribe::{Baseline, Bvmc, Guess, Prey, SolveOptions, Transcription, Vmc, solve};

const WEIGHTS: [f64; 3] = [1.0, 2.0, 3.0];
const GOAL: [f64; 3] = [1.0, 2.0, -1.0];
const TF: f64 = 2.0;

fn problem(vy_max: Option<f64>) -> Problem<DoubleIntegrator> {
    let mut b = Problem::builder(DoubleIntegrator::new(3).unwrap())
        .final_time(FinalTime::Fixed(TF))
        .cost(Cost::control_effort(WEIGHTS.to_vec()))
        .initial_position(vec![0.0; 3])
        .initial_velocity(vec![0.0; 3])
        .final_position(GOAL.to_vec())
        .final_velocity(vec![0.0; 3]);
    if let Some(vmax) = vy_max {
        // states: x, y, z, ẋ, ẏ, ż
        b = b.state_bound(
            4,
            Bound {
                lower: f64::NEG_INFINITY,
                upper: vmax,
            },
        );
    }
    b.build().unwrap()
}

fn analytic_cost() -> f64 {
    6.0 * WEIGHTS
        .iter()
        .zip(GOAL)
        .map(|(w, d)| w * d * d)
        .sum::<f64>()
        / TF.powi(3)
}

/// VMC with the unconstrained optimum's cubic time law as its prey.
fn cubic_prey() -> Vmc {
    Vmc {
        prey: Prey::Polynomial {
            coefficients: GOAL
                .iter()
                .map(|&d| vec![0.0, 0.0, 3.0 * d, -2.0 * d])
                .collect(),
        },
        ..Vmc::default()
    }
}

fn run<T: Transcription<DoubleIntegrator>>(
    method: &T,
    p: &Problem<DoubleIntegrator>,
    nodes: usize,
) -> Solution {
    // the exact Hessian: with one Bézier segment BFGS needs many iterations
    let mut options = SolveOptions::default();
    options.sqp.hessian = HessianMode::Exact;
    let sol = solve(method, p, nodes, &Guess::StraightLine, &options).unwrap();
    assert!(
        sol.is_success(),
        "{}: {:?} {}",
        method.name(),
        sol.status,
        sol.message
    );
    sol
}

#[test]
fn free_space_optimum_is_the_analytic_cubic() {
    let p = problem(None);
    let j = analytic_cost();
    assert!((j - 9.0).abs() < 1e-12);
    let base = run(&Baseline::new(), &p, 15);
    let bvmc = run(&Bvmc::default(), &p, 15);
    let vmc = run(&cubic_prey(), &p, 15);
    let line = run(&Vmc::default(), &p, 15);
    eprintln!(
        "J* = {j}: baseline {:.9}, BVMC {:.9}, VMC {:.9} (straight-line prey {:.6})",
        base.cost, bvmc.cost, vmc.cost, line.cost
    );
    assert!((base.cost - j).abs() < 1e-6 * j, "baseline {}", base.cost);
    assert!((bvmc.cost - j).abs() < 1e-6 * j, "BVMC {}", bvmc.cost);
    assert!((vmc.cost - j).abs() < 1e-6 * j, "VMC {}", vmc.cost);
    assert!(line.cost > 2.0 * j, "straight-line prey {}", line.cost);
    // The baseline's nodes lie on the cubic.
    for (t, x) in base.times.iter().zip(&base.states) {
        let s = t / TF;
        for c in 0..3 {
            let r = GOAL[c] * (3.0 * s * s - 2.0 * s * s * s);
            assert!(
                (x[c] - r).abs() < 1e-6,
                "t = {t}, component {c}: {} vs {r}",
                x[c]
            );
        }
    }
}

/// With `ẏ ≤ 1.2` (the cubic's peak is `1.5 Δy / T = 1.5`) there is no closed
/// form: the baseline, converged in the node count, is the reference. The
/// VMC methods' subspaces with the default prey shapes (four control points,
/// the cubic prey) cannot ride the bound and pay for it; eight control points
/// come within a few per cent, on either side, since BVMC's quadrature of the
/// cost is inexact across the spline's knots.
#[test]
fn an_active_velocity_bound_keeps_the_methods_in_order() {
    let p = problem(Some(1.2));
    let base = run(&Baseline::new(), &p, 15);
    let fine = run(&Baseline::new(), &p, 40);
    let bvmc = run(&Bvmc::default(), &p, 15);
    let bvmc8 = run(
        &Bvmc {
            control_points: 8,
            ..Bvmc::default()
        },
        &p,
        15,
    );
    let vmc = run(&cubic_prey(), &p, 15);
    let j = analytic_cost();
    eprintln!(
        "ẏ ≤ 1.2: baseline {:.6} (40 nodes {:.6}), BVMC {:.6} (8 control points {:.6}), \
         VMC {:.6}; unbounded {j}",
        base.cost, fine.cost, bvmc.cost, bvmc8.cost, vmc.cost
    );
    assert!((base.cost - fine.cost).abs() < 3e-3 * fine.cost);
    // the bound is active: the optimum costs more than the unbounded one
    assert!(fine.cost > 1.15 * j, "baseline {}", fine.cost);
    for s in [&base, &bvmc, &bvmc8, &vmc] {
        let peak = s.states.iter().map(|x| x[4]).fold(f64::MIN, f64::max);
        assert!(
            peak < 1.2 + 1e-6,
            "{}: peak ẏ at the nodes {peak}",
            s.method
        );
    }
    for s in [&bvmc, &vmc] {
        assert!(
            s.cost > fine.cost && s.cost < 1.35 * fine.cost,
            "{}: {}",
            s.method,
            s.cost
        );
    }
    assert!(
        (bvmc8.cost - fine.cost).abs() < 0.03 * fine.cost,
        "{}",
        bvmc8.cost
    );
}
