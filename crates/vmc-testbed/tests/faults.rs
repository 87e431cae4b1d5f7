//! The loop under faults: every robot arrives with no buffer or separation
//! violation (re-measured on the ground truth) under each fault variant and
//! under all of them together, on the three embedded cases and on the
//! crossing layout, with at most three replans per robot per new obstacle;
//! and the same with the default faults over seeded random layouts in which
//! a safe path exists.

mod common;

use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};
use vmc_testbed::faults::Fault;
use vmc_testbed::geom::distance;
use vmc_testbed::guess::{GridPlanner, KeepOut};
use vmc_testbed::planner::Rung;
use vmc_testbed::report::{Outcome, Report};
use vmc_testbed::scenario::{CROSSING, ObstacleSpec, RobotSpec, Scenario};
use vmc_testbed::testbed::{RunOptions, run};

fn quiet() -> RunOptions {
    RunOptions {
        log_commands: false,
        ..RunOptions::default()
    }
}

/// Arrival, safety and the replan budget of one run.
fn check(sc: &Scenario, report: &Report, what: &str) {
    eprintln!("{what}: {}\n{}", report.outcome, report.table());
    assert_eq!(
        report.outcome,
        Outcome::Completed,
        "{what}\n{}",
        report.table()
    );
    common::check_arrival(sc, report);
    common::check_ground_truth(sc, report);
    let new = sc.obstacles.iter().filter(|o| o.appears_at > 0.0).count();
    for r in &report.robots {
        assert!(
            r.replans <= 3 * new.max(1),
            "{what}: {} replanned {} times ({:?}) for {new} new obstacles\n{}",
            r.name,
            r.replans,
            r.replans_by,
            report.table()
        );
    }
}

fn under_every_fault(sc: &Scenario) {
    for fault in Fault::ALL {
        let s = fault.apply(sc);
        let report = run(&s, &quiet()).expect("the loop runs");
        check(&s, &report, &format!("{} under {fault}", sc.name));
    }
}

#[test]
fn case_1_under_faults() {
    under_every_fault(&Scenario::case(1).unwrap());
}

#[test]
fn case_2_under_faults() {
    under_every_fault(&Scenario::case(2).unwrap());
}

#[test]
fn case_3_under_faults() {
    under_every_fault(&Scenario::case(3).unwrap());
}

#[test]
fn the_crossing_under_faults() {
    under_every_fault(&Scenario::from_toml(CROSSING).unwrap());
}

/// A link outage while the robots drive is a pause, not a replan: both stop,
/// and go on with the same plans once the link is back.
#[test]
fn an_outage_pauses_and_resumes_the_same_plans() {
    let mut sc = Fault::Clean.apply(&Scenario::from_toml(CROSSING).unwrap());
    sc.link.loss.outages = vec![Fault::OUTAGE];
    let report = run(&sc, &quiet()).unwrap();
    check(&sc, &report, "crossing with an outage");
    assert!(report.pauses >= 1, "{}", report.table());
    for r in &report.robots {
        assert!(
            !r.replans_by.contains_key("unreachable") && !r.replans_by.contains_key("displaced"),
            "{:?}",
            r.replans_by
        );
        // stopped for the outage (and the settling after it)
        assert!(r.stopped_time >= 1.0, "{r:?}");
    }
}

/// A random layout in which both robots have a way around every obstacle,
/// including one that appears on Robot 1's way after 3 s.
fn random_layout(seed: u64) -> Scenario {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut sc = Scenario::from_toml(CROSSING).unwrap();
    sc.name = format!("random layout {seed}");
    let (w, h) = (sc.arena.width, sc.arena.height);
    let keep = sc.planner.buffer + sc.planner.margin;
    loop {
        let mut point =
            |x: (f64, f64)| [rng.random_range(x.0..x.1), rng.random_range(25.0..h - 25.0)];
        let starts = [point((20.0, 50.0)), point((20.0, 50.0))];
        let goals = [point((w - 50.0, w - 20.0)), point((w - 50.0, w - 20.0))];
        if distance(starts[0], starts[1]) < 50.0 || distance(goals[0], goals[1]) < 50.0 {
            continue;
        }
        let mut obstacles: Vec<[f64; 2]> = (0..3).map(|_| point((80.0, w - 80.0))).collect();
        // the new one on Robot 1's straight line, beyond where it is at 3 s
        let s = rng.random_range(0.55..0.8);
        obstacles.push([
            starts[0][0] + s * (goals[0][0] - starts[0][0]),
            starts[0][1] + s * (goals[0][1] - starts[0][1]),
        ]);
        // Discs that touch are one blob to the camera: keep them apart.
        let clear = obstacles.iter().enumerate().all(|(j, o)| {
            starts
                .iter()
                .chain(&goals)
                .all(|p| distance(*p, *o) > keep + 15.0)
                && obstacles[..j].iter().all(|q| distance(*q, *o) > 30.0)
        });
        if !clear {
            continue;
        }
        let grid = GridPlanner::new(sc.arena, 2.5);
        let discs: Vec<KeepOut> = obstacles
            .iter()
            .map(|&center| KeepOut {
                center,
                radius: keep + 5.0,
            })
            .collect();
        let passable = (0..2).all(|i| grid.shortest(starts[i], goals[i], &discs).is_some());
        if !passable {
            continue;
        }
        let heading = |i: usize| (goals[i][1] - starts[i][1]).atan2(goals[i][0] - starts[i][0]);
        for (i, r) in sc.robots.iter_mut().enumerate() {
            *r = RobotSpec {
                start: starts[i],
                goal: goals[i],
                heading: heading(i),
                ..r.clone()
            };
        }
        sc.obstacles = obstacles
            .iter()
            .enumerate()
            .map(|(j, &center)| ObstacleSpec {
                center,
                radius: 6.0,
                appears_at: if j == 3 { 3.0 } else { 0.0 },
            })
            .collect();
        sc.validate().expect("a valid layout");
        return sc;
    }
}

