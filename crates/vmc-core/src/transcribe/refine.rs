//! hp mesh refinement until the path is clear between the nodes.
//!
//! The constraints of every transcription hold at its nodes only; between them
//! the interpolant may cut into an obstacle, overshoot a bound, or leave the
//! dynamics. After a solve, each mesh interval is assessed on its own
//! interpolant:
//!
//! - the **geometry**: obstacle and moving-disc penetration relative to the
//!   obstacle's depth, and bound overshoot relative to the bound's range, on
//!   dense samples of the interval;
//! - the **dynamics residual**: at the midpoint of every pair of consecutive
//!   nodes, `|ẋ(t) − f(x(t), u(t), t)|` times the gap between the two nodes,
//!   relative to `1 + max |x|` over the nodes (an estimate of the state error
//!   the interpolant makes over the gap).
//!
//! An interval that violates the geometry is split at its worst point, so
//! that a node lands where the path cut; one whose residual alone is too
//! large has its degree raised by `P = ⌈log10(e / ε)⌉` (the rule of
//! Patterson, Hager and Rao) while it stays at most [`Refine::max_degree`],
//! else it is halved. The baseline is then solved on the new mesh
//! ([`BaselineNlp::on_mesh`]), warm-started from the previous solution's
//! piecewise interpolant, until every interval is clear or a budget
//! (passes, nodes, time) is spent.
//!
//! VMC and BVMC are refined the same way through the baseline: their solution
//! is the first pass (assessed like any other), and the refined passes are
//! the full-space baseline started from their path, so the solution's
//! `method` is `baseline` and its message says so. Their own
//! parameterizations (the PCPs at the nodes, the prey's control points) are
//! not refined.
//!
//! # Reference
//!
//! M. A. Patterson, W. W. Hager, A. V. Rao, "A ph mesh refinement method for
//! optimal control", Optimal Control Applications and Methods 36 (2015).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{BaselineNlp, Guess, SolveOptions, TranscribeError, TranscribedNlp};
use crate::mesh::{Mesh, Piecewise};
use crate::model::{Bound, Model};
use crate::nlp::SqpSolver;
use crate::problem::Problem;
use crate::solution::{MeshPass, Solution};

/// Settings of mesh refinement ([`SolveOptions::refine`]).
///
/// Unknown fields are an error when deserializing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Refine {
    /// Obstacle penetration allowed between the nodes, relative to the
    /// obstacle's depth (radius, buffer and vehicle radius). Default `1e-6`.
    pub tolerance: f64,
    /// Bound overshoot allowed between the nodes, relative to the bound's
    /// range. Default `1e-3`.
    pub bound_tolerance: f64,
    /// Largest dynamics residual between the nodes (see the module docs).
    /// Default `1e-4`.
    pub residual_tolerance: f64,
    /// Refined solves at most. Default `8`.
    pub max_passes: usize,
    /// Nodes of a mesh at most (each inner boundary counted twice). Default `400`.
    pub max_nodes: usize,
    /// Wall time of the whole refinement, seconds: no pass starts after it,
    /// and each pass's SQP gets what is left as its `max_time`. Default `60`.
    pub max_time: f64,
    /// Largest degree a residual may raise an interval to; beyond it the
    /// interval is halved. Default `16`.
    pub max_degree: usize,
    /// Smallest degree of an interval created by a split. Default `4`.
    pub min_degree: usize,
    /// Dense samples per node of an interval for the geometry. Default `16`.
    pub samples_per_node: usize,
}

impl Default for Refine {
    fn default() -> Self {
        Self {
            tolerance: 1e-6,
            bound_tolerance: 1e-3,
            residual_tolerance: 1e-4,
            max_passes: 8,
            max_nodes: 400,
            max_time: 60.0,
            max_degree: 16,
            min_degree: 4,
            samples_per_node: 16,
        }
    }
}

