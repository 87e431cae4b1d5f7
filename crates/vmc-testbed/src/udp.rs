//! UDP transport to a separate robot process (`vmc-testbed robot-sim`).
//!
//! # Message format
//!
//! One JSON object per datagram (UTF-8, at most 8 KiB), tagged by `"type"`.
//! Sequence numbers are unsigned 64-bit integers; times are simulated seconds.
//!
//! | type | direction | fields | meaning |
//! |---|---|---|---|
//! | `reset` | loop → sim | `seq`, `hardware`, `robots` (poses), `seed` | (re)create the robots at time 0; answered by `state` |
//! | `command` | loop → robot | `robot`, `seq`, `left`, `right` (cm/s) | wheel speeds; a robot takes only a `seq` above the last one it took |
//! | `ack` | robot → loop | `robot`, `seq` | the robot heard command `seq` |
//! | `step` | loop → sim | `seq`, `t` | advance the simulated world to time `t`; answered by `state` |
//! | `state` | sim → loop | `seq`, `t`, `robots` (pose, wheels, timed_out) | the world's true state (for the simulated camera) |
//! | `quit` | loop → sim | — | the simulator exits |
//!
//! `command` and `ack` are the radio link and may be lost (the simulator's
//! `--drop` share and `--outage` windows); a robot that has taken no command for
//! its `hardware.timeout` stops. `reset`, `step` and `state` stand for the
//! passing of physical time in a simulation and are never dropped on purpose;
//! the loop re-sends a `step` whose `state` does not come back in time (a step
//! to a time already reached changes nothing).
//!
//! Example datagrams:
//!
//! ```text
//! {"type":"command","robot":0,"seq":17,"left":20.5,"right":22.0}
//! {"type":"step","seq":301,"t":4.0}
//! {"type":"state","seq":301,"t":4.0,"robots":[{"pose":{"x":98.1,"y":151.0,"theta":0.41},"wheels":{"left":20.4,"right":22.1},"timed_out":false}]}
//! ```

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand::rngs::SmallRng;
use serde::{Deserialize, Serialize};

use crate::geom::Pose;
use crate::link::{Link, LinkError, LinkStats, LossModel};
use crate::robot::{Hardware, RobotTruth, SimRobot, WheelSpeeds};

/// Largest datagram accepted.
pub const MAX_DATAGRAM: usize = 8192;

/// One datagram (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Message {
    /// Create the robots.
    Reset {
        /// Sequence number of the clock channel.
        seq: u64,
        /// Their hardware.
        hardware: Hardware,
        /// Their poses at time 0.
        robots: Vec<Pose>,
        /// Seed of the motor noise (robot `i` uses `seed + i`).
        seed: u64,
    },
    /// Wheel speeds for one robot.
    Command {
        /// Robot index.
        robot: usize,
        /// Per-robot sequence number.
        seq: u64,
        /// Left wheel (cm/s).
        left: f64,
        /// Right wheel (cm/s).
        right: f64,
    },
    /// A robot heard a command.
    Ack {
        /// Robot index.
        robot: usize,
        /// The command's sequence number.
        seq: u64,
    },
    /// Advance the world.
    Step {
        /// Sequence number of the clock channel.
        seq: u64,
        /// Target time.
        t: f64,
    },
    /// The world's state.
    State {
        /// The `reset`'s or `step`'s sequence number.
        seq: u64,
        /// Its time.
        t: f64,
        /// Every robot.
        robots: Vec<RobotTruth>,
    },
    /// Stop the simulator.
    Quit,
}

impl Message {
    /// The datagram.
    pub fn encode(&self) -> Vec<u8> {
        serde_json::to_vec(self).unwrap_or_default()
    }

    /// A message from a datagram.
    ///
    /// # Errors
    ///
    /// [`LinkError::Protocol`] for anything that is not a message.
    pub fn decode(bytes: &[u8]) -> Result<Self, LinkError> {
        serde_json::from_slice(bytes).map_err(|e| LinkError::Protocol(e.to_string()))
    }
}

/// How the loop's side waits for the simulator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UdpTimeouts {
    /// Wait for one `state` before re-sending the `step`.
    pub reply: Duration,
    /// How often a `step` is sent before giving up.
    pub tries: usize,
}

impl Default for UdpTimeouts {
    /// 200 ms, 25 tries (5 s).
    fn default() -> Self {
        Self {
            reply: Duration::from_millis(200),
            tries: 25,
        }
    }
}

/// The loop's end of the UDP link.
#[derive(Debug)]
pub struct UdpLink {
    socket: UdpSocket,
    clock_seq: u64,
    seq: Vec<u64>,
    acks: Vec<Option<f64>>,
    now: f64,
    timeouts: UdpTimeouts,
    stats: LinkStats,
}

