//! `vmc-testbed`: the camera → vision → planner → controller → robots loop of
//! the dissertation's Sec. 8.4.
//!
//! ```text
//! vmc-testbed run --case 1 --out out/      # simulated camera and robots
//! vmc-testbed run --case 2 --fault all     # under every fault at once
//! vmc-testbed robot-sim --bind 127.0.0.1:7700 --drop 0.2 &
//! vmc-testbed run --case 1 --udp 127.0.0.1:7700
//! vmc-testbed replay --case 1 --frames out/frames
//! vmc-testbed scenario --case 2            # print an embedded scenario
//! ```
//!
//! Exit status of `run`: 0 when every robot reached its goal, 3 when the run
//! ended otherwise (stuck, link lost, ...: see the report), 1 on an error.

use std::io::Write as _;
use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use vmc_testbed::camera::{Camera, FolderCamera, Scene};
use vmc_testbed::faults::Fault;
use vmc_testbed::link::LossModel;
use vmc_testbed::report::Outcome;
use vmc_testbed::scenario::{CASES, Scenario};
use vmc_testbed::testbed::{LinkChoice, RunOptions, run};
use vmc_testbed::udp::{UdpTimeouts, serve};
use vmc_testbed::vision::{Palette, Tracker, Vision};

#[derive(Parser)]
#[command(
    name = "vmc-testbed",
    version,
    about = "Camera-to-robot replanning loop of two differential-drive robots among obstacles (dissertation Sec. 8.4)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
#[group(required = true, multiple = false)]
struct Which {
    /// An embedded case: 1 (the dissertation's), 2 or 3.
    #[arg(long)]
    case: Option<usize>,
    /// A scenario TOML file.
    #[arg(long)]
    scenario: Option<PathBuf>,
}

impl Which {
    fn load(&self) -> Result<Scenario> {
        match (&self.case, &self.scenario) {
            (Some(n), _) => Ok(Scenario::case(*n)?),
            (None, Some(p)) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("reading {}", p.display()))?;
                Scenario::from_toml(&text).with_context(|| format!("in {}", p.display()))
            }
            (None, None) => bail!("give --case or --scenario"),
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run the loop and report (table on stdout; JSON, PNG and event log in --out).
    Run {
        #[command(flatten)]
        which: Which,
        /// Folder for report.json, report.txt, paths.png and events.jsonl.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Pace the simulated time to the wall clock.
        #[arg(long)]
        realtime: bool,
        /// Write every camera frame as PNG into this folder.
        #[arg(long)]
        frames: Option<PathBuf>,
        /// Send the commands over UDP to a `robot-sim` at this address.
        #[arg(long)]
        udp: Option<SocketAddr>,
        /// Leave the per-frame wheel commands out of the event log.
        #[arg(long)]
        no_command_log: bool,
        /// Override the simulated camera's frame rate (Hz).
        #[arg(long)]
        frame_rate: Option<f64>,
        /// Override the camera resolution, e.g. 320x240.
        #[arg(long, value_parser = parse_size)]
        resolution: Option<(u32, u32)>,
        /// Run under a fault variant: clean, frame_drops, link_loss,
        /// wheel_errors or all.
        #[arg(long, value_parser = parse_fault)]
        fault: Option<Fault>,
    },
    /// Simulate the robots in a separate process, reached over UDP.
    RobotSim {
        /// Address to listen on (port 0: any free port; the address is printed).
        #[arg(long, default_value = "127.0.0.1:0")]
        bind: SocketAddr,
        /// Share of command and acknowledgement packets lost at random.
        #[arg(long, default_value_t = 0.0)]
        drop: f64,
        /// START:END (simulated seconds) during which every packet is lost; repeatable.
        #[arg(long, value_parser = parse_window)]
        outage: Vec<[f64; 2]>,
        /// Seed of the packet loss.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Exit after this many seconds without a packet.
        #[arg(long, default_value_t = 30.0)]
        idle: f64,
    },
    /// Run the vision and the tracker over a folder of recorded frames.
    Replay {
        #[command(flatten)]
        which: Which,
        /// The folder of PNG frames (e.g. from `run --frames`).
        #[arg(long)]
        frames: PathBuf,
    },
    /// Print an embedded scenario file.
    Scenario {
        /// Case 1, 2 or 3.
        #[arg(long)]
        case: usize,
    },
}

fn parse_window(s: &str) -> Result<[f64; 2], String> {
    let (a, b) = s.split_once(':').ok_or("expected START:END")?;
    let a: f64 = a.parse().map_err(|e| format!("{e}"))?;
    let b: f64 = b.parse().map_err(|e| format!("{e}"))?;
    Ok([a, b])
}

