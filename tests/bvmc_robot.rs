//! Minimum-time robot (Sec. 8.2, Tables 8.2–8.4) by BVMC: a cubic B-spline
//! prey with 4 control points, the reference point at `[130, −120]`, and the
//! library's multi-start over the straight line and the geometric detours (one
//! local minimum per side of each obstacle), next to polynomial VMC with the
//! dissertation's reference points on the same guesses.

mod common;

use vmc::geometry::{Obstacle, Obstacles};
use vmc::model::{Bound, Unicycle};
use vmc::nlp::NlpProblem;
use vmc::problem::{FinalTime, Problem};
use vmc::scenarios::{ROBOT_OMEGA_MAX, ROBOT_V_MAX, RobotCase, robot};
use vmc::solution::{MethodData, Solution};
use vmc::transcribe::{
    Baseline, Bvmc, Guess, ReferencePoint, SolveOptions, TranscribedNlp, Transcription, Vmc,
    detour_guesses, solve_multistart,
};

const REFERENCE: [f64; 2] = [130.0, -120.0];

fn bvmc() -> Bvmc {
    Bvmc {
        degree: 3,
        control_points: 4,
        reference: ReferencePoint::Fixed(REFERENCE.to_vec()),
        ..Bvmc::default()
    }
}

fn guesses(p: &Problem<Unicycle>) -> Vec<Guess> {
    let mut g = vec![Guess::StraightLine];
    g.extend(detour_guesses(p, 4));
    g.dedup();
    g
}

fn best<T: Transcription<Unicycle>>(method: &T, p: &Problem<Unicycle>, nodes: usize) -> Solution {
    solve_multistart(method, p, nodes, &guesses(p), &SolveOptions::default())
        .unwrap()
        .best
}

/// Cases 1–3 at 10/15/20/25 nodes: BVMC is solved, clear of the obstacles at
/// the nodes, and no slower than polynomial VMC on the same case and guesses
/// (Remark 5.6), with 0.1 % slack.
#[test]
fn cases_1_to_3_no_worse_than_polynomial_vmc() {
    for case in RobotCase::ALL {
        let p = robot(case).unwrap();
        let vmc = Vmc {
            reference: ReferencePoint::Fixed(case.vmc_reference_point().to_vec()),
            ..Vmc::default()
        };
        for (nodes, baseline) in case.baseline_indices() {
            let ours = best(&bvmc(), &p, nodes);
            let theirs = best(&vmc, &p, nodes);
            eprintln!(
                "case {} {nodes}: BVMC {:?} tf {:.4} ({} it), VMC {:?} tf {:.4}, dissertation baseline {baseline}, sides {:?}",
                case.number(),
                ours.status,
                ours.tf,
                ours.stats.iterations,
                theirs.status,
                theirs.tf,
                ours.check.sides()
            );
            assert!(
                ours.converged_at_nodes(),
                "case {} {nodes}: {:?}",
                case.number(),
                ours.status
            );
            assert!(theirs.converged_at_nodes());
            assert!(ours.check.max_node_penetration() < 1e-6);
            assert!(
                ours.tf <= 1.001 * theirs.tf,
                "case {} {nodes}: BVMC {} vs VMC {}",
                case.number(),
                ours.tf,
                theirs.tf
            );
            // not below the full-space optimum by more than its discretization
            let (own, floor) =
                common::full_space_floor(&p, nodes, &guesses(&p), &SolveOptions::default());
            assert!(
                ours.tf >= floor,
                "case {} {nodes}: BVMC {} below our baseline {own} (floor {floor})",
                case.number(),
                ours.tf
            );
            assert!(matches!(ours.extras, MethodData::Bvmc { .. }));
        }
    }
}

/// The reference point optimized from `[130, −120]`, started from the
/// fixed-reference solution (a warm start with the same spline) with up to
/// 1000 SQP iterations. The cost depends on the reference point only through
/// `(v − 1)(r_p − r_ref)` with `v ≈ 1`, so it moves far: in Case 1 it settles
/// near `[24, −15]` at every node count (solved, 111–266 iterations); in
/// Case 2 the cost keeps decreasing as it runs off along the diagonal toward
/// the parallel-ray limit (at 15 nodes to about `[1.7e6, −1.6e6]`, where the
/// SQP stops at its acceptable tolerance), and in Case 3 it crawls toward
/// `[16, −6]` without settling in 1000 iterations (the cost is flat along the
/// directions that move the reference point and the PCPs together). Asserted
/// everywhere: a path clear at the nodes, feasible, and no slower than with
/// the fixed reference point; solved: Case 1 at every node count and Case 2
/// at 15 nodes.
#[test]
fn optimized_reference_point() {
    let mut options = SolveOptions::default();
    options.sqp.max_iter = 1000;
    let optimized = Bvmc {
        reference: ReferencePoint::Optimized(REFERENCE.to_vec()),
        ..bvmc()
    };
    let runs = [
        (RobotCase::One, 10),
        (RobotCase::One, 15),
        (RobotCase::One, 20),
        (RobotCase::One, 25),
        (RobotCase::Two, 15),
        (RobotCase::Three, 15),
    ];
    for (case, nodes) in runs {
        let p = robot(case).unwrap();
        let fixed = best(&bvmc(), &p, nodes);
        assert!(fixed.converged_at_nodes());
        let warm = Guess::Solution(Box::new(fixed.clone()));
        let s = vmc::transcribe::solve(&optimized, &p, nodes, &warm, &options).unwrap();
        let MethodData::Bvmc { reference, .. } = &s.extras else {
            panic!("BVMC data expected");
        };
        eprintln!(
            "case {} {nodes}: optimized {:?} tf {:.4} ({} it), fixed {:.4}, reference {reference:?}, infeasibility {:.1e}",
            case.number(),
            s.status,
            s.tf,
            s.stats.iterations,
            fixed.tf,
            s.stats.kkt.feasibility_unscaled
        );
        assert!(
            s.converged_at_nodes() || case == RobotCase::Three,
            "case {} {nodes}: {:?}",
            case.number(),
            s.status
        );
        assert!(s.check.max_node_penetration() < 1e-6);
        assert!(s.stats.kkt.feasibility_unscaled < 1e-6);
        assert!(s.tf <= fixed.tf * (1.0 + 1e-9), "{} vs {}", s.tf, fixed.tf);
    }
}

