//! The planner: a minimum-time unicycle trajectory per robot (Sec. 8.4).
//!
//! Each robot solves
//!
//! ```text
//! min t_f   s.t.  ẋ = v cos θ, ẏ = v sin θ, θ̇ = ω,  |v| ≤ V_max, |ω| ≤ ω_max
//!                 r(0) = start, θ(0) = heading, r(t_f) = goal (final heading free)
//!                 ‖r − c_j‖ ≥ buffer + margin              every known obstacle j
//!                 ‖r(t) − r_i(t)‖ ≥ d_r + separation_margin  every higher-priority plan i
//!                 r inside the arena
//! ```
//!
//! in section time (each section's plans start at 0 together). Robots plan in
//! priority order; a higher-priority robot's plan enters as a
//! [`MovingDisc`] through its trajectory (holding its goal after it arrives),
//! evaluated at this robot's node times, which move with the free `t_f`.
//!
//! The method is any [`Transcription`]: BVMC by default (Sec. 8.4), polynomial
//! VMC with `planner.method = "vmc"` ([`PlannerSettings::method`]), any other through
//! [`Planner::new`]. A *try*, as in Tables
//! 8.13–8.15, is a solve from one initial guess: the planner tries the previous
//! plan's remainder (a warm start) when there is one, then shortest paths
//! around the keep-outs ([`crate::guess`]), then the library's detours and
//! the straight line, and accepts
//! the first converged plan that also passes the dense checks. The constraints
//! hold at the nodes only, and with a dozen nodes on a 2.5 m path the
//! interpolant can cut a 20 cm keep-out between two of them; a try whose plan
//! does that is refined: solved again from its own plan with the cut keep-outs
//! enlarged by the depth of the cut (up to `refinements` times). When the
//! method finds nothing, the LGL baseline gets the first two guesses. That is
//! the first rung of a ladder ([`Rung`]): then the same with a free start
//! heading, the method at a slower speed bound, and waiting in place for the
//! higher-priority robots to pass. Each rung may spend
//! [`PlannerSettings::budget`] SQP iterations, counted as work and not as
//! time so that the plan a robot gets does not depend on the machine; a
//! rung that has spent them ends and the next kind of remedy is tried. When
//! the higher-priority robots, at rest where their plans end, close every
//! way to the goal, no wait helps: the planner leaves the ladder to the
//! loop's swap of priorities before its first rung
//! ([`PlanRequest::may_defer`]). A plan is never accepted from a solve that
//! did not converge, and every rejected try says why (which constraint, when
//! and where); a robot without a plan stays stopped.
//!
//! The margins are the room the tracking and the vision errors need: a plan
//! on the boundary of the buffer would put half of the real robot's wobble
//! inside it.

use std::time::Instant;

use serde::{Deserialize, Serialize};
use vmc_core::geometry::{MovingDisc, Obstacle, Obstacles};
use vmc_core::mesh::Piecewise;
use vmc_core::model::{Bound, Unicycle};
use vmc_core::nlp::HessianMode;
use vmc_core::problem::{FinalTime, Problem};
use vmc_core::solution::{Solution, VariableKind};
use vmc_core::transcribe::{
    Baseline, Bvmc, Gauge, Guess, ReferencePoint, SolveOptions, Trajectory, Transcription, Vmc,
    detour_guesses, solve,
};

use crate::geom::{Pose, distance};
use crate::guess::{KeepOut, guesses as grid_guesses};
use crate::scenario::{Arena, ScenarioError, non_negative, positive, reject};

/// Settings of the planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerSettings {
    /// Speed bound `V_max` (cm/s). Default 22.4 (Sec. 8.4).
    pub v_max: f64,
    /// Turn-rate bound `ω_max` (rad/s). Default 1.5 (Sec. 8.4).
    pub omega_max: f64,
    /// The transcription that plans. Default [`PlannerMethod::Bvmc`], the
    /// dissertation's planner (Sec. 8.4): on Cases 1–3 its first plans of
    /// Robot 1 are shorter than polynomial VMC's (figures in
    /// `benches/RESULTS.md`, "Testbed planning latency").
    pub method: PlannerMethod,
    /// BVMC's gauge rows ([`Gauge`]). Default [`Gauge::Basis`]: the
    /// reference point is far to the side, where every radial move of a
    /// control point is nearly reproduced by the PCPs; with [`Gauge::Mean`]
    /// the SQP crawls along those directions, in many more iterations per
    /// try.
    pub gauge: Gauge,
    /// The SQP's Hessian for every solve of a plan. Default (omitted): each
    /// method's own, [`HessianMode::Bfgs`] for each: BVMC with the exact
    /// Hessian plans the same paths on Cases 1–3, with a worse worst plan
    /// (`cargo run --release -p vmc-testbed --example latency -- --hessian
    /// exact`; figures in `benches/RESULTS.md`); with the exact Hessian,
    /// polynomial VMC stops at the iteration limit on a third of the tries
    /// of Cases 2–3, and the baseline's is not robust on the robot table
    /// either.
    pub hessian: Option<HessianMode>,
    /// Keep-out radius around each obstacle's center, the dissertation's
    /// `a_buf` (cm), for discs up to [`PlannerSettings::obstacle_radius`].
    /// Default 17.6.
    pub buffer: f64,
    /// The radius of the obstacles the buffer is for (cm). Default 6, the
    /// scenario's discs. An obstacle seen larger by more than the vision's
    /// 1 cm (touching discs seen as one blob) keeps the excess out as well
    /// ([`PlannerSettings::keep_out`]).
    pub obstacle_radius: f64,
    /// Least distance between robots, `d_r` (cm). Default 17.6.
    pub separation: f64,
    /// Planning margin added to the buffer (cm). Default 5: a plan may dip
    /// half of it into the keep-out between nodes, a robot may stray
    /// `loop.deviation_tolerance` (2.5 cm) from its plan.
    pub margin: f64,
    /// Planning margin added to `d_r` (cm). Default 10: half of it between
    /// nodes, and both robots' tracking errors.
    pub separation_margin: f64,
    /// Collocation points of a plan. Default 10: on Cases 1–3 it plans in
    /// about half the time of 12 points (`--nodes 12` of the latency
    /// example), for plans up to a tenth longer (the refinement keeps either
    /// clear of the keep-outs between nodes).
    pub nodes: usize,
    /// Most tries (initial guesses) of the method per plan; the baseline's
    /// come on top. Default 6.
    pub max_tries: usize,
    /// Most refinements of a try (see [`Planner`]). Default 3.
    pub refinements: usize,
    /// When no plan starts along the robot's heading, plan with a free start
    /// heading (the robot turns on the spot first). Default true.
    pub turn_in_place: bool,
    /// Most shortest-path guesses (see [`crate::guess`]). Default 2.
    pub paths: usize,
    /// Most of the library's detour guesses. Default 2.
    pub detours: usize,
    /// SQP tolerances (stationarity, feasibility, complementarity; scaled).
    /// Default 1e-6.
    pub tolerance: f64,
    /// Try the LGL baseline when the method finds no plan. Default true.
    pub fallback: bool,
    /// Collocation points of a baseline try. Default 12.
    pub baseline_nodes: usize,
    /// SQP iteration limit per solve. Default 200.
    pub max_iter: usize,
    /// Wall-time limit per try (s). Default 2.
    pub max_solve_time: f64,
    /// Samples per node of a higher-priority plan's moving disc. Default 4.
    pub disc_samples_per_node: usize,
    /// The ladder's slower rung: when no plan is found at `v_max`, plan at
    /// this share of it (a slower robot can let another one pass, and a
    /// slower plan is easier to keep out of the keep-outs between nodes).
    /// Default 0.7; 1 leaves the rung out.
    pub slow_speed: f64,
    /// The ladder's last rungs: start delays (s) to try, waiting in place for
    /// the higher-priority robots to pass, when no plan starts at once.
    /// Default `[2, 4, 8]`.
    pub waits: Vec<f64>,
    /// The work a rung of the ladder may spend, in SQP iterations over all
    /// its solves (guesses, refinements and the baseline's; the last solve
    /// gets at most what is left). A rung that has spent it ends, and the
    /// planner goes on to the next rung (and the loop to its next remedy, the
    /// priority swap) instead of trying the rung's further guesses: a plan
    /// that is hard to find from one kind of start is mostly found by
    /// another, and a plan's work stays bounded. Counted in iterations, not
    /// seconds, so that which plan a robot gets does not depend on the
    /// machine. Default 1500, about seven solves that stop at the iteration
    /// limit: more than any rung that gives a plan spends on Cases 1–3 and
    /// in the fault tests, so that none of their plans changes, and less
    /// than half of what the first rungs spend when another robot parks in
    /// the only way out.
    pub budget: usize,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            v_max: 22.4,
            omega_max: 1.5,
            method: PlannerMethod::default(),
            gauge: Gauge::Basis,
            hessian: None,
            buffer: 17.6,
            obstacle_radius: 6.0,
            separation: 17.6,
            margin: 5.0,
            separation_margin: 10.0,
            nodes: 10,
            max_tries: 6,
            refinements: 3,
            turn_in_place: true,
            paths: 2,
            detours: 2,
            tolerance: 1e-6,
            fallback: true,
            baseline_nodes: 12,
            max_iter: 200,
            max_solve_time: 2.0,
            disc_samples_per_node: 4,
            slow_speed: 0.7,
            waits: vec![2.0, 4.0, 8.0],
            budget: 1500,
        }
    }
}

