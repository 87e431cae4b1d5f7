use super::*;
use crate::fleet::Vehicle;
use crate::geometry::ConstraintForm;
use crate::model::DoubleIntegrator;
use crate::nlp::NlpProblem;
use crate::problem::{Cost, FinalTime, Problem};
use crate::transcribe::flat_nlp::checks::{check_derivatives, check_hessian, wiggle};

/// A planar double integrator from rest at `start` to rest at `goal`,
/// minimum control effort.
fn vehicle(
    start: [f64; 2],
    goal: [f64; 2],
    tf: FinalTime,
    reference: [f64; 2],
) -> Vehicle<DoubleIntegrator> {
    let problem = Problem::builder(DoubleIntegrator::new(2).unwrap())
        .final_time(tf)
        .cost(Cost::control_effort(vec![1.0, 1.0]))
        .initial_position(start.to_vec())
        .initial_velocity(vec![0.0, 0.0])
        .final_position(goal.to_vec())
        .final_velocity(vec![0.0, 0.0])
        .build()
        .unwrap();
    Vehicle {
        problem,
        reference: reference.to_vec(),
    }
}

/// Two vehicles whose straight paths cross near the middle, one unit apart
/// at least.
fn crossing(tf: FinalTime) -> Fleet<DoubleIntegrator> {
    Fleet::new(vec![
        vehicle([0.0, 0.0], [4.0, 0.0], tf, [2.0, -10.0]),
        vehicle([2.3, -2.0], [1.9, 2.0], tf, [-10.0, 0.0]),
    ])
    .unwrap()
    .separation(0, 1, 1.0)
    .unwrap()
}

/// Derivative checks at a point off the straight lines (inside the bounds).
fn check_at_some_point<N: NlpProblem>(mut nlp: N, label: &str) {
    let d = nlp.dims();
    let (mut lb, mut ub) = (vec![0.0; d.n], vec![0.0; d.n]);
    nlp.bounds(&mut lb, &mut ub);
    let mut x: Vec<f64> = (0..d.n)
        .map(|i| 0.3 + 0.1 * (i as f64 * 0.37).cos())
        .collect();
    wiggle(&mut x, 0.05);
    for ((x, l), u) in x.iter_mut().zip(&lb).zip(&ub) {
        *x = x.clamp(*l, *u);
    }
    check_derivatives(&mut nlp, &x, 1e-5, label);
    check_hessian(&mut nlp, &x, 7, label);
}

/// The stacked NLP's gradient, Jacobians (the shared prey's duplicate
/// entries in the separation rows included) and Hessian against central
/// differences, with a free final time shared by differently scaled blocks.
#[test]
fn fleet_derivatives_agree_with_differences() {
    let methods = [
        FleetMethod::Baseline,
        FleetMethod::Vmc,
        FleetMethod::Bvmc {
            degree: 3,
            control_points: 6,
        },
    ];
    for tf in [FinalTime::Fixed(3.0), FinalTime::free(3.0)] {
        let fleet = crossing(tf);
        for method in &methods {
            let label = format!("{method:?} {tf:?}");
            match method {
                FleetMethod::Baseline => {
                    let nlps = fleet
                        .vehicles()
                        .iter()
                        .map(|v| {
                            BaselineNlp::new(
                                &v.problem,
                                8,
                                &Guess::StraightLine,
                                ConstraintForm::default(),
                            )
                            .unwrap()
                        })
                        .collect();
                    check_at_some_point(Composite::new(nlps, fleet.separations(), 8, 2), &label);
                }
                _ => {
                    let nlps = vmc_blocks(method, &fleet, 8).unwrap();
                    check_at_some_point(Composite::new(nlps, fleet.separations(), 8, 2), &label);
                }
            }
        }
    }
}