impl Refine {
    /// Checks the settings.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming the field (`refine.tolerance`, ...).
    pub fn validate(&self) -> Result<(), TranscribeError> {
        let bad = |field: &str, reason: &str| {
            Err(TranscribeError::Unsupported {
                field: format!("refine.{field}"),
                reason: reason.into(),
            })
        };
        for (field, v) in [
            ("tolerance", self.tolerance),
            ("bound_tolerance", self.bound_tolerance),
            ("residual_tolerance", self.residual_tolerance),
        ] {
            if v.is_nan() || v <= 0.0 {
                return bad(field, "must be positive");
            }
        }
        if self.max_time.is_nan() || self.max_time < 0.0 {
            return bad("max_time", "must be non-negative");
        }
        if !(Mesh::MIN_DEGREE..=crate::collocation::Lgl::MAX_N).contains(&self.min_degree) {
            return bad("min_degree", "must be a supported LGL degree (1..=2000)");
        }
        if self.max_degree < self.min_degree || self.max_degree > crate::collocation::Lgl::MAX_N {
            return bad("max_degree", "must be at least min_degree and at most 2000");
        }
        if self.samples_per_node == 0 {
            return bad("samples_per_node", "must be at least 1");
        }
        Ok(())
    }
}

/// What one interval's assessment found.
#[derive(Debug, Clone, Copy, Default)]
struct Assessment {
    /// Worst geometric violation relative to its tolerance (`≤ 1` is clear).
    violation: f64,
    /// When the worst geometric violation happens.
    worst_time: f64,
    /// Deepest obstacle penetration, in the problem's units.
    penetration: f64,
    /// Largest scaled dynamics residual.
    residual: f64,
}

/// The scale of a bound's overshoot, as [`Solution::violation`] takes it:
/// the range, or for a one-sided bound its magnitude or the nodes' spread.
fn bound_scale(bd: &Bound, column: &[f64]) -> f64 {
    if bd.lower.is_finite() && bd.upper.is_finite() {
        return bd.upper - bd.lower;
    }
    let (lo, hi) = column
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let magnitude = if bd.lower.is_finite() {
        bd.lower
    } else {
        bd.upper
    };
    magnitude.abs().max(hi - lo).max(f64::MIN_POSITIVE)
}

/// Assesses every interval of `sol` (see the module docs).
fn assess<M: Model>(
    problem: &Problem<M>,
    sol: &Solution,
    interp: &Piecewise,
    refine: &Refine,
) -> Vec<Assessment> {
    let n_x = sol.states.first().map_or(0, Vec::len);
    let n_u = sol.controls.first().map_or(0, Vec::len);
    let col = |rows: &[Vec<f64>], i: usize| -> Vec<f64> { rows.iter().map(|r| r[i]).collect() };
    let xs: Vec<Vec<f64>> = (0..n_x).map(|i| col(&sol.states, i)).collect();
    let us: Vec<Vec<f64>> = (0..n_u).map(|i| col(&sol.controls, i)).collect();
    let x_scale: Vec<f64> = xs
        .iter()
        .map(|c| 1.0 + c.iter().fold(0.0_f64, |m, v| m.max(v.abs())))
        .collect();
    let planar = sol.positions.first().is_some_and(|p| p.len() == 2);
    let obstacles = problem.obstacles();
    let moving = problem.moving_obstacles();
    let rho = obstacles.vehicle_radius();
    let depths: Vec<f64> = obstacles.as_slice().iter().map(|o| o.depth(rho)).collect();
    let bounded: Vec<(&Bound, &[f64], f64)> = problem
        .state_bounds()
        .iter()
        .zip(&xs)
        .chain(problem.control_bounds().iter().zip(&us))
        .filter(|(bd, _)| **bd != Bound::FREE)
        .map(|(bd, c)| (bd, c.as_slice(), bound_scale(bd, c)))
        .collect();
    let model = problem.model();
    let mut f = vec![0.0; n_x];
    let mut out = Vec::with_capacity(interp.intervals());
    for i in 0..interp.intervals() {
        let r = interp.range(i);
        let piece = interp.piece(i);
        let local = |c: &[f64]| c[r.clone()].to_vec();
        let lx: Vec<Vec<f64>> = xs.iter().map(|c| local(c)).collect();
        let lu: Vec<Vec<f64>> = us.iter().map(|c| local(c)).collect();
        let lb: Vec<Vec<f64>> = bounded.iter().map(|(_, c, _)| local(c)).collect();
        let times = &sol.times[r.clone()];
        let (a, b) = (times[0], times[times.len() - 1]);
        let mut asm = Assessment {
            worst_time: 0.5 * (a + b),
            ..Default::default()
        };
        let m = refine.samples_per_node * r.len();
        for s in 0..=m {
            let t = a + (b - a) * s as f64 / m as f64;
            let mut consider = |ratio: f64| {
                if ratio > asm.violation {
                    asm.violation = ratio;
                    asm.worst_time = t;
                }
            };
            if planar && n_x >= 2 {
                let p = [
                    piece.eval(&lx[0], t).unwrap_or(f64::NAN),
                    piece.eval(&lx[1], t).unwrap_or(f64::NAN),
                ];
                for (j, depth) in depths.iter().enumerate() {
                    let pen = -obstacles.clearance(j, p);
                    if pen > 0.0 {
                        asm.penetration = asm.penetration.max(pen);
                        consider(pen / (refine.tolerance * depth));
                    }
                }
                for disc in moving {
                    let pen = -disc.clearance(p, t, rho);
                    if pen > 0.0 {
                        asm.penetration = asm.penetration.max(pen);
                        consider(pen / (refine.tolerance * (disc.radius() + rho)));
                    }
                }
            }
            for ((bd, _, scale), c) in bounded.iter().zip(&lb) {
                let v = piece.eval(c, t).unwrap_or(f64::NAN);
                let amount = (bd.lower - v).max(v - bd.upper);
                if amount > 0.0 {
                    consider(amount / (refine.bound_tolerance * scale));
                }
            }
        }
        // The dynamics between consecutive nodes.
        let mut x = vec![0.0; n_x];
        let mut dx = vec![0.0; n_x];
        let mut u = vec![0.0; n_u];
        for w in times.windows(2) {
            let t = 0.5 * (w[0] + w[1]);
            for (k, c) in lx.iter().enumerate() {
                let (v, d, _) = piece
                    .eval_with_derivatives(c, t)
                    .unwrap_or((f64::NAN, 0.0, 0.0));
                (x[k], dx[k]) = (v, d);
            }
            for (k, c) in lu.iter().enumerate() {
                u[k] = piece.eval(c, t).unwrap_or(f64::NAN);
            }
            model.dynamics(&x, &u, t, &mut f);
            for k in 0..n_x {
                let e = (dx[k] - f[k]).abs() * (w[1] - w[0]) / x_scale[k];
                // NaN (a diverged solve) counts as unbounded
                asm.residual = if e.is_nan() {
                    f64::INFINITY
                } else {
                    asm.residual.max(e)
                };
            }
        }
        out.push(asm);
    }
    out
}