/// The vision's bound on a disc's seen radius (cm; `vision` tests).
const RADIUS_BOUND: f64 = 1.0;

impl PlannerSettings {
    /// The keep-out of an obstacle seen at `center` with `radius`: the
    /// buffer, plus the excess of the radius over the obstacles the buffer
    /// is for when it exceeds the vision's bound. A blob of touching discs
    /// covers them within `radius` of its center, so each disc's center is
    /// within `radius − obstacle_radius` of it, and a robot that keeps this
    /// keep-out keeps the buffer from every disc.
    pub fn keep_out(&self, center: [f64; 2], radius: f64) -> KeepOut {
        let excess = radius - self.obstacle_radius;
        KeepOut {
            center,
            radius: self.buffer + if excess > RADIUS_BOUND { excess } else { 0.0 },
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ScenarioError::Invalid`] naming `planner.<field>`.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("planner.v_max", self.v_max)?;
        positive("planner.omega_max", self.omega_max)?;
        positive("planner.buffer", self.buffer)?;
        positive("planner.obstacle_radius", self.obstacle_radius)?;
        positive("planner.separation", self.separation)?;
        non_negative("planner.margin", self.margin)?;
        non_negative("planner.separation_margin", self.separation_margin)?;
        positive("planner.max_solve_time", self.max_solve_time)?;
        positive("planner.tolerance", self.tolerance)?;
        if !(4..=60).contains(&self.nodes) {
            return reject("planner.nodes", "must be 4 to 60");
        }
        if !(4..=60).contains(&self.baseline_nodes) {
            return reject("planner.baseline_nodes", "must be 4 to 60");
        }
        if self.max_tries == 0 {
            return reject("planner.max_tries", "must be at least 1");
        }
        if self.max_iter == 0 {
            return reject("planner.max_iter", "must be at least 1");
        }
        if self.budget == 0 {
            return reject("planner.budget", "must be at least 1 SQP iteration");
        }
        if self.disc_samples_per_node == 0 {
            return reject("planner.disc_samples_per_node", "must be at least 1");
        }
        positive("planner.slow_speed", self.slow_speed)?;
        if self.slow_speed > 1.0 {
            return reject("planner.slow_speed", "must be at most 1 (a share of v_max)");
        }
        for (i, &w) in self.waits.iter().enumerate() {
            positive(&format!("planner.waits[{i}]"), w)?;
            if w > 600.0 {
                return reject(&format!("planner.waits[{i}]"), "must be at most 600 s");
            }
        }
        Ok(())
    }
}

/// The transcription a [`Planner`] uses; both place their reference point
/// with [`side_reference`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlannerMethod {
    /// B-spline augmented VMC, cubic with 4 control points (Sec. 8.4).
    #[default]
    Bvmc,
    /// Polynomial VMC with the straight-line prey.
    Vmc,
}

/// What a robot must plan around.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    /// Where the robot is (section time 0).
    pub start: Pose,
    /// Where it must go.
    pub goal: [f64; 2],
    /// The known obstacles' keep-outs ([`PlannerSettings::keep_out`]).
    pub obstacles: Vec<KeepOut>,
    /// Higher-priority robots' plans, as discs of radius `separation +
    /// separation_margin` (see [`plan_disc`]).
    pub moving: Vec<MovingDisc>,
    /// Stopped robots without a plan: discs of that radius at their positions.
    pub parked: Vec<[f64; 2]>,
    /// The previous plan's remainder (see [`remainder`]).
    pub warm: Option<Trajectory>,
    /// The arena.
    pub arena: Arena,
    /// Whether the robot may turn on the spot before it goes (it may while
    /// everyone stands still before a section, not when it joins one that
    /// runs: the others' plans do not wait for its turn).
    pub may_turn: bool,
    /// Whether the planner may leave the ladder, before its first rung, when
    /// the higher-priority robots, at rest where their plans end, close every
    /// way to the goal ([`PlanOutcome::deferred`]): waiting cannot help
    /// then, going before them can, so the loop swaps the priorities at once
    /// (and plans the robot again with the whole ladder if that does not
    /// help). False where no swap follows.
    pub may_defer: bool,
}

/// One solve of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Try {
    /// The rung of the planner's ladder ([`Rung`]).
    pub rung: Rung,
    /// The transcription (`vmc`, `baseline`, ...).
    pub method: String,
    /// The guess: `warm start`, `detour k`, `straight line`.
    pub guess: String,
    /// 0 for the solve from the guess, `k` for its `k`-th refinement (keep-outs
    /// enlarged where the previous solve cut them between nodes).
    pub round: usize,
    /// Collocation points.
    pub nodes: usize,
    /// How the SQP ended.
    pub status: String,
    /// Its final time (s).
    pub tf: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall time (s).
    pub time: f64,
    /// Whether the plan was taken.
    pub accepted: bool,
    /// Why not: the status of a solve that did not converge, or the
    /// constraint a converged plan breaks between its nodes and where.
    pub rejected: Option<String>,
}

/// A rung of the planner's ladder, tried in this order until one gives a
/// plan: the method from the warm start and the shortest routes (then the
/// LGL baseline) from the robot's heading, the same with a free start heading
/// (the robot turns on the spot first), the method from the routes at a
/// slower speed bound, and last waiting in place for the higher-priority
/// robots to pass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rung", rename_all = "snake_case")]
pub enum Rung {
    /// From the robot's pose at once.
    Now,
    /// From its position, turning to the plan's heading first.
    TurnFirst,
    /// At `planner.slow_speed` times `V_max`.
    Slower {
        /// The speed bound (cm/s).
        v_max: f64,
    },
    /// Waiting in place, then going.
    Wait {
        /// The start delay (s of section time).
        delay: f64,
    },
}

impl std::fmt::Display for Rung {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rung::Now => write!(f, "now"),
            Rung::TurnFirst => write!(f, "turn first"),
            Rung::Slower { v_max } => write!(f, "slower ({v_max:.1} cm/s)"),
            Rung::Wait { delay } => write!(f, "wait {delay:.1} s"),
        }
    }
}

