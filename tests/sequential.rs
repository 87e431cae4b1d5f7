//! Sequential VMC (Algorithm 4.1) where the answer is known: Breakwell, where
//! polynomial VMC is already full-space optimal (Sec. 3.4), a planar double
//! integrator that it brings to the baseline's optimum, the settings and the
//! error paths. The robot tables are in `sequential_robot.rs`.

use vmc::geometry::{Obstacle, Obstacles};
use vmc::model::DoubleIntegrator;
use vmc::nlp::HessianMode;
use vmc::problem::{Cost, FinalTime, Problem};
use vmc::scenarios::{RobotCase, breakwell, robot};
use vmc::solution::{MethodData, SequentialHistory, SequentialStop, Solution};
use vmc::transcribe::{
    Baseline, CertifySettings, Guess, ReferencePoint, Sequential, SolveOptions, TranscribeError,
    Vmc, solve,
};

fn exact() -> SolveOptions {
    let mut o = SolveOptions::default();
    o.sqp.hessian = HessianMode::Exact;
    o
}

fn history(sol: &Solution) -> &SequentialHistory {
    match &sol.extras {
        MethodData::Sequential { history, .. } => history,
        other => panic!("{other:?}"),
    }
}

fn monotone(h: &SequentialHistory) {
    for w in h.iterations.windows(2) {
        assert!(w[1].cost <= w[0].cost, "{} > {}", w[1].cost, w[0].cost);
    }
}

/// Step 2 of Algorithm 4.1 stops at once: the first run passes Lemma 3.7.
#[test]
fn breakwell_stops_at_the_full_space_optimum() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let sol = Sequential::default()
        .solve(&p, 25, &[Guess::StraightLine], &exact())
        .unwrap();
    let h = history(&sol);
    assert_eq!(h.stop, SequentialStop::FullSpaceOptimal);
    assert_eq!(h.iterations.len(), 1);
    assert!(h.iterations[0].residual.unwrap() < 1e-3);
    assert!((sol.cost - 4.0).abs() < 4e-3, "{}", sol.cost);
}

/// Without the check, P5 and P6 find no direction that improves Breakwell's
/// VMC optimum (Sec. 4.3: they validate optimality too): the cost stays put.
#[test]
fn breakwell_without_the_check_finds_no_improving_direction() {
    let p = breakwell(1.0 / 9.0).unwrap();
    let method = Sequential {
        certify: None,
        max_iterations: 5,
        ..Sequential::default()
    };
    let sol = method
        .solve(&p, 15, &[Guess::StraightLine], &exact())
        .unwrap();
    let h = history(&sol);
    eprintln!(
        "stop {:?}, costs {:?}, z {:?}",
        h.stop,
        h.iterations.iter().map(|i| i.cost).collect::<Vec<_>>(),
        h.iterations.iter().map(|i| i.lp_z).collect::<Vec<_>>()
    );
    monotone(h);
    let first = h.iterations[0].cost;
    assert!(
        (first - sol.cost).abs() <= 1e-6 * first,
        "{first} -> {}",
        sol.cost
    );
}

/// Minimum effort for a planar double integrator in fixed time with prescribed
/// end velocities (BC3) around one obstacle.
fn planar() -> Problem<DoubleIntegrator> {
    let obstacles =
        Obstacles::new(vec![Obstacle::circle([0.5, 0.45], 0.2, 0.0).unwrap()], 0.0).unwrap();
    Problem::builder(DoubleIntegrator::new(2).unwrap())
        .final_time(FinalTime::Fixed(1.0))
        .cost(Cost::control_effort(vec![1.0, 1.0]))
        .initial_position(vec![0.0, 0.0])
        .initial_velocity(vec![1.0, 0.0])
        .final_position(vec![1.0, 1.0])
        .final_velocity(vec![0.0, 1.0])
        .obstacles(obstacles)
        .build()
        .unwrap()
}