/// Every vehicle's NLP starts where the fleet's does: the VMC blocks share
/// one prey, and their starting positions are the vehicles' straight lines.
#[test]
fn vmc_fleets_start_on_the_straight_lines_with_one_prey() {
    let fleet = crossing(FinalTime::Fixed(3.0));
    let blocks = vmc_blocks(&FleetMethod::Vmc, &fleet, 8).unwrap();
    let nlp = Composite::new(blocks, fleet.separations(), 8, 2);
    let x0 = nlp.initial_point().to_vec();
    for (i, v) in fleet.vehicles().iter().enumerate() {
        let local = nlp.local_point(i, &x0);
        let block = &nlp.blocks[i].nlp;
        let (start, goal) = (
            v.problem.initial().position.clone().unwrap(),
            v.problem.terminal().position.clone().unwrap(),
        );
        for (k, &s) in block.frame.grid.tau.iter().enumerate() {
            let mut r = [0.0; 2];
            block.position(&local, k, &mut r);
            for c in 0..2 {
                let want = start[c] + s * (goal[c] - start[c]);
                assert!((r[c] - want).abs() < 1e-7, "vehicle {i} node {k}: {r:?}");
            }
        }
    }
}

/// Constant PCPs behind a straight, level phantom at constant velocity: each
/// aircraft flies level at `v V_p`, so its thrust is the level-flight drag
/// `D(v V_p, 1)` and `∫ T² dt = D² t_f` at every node count (the phantom-track
/// specification's P15: 13098.4467 N at 105 m/s). This runs the shared prey,
/// the rule, the aircraft's flat map and the quadrature together.
#[test]
fn constant_pcps_behind_a_level_phantom_fly_level_at_the_scaled_speed() {
    use crate::model::Aircraft;
    let plane = Aircraft::default();
    let (tf, nu, speed) = (30.0, 0.7, 150.0);
    let heading = 10f64.to_radians();
    let p0 = [-6709.4, -4357.1, 3600.0];
    let pdot = [speed * heading.cos(), speed * heading.sin(), 0.0];
    let phantom = |t: f64| -> Vec<f64> { (0..3).map(|c| p0[c] + pdot[c] * t).collect() };
    let radars = [[1000.0, -4000.0, 10.0], [0.0, 4000.0, 60.0]];
    let on_line = |r: &[f64; 3], p: &[f64]| -> Vec<f64> {
        (0..3).map(|c| r[c] + nu * (p[c] - r[c])).collect()
    };
    let vehicles = radars
        .iter()
        .map(|r| Vehicle {
            problem: Problem::builder(plane)
                .final_time(FinalTime::Fixed(tf))
                .cost(Cost::control_effort(vec![2.0, 0.0, 0.0]))
                .initial_position(on_line(r, &phantom(0.0)))
                .final_position(on_line(r, &phantom(tf)))
                .build()
                .unwrap(),
            reference: r.to_vec(),
        })
        .collect();
    let fleet = Fleet::new(vehicles).unwrap();
    let thrust = plane.drag(nu * speed, 1.0);
    assert!((thrust - 13098.4467).abs() < 1e-4, "{thrust}");
    let want = 2.0 * thrust * thrust * tf;
    for nodes in [6, 10, 14] {
        let blocks = vmc_blocks(&FleetMethod::Vmc, &fleet, nodes).unwrap();
        let mut nlp = Composite::new(blocks, fleet.separations(), nodes, 3);
        let mut x = nlp.initial_point().to_vec();
        for (i, radar) in radars.iter().enumerate() {
            let block = &nlp.blocks[i].nlp;
            let tau = block.frame.grid.tau.clone();
            let mut prey = vec![0.0; 3 * nodes];
            for (k, s) in tau.iter().enumerate() {
                let p = phantom(s * tf);
                for c in 0..3 {
                    prey[c * nodes + k] = p[c];
                }
            }
            let local = block.point_of(&vec![nu; nodes], &prey, tf, radar);
            for (l, &(g, f)) in nlp.blocks[i].map.iter().enumerate() {
                x[g] = local[l] / f;
            }
        }
        let cost = nlp.objective(&x).unwrap();
        assert!(
            (cost - want).abs() < 1e-9 * want,
            "{nodes} nodes: {cost} against {want}"
        );
        let d = nlp.dims();
        let (mut ce, mut ci) = (vec![0.0; d.m_eq], vec![0.0; d.m_ineq]);
        nlp.constraints(&x, &mut ce, &mut ci).unwrap();
        // the ends are on the lines of sight: the boundary rows hold
        let worst = ce.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst < 1e-9, "{nodes} nodes: boundary rows {worst}");
    }
}
