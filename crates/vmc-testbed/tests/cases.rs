//! The loop on the three embedded cases, in process: both robots reach their
//! goals, safety holds on the simulated ground truth (re-measured here from
//! the true paths, independently of the loop's own bookkeeping), the robots
//! replan after the new obstacles appear, and the vision stays within its
//! stated bound. And a walled-in goal leaves its robot stopped and reported.

mod common;

use std::path::PathBuf;

use common::{check_arrival, check_ground_truth};

use vmc_testbed::geom::distance;
use vmc_testbed::report::{Outcome, Report};
use vmc_testbed::scenario::{CASES, Scenario};
use vmc_testbed::testbed::{Event, RunOptions, Trigger, run};

/// The vision bound stated for the default camera (640 × 480, noise 6): a
/// pixel is 0.45 cm, and a marker's centroid over ~250 noisy pixels is good
/// to a small fraction of one; the heading comes from a dot 4.5 cm ahead of
/// the center.
const POSITION_BOUND: f64 = 0.5;
const HEADING_BOUND: f64 = 0.06;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vmc-testbed-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run_case(sc: &Scenario, name: &str) -> (Report, PathBuf) {
    let dir = out_dir(name);
    let options = RunOptions {
        events: Some(dir.join("events.jsonl")),
        ..RunOptions::default()
    };
    let report = run(sc, &options).expect("the loop runs");
    eprintln!("{}", report.table());
    (report, dir)
}