impl UdpLink {
    /// Connects to a simulator at `server` and resets it to robots of
    /// hardware `hw` at `poses`.
    ///
    /// # Errors
    ///
    /// [`LinkError`] if the socket fails or the simulator does not answer.
    pub fn connect(
        server: SocketAddr,
        hw: &Hardware,
        poses: &[Pose],
        seed: u64,
        timeouts: UdpTimeouts,
    ) -> Result<Self, LinkError> {
        let bind: SocketAddr = if server.is_ipv4() {
            "127.0.0.1:0".parse().expect("literal address")
        } else {
            "[::1]:0".parse().expect("literal address")
        };
        let socket = UdpSocket::bind(bind)?;
        socket.connect(server)?;
        let mut link = Self {
            socket,
            clock_seq: 0,
            seq: vec![0; poses.len()],
            acks: vec![None; poses.len()],
            now: 0.0,
            timeouts,
            stats: LinkStats::default(),
        };
        let reset = Message::Reset {
            seq: 0,
            hardware: hw.clone(),
            robots: poses.to_vec(),
            seed,
        };
        link.request(&reset, 0)?;
        Ok(link)
    }

    /// Tells the simulator to exit (best effort).
    pub fn quit(&self) {
        let _ = self.socket.send(&Message::Quit.encode());
    }

    /// Sends `msg` until the `state` with sequence number `seq` arrives,
    /// taking in the acknowledgements that come meanwhile.
    fn request(&mut self, msg: &Message, seq: u64) -> Result<Vec<RobotTruth>, LinkError> {
        let mut buf = [0u8; MAX_DATAGRAM];
        for _ in 0..self.timeouts.tries {
            self.socket.send(&msg.encode())?;
            let deadline = Instant::now() + self.timeouts.reply;
            loop {
                let left = deadline.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                self.socket.set_read_timeout(Some(left))?;
                let n = match self.socket.recv(&mut buf) {
                    Ok(n) => n,
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        break;
                    }
                    // The simulator is not (yet) there: ICMP port unreachable.
                    Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {
                        std::thread::sleep(self.timeouts.reply.min(Duration::from_millis(20)));
                        break;
                    }
                    Err(e) => return Err(e.into()),
                };
                match Message::decode(&buf[..n]) {
                    Ok(Message::State { seq: s, robots, .. }) if s == seq => return Ok(robots),
                    Ok(Message::Ack { robot, .. }) => self.take_ack(robot),
                    // A late answer to an earlier step, or garbage: ignore.
                    _ => {}
                }
            }
        }
        Err(LinkError::NoAnswer {
            seq,
            tries: self.timeouts.tries,
        })
    }

    fn take_ack(&mut self, robot: usize) {
        if let Some(a) = self.acks.get_mut(robot) {
            *a = Some(self.now);
            self.stats.acked += 1;
        }
    }
}

impl Link for UdpLink {
    fn send(&mut self, robot: usize, command: WheelSpeeds, t: f64) -> Result<(), LinkError> {
        let Some(seq) = self.seq.get_mut(robot) else {
            return Err(LinkError::Protocol(format!("no robot {robot}")));
        };
        *seq += 1;
        self.now = t;
        let msg = Message::Command {
            robot,
            seq: *seq,
            left: command.left,
            right: command.right,
        };
        self.stats.sent += 1;
        match self.socket.send(&msg.encode()) {
            Ok(_) => Ok(()),
            // A lost datagram is the link's normal behaviour, not an error.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(e.into()),
        }
    }

    fn advance(&mut self, t: f64) -> Result<Option<Vec<RobotTruth>>, LinkError> {
        self.now = t;
        self.clock_seq += 1;
        let seq = self.clock_seq;
        self.request(&Message::Step { seq, t }, seq).map(Some)
    }

    fn last_ack(&self, robot: usize) -> Option<f64> {
        self.acks.get(robot).copied().flatten()
    }

    fn stats(&self) -> LinkStats {
        self.stats
    }
}

/// Counts of a simulator run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimStats {
    /// Commands received.
    pub commands: u64,
    /// Commands dropped by the loss model.
    pub dropped: u64,
    /// Datagrams that were not messages.
    pub bad: u64,
}

