//! Fleets of vehicles: the baseline against the analytic optimum, the VMC
//! family against the baseline of the same fleet, and a separation that is
//! active at the optimum.

use vmc_core::fleet::{Fleet, Vehicle};
use vmc_core::model::DoubleIntegrator;
use vmc_core::nlp::Status;
use vmc_core::problem::{Cost, FinalTime, Problem};
use vmc_core::transcribe::{FleetMethod, SolveOptions, solve_fleet};

const T: f64 = 3.0;

/// A planar double integrator from rest at `start` to rest at `goal` in `T`,
/// minimum `∫ ½ u·u dt`: alone, `u` is linear in time and the cost
/// `6 L²/T³` for a path of length `L`.
fn vehicle(start: [f64; 2], goal: [f64; 2], reference: [f64; 2]) -> Vehicle<DoubleIntegrator> {
    let problem = Problem::builder(DoubleIntegrator::new(2).unwrap())
        .final_time(FinalTime::Fixed(T))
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

fn pair() -> Vec<Vehicle<DoubleIntegrator>> {
    vec![
        vehicle([0.0, 0.0], [4.0, 0.0], [2.0, -10.0]),
        vehicle([2.3, -2.0], [1.9, 2.0], [-10.0, 0.0]),
    ]
}

fn alone_cost(v: &Vehicle<DoubleIntegrator>) -> f64 {
    let a = v.problem.initial().position.clone().unwrap();
    let b = v.problem.terminal().position.clone().unwrap();
    let l2: f64 = a.iter().zip(&b).map(|(x, y)| (x - y) * (x - y)).sum();
    6.0 * l2 / T.powi(3)
}

const BVMC: FleetMethod = FleetMethod::Bvmc {
    degree: 3,
    control_points: 8,
};

/// Without a separation the vehicles do not interact: the fleet's optimum is
/// the sum of the vehicles' analytic optima. In the plane two lines of sight
/// through one prey meet, so polynomial VMC reaches it too; BVMC's eight
/// control points per component stay within its subspace's gap.
#[test]
fn fleets_without_separation_reach_the_sum_of_the_vehicles_optima() {
    let fleet = Fleet::new(pair()).unwrap();
    let exact: f64 = fleet.vehicles().iter().map(alone_cost).sum();
    for (method, tol) in [
        (FleetMethod::Baseline, 1e-10),
        (FleetMethod::Vmc, 1e-8),
        (BVMC, 5e-3),
    ] {
        let sol = solve_fleet(&method, &fleet, 16, &SolveOptions::default()).unwrap();
        assert_eq!(sol.status, Status::Solved, "{method:?}: {}", sol.message);
        let gap = (sol.cost - exact) / exact;
        assert!(
            gap.abs() < tol,
            "{method:?}: cost {} against {exact}",
            sol.cost
        );
        let per_vehicle: f64 = sol.vehicles.iter().map(|v| v.cost).sum();
        assert!((per_vehicle - sol.cost).abs() < 1e-12 * exact);
        for (v, s) in fleet.vehicles().iter().zip(&sol.vehicles) {
            let start = v.problem.initial().position.clone().unwrap();
            let goal = v.problem.terminal().position.clone().unwrap();
            for c in 0..2 {
                assert!(
                    (s.states[0][c] - start[c]).abs() < 1e-8,
                    "{method:?}: start"
                );
                assert!(
                    (s.states.last().unwrap()[c] - goal[c]).abs() < 1e-8,
                    "{method:?}: goal"
                );
            }
        }
    }
}

/// Two vehicles whose straight paths pass 0.3 apart must keep 1 apart: the
/// separation binds over an arc (positive multipliers, distance 1 at the
/// nodes there, and within the check's 1 % between them), it costs more
/// than the free optimum, and VMC and BVMC agree with the baseline.
#[test]
fn a_separation_is_active_at_the_fleets_optimum() {
    let vehicles = vec![
        vehicle([0.0, 0.0], [4.0, 0.0], [2.0, -10.0]),
        vehicle([0.3, 1.2], [4.3, -1.2], [-10.0, 0.0]),
    ];
    let free: f64 = vehicles.iter().map(alone_cost).sum();
    let fleet = Fleet::new(vehicles).unwrap().separation(0, 1, 1.0).unwrap();
    let base = solve_fleet(&FleetMethod::Baseline, &fleet, 16, &SolveOptions::default()).unwrap();
    assert_eq!(base.status, Status::Solved, "{}", base.message);
    assert!(base.cost > 1.05 * free, "{} against {free}", base.cost);
    for (method, tol) in [
        (FleetMethod::Baseline, 0.0),
        (FleetMethod::Vmc, 1e-3),
        (BVMC, 5e-3),
    ] {
        let sol = solve_fleet(&method, &fleet, 16, &SolveOptions::default()).unwrap();
        assert_eq!(sol.status, Status::Solved, "{method:?}: {}", sol.message);
        let gap = (sol.cost - base.cost) / base.cost;
        assert!(
            gap.abs() <= tol,
            "{method:?}: cost {} against {}",
            sol.cost,
            base.cost
        );
        let s = &sol.separations[0];
        assert!(
            (s.at_nodes - 1.0).abs() < 1e-6,
            "{method:?}: {}",
            s.at_nodes
        );
        assert!(s.between_nodes > 0.99, "{method:?}: {}", s.between_nodes);
        let active = s.multipliers.iter().filter(|&&m| m > 0.1).count();
        assert!(active >= 2, "{method:?}: {:?}", s.multipliers);
    }
}