/// Convex polygons work exactly as circles: a square in the middle and a
/// pentagon near the goal, solved by BVMC and by the baseline on the same
/// nodes, clear at the nodes, on the same side of each obstacle, with BVMC
/// within 2 % of the baseline. The square sits off the start–goal diagonal
/// (centred 0.57 below it), so that one side is the better one: centred on the
/// diagonal the two sides' times differ by 0.2 %, a tie that either method may
/// break either way.
#[test]
fn polygonal_obstacles() {
    let square =
        Obstacle::polygon(vec![[4.4, 3.6], [6.4, 3.6], [6.4, 5.6], [4.4, 5.6]], 0.1).unwrap();
    let pentagon = Obstacle::polygon(
        vec![[7.3, 6.8], [8.2, 7.2], [8.1, 8.1], [7.2, 8.2], [6.9, 7.4]],
        0.0,
    )
    .unwrap();
    let p = Problem::builder(Unicycle::default())
        .final_time(FinalTime::free(120.0))
        .initial_position(vec![1.0, 1.0])
        .initial_heading(std::f64::consts::FRAC_PI_4)
        .final_position(vec![9.0, 9.0])
        .control_bounds(vec![
            Bound {
                lower: -ROBOT_V_MAX,
                upper: ROBOT_V_MAX,
            },
            Bound {
                lower: -ROBOT_OMEGA_MAX,
                upper: ROBOT_OMEGA_MAX,
            },
        ])
        .obstacles(Obstacles::new(vec![square, pentagon], 0.0).unwrap())
        .build()
        .unwrap();
    for nodes in [15, 25] {
        let ours = best(&bvmc(), &p, nodes);
        let base = best(&Baseline::default(), &p, nodes);
        eprintln!(
            "polygons {nodes}: BVMC {:?} tf {:.4} sides {:?}, baseline {:?} tf {:.4} sides {:?}",
            ours.status,
            ours.tf,
            ours.check.sides(),
            base.status,
            base.tf,
            base.check.sides()
        );
        assert!(ours.is_success() && base.is_success());
        assert!(ours.check.max_node_penetration() < 1e-6);
        assert_eq!(ours.check.sides(), base.check.sides());
        assert!(
            (ours.tf - base.tf).abs() <= 0.02 * base.tf,
            "{} vs {}",
            ours.tf,
            base.tf
        );
    }
}