/// The result of planning one robot.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    /// The accepted plan, in its own time: it starts `delay` seconds into the
    /// section.
    pub plan: Option<Solution>,
    /// The rung that gave the plan.
    pub rung: Option<Rung>,
    /// Section time at which the plan starts (s; the robot stands still
    /// until then). 0 but on a [`Rung::Wait`].
    pub delay: f64,
    /// Every try, in order.
    pub tries: Vec<Try>,
    /// CPU time of the planning thread for the whole planning call (s).
    pub cpu_time: f64,
    /// Wall time of the whole planning call (s).
    pub wall_time: f64,
    /// Why there is no plan (bad request or no try accepted).
    pub failure: Option<String>,
    /// Adjustments made to keep the problem feasible (e.g. a keep-out shrunk
    /// because the robot already stood in it), and each rung that the
    /// budget ended ([`PlannerSettings::budget`]).
    pub notes: Vec<String>,
    /// Whether the ladder was left for a priority swap
    /// ([`PlanRequest::may_defer`]).
    pub deferred: bool,
}

/// The transcription to use for one problem.
pub type MethodFor<P> = Box<dyn Fn(&Problem<Unicycle>) -> P + Send + Sync>;

/// The planner over a transcription `P`, with the LGL baseline as fallback.
pub struct Planner<P = Vmc> {
    method: MethodFor<P>,
    name: &'static str,
    settings: PlannerSettings,
    options: SolveOptions,
    /// The baseline fallback's options (its own Hessian default).
    fallback_options: SolveOptions,
}

impl<P> std::fmt::Debug for Planner<P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planner")
            .field("method", &self.name)
            .field("settings", &self.settings)
            .finish()
    }
}

impl Planner<Vmc> {
    /// Polynomial VMC with the straight-line prey and, for each problem, the
    /// reference point ten path lengths to the right of the start–goal line's
    /// midpoint: the rays through the prey are then nearly perpendicular to
    /// it, so every node may move sideways around the obstacles (with the
    /// library's default reference point, off along `(1, −1)`, they are
    /// oblique to most of the testbed's paths and the subspace holds only
    /// poor detours).
    pub fn vmc(settings: PlannerSettings) -> Self {
        Self::with(
            |p: &Problem<Unicycle>| Vmc {
                reference: ReferencePoint::Fixed(side_reference(p).to_vec()),
                ..Vmc::default()
            },
            "vmc",
            HessianMode::Bfgs,
            settings,
        )
    }
}

impl Planner<Bvmc> {
    /// B-spline augmented VMC (cubic, 4 control points, Sec. 8.4) with the
    /// reference point of [`Planner::vmc`]: the control points bend the prey
    /// around the obstacles, the PCPs slide along the rays.
    pub fn bvmc(settings: PlannerSettings) -> Self {
        let gauge = settings.gauge;
        Self::with(
            move |p: &Problem<Unicycle>| Bvmc {
                degree: 3,
                control_points: 4,
                reference: ReferencePoint::Fixed(side_reference(p).to_vec()),
                gauge,
            },
            "bvmc",
            HessianMode::Bfgs,
            settings,
        )
    }
}

/// Ten path lengths (at least 10 cm) to the right of the midpoint of the
/// start and the goal, looking from the start.
pub fn side_reference(p: &Problem<Unicycle>) -> [f64; 2] {
    let s = p
        .initial()
        .position
        .clone()
        .unwrap_or_else(|| vec![0.0, 0.0]);
    let g = p.terminal().position.clone().unwrap_or_else(|| s.clone());
    let d = [g[0] - s[0], g[1] - s[1]];
    let l = d[0].hypot(d[1]);
    let (n, reach) = if l > 0.0 {
        ([d[1] / l, -d[0] / l], 10.0 * l.max(1.0))
    } else {
        ([0.0, -1.0], 10.0)
    };
    [
        0.5 * (s[0] + g[0]) + reach * n[0],
        0.5 * (s[1] + g[1]) + reach * n[1],
    ]
}

impl<P: Transcription<Unicycle> + Clone + Send + Sync + 'static> Planner<P> {
    /// A planner with the same `method` for every problem, e.g.
    /// `Planner::new(Bvmc { degree, control_points, reference }, settings)`.
    pub fn new(method: P, settings: PlannerSettings) -> Self {
        let name = method.name();
        Self::with(
            move |_: &Problem<Unicycle>| method.clone(),
            name,
            HessianMode::Auto,
            settings,
        )
    }
}

impl<P: Transcription<Unicycle>> Planner<P> {
    /// A planner that picks the transcription for each problem with `method`,
    /// solving with `hessian` unless [`PlannerSettings::hessian`] says otherwise.
    pub fn with(
        method: impl Fn(&Problem<Unicycle>) -> P + Send + Sync + 'static,
        name: &'static str,
        hessian: HessianMode,
        settings: PlannerSettings,
    ) -> Self {
        let mut options = SolveOptions::default();
        options.sqp.max_iter = settings.max_iter;
        options.sqp.max_time = settings.max_solve_time;
        // A plan needs centimetres, not the last digits: stop at 1e-6.
        options.sqp.tol = settings.tolerance;
        options.sqp.tol_feasibility = settings.tolerance;
        options.sqp.tol_complementarity = settings.tolerance;
        let mut fallback_options = options.clone();
        options.sqp.hessian = settings.hessian.unwrap_or(hessian);
        fallback_options.sqp.hessian = settings.hessian.unwrap_or(HessianMode::Bfgs);
        Self {
            method: Box::new(method),
            name,
            settings,
            options,
            fallback_options,
        }
    }

    /// The settings.
    pub fn settings(&self) -> &PlannerSettings {
        &self.settings
    }