/// The next mesh from the assessment of each interval of `mesh`, `None` when
/// every interval is clear.
fn next_mesh(
    mesh: &Mesh,
    assessed: &[Assessment],
    t0: f64,
    tf: f64,
    refine: &Refine,
) -> Result<Option<Mesh>, TranscribeError> {
    let mut boundaries = vec![0.0];
    let mut degrees = Vec::new();
    let mut changed = false;
    let clamp = |n: usize| n.clamp(refine.min_degree, refine.max_degree.max(refine.min_degree));
    for (i, asm) in assessed.iter().enumerate() {
        let (s_a, s_b) = (mesh.boundaries()[i], mesh.boundaries()[i + 1]);
        let n = mesh.degrees()[i];
        let geometric = asm.violation > 1.0;
        let dynamic = asm.residual > refine.residual_tolerance;
        let split_at = |s: f64| {
            // away from the ends, so that no interval becomes a sliver
            let margin = 0.1 * (s_b - s_a);
            s.clamp(s_a + margin, s_b - margin)
        };
        if geometric {
            // Halving at the worst point, each half of the old degree: a
            // narrower carve-out around the cut (one interval of the lowest
            // degree two node gaps wide) left robot Case 3 at 46 nodes with
            // 2.3e-3 of penetration and its next pass failing, where halving
            // reached 68 nodes and 4.4e-4.
            let s = (asm.worst_time - t0) / (tf - t0);
            boundaries.push(split_at(s));
            degrees.extend([clamp(n), clamp(n)]);
            changed = true;
        } else if dynamic {
            let p = (asm.residual / refine.residual_tolerance)
                .log10()
                .ceil()
                .max(1.0);
            let raised = n + if p.is_finite() { p as usize } else { n };
            if raised <= refine.max_degree {
                degrees.push(raised);
            } else {
                boundaries.push(split_at(0.5 * (s_a + s_b)));
                degrees.extend([clamp(n), clamp(n)]);
            }
            changed = true;
        } else {
            degrees.push(n);
        }
        boundaries.push(s_b);
    }
    if !changed {
        return Ok(None);
    }
    Ok(Some(Mesh::new(boundaries, degrees)?))
}

