//! The dissertation's problems with all their numbers, so that users, tests and
//! benchmarks start from the same definitions (see also `SCENARIOS.md`).
//!
//! - [`breakwell`]: the Breakwell problem (Bryson & Ho), with its analytic optimum.
//! - [`robot`]: the minimum-time mobile robot among obstacles, Cases 1–3 (Sec. 8.2),
//!   with the dissertation's reported baseline indices (Tables 8.2–8.4).

mod breakwell;
mod robot;

pub use breakwell::{breakwell, breakwell_optimum, breakwell_state};
pub use robot::{
    ROBOT_GOAL, ROBOT_OMEGA_MAX, ROBOT_START, ROBOT_THETA0, ROBOT_V_MAX, RobotCase,
    SequentialColumn, robot, robot_obstacle,
};
