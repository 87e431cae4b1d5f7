//! The UDP link to `vmc-testbed robot-sim` running as a separate process on
//! loopback: Case 1 completes over it; with packets dropped the robots stop
//! by their own timeout and the loop recovers; with the link dead for good the
//! loop reports it, the robots stand still, nothing crashes.

use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vmc_testbed::geom::distance;
use vmc_testbed::report::{Outcome, Report};
use vmc_testbed::scenario::Scenario;
use vmc_testbed::testbed::{LinkChoice, RunOptions, run};
use vmc_testbed::udp::UdpTimeouts;

const BIN: &str = env!("CARGO_BIN_EXE_vmc-testbed");

/// A robot simulator process, killed (by its handle) when dropped.
struct Sim {
    child: Child,
    addr: SocketAddr,
}

impl Sim {
    fn spawn(args: &[&str]) -> Self {
        let mut child = Command::new(BIN)
            .args(["robot-sim", "--bind", "127.0.0.1:0", "--idle", "20"])
            .args(args)
            .stdout(Stdio::piped())
            .spawn()
            .expect("robot-sim starts");
        let mut line = String::new();
        BufReader::new(child.stdout.as_mut().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .trim()
            .strip_prefix("listening on ")
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .parse()
            .unwrap();
        Self { child, addr }
    }

    /// Waits (at most 10 s) for the simulator to exit by itself.
    fn exits(&mut self) -> bool {
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.success();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        false
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vmc-testbed-udp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn over_udp(sc: &Scenario, sim: &Sim) -> Report {
    let options = RunOptions {
        link: LinkChoice::Udp(sim.addr, UdpTimeouts::default()),
        log_commands: false,
        ..RunOptions::default()
    };
    let report = run(sc, &options).expect("the loop runs");
    eprintln!("{}", report.table());
    report
}

fn assert_safe(sc: &Scenario, r: &Report) {
    let s = &r.safety;
    assert_eq!(
        (s.buffer_violations, s.separation_violations),
        (0, 0),
        "{s:?}"
    );
    assert!(s.min_obstacle_distance >= sc.planner.buffer, "{s:?}");
    assert!(s.min_robot_distance >= sc.planner.separation, "{s:?}");
}

/// Both the loop and the simulator as processes: the binary's `run --udp`.
#[test]
fn case_1_completes_over_udp() {
    let mut sim = Sim::spawn(&[]);
    let dir = out_dir("case1");
    let out = Command::new(BIN)
        .args([
            "run",
            "--case",
            "1",
            "--udp",
            &sim.addr.to_string(),
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("completed"), "{stdout}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["outcome"]["outcome"], "completed");
    assert_eq!(json["safety"]["buffer_violations"], 0);
    assert_eq!(json["safety"]["separation_violations"], 0);
    assert!(json["link"]["acked"].as_u64().unwrap() > 100);
    assert!(dir.join("paths.png").exists() && dir.join("events.jsonl").exists());
    // the loop tells the simulator to quit when it is done
    assert!(sim.exits());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A quarter of the commands and acknowledgements lost at random, and every
/// packet between 2 s and 3.5 s: the robots stop by their own timeout during
/// the outage, the loop pauses and resumes the same plans, and the robots
/// finish.
#[test]
fn dropped_packets_stop_the_robots_and_the_loop_recovers() {
    let sc = Scenario::case(1).unwrap();
    let sim = Sim::spawn(&["--drop", "0.25", "--outage", "2.0:3.5", "--seed", "3"]);
    let r = over_udp(&sc, &sim);
    assert_eq!(r.outcome, Outcome::Completed);
    assert!(r.robots.iter().all(|x| x.arrived));
    assert_safe(&sc, &r);
    // Stopped by the firmware: from timeout + braking after the outage's
    // start to its end, nobody moves.
    let dt = 1.0 / sc.camera.frame_rate;
    let still = |k: usize| {
        let t = k as f64 * dt;
        t > 2.0 + sc.hardware.timeout + 0.15 && t < 3.5
    };
    for path in &r.driven {
        let held: Vec<[f64; 2]> = (0..path.len())
            .filter(|&k| still(k))
            .map(|k| path[k])
            .collect();
        assert!(held.len() > 10);
        assert!(
            held.iter().all(|p| distance(*p, held[0]) < 1e-9),
            "moved during the outage"
        );
    }
    // The loop noticed, paused everyone and went on with the same plans
    // once the link was back: no replan for the outage.
    assert!(r.pauses >= 1, "{}", r.table());
    for x in &r.robots {
        assert!(
            !x.replans_by.contains_key("unreachable") && !x.replans_by.contains_key("displaced"),
            "{:?}",
            x.replans_by
        );
    }
    assert!(r.link.acked < r.link.sent);
}

/// Every packet lost from 1 s on: the robots stop, the loop gives up after
/// `loop.link_give_up` and says so.
#[test]
fn a_dead_link_is_reported_and_the_robots_stand_still() {
    let sc = Scenario::case(1).unwrap();
    let sim = Sim::spawn(&["--outage", "1.0:1000"]);
    let r = over_udp(&sc, &sim);
    assert!(
        matches!(r.outcome, Outcome::LinkLost { .. }),
        "{:?}",
        r.outcome
    );
    assert!(r.robots.iter().all(|x| !x.arrived));
    assert_safe(&sc, &r);
    let dt = 1.0 / sc.camera.frame_rate;
    for path in &r.driven {
        let k0 = ((1.0 + sc.hardware.timeout + 0.15) / dt).ceil() as usize;
        assert!(path.len() > k0 + 30);
        assert!(path[k0..].iter().all(|p| distance(*p, path[k0]) < 1e-9));
    }
    assert!(r.sim_time >= sc.run.link_give_up);
    assert!(r.table().contains("unreachable"));
}
