//! Minimum-time robot (Sec. 8.2) by polynomial VMC with the dissertation's
//! reference points and the straight-line prey.

use vmc::geometry::{Obstacle, Obstacles};
use vmc::model::Unicycle;
use vmc::problem::{FinalTime, Problem};
use vmc::transcribe::vmc::{ReferencePoint, Vmc};

fn robot(case: usize) -> (Problem<Unicycle>, Vec<f64>) {
    let c = |x: f64, y: f64, r2: f64| Obstacle::circle([x, y], r2.sqrt(), 0.0).unwrap();
    let (obs, r) = match case {
        1 => (vec![c(5., 5., 4.)], vec![130.0, -120.0]),
        2 => (
            vec![c(4., 4., 4.), c(6., 7., 1.), c(8., 8., 0.5)],
            vec![150.0, -160.0],
        ),
        _ => (
            vec![c(4., 4., 4.), c(6., 7., 1.), c(8., 8., 0.5), c(8., 6., 1.)],
            vec![100.0, -100.0],
        ),
    };
    let p = Problem::builder(Unicycle::default())
        .final_time(FinalTime::free(120.0))
        .initial_position(vec![1.0, 1.0])
        .initial_heading(45f64.to_radians())
        .final_position(vec![9.0, 9.0])
        .control_bounds(
            Unicycle::control_bounds(0.1, 135f64.to_radians())
                .unwrap()
                .to_vec(),
        )
        .obstacles(Obstacles::new(obs, 0.0).unwrap())
        .build()
        .unwrap();
    (p, r)
}

fn solve(case: usize, nodes: usize) -> vmc::transcribe::vmc::VmcSolution {
    let (p, r) = robot(case);
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(r),
        ..Vmc::default()
    };
    let s = vmc.solve(&p, nodes).unwrap();
    assert!(
        s.status.is_success(),
        "case {case}, {nodes} nodes: {:?}",
        s.status
    );
    let pen = s.node_check.as_ref().unwrap().max_penetration();
    assert!(
        pen < 1e-6,
        "case {case}, {nodes} nodes: node penetration {pen}"
    );
    eprintln!(
        "case {case} nodes {nodes}: tf {:.4} iters {} guess {} sides {:?} dense pen {:.3e}",
        s.tf,
        s.iterations,
        s.guess,
        s.sides,
        s.dense_check.as_ref().unwrap().max_penetration()
    );
    s
}

#[test]
fn case1_within_the_dissertations_gap() {
    // Table 8.2: baseline 120.3-120.8, polynomial VMC 121.0-122.4
    for (nodes, vmc_index) in [(10, 122.4358), (25, 121.0189)] {
        let s = solve(1, nodes);
        assert!(
            s.tf > 120.0 && s.tf <= vmc_index + 0.5,
            "{nodes} nodes: tf {}",
            s.tf
        );
    }
}

#[test]
fn cases_2_and_3_are_solved_outside_the_obstacles() {
    // Best subspace optima found so far: 131.29 (Case 2) and 129.82 (Case 3) at
    // 25 nodes, worse than Tables 8.3-8.4's 125.96 / 125.99 (open).
    for case in [2, 3] {
        let s = solve(case, 25);
        assert!(s.tf > 121.0 && s.tf < 135.0, "case {case}: tf {}", s.tf);
    }
}

#[test]
fn dimensions_are_counted_from_the_nlp() {
    let (p, r) = robot(3);
    let nlp = Vmc {
        reference: ReferencePoint::Fixed(r),
        ..Vmc::default()
    }
    .transcribe(&p, 25)
    .unwrap();
    let d = nlp.dimensions();
    // 23 free PCPs + t_f; heading equality; heading sign + 4 obstacles x 23
    // interior nodes + (speed, 2 turn rate) x 25 nodes
    assert_eq!(
        (d.parameters, d.equalities, d.inequalities),
        (24, 1, 1 + 92 + 75)
    );
}