fn parse_fault(s: &str) -> Result<Fault, String> {
    serde_json::from_value(serde_json::Value::String(s.to_owned()))
        .map_err(|_| "expected clean, frame_drops, link_loss, wheel_errors or all".to_owned())
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (a, b) = s.split_once('x').ok_or("expected WIDTHxHEIGHT")?;
    Ok((
        a.parse().map_err(|e| format!("{e}"))?,
        b.parse().map_err(|e| format!("{e}"))?,
    ))
}

/// Writes to stdout and flushes; a reader that went away (`| head`) is not an
/// error.
fn emit(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r,
    }
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("vmc-testbed: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn real_main() -> Result<ExitCode> {
    match Cli::parse().command {
        Command::Run {
            which,
            out,
            realtime,
            frames,
            udp,
            no_command_log,
            frame_rate,
            resolution,
            fault,
        } => {
            let mut scenario = which.load()?;
            if let Some(f) = fault {
                scenario = f.apply(&scenario);
            }
            if let Some(f) = frame_rate {
                scenario.camera.frame_rate = f;
            }
            if let Some((w, h)) = resolution {
                scenario.camera.width = w;
                scenario.camera.height = h;
            }
            scenario.validate()?;
            let options = RunOptions {
                realtime,
                frames,
                events: out.as_ref().map(|d| d.join("events.jsonl")),
                log_commands: !no_command_log,
                link: match udp {
                    Some(a) => LinkChoice::Udp(a, UdpTimeouts::default()),
                    None => LinkChoice::InProcess,
                },
            };
            let report = run(&scenario, &options)?;
            let mut text = report.table();
            if let Some(dir) = &out {
                for f in report
                    .write(dir)
                    .with_context(|| format!("writing {}", dir.display()))?
                {
                    text.push_str(&format!("wrote {}\n", f.display()));
                }
                text.push_str(&format!("wrote {}\n", dir.join("events.jsonl").display()));
            }
            emit(&text)?;
            Ok(if report.outcome == Outcome::Completed {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            })
        }
        Command::RobotSim {
            bind,
            drop,
            outage,
            seed,
            idle,
        } => {
            let loss = LossModel {
                drop_rate: drop,
                outages: outage,
            };
            loss.validate("robot-sim")?;
            if !(idle.is_finite() && idle > 0.0) {
                bail!("--idle must be positive");
            }
            let socket = UdpSocket::bind(bind).with_context(|| format!("binding {bind}"))?;
            emit(&format!("listening on {}\n", socket.local_addr()?))?;
            let stats = serve(&socket, &loss, seed, Duration::from_secs_f64(idle))?;
            emit(&format!(
                "robot-sim: {} commands, {} dropped, {} bad datagrams\n",
                stats.commands, stats.dropped, stats.bad
            ))?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Replay { which, frames } => {
            let sc = which.load()?;
            let mut camera = FolderCamera::open(&frames)?;
            if camera.is_empty() {
                bail!("{}: no PNG frames", frames.display());
            }
            let colors: Vec<[u8; 3]> = sc.robots.iter().map(|r| r.color).collect();
            let c = &sc.camera;
            let palette =
                Palette::new(c.fiducial_color, c.obstacle_color, c.heading_color, &colors);
            let mut vision = Vision::new(
                &sc.vision,
                palette,
                c.fiducial_points(&sc.arena),
                colors.len(),
            );
            let mut tracker = Tracker::new(&sc.vision, colors.len());
            let mut k = 0u64;
            while let Some(f) = camera.capture(k as f64 * c.period(), &Scene::default())? {
                let t = f.time;
                if vision.calibration().is_none() {
                    vision
                        .calibrate(&f.image)
                        .with_context(|| format!("calibrating on frame {k}"))?;
                }
                let d = vision.detect(&f.image, t)?;
                let ev = tracker.update(t, Some(&d));
                emit(&format!("{}\n", serde_json::to_string(&d)?))?;
                for j in ev.new_obstacles {
                    let o = tracker.obstacles()[j];
                    eprintln!(
                        "t {t:.2}: obstacle at ({:.1}, {:.1})",
                        o.center[0], o.center[1]
                    );
                }
                k += 1;
            }
            eprintln!(
                "{k} frames, {} obstacles known",
                tracker.known_obstacles().len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario { case } => {
            let text = case
                .checked_sub(1)
                .and_then(|i| CASES.get(i))
                .with_context(|| format!("case {case} does not exist (1, 2 or 3)"))?;
            emit(text)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