    /// The method's name.
    pub fn method_name(&self) -> &'static str {
        self.name
    }

    /// Plans one robot (never panics; a failure is in the outcome), climbing
    /// the ladder of [`Rung`]s until one gives a plan.
    pub fn plan(&self, req: &PlanRequest) -> PlanOutcome {
        let start = Instant::now();
        let cpu = thread_cpu_time();
        let mut out = PlanOutcome {
            plan: None,
            rung: None,
            delay: 0.0,
            tries: Vec::new(),
            cpu_time: 0.0,
            wall_time: 0.0,
            failure: None,
            notes: Vec::new(),
            deferred: false,
        };
        match Geometry::new(req, &self.settings, &mut out.notes) {
            Ok(geometry) if !geometry.reachable(req.arena) => {
                out.failure =
                    Some("the goal cannot be reached: no way around the obstacles".into());
            }
            Ok(geometry) => self.climb(req, &geometry, &mut out),
            Err(why) => out.failure = Some(why),
        }
        out.wall_time = start.elapsed().as_secs_f64();
        out.cpu_time = match (cpu, thread_cpu_time()) {
            (Some(a), Some(b)) => b - a,
            _ => out.wall_time,
        };
        out
    }

    /// The rungs to try for `req`, in order.
    pub fn ladder(&self, req: &PlanRequest) -> Vec<Rung> {
        let s = &self.settings;
        let mut rungs = vec![Rung::Now];
        if s.turn_in_place && req.may_turn {
            rungs.push(Rung::TurnFirst);
        }
        if s.slow_speed < 1.0 {
            rungs.push(Rung::Slower {
                v_max: s.slow_speed * s.v_max,
            });
        }
        if !req.moving.is_empty() {
            rungs.extend(s.waits.iter().map(|&delay| Rung::Wait { delay }));
        }
        rungs
    }

    fn climb(&self, req: &PlanRequest, geometry: &Geometry, out: &mut PlanOutcome) {
        let s = &self.settings;
        // A grid search, no solve: when the others at rest close the way, a
        // plan must race them to it, and no rung gets round them once they
        // are there (another start heading, a slower robot, waits); going
        // first can.
        if req.may_defer && geometry.closed_by_resting(s) {
            let why = "the higher-priority robots at rest close every way to the goal: \
                       the ladder is left for a swap of priorities";
            out.notes.push(why.to_owned());
            out.failure = Some(why.to_owned());
            out.deferred = true;
            return;
        }
        let mut failures: Vec<String> = Vec::new();
        for rung in self.ladder(req) {
            // A robot standing still can turn on the spot: the later rungs
            // leave the start heading free when it may.
            let free = if s.turn_in_place && req.may_turn {
                None
            } else {
                geometry.heading
            };
            let geo = match rung {
                Rung::Now => geometry.clone(),
                Rung::TurnFirst => Geometry {
                    heading: None,
                    ..geometry.clone()
                },
                Rung::Slower { v_max } => Geometry {
                    heading: free,
                    v_max,
                    ..geometry.clone()
                },
                Rung::Wait { delay } => match geometry.delayed(delay, s) {
                    Ok(g) => Geometry { heading: free, ..g },
                    Err(why) => {
                        failures.push(format!("{rung}: {why}"));
                        continue;
                    }
                },
            };
            // The first two rungs take every guess and then the baseline; the
            // others the method from the routes (the baseline's solves are the
            // slow ones when a plan is hard to find).
            let (guesses, first) = match rung {
                Rung::Now | Rung::TurnFirst => (s.max_tries, true),
                _ => (s.paths.max(1).min(s.max_tries), false),
            };
            self.search(req, &geo, out, rung, guesses, first);
            if out.plan.is_some() {
                out.rung = Some(rung);
                out.delay = match rung {
                    Rung::Wait { delay } => delay,
                    _ => 0.0,
                };
                out.failure = None;
                return;
            }
            if let Some(f) = out.failure.take() {
                failures.push(format!("{rung}: {f}"));
            }
        }
        out.failure = Some(failures.join("; "));
    }

    /// Solves from up to `max_guesses` guesses, and if `first` (a first
    /// rung) from the warm start before them and with the baseline from the
    /// first two after them.
    fn search(
        &self,
        req: &PlanRequest,
        geo: &Geometry,
        out: &mut PlanOutcome,
        rung: Rung,
        max_guesses: usize,
        first: bool,
    ) {
        let s = &self.settings;
        let none = Growth {
            statics: vec![0.0; geo.statics.len()],
            moving: vec![0.0; geo.moving.len()],
            walls: [0.0; 4],
            cuts: Vec::new(),
        };
        let problem = match geo.problem(&none) {
            Ok(p) => p,
            Err(e) => {
                out.failure = Some(e);
                return;
            }
        };
        let mut guesses: Vec<(String, Guess)> = Vec::new();
        if let Some(w) = req.warm.as_ref().filter(|_| first) {
            guesses.push(("warm start".into(), Guess::Trajectory(w.clone())));
        }
        // Shortest paths around the keep-outs (a little enlarged, so that the
        // guess keeps clear of them), then the library's detours.
        let discs: Vec<KeepOut> = geo
            .statics
            .iter()
            .map(|d| KeepOut {
                center: d.center,
                radius: (1.15 * d.target + 2.0).min(d.cap),
            })
            .collect();
        for (k, w) in grid_guesses(req.arena, geo.start, geo.goal, &discs, s.paths)
            .into_iter()
            .enumerate()
        {
            let g = if w.is_empty() {
                Guess::StraightLine
            } else {
                Guess::Polyline(w.into_iter().map(|p| p.to_vec()).collect())
            };
            guesses.push((format!("path {}", k + 1), g));
        }
        for (k, g) in detour_guesses(&problem, s.detours).into_iter().enumerate() {
            let label = match g {
                Guess::StraightLine => "straight line".to_owned(),
                _ => format!("detour {}", k + 1),
            };
            guesses.push((label, g));
        }
        if !guesses.iter().any(|g| g.1 == Guess::StraightLine) {
            guesses.push(("straight line".into(), Guess::StraightLine));
        }
        // The same guess twice is one try.
        let mut seen: Vec<Guess> = Vec::new();
        guesses.retain(|(_, g)| {
            let new = !seen.contains(g);
            seen.push(g.clone());
            new
        });
        let method = (self.method)(&problem);
        let before = out.tries.len();
        // What is left of the rung's budget.
        let left = |out: &PlanOutcome| {
            let spent: usize = out.tries[before..].iter().map(|t| t.iterations).sum();
            s.budget.saturating_sub(spent)
        };
        for (label, guess) in guesses.iter().take(max_guesses) {
            let room = left(out);
            if room == 0 {
                break;
            }
            if let Some(plan) = self.attempt(
                &method,
                &self.options,
                geo,
                s.nodes,
                rung,
                label,
                guess,
                room,
                out,
            ) {
                out.plan = Some(plan);
                return;
            }
        }
        if s.fallback && first {
            for (label, guess) in guesses.iter().take(2) {
                let room = left(out);
                if room == 0 {
                    break;
                }
                if let Some(plan) = self.attempt(
                    &Baseline::new(),
                    &self.fallback_options,
                    geo,
                    s.baseline_nodes,
                    rung,
                    label,
                    guess,
                    room,
                    out,
                ) {
                    out.plan = Some(plan);
                    return;
                }
            }
        }
        let spent = left(out) == 0;
        let mine = &out.tries[before..];
        let tries = mine.iter().filter(|t| t.round == 0).count();
        let last = mine
            .iter()
            .rev()
            .find_map(|t| t.rejected.clone())
            .unwrap_or_default();
        let mut failure = format!("no plan after {tries} tries, the last: {last}");
        if spent {
            let ended = format!(
                "the budget of {} SQP iterations ended the rung after {tries} tries",
                s.budget
            );
            out.notes.push(format!("{rung}: {ended}"));
            failure = format!("{ended}, the last: {last}");
        }
        out.failure = Some(failure);
    }

    /// One try: a solve from `guess`, then up to `refinements` solves warm
    /// started from the last one, each with the keep-outs that were cut between
    /// nodes enlarged by the depth of the cut (the constraints hold at the nodes
    /// only); in all at most `budget` SQP iterations.
    #[allow(clippy::too_many_arguments)]
    fn attempt<T: Transcription<Unicycle>>(
        &self,
        method: &T,
        options: &SolveOptions,
        geo: &Geometry,
        nodes: usize,
        rung: Rung,
        label: &str,
        guess: &Guess,
        budget: usize,
        out: &mut PlanOutcome,
    ) -> Option<Solution> {
        let limit = options.sqp.max_iter;
        let mut options = options.clone();
        let mut left = budget;
        let mut grow = Growth {
            statics: vec![0.0; geo.statics.len()],
            moving: vec![0.0; geo.moving.len()],
            walls: [0.0; 4],
            cuts: Vec::new(),
        };
        let mut guess = guess.clone();
        let mut last_cuts: Vec<f64> = Vec::new();
        for round in 0..=self.settings.refinements {
            if left == 0 {
                return None;
            }
            options.sqp.max_iter = limit.min(left);
            let problem = match geo.problem(&grow) {
                Ok(p) => p,
                Err(e) => {
                    out.notes.push(e);
                    return None;
                }
            };
            let t = Instant::now();
            let result = solve(method, &problem, nodes, &guess, &options);
            let time = t.elapsed().as_secs_f64();
            if let Ok(sol) = &result {
                left = left.saturating_sub(sol.stats.iterations);
            }
            let (verdict, sol) = match result {
                Ok(sol) => (self.judge(geo, &problem, &sol, &mut grow), Some(sol)),
                // A guess that does not fit (e.g. a degenerate warm start).
                Err(e) => (Verdict::Reject(e.to_string()), None),
            };
            out.tries.push(Try {
                rung,
                method: method.name().to_owned(),
                guess: label.to_owned(),
                round,
                nodes,
                status: sol
                    .as_ref()
                    .map_or_else(|| "error".to_owned(), |s| format!("{:?}", s.status)),
                tf: sol.as_ref().map_or(f64::NAN, |s| s.tf),
                iterations: sol.as_ref().map_or(0, |s| s.stats.iterations),
                time,
                accepted: verdict == Verdict::Accept,
                rejected: match &verdict {
                    Verdict::Accept => None,
                    Verdict::Refine(w) | Verdict::Reject(w) => Some(w.clone()),
                },
            });
            match (verdict, sol) {
                (Verdict::Accept, sol) => return sol,
                // Refine while every cut that was there before shrinks by a
                // fifth or more each round.
                (Verdict::Refine(_), Some(sol))
                    if last_cuts.is_empty()
                        || grow
                            .cuts
                            .iter()
                            .zip(&last_cuts)
                            .all(|(&now, &before)| before == 0.0 || now < 0.8 * before) =>
                {
                    last_cuts = grow.cuts.clone();
                    guess = Guess::Solution(Box::new(sol));
                }
                _ => return None,
            }
        }
        None
    }

    /// Whether a solve gives a plan the robots can follow; for a plan that
    /// cuts into keep-outs (or leaves the arena) between nodes, the
    /// enlargements that would push it out (added to `grow`).
    fn judge(
        &self,
        geo: &Geometry,
        problem: &Problem<Unicycle>,
        sol: &Solution,
        grow: &mut Growth,
    ) -> Verdict {
        let s = &self.settings;
        // The cuts between nodes are judged below against the keep-outs the
        // plan must respect, not the dense check's default tolerance.
        if !sol.converged_at_nodes() {
            return Verdict::Reject(format!("not converged: {:?}", sol.status));
        }
        if sol.check.max_node_penetration() > 1e-6 {
            let at = sol
                .check
                .nodes
                .as_ref()
                .and_then(|c| c.worst)
                .map(|w| {
                    format!(
                        " ({} by {:.2} cm at t = {:.2} s, {})",
                        geo.statics
                            .get(w.obstacle)
                            .map_or("a keep-out", |d| d.label.as_str()),
                        w.depth,
                        w.time,
                        at_point(w.point)
                    )
                })
                .unwrap_or_default();
            return Verdict::Reject(format!("inside a keep-out at a node{at}"));
        }
        let mut cut: Vec<String> = Vec::new();
        let (ns, nm) = (geo.statics.len(), geo.moving.len());
        grow.cuts = vec![0.0; ns + nm + 4];
        // Clearance from the keep-out the plan must respect, not the enlarged
        // one it was solved with.
        if let Some(dense) = &sol.check.dense {
            for (j, oc) in dense.obstacles.iter().enumerate() {
                let planned = problem.obstacles().as_slice()[j].buffer();
                let target = geo.statics[j].target;
                let depth = -(oc.clearance + planned - target);
                if depth > 0.5 * geo.statics[j].slack {
                    grow.statics[j] += depth + 0.5 * geo.statics[j].slack;
                    grow.cuts[j] = depth;
                    cut.push(format!(
                        "{} by {depth:.1} cm at t = {:.2} s, {}",
                        geo.statics[j].label,
                        oc.time,
                        at_point(oc.point)
                    ));
                }
            }
        }
        for (j, mc) in sol.check.moving_dense.iter().enumerate() {
            let planned = problem.moving_obstacles()[j].radius();
            let target = geo.moving[j].1;
            let depth = -(mc.clearance + planned - target);
            if depth > 0.5 * s.separation_margin {
                grow.moving[j] += depth + 0.5 * s.separation_margin;
                grow.cuts[ns + j] = depth;
                cut.push(format!(
                    "robot plan {} by {depth:.1} cm at t = {:.2} s, {}",
                    j + 1,
                    mc.time,
                    at_point(mc.point)
                ));
            }
        }
        for b in &sol.check.bounds {
            // The arena's walls, like the keep-outs, hold at the nodes only.
            if b.kind == VariableKind::State && b.index < 2 && b.amount > 0.5 {
                let bound = problem.state_bounds()[b.index];
                let wall = 2 * b.index + usize::from(b.value > bound.upper);
                grow.walls[wall] += b.amount + 1.0;
                grow.cuts[ns + nm + wall] = b.amount;
                cut.push(format!(
                    "the arena's edge by {:.1} cm at t = {:.2} s",
                    b.amount, b.time
                ));
            }
        }
        if !cut.is_empty() {
            return Verdict::Refine(format!("cuts between nodes: {}", cut.join(", ")));
        }
        for b in &sol.check.bounds {
            // Between nodes the interpolant may exceed a bound a little; the
            // wheels have headroom above V_max for that.
            let limit = match (b.kind, b.index) {
                (VariableKind::Control, 0) => 0.1 * s.v_max,
                (VariableKind::Control, 1) => 0.25 * s.omega_max,
                (VariableKind::State, i) if i < 2 => 0.5,
                _ => f64::INFINITY,
            };
            if b.amount > limit {
                return Verdict::Reject(format!(
                    "{} exceeds its bound by {:.3} between nodes at t = {:.2} s",
                    b.name, b.amount, b.time
                ));
            }
        }
        Verdict::Accept
    }
}