fn check_case(n: usize) {
    let sc = Scenario::case(n).unwrap();
    let (report, dir) = run_case(&sc, &format!("case{n}"));
    assert_eq!(report.outcome, Outcome::Completed, "case {n}");
    // arrival is judged by the vision; the truth is within its error
    check_arrival(&sc, &report);
    check_ground_truth(&sc, &report);
    // Every robot still on its way when the new obstacles appear replans
    // after they appear.
    let appear = sc
        .obstacles
        .iter()
        .map(|o| o.appears_at)
        .filter(|&t| t > 0.0)
        .fold(f64::INFINITY, f64::min);
    for i in 0..sc.robots.len() {
        let sections: Vec<_> = report.sections_of(i).collect();
        assert!(sections.len() >= 2, "case {n}: robot {i} never replanned");
        assert!(
            sections
                .iter()
                .any(|s| s.started_by.starts_with("new obstacle") && s.start >= appear),
            "case {n}: robot {i}: {:?}",
            sections.iter().map(|s| &s.started_by).collect::<Vec<_>>()
        );
        for s in &sections {
            assert!(s.planned_time.is_some() && s.tries >= 1, "{s:?}");
            // BVMC plans every section (Sec. 8.4); the baseline is the fallback
            assert_eq!(s.method.as_deref(), Some("bvmc"), "case {n}: {s:?}");
            // the plan the robot drove is the minimum time it was given,
            // give or take the tracking
            if s.arrived {
                let taken = s.time_taken.unwrap();
                assert!((taken - s.planned_time.unwrap()).abs() < 1.0, "{s:?}");
            }
        }
    }
    let v = &report.vision;
    assert!(v.detections > 100 && v.missed == 0, "{v:?}");
    assert!(
        v.max_position_error <= POSITION_BOUND && v.max_heading_error <= HEADING_BOUND,
        "{v:?}"
    );
    // The event log: one JSON event per line, with every kind of event.
    let log = std::fs::read_to_string(dir.join("events.jsonl")).unwrap();
    let events: Vec<Event> = log
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let has = |f: &dyn Fn(&Event) -> bool| events.iter().any(f);
    assert!(has(&|e| matches!(e, Event::Detection { .. })));
    assert!(has(&|e| matches!(e, Event::Command { .. })));
    assert!(has(&|e| matches!(e, Event::Plan { .. })));
    assert!(has(&|e| matches!(
        e,
        Event::Replan {
            trigger: Trigger::NewObstacle { .. },
            ..
        }
    )));
    assert_eq!(
        events
            .iter()
            .filter(|e| matches!(e, Event::Arrived { .. }))
            .count(),
        sc.robots.len()
    );
    assert!(matches!(
        events.last(),
        Some(Event::Finished {
            outcome: Outcome::Completed,
            ..
        })
    ));
    // The report files.
    let files = report.write(&dir).unwrap();
    assert_eq!(files.len(), 3);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        json["sections"].as_array().unwrap().len(),
        report.sections.len()
    );
    // The figure: the arena at 3 px/cm inside its axes and legend.
    let png = image::open(dir.join("paths.png")).unwrap();
    assert!(
        png.width() > (3.0 * sc.arena.width) as u32
            && png.height() > (3.0 * sc.arena.height) as u32,
        "{}x{}",
        png.width(),
        png.height()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn case_1_completes_safely() {
    check_case(1);
}

#[test]
fn case_2_completes_safely() {
    check_case(2);
}

#[test]
fn case_3_completes_safely() {
    check_case(3);
}

/// Robot 2's goal inside a ring of obstacles whose buffers overlap: no plan,
/// so it stays where it is, and the run ends reporting it; Robot 1 still
/// arrives, and nothing enters a buffer.
#[test]
fn a_walled_in_goal_leaves_the_robot_stopped_and_reported() {
    let goal = [200.0, 60.0];
    let mut text = CASES[0].replace(
        "goal = [248.0, 8.0]",
        &format!("goal = [{}, {}]", goal[0], goal[1]),
    );
    for k in 0..8 {
        let a = k as f64 * std::f64::consts::TAU / 8.0;
        text.push_str(&format!(
            "\n[[obstacles]]\ncenter = [{:.3}, {:.3}]\n",
            goal[0] + 28.0 * a.cos(),
            goal[1] + 28.0 * a.sin()
        ));
    }
    let sc = Scenario::from_toml(&text).unwrap();
    let (report, dir) = run_case(&sc, "walled");
    assert_eq!(report.outcome, Outcome::Stuck { robots: vec![1] });
    assert!(report.robots[0].arrived && !report.robots[1].arrived && report.robots[1].stuck);
    let failure = report
        .sections_of(1)
        .last()
        .and_then(|s| s.failure.clone())
        .expect("robot 2's failure is reported");
    assert!(failure.contains("cannot be reached"), "{failure}");
    // it never moved (beyond the camera's noise on its own pose: nothing)
    let start = sc.robots[1].start;
    assert!(report.driven[1].iter().all(|p| distance(*p, start) < 1e-9));
    check_ground_truth(&sc, &report);
    assert!(report.table().contains("no plan"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Frames written by a run and read back by the folder camera give the same
/// detections (PNG is lossless); the run stops at `loop.max_time` and says so.
#[test]
fn recorded_frames_replay_to_the_same_detections() {
    use vmc_testbed::camera::{Camera, FolderCamera, Scene};
    use vmc_testbed::vision::{Palette, Vision};
    let mut sc = Scenario::case(1).unwrap();
    sc.run.max_time = 1.5;
    sc.camera.drop_rate = 0.0;
    let dir = out_dir("replay");
    let options = RunOptions {
        frames: Some(dir.join("frames")),
        events: Some(dir.join("events.jsonl")),
        ..RunOptions::default()
    };
    let report = run(&sc, &options).unwrap();
    assert_eq!(report.outcome, Outcome::TimedOut);
    let live: Vec<(u64, Vec<Option<vmc_testbed::geom::Pose>>)> =
        std::fs::read_to_string(dir.join("events.jsonl"))
            .unwrap()
            .lines()
            .filter_map(|l| match serde_json::from_str(l).unwrap() {
                Event::Detection { frame, robots, .. } => Some((frame, robots)),
                _ => None,
            })
            .collect();
    let mut cam = FolderCamera::open(&dir.join("frames")).unwrap();
    // one frame per step; the first also calibrates
    assert_eq!(cam.len(), live.len());
    let colors: Vec<[u8; 3]> = sc.robots.iter().map(|r| r.color).collect();
    let c = &sc.camera;
    let palette = Palette::new(c.fiducial_color, c.obstacle_color, c.heading_color, &colors);
    let mut vision = Vision::new(&sc.vision, palette, c.fiducial_points(&sc.arena), 2);
    let mut k = 0;
    while let Some(f) = cam.capture(0.0, &Scene::default()).unwrap() {
        if k == 0 {
            vision.calibrate(&f.image).unwrap();
        }
        let d = vision.detect(&f.image, 0.0).unwrap();
        assert_eq!(live[k].0, f.index);
        assert_eq!(d.robots, live[k].1, "frame {k}");
        k += 1;
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--realtime` paces the simulated time to the wall clock.
#[test]
fn realtime_runs_no_faster_than_the_clock() {
    let mut sc = Scenario::case(1).unwrap();
    sc.run.max_time = 1.0;
    let start = std::time::Instant::now();
    let r = run(
        &sc,
        &RunOptions {
            realtime: true,
            ..RunOptions::default()
        },
    )
    .unwrap();
    assert_eq!(r.outcome, Outcome::TimedOut);
    assert!(
        start.elapsed().as_secs_f64() >= 0.95,
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn the_command_line_prints_scenarios_and_rejects_bad_input() {
    let bin = env!("CARGO_BIN_EXE_vmc-testbed");
    let out = std::process::Command::new(bin)
        .args(["scenario", "--case", "2"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        Scenario::from_toml(&text).unwrap(),
        Scenario::case(2).unwrap()
    );
    let out = std::process::Command::new(bin)
        .args(["run", "--case", "7"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("case 7 does not exist"));
    let bad = out_dir("bad.toml");
    std::fs::write(
        &bad,
        CASES[0]
            .replace("frame_rate", "x")
            .replace("[camera]", "[camera]\nframe_rate = -2.0"),
    )
    .unwrap();
    let out = std::process::Command::new(bin)
        .args(["run", "--scenario"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("camera.frame_rate"));
    let _ = std::fs::remove_file(&bad);
}
