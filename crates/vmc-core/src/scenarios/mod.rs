//! The dissertation's problems with all their numbers, so that users, tests and
//! benchmarks start from the same definitions (see also `SCENARIOS.md`).
//!
//! - [`breakwell()`]: the Breakwell problem (Bryson & Ho), with its analytic optimum.
//! - [`robot()`]: the minimum-time mobile robot among obstacles, Cases 1–3 (Sec. 8.2),
//!   with the dissertation's reported baseline indices (Tables 8.2–8.4).
//! - [`snell()`]: Snell's river (Sec. 8.1), a boat in a sheared current meeting a
//!   moving target, with Table 8.1's indices.
//! - [`zermelo()`]: Zermelo's navigation problem in Snell's current without the
//!   obstacle, with its closed-form optimum ([`zermelo_optimum`]).
//! - [`phantom()`]: the phantom track of Sec. 8.3, four ECAVs against four radars.
//! - [`rendezvous()`]: the LVLH rendezvous of Ch. 7 with the project's numbers.
//! - [`random_field()`]: the robot among seeded random circles, the straight line
//!   blocked and a clear corridor kept, for reproducible Monte-Carlo studies.

mod breakwell;
mod phantom;
mod random_field;
mod rendezvous;
mod robot;
mod snell;
mod zermelo;

pub use breakwell::{breakwell, breakwell_optimum, breakwell_state};
pub use phantom::{
    PHANTOM_END, PHANTOM_NODES, PHANTOM_PCPS, PHANTOM_RADARS, PHANTOM_START, PHANTOM_TF, phantom,
};
pub use random_field::{FIELD_SIZE, RandomField, random_field, random_field_corridor};
pub use rendezvous::{
    RENDEZVOUS_MU, RENDEZVOUS_NU_DOT, RENDEZVOUS_ORBIT_RADIUS, RENDEZVOUS_REFERENCE,
    RENDEZVOUS_SHADOWEE, RENDEZVOUS_TF, rendezvous, rendezvous_orbit,
};
pub use robot::{
    ROBOT_BVMC_CONTROL_POINTS, ROBOT_BVMC_DEGREE, ROBOT_BVMC_REFERENCE, ROBOT_GOAL,
    ROBOT_OMEGA_MAX, ROBOT_START, ROBOT_THETA0, ROBOT_V_MAX, RobotCase, SequentialColumn, robot,
    robot_obstacle,
};
pub use snell::{
    SNELL_BASELINE_INDICES, SNELL_BVMC_CONTROL_POINTS, SNELL_BVMC_DEGREE, SNELL_BVMC_INDICES,
    SNELL_LOOP_WAYPOINTS, SNELL_OBSTACLE, SNELL_REFERENCE, SNELL_START, SNELL_TARGET_DRIFT,
    SnellTarget, snell,
};
pub use zermelo::{ZERMELO_START, ZermeloOptimum, zermelo, zermelo_optimum};
