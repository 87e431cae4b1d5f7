//! Checks shared by the end-to-end tests: safety re-measured from the true
//! paths, independently of the loop's own bookkeeping.

use vmc_testbed::geom::distance;
use vmc_testbed::report::Report;
use vmc_testbed::scenario::Scenario;

/// The true positions of robot `i` at tick `k` are `driven[i][k]`, at time
/// `k / frame_rate`: no robot center within a visible obstacle's buffer, no
/// two robots closer than `d_r`; and the loop's own measure (between frames
/// too) agrees and is no larger.
pub fn check_ground_truth(sc: &Scenario, report: &Report) {
    let dt = 1.0 / sc.camera.frame_rate;
    let ticks = report.driven[0].len();
    let mut closest_obstacle = f64::INFINITY;
    let mut closest_robots = f64::INFINITY;
    for k in 0..ticks {
        let t = k as f64 * dt;
        for path in &report.driven {
            for o in sc.obstacles.iter().filter(|o| o.appears_at <= t) {
                closest_obstacle = closest_obstacle.min(distance(path[k], o.center));
            }
        }
        for i in 0..report.driven.len() {
            for j in i + 1..report.driven.len() {
                closest_robots =
                    closest_robots.min(distance(report.driven[i][k], report.driven[j][k]));
            }
        }
    }
    assert!(
        closest_obstacle >= sc.planner.buffer,
        "{}: a robot entered a buffer: {closest_obstacle:.2} cm from an obstacle's center",
        sc.name
    );
    assert!(
        closest_robots >= sc.planner.separation,
        "{}: robots {closest_robots:.2} cm apart",
        sc.name
    );
    let s = &report.safety;
    assert_eq!(
        (s.buffer_violations, s.separation_violations),
        (0, 0),
        "{}",
        sc.name
    );
    assert!(s.min_obstacle_distance <= closest_obstacle + 1e-9);
    assert!(s.min_obstacle_distance >= sc.planner.buffer);
    assert!(s.min_robot_distance <= closest_robots + 1e-9);
    assert!(s.min_robot_distance >= sc.planner.separation);
}

/// Every robot arrived (its true final position within the arrival
/// tolerance and the vision's error of its goal).
pub fn check_arrival(sc: &Scenario, report: &Report) {
    assert!(
        report.robots.iter().all(|r| r.arrived),
        "{}: {}\n{}",
        sc.name,
        report.outcome,
        report.table()
    );
    for (r, spec) in report.robots.iter().zip(&sc.robots) {
        assert!(
            distance(r.final_pose.position(), spec.goal) <= sc.run.arrive_tolerance + 1.0,
            "{}: {r:?}",
            sc.name
        );
    }
}