/// A wall across the arena with one gap, which both robots must pass in
/// opposite directions at about the same time: Robot 2 finds no plan at once
/// and climbs the planner's ladder; both arrive safely.
#[test]
fn a_shared_gap_is_passed_by_the_planners_ladder() {
    let mut text = String::from(
        "name = \"Gap\"\n\
         [[robots]]\nname = \"Robot 1\"\nstart = [40.0, 105.0]\ngoal = [240.0, 105.0]\ncolor = [200, 30, 30]\n\
         [[robots]]\nname = \"Robot 2\"\nstart = [235.0, 110.0]\nheading = 3.14159\ngoal = [40.0, 140.0]\ncolor = [30, 160, 60]\n",
    );
    for y in [15.0, 45.0, 75.0, 135.0, 165.0, 195.0] {
        text.push_str(&format!("[[obstacles]]\ncenter = [140.0, {y}]\n"));
    }
    text.push_str("[[obstacles]]\ncenter = [60.0, 180.0]\nappears_at = 3.0\n");
    let sc = Scenario::from_toml(&text).unwrap();
    let report = run(&sc, &quiet()).unwrap();
    check(&sc, &report, "gap");
    assert!(
        report
            .sections
            .iter()
            .any(|s| s.rung.as_deref().is_some_and(|r| r != "now")),
        "{}",
        report.table()
    );
    assert!(
        report.robots[1]
            .rejections
            .iter()
            .any(|r| r.contains("robot plan 1"))
    );
}

/// Robot 2 starts at the end of a blind corridor whose only exit is Robot
/// 1's goal (`scenarios/corridor.toml`): in the given order Robot 1 parks in
/// the corridor and Robot 2 can never get out (the corridor leaves a band of
/// 25 cm for a robot's center, two robots need 35.2 cm side by side), so the
/// planner must swap the priorities and let Robot 2 out first. Both arrive
/// safely, clean and under the default faults.
#[test]
fn a_robot_parked_in_the_only_exit_lets_the_other_out_first() {
    let sc = Scenario::from_toml(include_str!("../scenarios/corridor.toml")).unwrap();
    for s in [Fault::Clean.apply(&sc), sc.clone()] {
        let report = run(&s, &quiet()).expect("the loop runs");
        check(&s, &report, "blind corridor");
        assert!(
            report
                .sections
                .iter()
                .any(|r| r.notes.iter().any(|n| n.contains("priorities swapped"))),
            "{}",
            report.table()
        );
        // Robot 1 at rest closes the corridor: Robot 2 leaves its ladder for
        // the swap before a solve, without trying the other start heading,
        // the slower speed or the waits.
        let first = report.sections_of(1).next().expect("a first plan");
        assert!(
            first.notes.iter().any(|n| n.contains("swap of priorities")),
            "{:?}",
            first.notes
        );
        assert!(
            first.attempts.iter().all(|a| a.rung == Rung::Now),
            "{}",
            report.table()
        );
    }
}

/// Touching discs are one blob to the camera, whose center is none of
/// theirs: a pair on Robot 1's straight path and a trio on Robot 2's, known
/// from the start, and a pair that appears on Robot 1's way after 3 s. Both
/// robots keep the buffer from every disc's true center, without faults and
/// with the default ones.
#[test]
fn touching_obstacles_keep_the_buffer_from_every_disc() {
    let mut text = String::from(CROSSING);
    let column = text
        .find("[[obstacles]]")
        .expect("the crossing has obstacles");
    text.truncate(column);
    for (c, t) in [
        ([100.0, 81.0], 0.0),
        ([112.0, 81.0], 0.0),
        ([190.0, 70.0], 0.0),
        ([202.0, 70.0], 0.0),
        ([196.0, 80.0], 0.0),
        ([200.0, 140.0], 3.0),
        ([212.0, 140.0], 3.0),
    ] {
        text.push_str(&format!(
            "[[obstacles]]\ncenter = [{:.1}, {:.1}]\nappears_at = {t:.1}\n",
            c[0], c[1]
        ));
    }
    let sc = Scenario::from_toml(&text).unwrap();
    for s in [Fault::Clean.apply(&sc), sc.clone()] {
        let report = run(&s, &quiet()).expect("the loop runs");
        check(&s, &report, "touching obstacles");
    }
}

#[test]
fn random_layouts_with_the_default_faults() {
    for seed in 1..=8 {
        let sc = random_layout(seed);
        eprintln!("{}", toml::to_string(&sc).unwrap_or_default());
        let report = run(&sc, &quiet()).expect("the loop runs");
        check(&sc, &report, &sc.name);
    }
}