fn at_point(p: [f64; 2]) -> String {
    format!("({:.1}, {:.1})", p[0], p[1])
}

/// How much a try's refinements have enlarged the keep-outs (cm).
#[derive(Debug, Clone)]
struct Growth {
    statics: Vec<f64>,
    moving: Vec<f64>,
    /// The arena's walls pulled in: left, right, bottom, top.
    walls: [f64; 4],
    /// Each constraint's cut in the last judged solve: statics, moving, walls.
    cuts: Vec<f64>,
}

/// A keep-out disc around a fixed point.
#[derive(Debug, Clone)]
struct StaticDisc {
    center: [f64; 2],
    /// The radius the plan must keep (buffer + margin, or less where the
    /// robot already stands inside it).
    target: f64,
    /// How far the plan may dip into `target` between nodes, doubled.
    slack: f64,
    /// Largest radius that keeps the start and goal outside.
    cap: f64,
    /// The radius that must never be entered (the buffer, or `d_r`).
    hard: f64,
    label: String,
}

/// The discs of a request, before enlargement.
#[derive(Debug, Clone)]
struct Geometry {
    start: [f64; 2],
    /// The start heading (`None`: free, the robot turns on the spot first).
    heading: Option<f64>,
    goal: [f64; 2],
    arena: Arena,
    statics: Vec<StaticDisc>,
    /// Moving discs with their target radius and cap.
    moving: Vec<(MovingDisc, f64, f64)>,
    v_max: f64,
    omega_max: f64,
}

impl Geometry {
    fn new(
        req: &PlanRequest,
        s: &PlannerSettings,
        notes: &mut Vec<String>,
    ) -> Result<Self, String> {
        let a = req.arena;
        let clamp = |p: [f64; 2]| [p[0].clamp(0.0, a.width), p[1].clamp(0.0, a.height)];
        let start = clamp(req.start.position());
        let goal = clamp(req.goal);
        let mut statics = Vec::new();
        let discs = req
            .obstacles
            .iter()
            .map(|k| {
                (
                    k.center,
                    k.radius,
                    s.margin,
                    format!("obstacle at {}", at_point(k.center)),
                )
            })
            .chain(req.parked.iter().map(|c| {
                (
                    *c,
                    s.separation,
                    s.separation_margin,
                    format!("stopped robot at {}", at_point(*c)),
                )
            }));
        for (center, hard, margin, label) in discs {
            // Start and goal must lie outside; a robot already inside may leave.
            let ds = distance(start, center) - 0.5;
            let dg = distance(goal, center) - 0.5;
            if dg + 0.5 < hard {
                return Err(format!("goal within {hard} cm of {label}"));
            }
            let cap = ds.min(dg).max(0.0);
            let target = (hard + margin).min(cap);
            if target < hard + margin {
                notes.push(format!(
                    "{label}: keep-out {target:.1} cm (the robot is near it)"
                ));
            }
            statics.push(StaticDisc {
                center,
                target,
                slack: margin,
                cap,
                hard,
                label,
            });
        }
        let mut moving = Vec::new();
        for (i, d) in req.moving.iter().enumerate() {
            let d0 = distance(start, d.center(0.0)) - 0.5;
            let end = d.center(f64::INFINITY);
            let dg = distance(goal, end) - 0.5;
            if dg + 0.5 < s.separation {
                return Err(format!(
                    "goal within {} cm of robot plan {}'s goal",
                    s.separation,
                    i + 1
                ));
            }
            let cap = d0.min(dg).max(0.0);
            let target = d.radius().min(cap);
            if target < d.radius() {
                notes.push(format!(
                    "robot plan {}: separation {target:.1} cm (the robots are close)",
                    i + 1
                ));
            }
            moving.push((d.clone(), target, cap));
        }
        Ok(Self {
            start,
            heading: Some(req.start.theta),
            goal,
            arena: a,
            statics,
            moving,
            v_max: s.v_max,
            omega_max: s.omega_max,
        })
    }