/// The mesh a solution was found on (one interval for an empty
/// [`Solution::intervals`]).
fn mesh_of(sol: &Solution) -> Result<Mesh, TranscribeError> {
    if sol.intervals.is_empty() {
        return Ok(Mesh::single(sol.nodes())?);
    }
    let span = sol.tf - sol.t0;
    let mut boundaries = vec![0.0];
    let mut at = 0;
    for (i, &c) in sol.intervals.iter().enumerate() {
        at += c;
        boundaries.push(if i + 1 == sol.intervals.len() {
            1.0
        } else {
            (sol.times[at - 1] - sol.t0) / span
        });
    }
    Ok(Mesh::new(
        boundaries,
        sol.intervals.iter().map(|c| c.saturating_sub(1)).collect(),
    )?)
}

/// The record of a pass.
fn record(sol: &Solution, mesh: &Mesh, assessed: &[Assessment], wall_time: f64) -> MeshPass {
    MeshPass {
        method: sol.method.clone(),
        mesh: mesh.clone(),
        status: sol.status,
        cost: sol.cost,
        tf: sol.tf,
        violation: assessed.iter().map(|a| a.violation).fold(0.0, f64::max),
        penetration: assessed.iter().map(|a| a.penetration).fold(0.0, f64::max),
        residual: assessed.iter().map(|a| a.residual).fold(0.0, f64::max),
        iterations: sol.stats.iterations,
        wall_time,
    }
}

/// Solves the baseline on `mesh` from `guess` (a fresh solver; the dense
/// check on `options.dense_samples` samples judged by its check tolerance;
/// `options.refine` is not applied).
///
/// # Errors
///
/// As [`BaselineNlp::on_mesh`], and invalid settings.
pub fn solve_on_mesh<M: Model + Clone>(
    problem: &Problem<M>,
    mesh: &Mesh,
    guess: &Guess,
    options: &SolveOptions,
) -> Result<Solution, TranscribeError> {
    options.sqp.validate()?;
    options.check_tolerance.validate()?;
    let t = Instant::now();
    let guess = &super::resolve_guess(problem, guess)?;
    let mut nlp = BaselineNlp::on_mesh(problem, mesh, guess, options.obstacle_form)?;
    let x0 = nlp.initial_point().to_vec();
    let result = SqpSolver::new(options.sqp.clone()).solve(&mut nlp, &x0);
    let mut sol = nlp.solution(&result, options.dense_samples)?;
    sol.judge(problem, &options.check_tolerance);
    sol.stats.wall_time = t.elapsed().as_secs_f64();
    Ok(sol)
}