/// A previous BVMC solution as the guess restores its control points, PCPs
/// and final time: the starting point has the solution's cost, and a solve
/// from it takes at most a couple of iterations (on the nodal NLP, without
/// obstacle rows between the nodes). At another node count the PCPs are the
/// previous PCPs' LGL interpolant at the new nodes (exactly) and the prey
/// keeps its control points.
#[test]
fn warm_start_from_a_solution() {
    let p = robot(RobotCase::Two).unwrap();
    let nodal = SolveOptions {
        clearance_rounds: 0,
        ..SolveOptions::default()
    };
    let s = solve_multistart(&bvmc(), &p, 15, &guesses(&p), &nodal)
        .unwrap()
        .best;
    assert!(s.converged_at_nodes());
    let warm = Guess::Solution(Box::new(s.clone()));
    let mut nlp = bvmc().transcribe(&p, 15, &warm).unwrap();
    let x0 = nlp.initial_point().to_vec();
    let j0 = nlp.objective(&x0).unwrap();
    assert!((j0 - s.cost).abs() < 1e-9 * s.cost, "{j0} vs {}", s.cost);
    let again = vmc::transcribe::solve(&bvmc(), &p, 15, &warm, &nodal).unwrap();
    assert!(
        again.converged_at_nodes() && again.stats.iterations <= 3,
        "{:?} {}",
        again.status,
        again.stats.iterations
    );
    assert!((again.tf - s.tf).abs() < 1e-6 * s.tf);
    // a different node count interpolates the PCPs
    let mut nlp = bvmc().transcribe(&p, 21, &warm).unwrap();
    let x0 = nlp.initial_point().to_vec();
    let j0 = nlp.objective(&x0).unwrap();
    assert!(
        (j0 - s.cost).abs() < 1e-9 * s.cost,
        "t_f is restored exactly: {j0}"
    );
    let mut start = nodal.clone();
    start.sqp.max_iter = 0;
    let at21 = vmc::transcribe::solve(&bvmc(), &p, 21, &warm, &start).unwrap();
    let spline = |sol: &Solution| match &sol.extras {
        MethodData::Bvmc {
            pcps,
            control_points,
            ..
        } => (pcps.clone(), control_points.clone()),
        other => panic!("not BVMC: {other:?}"),
    };
    let interp = vmc::collocation::Lgl::new(14)
        .unwrap()
        .interpolator(s.times[0], s.tf)
        .unwrap();
    let ((old, old_cp), (new, new_cp)) = (spline(&s), spline(&at21));
    let worst_pcp = at21
        .times
        .iter()
        .zip(&new)
        .map(|(&t, v)| (v - interp.eval(&old, t).unwrap()).abs())
        .fold(0.0, f64::max);
    eprintln!("21 nodes from 15: PCPs off the interpolant by {worst_pcp:.2e}");
    assert!(worst_pcp < 1e-9, "{worst_pcp}");
    assert_eq!(new_cp, old_cp, "the same prey spline");
}

/// Table 5.1 for Case 3 at 25 nodes, counted from the NLPs.
#[test]
fn dimensions_table_5_1() {
    let p = robot(RobotCase::Three).unwrap();
    let g = Guess::StraightLine;
    let base = Baseline::default()
        .transcribe(&p, 25, &g)
        .unwrap()
        .dimensions();
    let vmc = Vmc {
        reference: ReferencePoint::Fixed(RobotCase::Three.vmc_reference_point().to_vec()),
        ..Vmc::default()
    }
    .transcribe(&p, 25, &g)
    .unwrap()
    .dimensions();
    let fixed = bvmc().transcribe(&p, 25, &g).unwrap().dimensions();
    let opt = Bvmc {
        reference: ReferencePoint::Optimized(REFERENCE.to_vec()),
        ..bvmc()
    }
    .transcribe(&p, 25, &g)
    .unwrap()
    .dimensions();
    eprintln!("baseline {base:?}\nvmc {vmc:?}\nbvmc fixed {fixed:?}\nbvmc optimized {opt:?}");
    // 23 free PCPs + t_f (VMC); + 2 interior control points × 2 (BVMC); + r_ref
    assert_eq!(
        (vmc.parameters, fixed.parameters, opt.parameters),
        (24, 28, 30)
    );
    // the initial heading (both); BVMC's gauge row
    assert_eq!((vmc.equalities, fixed.equalities), (1, 2));
    // heading sign + 4 obstacles × 23 interior nodes + (speed, 2 turn rates) × 25
    assert_eq!((vmc.inequalities, fixed.inequalities), (168, 168));
    // (3 states + 2 controls) × 25 + t_f; dynamics 3 × 25, start 2, heading 1,
    // goal 2; 4 obstacles × 25 nodes
    assert_eq!(
        (base.parameters, base.equalities, base.inequalities),
        (126, 80, 100)
    );
}

/// Of the multistart's attempts at the best one's minimum (same status, cost
/// within 1e-9 relative), the best took the least work: SQP iterations plus
/// Clarabel's. On Case 2 at 25 nodes the straight line through the obstacles
/// reaches that minimum in fewer SQP iterations than the right detour, but
/// through elastic QPs that Clarabel solves in dozens of iterations. The
/// ranking rule is the requirement; the last assertion (the winner needed no
/// elastic QP) is a regression sentinel of today's solver on this case, and
/// a solver change that legitimately alters it should update it.
#[test]
fn multistart_ties_rank_by_sqp_and_clarabel_iterations() {
    let p = robot(RobotCase::Two).unwrap();
    let ms = solve_multistart(&bvmc(), &p, 25, &guesses(&p), &SolveOptions::default()).unwrap();
    let best = &ms.attempts[ms.best_index];
    let work = |a: &vmc::transcribe::Attempt| a.iterations + a.qp_iterations;
    for a in &ms.attempts {
        eprintln!(
            "{:?}: {:?} cost {:.9} in {} SQP + {} Clarabel iterations",
            a.guess, a.status, a.cost, a.iterations, a.qp_iterations
        );
        let tied = a.status == best.status && (a.cost - best.cost).abs() <= 1e-9 * best.cost.abs();
        if tied {
            assert!(work(best) <= work(a), "{best:?} ranked over {a:?}");
        }
    }
    assert_eq!(
        best.qp_iterations, 0,
        "regression sentinel: no elastic QPs in the winner"
    );
}