    /// The same request for a plan that starts `delay` seconds into the
    /// section: the higher-priority plans shifted back by `delay`, after
    /// checking that the robot may stand at its start until then.
    fn delayed(&self, delay: f64, s: &PlannerSettings) -> Result<Self, String> {
        let keep = s.separation + 0.5 * s.separation_margin;
        let mut moving = Vec::with_capacity(self.moving.len());
        for (i, (d, _, _)) in self.moving.iter().enumerate() {
            let samples = 60;
            let closest = (0..=samples)
                .map(|k| delay * f64::from(k) / f64::from(samples))
                .map(|t| distance(self.start, d.center(t)))
                .fold(f64::INFINITY, f64::min);
            if closest < keep {
                return Err(format!(
                    "robot plan {} passes {closest:.1} cm from the start during the wait",
                    i + 1
                ));
            }
            let shifted = shift_disc(d, -delay)?;
            let d0 = distance(self.start, shifted.center(0.0)) - 0.5;
            let dg = distance(self.goal, d.center(f64::INFINITY)) - 0.5;
            let cap = d0.min(dg).max(0.0);
            moving.push((shifted, d.radius().min(cap), cap));
        }
        Ok(Self {
            moving,
            ..self.clone()
        })
    }

    /// Whether any path at all leads from the start to the goal outside the
    /// hard radii (each shrunk by a grid cell, so that the grid cannot close a
    /// gap that is there): a walled-in goal needs no solve to be given up.
    fn reachable(&self, arena: Arena) -> bool {
        let grid = crate::guess::GridPlanner::new(arena, 2.5);
        let discs: Vec<KeepOut> = self
            .statics
            .iter()
            .map(|d| KeepOut {
                center: d.center,
                radius: (d.hard - 2.5).max(0.0).min(d.cap),
            })
            .collect();
        grid.shortest(self.start, self.goal, &discs).is_some()
    }

    /// Whether the higher-priority robots, once at rest where their plans end,
    /// close every way to the goal: then no wait gets this robot through,
    /// only going before them. Each disc is as large as a plan must keep
    /// clear of it, its planning margin but the half a plan may dip into
    /// between nodes.
    fn closed_by_resting(&self, s: &PlannerSettings) -> bool {
        if self.moving.is_empty() {
            return false;
        }
        let statics = self.statics.iter().map(|d| KeepOut {
            center: d.center,
            radius: d.target - 0.5 * d.slack,
        });
        let resting = self.moving.iter().map(|(d, _, _)| {
            let center = d.center(f64::INFINITY);
            let cap = (distance(self.start, center) - 0.5)
                .min(distance(self.goal, center) - 0.5)
                .max(0.0);
            KeepOut {
                center,
                radius: (s.separation + 0.5 * s.separation_margin).min(cap),
            }
        });
        let discs: Vec<KeepOut> = statics.chain(resting).collect();
        let grid = crate::guess::GridPlanner::new(self.arena, 2.5);
        grid.shortest(self.start, self.goal, &discs).is_none()
    }