/// A planar double integrator (minimum effort, fixed t_f, prescribed end
/// velocities, one obstacle): the straight-line prey's VMC is not full-space
/// optimal; sequential VMC closes most of the gap to the baseline, monotonically.
#[test]
fn planar_double_integrator_approaches_the_baseline() {
    let p = planar();
    let nodes = 12;
    let method = Sequential {
        vmc: Vmc {
            reference: ReferencePoint::Fixed(vec![3.0, -2.0]),
            ..Vmc::default()
        },
        max_iterations: 15,
        ..Sequential::default()
    };
    let sol = method
        .solve(&p, nodes, &[Guess::StraightLine], &exact())
        .unwrap();
    let base = solve(
        &Baseline::new(),
        &p,
        nodes,
        &Guess::Solution(Box::new(sol.clone())),
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(base.converged_at_nodes());
    let h = history(&sol);
    let first = h.iterations[0].cost;
    eprintln!(
        "baseline {:.6}, runs {:?}, stop {:?}",
        base.cost,
        h.iterations.iter().map(|i| i.cost).collect::<Vec<_>>(),
        h.stop
    );
    assert!(sol.converged_at_nodes() && h.iterations.len() >= 4);
    monotone(h);
    assert!(
        first > 1.01 * base.cost,
        "VMC already at the baseline: {first}"
    );
    assert!(
        sol.cost - base.cost < 0.2 * (first - base.cost),
        "{}",
        sol.cost
    );
    assert!(sol.check.max_node_penetration() < 1e-6);
}

/// `improve` from an existing VMC run gives what `solve` gives from the same
/// run; a fixed reference point stays where it was.
#[test]
fn improve_continues_a_vmc_solution() {
    let case = RobotCase::One;
    let p = robot(case).unwrap();
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
        ..Vmc::default()
    };
    let method = Sequential {
        vmc: vmc.clone(),
        max_iterations: 3,
        move_reference: false,
        ..Sequential::default()
    };
    let options = SolveOptions::default();
    let first = solve(&vmc, &p, 10, &Guess::StraightLine, &options).unwrap();
    let a = method.improve(&p, &first, &options).unwrap();
    let b = method
        .solve(&p, 10, &[Guess::StraightLine], &options)
        .unwrap();
    assert_eq!(history(&a).iterations[0].cost, first.cost);
    assert!((a.tf - b.tf).abs() < 1e-9 * a.tf, "{} vs {}", a.tf, b.tf);
    assert!(a.tf < first.tf);
    let MethodData::Sequential { subspace, .. } = &a.extras else {
        panic!()
    };
    let MethodData::Vmc { reference, .. } = subspace.as_ref() else {
        panic!()
    };
    assert_eq!(reference, &case.vmc_reference_point().to_vec());
    // the history survives JSON
    assert_eq!(Solution::from_json(&a.to_json().unwrap()).unwrap(), a);
}

/// An optimized reference point stays optimized in every run (on the planar
/// double integrator: with the robot, polynomial VMC with an optimized
/// reference point does not converge within the SQP's iteration limit).
#[test]
fn optimized_reference_point_runs() {
    let p = planar();
    let method = Sequential {
        vmc: Vmc {
            reference: ReferencePoint::Optimized(vec![3.0, -2.0]),
            ..Vmc::default()
        },
        max_iterations: 4,
        ..Sequential::default()
    };
    let sol = method
        .solve(&p, 12, &[Guess::StraightLine], &exact())
        .unwrap();
    let h = history(&sol);
    eprintln!(
        "optimized reference: runs {:?}, stop {:?}",
        h.iterations.iter().map(|i| i.cost).collect::<Vec<_>>(),
        h.stop
    );
    assert!(
        sol.converged_at_nodes() && h.iterations.len() == 5,
        "{:?}",
        h.stop
    );
    monotone(h);
    assert!(sol.cost < h.iterations[0].cost);
    // 8 free PCPs (12 nodes, BC3) and the reference point; t_f is fixed
    assert_eq!(sol.dimensions.parameters, 8 + 2);
}

#[test]
fn bad_settings_and_inputs_name_the_field() {
    let p = breakwell(0.3).unwrap();
    let field = |r: Result<Solution, TranscribeError>| match r {
        Err(TranscribeError::Unsupported { field, .. }) => field,
        other => panic!("{other:?}"),
    };
    let guesses = [Guess::StraightLine];
    let o = SolveOptions::default();
    for (method, name) in [
        (
            Sequential {
                xi_min: 0.0,
                ..Sequential::default()
            },
            "sequential.xi_min",
        ),
        (
            Sequential {
                xi_min: 1.5,
                ..Sequential::default()
            },
            "sequential.xi_min",
        ),
        (
            Sequential {
                step: f64::NAN,
                ..Sequential::default()
            },
            "sequential.step",
        ),
        (
            Sequential {
                direction_tol: -1.0,
                ..Sequential::default()
            },
            "sequential.direction_tol",
        ),
        (
            Sequential {
                max_box: 0.5,
                ..Sequential::default()
            },
            "sequential.max_box",
        ),
        (
            Sequential {
                improvement_tol: f64::INFINITY,
                ..Sequential::default()
            },
            "sequential.improvement_tol",
        ),
        (
            Sequential {
                certify: Some(CertifySettings {
                    stationarity_tol: 0.0,
                    ..CertifySettings::default()
                }),
                ..Sequential::default()
            },
            "certify.stationarity_tol",
        ),
    ] {
        assert_eq!(field(method.solve(&p, 8, &guesses, &o)), name);
    }
    let base = solve(&Baseline::new(), &p, 8, &Guess::StraightLine, &o).unwrap();
    assert_eq!(
        field(Sequential::default().improve(&p, &base, &o)),
        "solution.extras"
    );
    assert!(matches!(
        Sequential::default().solve(&p, 1, &guesses, &o),
        Err(TranscribeError::TooFewNodes { .. })
    ));
}