/// Runs the robot simulator on `socket` until a `quit` message or until no
/// datagram has come for `idle` (wall time). Commands and acknowledgements are
/// lost by `loss` (drawn from `seed`). Bad datagrams are counted and ignored.
///
/// # Errors
///
/// [`LinkError::Io`] if the socket fails.
pub fn serve(
    socket: &UdpSocket,
    loss: &LossModel,
    seed: u64,
    idle: Duration,
) -> Result<SimStats, LinkError> {
    let mut rng = SmallRng::seed_from_u64(seed);
    let mut robots: Vec<SimRobot> = Vec::new();
    let mut now = 0.0;
    let mut stats = SimStats::default();
    let mut buf = [0u8; MAX_DATAGRAM];
    socket.set_read_timeout(Some(idle.min(Duration::from_millis(500))))?;
    let mut last = Instant::now();
    loop {
        let (n, from) = match socket.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::ConnectionRefused
                        | std::io::ErrorKind::ConnectionReset
                ) =>
            {
                if last.elapsed() >= idle {
                    return Ok(stats);
                }
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        last = Instant::now();
        let state = |robots: &[SimRobot], seq, t| Message::State {
            seq,
            t,
            robots: robots.iter().map(SimRobot::truth).collect(),
        };
        let reply = match Message::decode(&buf[..n]) {
            Ok(Message::Reset {
                seq,
                hardware,
                robots: poses,
                seed,
            }) => {
                if hardware.validate().is_err() {
                    stats.bad += 1;
                    continue;
                }
                robots = poses
                    .iter()
                    .enumerate()
                    .map(|(i, p)| SimRobot::new(&hardware, *p, 0.0, seed.wrapping_add(i as u64)))
                    .collect();
                now = 0.0;
                Some(state(&robots, seq, now))
            }
            Ok(Message::Command {
                robot,
                seq,
                left,
                right,
            }) => {
                stats.commands += 1;
                match robots.get_mut(robot) {
                    Some(r) if !loss.drops(now, &mut rng) => {
                        r.receive(seq, WheelSpeeds { left, right });
                        (!loss.drops(now, &mut rng)).then_some(Message::Ack { robot, seq })
                    }
                    Some(_) => {
                        stats.dropped += 1;
                        None
                    }
                    None => {
                        stats.bad += 1;
                        None
                    }
                }
            }
            Ok(Message::Step { seq, t }) if t.is_finite() => {
                if t > now {
                    for r in &mut robots {
                        r.advance(t);
                    }
                    now = t;
                }
                Some(state(&robots, seq, now))
            }
            Ok(Message::Quit) => return Ok(stats),
            _ => {
                stats.bad += 1;
                None
            }
        };
        if let Some(m) = reply {
            // The loop may have gone; a failed send is not the simulator's problem.
            let _ = socket.send_to(&m.encode(), from);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_garbage_is_an_error() {
        let msgs = [
            Message::Command {
                robot: 1,
                seq: 7,
                left: 1.5,
                right: -2.0,
            },
            Message::Step { seq: 3, t: 0.25 },
            Message::Ack { robot: 0, seq: 9 },
            Message::Quit,
        ];
        for m in msgs {
            assert_eq!(Message::decode(&m.encode()).unwrap(), m);
        }
        let c = String::from_utf8(
            Message::Command {
                robot: 0,
                seq: 17,
                left: 20.5,
                right: 22.0,
            }
            .encode(),
        )
        .unwrap();
        assert_eq!(
            c,
            r#"{"type":"command","robot":0,"seq":17,"left":20.5,"right":22.0}"#
        );
        assert!(Message::decode(b"{\"type\":\"warp\"}").is_err());
        assert!(Message::decode(&[0xff, 0x00]).is_err());
    }

    #[test]
    fn a_simulator_thread_answers_steps_and_survives_garbage() {
        let server = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = server.local_addr().unwrap();
        let handle = std::thread::spawn(move || {
            serve(&server, &LossModel::default(), 1, Duration::from_secs(5)).unwrap()
        });
        let hw = Hardware::default();
        let mut link = UdpLink::connect(
            addr,
            &hw,
            &[Pose::new(10.0, 10.0, 0.0)],
            3,
            UdpTimeouts::default(),
        )
        .unwrap();
        // garbage straight to the simulator
        let junk = UdpSocket::bind("127.0.0.1:0").unwrap();
        junk.send_to(b"not json", addr).unwrap();
        let mut t = 0.0;
        for _ in 0..20 {
            link.send(
                0,
                WheelSpeeds {
                    left: 10.0,
                    right: 10.0,
                },
                t,
            )
            .unwrap();
            t += 0.05;
            link.advance(t).unwrap();
        }
        let truth = link.advance(t).unwrap().unwrap();
        assert!(truth[0].pose.x > 15.0, "{:?}", truth[0]);
        assert!(link.last_ack(0).is_some());
        link.quit();
        let stats = handle.join().unwrap();
        assert_eq!(stats.commands, 20);
        assert!(stats.bad >= 1);
    }

    #[test]
    fn no_simulator_is_an_error_not_a_hang() {
        let free = UdpSocket::bind("127.0.0.1:0").unwrap();
        let addr = free.local_addr().unwrap();
        drop(free);
        let e = UdpLink::connect(
            addr,
            &Hardware::default(),
            &[Pose::default()],
            1,
            UdpTimeouts {
                reply: Duration::from_millis(20),
                tries: 3,
            },
        )
        .unwrap_err();
        assert!(matches!(e, LinkError::NoAnswer { tries: 3, .. }), "{e}");
    }
}