    /// The problem with each disc enlarged by `grow` (capped so that the start
    /// and the goal stay outside).
    fn problem(&self, grow: &Growth) -> Result<Problem<Unicycle>, String> {
        let obstacles = self
            .statics
            .iter()
            .zip(&grow.statics)
            .map(|(d, g)| {
                // The keep-out is carried as the buffer of a point obstacle, so
                // that the dense check reports it back.
                Obstacle::circle(d.center, 0.0, (d.target + g).min(d.cap))
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let moving = self
            .moving
            .iter()
            .zip(&grow.moving)
            .map(|((d, target, cap), g)| {
                MovingDisc::with_velocities(
                    d.times().to_vec(),
                    d.points().to_vec(),
                    d.velocities().to_vec(),
                    (target + g).min(*cap),
                )
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?;
        let obstacles = Obstacles::new(obstacles, 0.0).map_err(|e| e.to_string())?;
        let length = distance(self.start, self.goal);
        let guess = 1.3 * length / self.v_max + 1.0;
        let bounds =
            Unicycle::control_bounds(self.v_max, self.omega_max).map_err(|e| e.to_string())?;
        let a = self.arena;
        // Walls pulled in, never past the start or the goal.
        let (lo_x, hi_x) = (
            self.start[0].min(self.goal[0]),
            self.start[0].max(self.goal[0]),
        );
        let (lo_y, hi_y) = (
            self.start[1].min(self.goal[1]),
            self.start[1].max(self.goal[1]),
        );
        let w = &grow.walls;
        let x = Bound {
            lower: w[0].min(lo_x),
            upper: (a.width - w[1]).max(hi_x),
        };
        let y = Bound {
            lower: w[2].min(lo_y),
            upper: (a.height - w[3]).max(hi_y),
        };
        let mut b = Problem::builder(Unicycle::default());
        if let Some(h) = self.heading {
            b = b.initial_heading(h);
        }
        b.final_time(FinalTime::Free {
            guess,
            lower: 0.0,
            upper: f64::INFINITY,
        })
        .initial_position(self.start.to_vec())
        .final_position(self.goal.to_vec())
        .control_bounds(bounds.to_vec())
        .state_bound(0, x)
        .state_bound(1, y)
        .obstacles(obstacles)
        .moving_obstacles(moving)
        .build()
        .map_err(|e| e.to_string())
    }
}

#[derive(Debug, Clone, PartialEq, Eq)]
enum Verdict {
    Accept,
    /// Converged and feasible at the nodes, but not between them.
    Refine(String),
    Reject(String),
}

/// Position, velocity and acceleration of a plan's interpolant at `t`
/// (clamped to the plan's interval).
#[derive(Debug, Clone)]
pub struct PlanCurve {
    interp: Piecewise,
    xs: Vec<f64>,
    ys: Vec<f64>,
    t0: f64,
    tf: f64,
}

impl PlanCurve {
    /// The curve of a plan (`None` for a plan without finite node times).
    pub fn new(sol: &Solution) -> Option<Self> {
        let interp = sol.interpolator().ok()?;
        let (xs, ys) = sol.positions.iter().map(|p| (p[0], p[1])).unzip();
        Some(Self {
            interp,
            xs,
            ys,
            t0: sol.t0,
            tf: sol.tf,
        })
    }

    /// The interpolant through `points` at the distinct, increasing `times`
    /// (`None` for fewer than two or for times out of order).
    pub fn from_nodes(times: &[f64], points: &[[f64; 2]]) -> Option<Self> {
        if times.len() < 2 || times.len() != points.len() {
            return None;
        }
        let interp = Piecewise::new(times, &[]).ok()?;
        Some(Self {
            interp,
            xs: points.iter().map(|p| p[0]).collect(),
            ys: points.iter().map(|p| p[1]).collect(),
            t0: times[0],
            tf: times[times.len() - 1],
        })
    }

    /// Start and end time.
    pub fn span(&self) -> (f64, f64) {
        (self.t0, self.tf)
    }

    /// `(r, ṙ, r̈)` at `t` in `[t0, tf]` (clamped).
    pub fn eval(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let t = t.clamp(self.t0, self.tf);
        let x = self
            .interp
            .eval_with_derivatives(&self.xs, t)
            .unwrap_or((f64::NAN, 0.0, 0.0));
        let y = self
            .interp
            .eval_with_derivatives(&self.ys, t)
            .unwrap_or((f64::NAN, 0.0, 0.0));
        ([x.0, y.0], [x.1, y.1], [x.2, y.2])
    }
}

/// A higher-priority plan as a disc of `radius` for the robots below it: the
/// interpolant sampled at `per_node` points per node with its own velocities
/// (a C¹ Hermite curve through them), holding the goal afterwards.
///
/// # Errors
///
/// A message if the plan has no finite trajectory.
pub fn plan_disc(sol: &Solution, radius: f64, per_node: usize) -> Result<MovingDisc, String> {
    let c = PlanCurve::new(sol).ok_or("plan without a trajectory")?;
    let (t0, tf) = c.span();
    let n = (per_node * sol.nodes()).max(2);
    let times: Vec<f64> = (0..n)
        .map(|k| t0 + (tf - t0) * k as f64 / (n - 1) as f64)
        .collect();
    let (points, velocities): (Vec<_>, Vec<_>) = times
        .iter()
        .map(|&t| {
            let (r, v, _) = c.eval(t);
            (r, v)
        })
        .unzip();
    MovingDisc::with_velocities(times, points, velocities, radius).map_err(|e| e.to_string())
}

/// The same disc `by` seconds later: its center at `t + by` is `disc`'s at `t`.
///
/// # Errors
///
/// A message if the shifted samples are not valid (a non-finite shift).
pub fn shift_disc(disc: &MovingDisc, by: f64) -> Result<MovingDisc, String> {
    MovingDisc::with_velocities(
        disc.times().iter().map(|t| t + by).collect(),
        disc.points().to_vec(),
        disc.velocities().to_vec(),
        disc.radius(),
    )
    .map_err(|e| e.to_string())
}

/// The part of `sol` after time `from`, shifted to start at 0, as a warm-start
/// guess (`None` if less than half a second is left). States and controls come
/// from the interpolant's derivatives (`θ = atan2(ẏ, ẋ)`, `v = ‖ṙ‖`).
pub fn remainder(sol: &Solution, from: f64) -> Option<Trajectory> {
    let c = PlanCurve::new(sol)?;
    let (_, tf) = c.span();
    if tf - from < 0.5 {
        return None;
    }
    let n = 2 * sol.nodes();
    let mut tr = Trajectory {
        times: Vec::with_capacity(n),
        states: Vec::with_capacity(n),
        controls: Vec::with_capacity(n),
    };
    for k in 0..n {
        let t = from + (tf - from) * k as f64 / (n - 1) as f64;
        let (r, v, a) = c.eval(t);
        let s2 = v[0] * v[0] + v[1] * v[1];
        let (theta, w) = if s2 > 0.0 {
            (v[1].atan2(v[0]), (a[1] * v[0] - a[0] * v[1]) / s2)
        } else {
            (0.0, 0.0)
        };
        tr.times.push(t - from);
        tr.states.push(vec![r[0], r[1], theta]);
        tr.controls.push(vec![s2.sqrt(), w]);
    }
    tr.states
        .iter()
        .all(|x| x.iter().all(|v| v.is_finite()))
        .then_some(tr)
}

/// CPU time of the calling thread (s), where the platform has it.
#[cfg(unix)]
pub fn thread_cpu_time() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `clock_gettime` writes one `timespec` through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64)
}

/// CPU time of the calling thread (s), where the platform has it.
#[cfg(not(unix))]
pub fn thread_cpu_time() -> Option<f64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_cpu_time_counts_work_not_sleep() {
        let Some(a) = thread_cpu_time() else { return };
        std::thread::sleep(std::time::Duration::from_millis(50));
        let b = thread_cpu_time().unwrap();
        // Spinning advances it, never faster than the wall clock (one thread).
        let t = Instant::now();
        let mut c = b;
        while c - b < 0.05 && t.elapsed().as_secs() < 10 {
            std::hint::black_box(&mut c);
            c = thread_cpu_time().unwrap();
        }
        assert!(b - a < 0.02, "sleeping took {} s of CPU", b - a);
        assert!(c - b >= 0.05, "no CPU time in {:?}", t.elapsed());
        assert!(t.elapsed().as_secs_f64() >= c - b - 1e-3);
    }

    fn head_on(
        moving: Vec<MovingDisc>,
        start: [f64; 2],
        heading: f64,
        goal: [f64; 2],
    ) -> PlanRequest {
        PlanRequest {
            start: Pose::new(start[0], start[1], heading),
            goal,
            obstacles: vec![],
            moving,
            parked: vec![],
            warm: None,
            arena: Arena::default(),
            may_turn: true,
            may_defer: false,
        }
    }

    /// Two robots exchanging places on one line: the lower-priority robot's
    /// plan keeps `d_r` (and half its margin) from the other's plan at every
    /// common time, measured by sampling both plans, and without the other's
    /// plan it would drive straight through it.
    #[test]
    fn the_second_robot_keeps_clear_of_the_first_ones_plan() {
        let s = PlannerSettings::default();
        let planner = Planner::vmc(s.clone());
        let first = planner.plan(&head_on(vec![], [30.0, 100.0], 0.0, [250.0, 100.0]));
        let p1 = first.plan.expect("a straight plan");
        let disc = plan_disc(
            &p1,
            s.separation + s.separation_margin,
            s.disc_samples_per_node,
        )
        .unwrap();
        let alone = planner.plan(&head_on(
            vec![],
            [250.0, 104.0],
            std::f64::consts::PI,
            [30.0, 104.0],
        ));
        let second = planner.plan(&head_on(
            vec![disc],
            [250.0, 104.0],
            std::f64::consts::PI,
            [30.0, 104.0],
        ));
        let p2 = second
            .plan
            .unwrap_or_else(|| panic!("{:?} {:?}", second.failure, second.tries));
        let (c1, c2, c0) = (
            PlanCurve::new(&p1).unwrap(),
            PlanCurve::new(&p2).unwrap(),
            PlanCurve::new(alone.plan.as_ref().unwrap()).unwrap(),
        );
        let gap = |c: &PlanCurve| {
            (0..=2000)
                .map(|k| 20.0 * f64::from(k) / 2000.0)
                .map(|t| distance(c1.eval(t).0, c.eval(t).0))
                .fold(f64::INFINITY, f64::min)
        };
        assert!(
            gap(&c0) < 10.0,
            "alone it meets the other robot: {}",
            gap(&c0)
        );
        let min = s.separation + 0.5 * s.separation_margin;
        assert!(gap(&c2) >= min - 1e-6, "{} < {min}", gap(&c2));
        assert!(p2.tf > alone.plan.unwrap().tf);
    }

    /// A request among the keep-outs of `centers`, which may defer.
    fn among(
        s: &PlannerSettings,
        centers: &[[f64; 2]],
        start: [f64; 2],
        heading: f64,
        goal: [f64; 2],
        moving: Vec<MovingDisc>,
    ) -> PlanRequest {
        PlanRequest {
            start: Pose::new(start[0], start[1], heading),
            goal,
            obstacles: centers
                .iter()
                .map(|&c| s.keep_out(c, s.obstacle_radius))
                .collect(),
            moving,
            parked: vec![],
            warm: None,
            arena: Arena::default(),
            may_turn: true,
            may_defer: true,
        }
    }

    /// A wall across the arena at x = 140 with one gap a robot's width wide
    /// at y = 105, and two robots that must pass it in opposite directions
    /// at about the same time: the first one's plan and the second one's
    /// request.
    fn shared_gap(planner: &Planner<Bvmc>) -> (Vec<[f64; 2]>, Solution, PlanRequest) {
        let s = planner.settings();
        let wall: Vec<[f64; 2]> = [15.0, 45.0, 75.0, 135.0, 165.0, 195.0]
            .iter()
            .map(|&y| [140.0, y])
            .collect();
        let first = planner.plan(&among(s, &wall, [40.0, 105.0], 0.0, [240.0, 105.0], vec![]));
        let p1 = first.plan.expect("through the gap");
        let disc = plan_disc(
            &p1,
            s.separation + s.separation_margin,
            s.disc_samples_per_node,
        )
        .unwrap();
        let second = among(
            s,
            &wall,
            [235.0, 110.0],
            std::f64::consts::PI,
            [40.0, 140.0],
            vec![disc],
        );
        (wall, p1, second)
    }

    /// The shared gap: the second robot finds a plan (slower, or after a
    /// wait) that keeps `d_r` and half its margin from the first one's plan
    /// at every time. The first one at rest leaves the gap open, so the
    /// planner does not leave the ladder for a swap.
    #[test]
    fn the_ladder_gets_the_second_robot_through_a_shared_gap() {
        let s = PlannerSettings::default();
        let planner = Planner::bvmc(s.clone());
        let (wall, p1, request) = shared_gap(&planner);
        let second = planner.plan(&request);
        assert!(!second.deferred);
        let p2 = second
            .plan
            .unwrap_or_else(|| panic!("{:?}\n{:#?}", second.failure, second.tries));
        assert!(second.tries.iter().any(|t| t.rejected.is_some()));
        let (c1, c2) = (PlanCurve::new(&p1).unwrap(), PlanCurve::new(&p2).unwrap());
        let end = p1.tf.max(second.delay + p2.tf);
        let gap = (0..=4000)
            .map(|k| end * f64::from(k) / 4000.0)
            .map(|t| distance(c1.eval(t).0, c2.eval(t - second.delay).0))
            .fold(f64::INFINITY, f64::min);
        let min = s.separation + 0.5 * s.separation_margin;
        assert!(gap >= min - 1e-6, "{gap} < {min} ({:?})", second.rung);
        // the keep-outs hold too, between the nodes
        for &k in &wall {
            let closest = (0..=2000)
                .map(|i| p2.tf * f64::from(i) / 2000.0)
                .map(|t| distance(c2.eval(t).0, k))
                .fold(f64::INFINITY, f64::min);
            assert!(closest >= s.buffer + 0.5 * s.margin - 1e-6, "{closest}");
        }
    }

    /// The budget ends the rungs that find nothing, not the one that gives
    /// the plan: in the shared gap the second robot gets the plan it gets
    /// without a budget (the same rung, guess and t_f), no solve starts in a
    /// rung that has spent the budget, the notes name the rungs it ended,
    /// and the plan costs fewer SQP iterations.
    #[test]
    fn the_budget_ends_the_rungs_that_find_nothing() {
        let s = PlannerSettings::default();
        let planner = Planner::bvmc(s.clone());
        let (_, _, request) = shared_gap(&planner);
        let budgeted = planner.plan(&request);
        let unbounded = Planner::bvmc(PlannerSettings {
            budget: usize::MAX,
            ..s.clone()
        })
        .plan(&request);
        let accepted = |o: &PlanOutcome| {
            let t = o.tries.iter().find(|t| t.accepted).expect("a plan");
            (t.rung, t.guess.clone(), t.tf)
        };
        assert_eq!(accepted(&budgeted), accepted(&unbounded));
        let work = |o: &PlanOutcome, rung: Option<Rung>| -> usize {
            o.tries
                .iter()
                .filter(|t| rung.is_none_or(|r| t.rung == r))
                .map(|t| t.iterations)
                .sum()
        };
        assert!(work(&budgeted, None) < work(&unbounded, None));
        let mut ended = 0;
        for rung in planner.ladder(&request) {
            // No solve starts once the rung has spent the budget.
            let solves: Vec<usize> = budgeted
                .tries
                .iter()
                .filter(|t| t.rung == rung)
                .map(|t| t.iterations)
                .collect();
            if let Some((_, started)) = solves.split_last() {
                let before: usize = started.iter().sum();
                assert!(
                    before < s.budget,
                    "{rung}: a solve after {before} iterations"
                );
            }
            if work(&unbounded, Some(rung)) > s.budget {
                ended += 1;
                let note = format!("{rung}: the budget of {} SQP iterations", s.budget);
                assert!(
                    budgeted.notes.iter().any(|n| n.starts_with(&note)),
                    "{:?}",
                    budgeted.notes
                );
            }
        }
        assert!(ended > 0, "no rung spent the budget");
    }

    /// A blind corridor whose only exit is where the higher-priority robot's
    /// plan ends: at rest there it closes every way out (alone, the robot
    /// gets out), so the planner leaves the ladder for a swap of priorities
    /// without a solve when it may, and climbs it when it may not.
    #[test]
    fn a_robot_walled_in_by_the_others_rest_leaves_the_ladder_for_a_swap() {
        let s = PlannerSettings::default();
        let planner = Planner::bvmc(s.clone());
        let corridor: Vec<[f64; 2]> = [15.0, 45.0, 75.0, 105.0]
            .iter()
            .flat_map(|&x| [[x, 75.0], [x, 135.0]])
            .collect();
        let first = planner.plan(&among(
            &s,
            &corridor,
            [240.0, 105.0],
            std::f64::consts::PI,
            [85.0, 105.0],
            vec![],
        ));
        assert!(!first.deferred);
        let p1 = first.plan.expect("into the corridor");
        let disc = plan_disc(
            &p1,
            s.separation + s.separation_margin,
            s.disc_samples_per_node,
        )
        .unwrap();
        let out = |moving| among(&s, &corridor, [25.0, 105.0], 0.0, [240.0, 175.0], moving);
        assert!(
            planner.plan(&out(vec![])).plan.is_some(),
            "alone it gets out"
        );
        let blocked = planner.plan(&out(vec![disc.clone()]));
        assert!(
            blocked.plan.is_none() && blocked.deferred,
            "{:?}",
            blocked.failure
        );
        assert!(blocked.tries.is_empty());
        assert!(blocked.failure.unwrap().contains("swap of priorities"));
        let climbed = planner.plan(&PlanRequest {
            may_defer: false,
            ..out(vec![disc])
        });
        assert!(!climbed.deferred);
        assert!(climbed.tries.iter().any(|t| t.rung != Rung::Now));
    }

    #[test]
    fn the_ladder_leaves_out_what_does_not_apply() {
        let planner = Planner::bvmc(PlannerSettings::default());
        let mut req = head_on(vec![], [30.0, 100.0], 0.0, [250.0, 100.0]);
        assert_eq!(
            planner.ladder(&req),
            [
                Rung::Now,
                Rung::TurnFirst,
                Rung::Slower { v_max: 0.7 * 22.4 }
            ]
        );
        req.may_turn = false;
        let disc = MovingDisc::new(vec![0.0], vec![[150.0, 150.0]], 27.6).unwrap();
        req.moving = vec![disc];
        let rungs = planner.ladder(&req);
        assert_eq!(rungs[0], Rung::Now);
        assert!(!rungs.contains(&Rung::TurnFirst));
        assert_eq!(rungs.last(), Some(&Rung::Wait { delay: 8.0 }));
    }

    #[test]
    fn the_reference_point_is_beside_the_line() {
        let p = Problem::builder(Unicycle::default())
            .initial_position(vec![0.0, 0.0])
            .final_position(vec![100.0, 0.0])
            .build()
            .unwrap();
        // ten path lengths to the right (−y) of the midpoint
        assert_eq!(side_reference(&p), [50.0, -1000.0]);
    }
}