/// Refines `first` (a solution of any method, on its own mesh) by solving the
/// baseline on refined meshes, as the module docs describe, and returns the
/// last pass that converged at its nodes with the history of every pass in
/// [`Solution::refinement`]. Its statistics (iterations, QP solves, wall
/// time) cover every pass; its status is judged by `options`'s check
/// tolerance, and its message says why refinement stopped when it is not
/// clear.
///
/// # Errors
///
/// [`TranscribeError::Unsupported`] for invalid refinement settings; else as
/// [`BaselineNlp::on_mesh`].
pub fn refine_solution<M: Model + Clone>(
    problem: &Problem<M>,
    first: Solution,
    options: &SolveOptions,
    refine: &Refine,
) -> Result<Solution, TranscribeError> {
    refine.validate()?;
    let start = Instant::now();
    let from = first.method.clone();
    let mut mesh = mesh_of(&first)?;
    let mut best = first;
    let mut history = Vec::new();
    let (mut iterations, mut qp_solves, mut qp_iterations) = (
        best.stats.iterations,
        best.stats.qp_solves,
        best.stats.qp_iterations,
    );
    let first_wall = best.stats.wall_time;
    let elapsed = || first_wall + start.elapsed().as_secs_f64();
    let mut passes = 0;
    let stop = loop {
        let assessed = assess(problem, &best, &best.interpolator()?, refine);
        history.push(record(&best, &mesh, &assessed, best.stats.wall_time));
        if !best.converged_at_nodes() {
            break Some(format!(
                "mesh refinement stopped: the solve on {} nodes did not converge",
                mesh.nodes()
            ));
        }
        let Some(next) = next_mesh(&mesh, &assessed, best.t0, best.tf, refine)? else {
            break None;
        };
        if passes >= refine.max_passes {
            break Some(format!(
                "mesh refinement stopped after {passes} passes (refine.max_passes)"
            ));
        }
        if next.nodes() > refine.max_nodes {
            break Some(format!(
                "mesh refinement stopped: the next mesh has {} nodes (refine.max_nodes = {})",
                next.nodes(),
                refine.max_nodes
            ));
        }
        if elapsed() >= refine.max_time {
            break Some(format!(
                "mesh refinement stopped after {:.3} s (refine.max_time)",
                elapsed()
            ));
        }
        passes += 1;
        let guess = Guess::Solution(Box::new(best.clone()));
        // The pass gets what is left of the budget, so that one slow solve
        // cannot overrun `max_time`.
        let mut pass_options = options.clone();
        pass_options.sqp.max_time = options.sqp.max_time.min(refine.max_time - elapsed());
        let sol = solve_on_mesh(problem, &next, &guess, &pass_options)?;
        iterations += sol.stats.iterations;
        qp_solves += sol.stats.qp_solves;
        qp_iterations += sol.stats.qp_iterations;
        if !sol.converged_at_nodes() {
            let assessed = assess(problem, &sol, &sol.interpolator()?, refine);
            history.push(record(&sol, &next, &assessed, sol.stats.wall_time));
            break Some(format!(
                "mesh refinement stopped: the solve on {} nodes did not converge ({:?}); \
                 the last converged pass is returned",
                next.nodes(),
                sol.status
            ));
        }
        best = sol;
        mesh = next;
    };
    if best.method != from {
        let note = format!("refined with the baseline from the {from} solution");
        best.message = if best.message.is_empty() {
            note
        } else {
            format!("{note}; {}", best.message)
        };
    }
    if let Some(why) = stop {
        best.message = if best.message.is_empty() {
            why
        } else {
            format!("{}; {why}", best.message)
        };
    }
    best.stats.iterations = iterations;
    best.stats.qp_solves = qp_solves;
    best.stats.qp_iterations = qp_iterations;
    best.stats.wall_time = elapsed();
    best.refinement = history;
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_settings_name_the_field() {
        for (r, field) in [
            (
                Refine {
                    tolerance: 0.0,
                    ..Default::default()
                },
                "refine.tolerance",
            ),
            (
                Refine {
                    residual_tolerance: f64::NAN,
                    ..Default::default()
                },
                "refine.residual_tolerance",
            ),
            (
                Refine {
                    max_degree: 3,
                    ..Default::default()
                },
                "refine.max_degree",
            ),
            (
                Refine {
                    min_degree: 0,
                    ..Default::default()
                },
                "refine.min_degree",
            ),
        ] {
            let e = r.validate().unwrap_err();
            assert!(e.to_string().starts_with(field), "{e}");
        }
        assert!(Refine::default().validate().is_ok());
    }

    #[test]
    fn geometry_splits_at_the_cut_and_residuals_raise_the_degree() {
        let mesh = Mesh::single(25).unwrap();
        let r = Refine::default();
        let cut = Assessment {
            violation: 5.0,
            worst_time: 30.0,
            ..Default::default()
        };
        let next = next_mesh(&mesh, &[cut], 0.0, 120.0, &r).unwrap().unwrap();
        assert_eq!(next.boundaries(), &[0.0, 0.25, 1.0]);
        assert_eq!(next.degrees(), &[16, 16]);
        // a residual 100 times the tolerance raises a degree-8 interval by 2
        let mesh = Mesh::uniform(2, 8).unwrap();
        let smooth = Assessment {
            residual: 1e-2 * 1.001,
            ..Default::default()
        };
        let next = next_mesh(&mesh, &[smooth, Assessment::default()], 0.0, 1.0, &r)
            .unwrap()
            .unwrap();
        assert_eq!(next.degrees(), &[11, 8]);
        // beyond the largest degree it is halved instead
        let mesh = Mesh::uniform(1, 15).unwrap();
        let next = next_mesh(&mesh, &[smooth], 0.0, 1.0, &r).unwrap().unwrap();
        assert_eq!(
            (next.boundaries(), next.degrees()),
            (&[0.0, 0.5, 1.0][..], &[15, 15][..])
        );
        // clear everywhere: no new mesh
        assert!(
            next_mesh(&mesh, &[Assessment::default()], 0.0, 1.0, &r)
                .unwrap()
                .is_none()
        );
    }
}
