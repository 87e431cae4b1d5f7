//! The phantom track by decentralized polynomial VMC (Sec. 6.2, 8.3): the
//! dissertation's two loops.
//!
//! 1. **The phantom.** Each candidate is a polynomial of degrees
//!    `(p_E, p_N, p_U)` in `τ = t/t_f` through the phantom's ends,
//!    `p_c(τ) = s_c + (e_c − s_c) τ + Σ_{m=2}^{p_c} a_c,m (τ^m − τ)`. Its free
//!    coefficients `a` (0 to 3 for the six candidates of Sec. 8.3) are chosen
//!    to meet the soft end speeds, `min (V(0) − V_0)² + (V(t_f) − V_f)²`,
//!    subject to the phantom's speed and thrust bounds and Lemma 6.3's
//!    early-termination test at every node for every radar,
//!    `V_p² − (qᵀṙ_p)²/‖q‖² ≤ V_max²/ν_b²` with `q = r_p − R_i`, `V_max` the
//!    ECAVs' top speed and `ν_b = min(ν_0, ν_f)` (the text asks only that
//!    `ν_b` be close to it). A candidate that cannot pass is dropped, with
//!    the reason.
//! 2. **The ECAVs.** Given the phantom, the cost and every constraint
//!    separate by ECAV: each is one polynomial-VMC NLP in its PCPs alone
//!    (the radar the fixed reference, the phantom the fixed prey, the ends
//!    rows on the lines of sight), solved in parallel.
//!
//! The best candidate (least `J` among those whose every ECAV converged)
//! is the answer. `J` is a sum of the ECAVs' `∫ T² dt ≥ 0`, so a candidate
//! is lost as soon as one of its ECAVs fails or the ECAVs solved so far
//! cost more than the best complete candidate before it: its other ECAVs
//! are then stopped or not started (the answer is the same, sooner). The text says neither how the free coefficients are
//! chosen nor what `ν_b` is; these are the readings of `PHANTOM_LVLH.md`
//! 1.9–1.10.
//!
//! **Centralized** ([`solve_centralized`]): the phantom and every ECAV's
//! PCPs in one NLP (the phantom a block of its own, with its speed and
//! thrust bounds and its end-speed windows, shared by the ECAVs' blocks as
//! their prey), started from the best decentralized solution, which is
//! feasible for it: a local solver then ends no worse, and a solve that
//! does not converge returns the best feasible point it evaluated (at worst
//! the warm start) with its own status. The text does not
//! say how its phantom is parameterized ([`CentralPhantom`]): by default a
//! cubic B-spline with 4 control points per component, i.e. any cubic
//! polynomial, which holds every candidate of the decentralized loop; the
//! phantom's value at every node is far freer (its ECAVs glide, `J → 0`).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::flat_nlp::FlatNlp;
use super::fleet::{FleetMap, FleetSolution, PreyShape, solve_stacked};
use super::frame::Frame;
use super::{Guess, ReferencePoint, SolveOptions, TranscribeError, TranscribedNlp};
use crate::bspline::BSplineBasis;
use crate::model::{Aircraft, MAX_CONTROLS, MAX_STATES, Model, Scalar};
use crate::nlp::{DenseProblem, EvalError, Interrupt, SqpSettings, SqpSolver, Status};
use crate::phantom::PhantomTrack;
use crate::solution::{MethodData, Solution};

/// The six phantom candidates of Sec. 8.3, degrees `(E, N, U)`.
pub const PHANTOM_CANDIDATES: [[usize; 3]; 6] = [
    [1, 1, 1],
    [2, 1, 1],
    [2, 2, 1],
    [2, 2, 2],
    [3, 2, 1],
    [2, 3, 1],
];

/// Settings of [`solve_decentralized`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decentralized {
    /// The phantom's candidate degrees `(E, N, U)`, each at least 1.
    /// Default: [`PHANTOM_CANDIDATES`].
    pub candidates: Vec<[usize; 3]>,
    /// Each ECAV's solve (the SQP, the dense check).
    pub options: SolveOptions,
}

impl Default for Decentralized {
    fn default() -> Self {
        Self {
            candidates: PHANTOM_CANDIDATES.to_vec(),
            options: SolveOptions::default(),
        }
    }
}

/// One phantom candidate and, if it passed the first loop, its ECAVs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhantomCandidate {
    /// Degrees `(E, N, U)`.
    pub degrees: [usize; 3],
    /// `coefficients[c][m]` multiplies `τ^m` in component `c` (`τ = t/t_f`).
    pub coefficients: Vec<Vec<f64>>,
    /// The phantom's speed at the ends (m/s).
    pub end_speeds: [f64; 2],
    /// `None` when the phantom passed the first loop; otherwise why not.
    pub rejected: Option<String>,
    /// `None` when every ECAV was solved to its end; otherwise why the
    /// candidate cannot be the answer (an ECAV failed, or the ECAVs solved
    /// so far cost more than an earlier complete candidate), its other
    /// ECAVs stopped ([`Status::Interrupted`]) or not started.
    #[serde(default)]
    pub lost: Option<String>,
    /// Each ECAV's solution (empty for a rejected candidate; for a lost
    /// one, those started, in the track's order).
    pub ecavs: Vec<Solution>,
    /// `J = Σ_i ∫ T_i² dt` (infinite for a rejected or lost candidate).
    pub cost: f64,
    /// Each ECAV's solve time (s), in parallel (as `ecavs`).
    pub ecav_times: Vec<f64>,
}

impl PhantomCandidate {
    /// The phantom passed and every ECAV converged at the nodes.
    pub fn converged(&self) -> bool {
        self.rejected.is_none()
            && self.lost.is_none()
            && self.ecavs.iter().all(Solution::converged_at_nodes)
    }
}

/// The decentralized phantom track: every candidate and the best.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhantomSolution {
    /// `Solved` when the best candidate's ECAVs all succeeded (their dense
    /// checks included); else the worst of its ECAVs' statuses, or
    /// `LocallyInfeasible` when no candidate converged.
    pub status: Status,
    /// What happened, in a sentence.
    pub message: String,
    /// The index of the best candidate, if any converged.
    pub best: Option<usize>,
    /// Every candidate, in the order asked.
    pub candidates: Vec<PhantomCandidate>,
    /// The best candidate's `J`.
    pub cost: f64,
    /// Wall time of the whole solve (s).
    pub wall_time: f64,
}

impl PhantomSolution {
    /// The best candidate, if any converged.
    pub fn best(&self) -> Option<&PhantomCandidate> {
        self.best.map(|i| &self.candidates[i])
    }
}

/// Solves `track` by decentralized VMC on `nodes` LGL points (module docs).
///
/// # Errors
///
/// [`TranscribeError`] naming the field: a candidate degree of 0, too few
/// nodes for a candidate's degree (the nodal prey must hold it), invalid
/// solve options.
pub fn solve_decentralized(
    track: &PhantomTrack,
    nodes: usize,
    settings: &Decentralized,
) -> Result<PhantomSolution, TranscribeError> {
    settings.options.validate()?;
    for (i, d) in settings.candidates.iter().enumerate() {
        if d.contains(&0) {
            return Err(TranscribeError::Unsupported {
                field: format!("candidates[{i}]"),
                reason: "every degree must be at least 1 (the phantom joins two points)".into(),
            });
        }
        if d.iter().any(|&p| p + 1 > nodes) {
            return Err(TranscribeError::Unsupported {
                field: format!("candidates[{i}]"),
                reason: format!("degree {d:?} needs more than {nodes} nodes"),
            });
        }
    }
    let start = std::time::Instant::now();
    let mut candidates = Vec::with_capacity(settings.candidates.len());
    // the least J of the complete, converged candidates so far
    let mut bound = f64::INFINITY;
    for &degrees in &settings.candidates {
        let c = candidate(track, nodes, degrees, &settings.options, bound)?;
        if c.converged() {
            bound = bound.min(c.cost);
        }
        candidates.push(c);
    }
    let best = (0..candidates.len())
        .filter(|&i| candidates[i].converged())
        .min_by(|&a, &b| candidates[a].cost.total_cmp(&candidates[b].cost));
    let (status, message, cost) = match best {
        None => (
            Status::LocallyInfeasible,
            "no phantom candidate gave converged ECAVs".to_string(),
            f64::INFINITY,
        ),
        Some(i) => {
            let c = &candidates[i];
            let failed = c.ecavs.iter().enumerate().find(|(_, s)| !s.is_success());
            match failed {
                None => (
                    Status::Solved,
                    format!("candidate {:?}: every ECAV solved", c.degrees),
                    c.cost,
                ),
                Some((k, s)) => (
                    s.status,
                    format!("candidate {:?}, ECAV {}: {}", c.degrees, k + 1, s.message),
                    c.cost,
                ),
            }
        }
    };
    Ok(PhantomSolution {
        status,
        message,
        best,
        candidates,
        cost,
        wall_time: start.elapsed().as_secs_f64(),
    })
}

/// How the centralized NLP parameterizes the phantom.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum CentralPhantom {
    /// A clamped uniform B-spline in `τ` (its control points the variables).
    Spline {
        /// Degree, at least the largest candidate degree (so the warm start
        /// is held exactly).
        degree: usize,
        /// Control points per component.
        control_points: usize,
    },
    /// The phantom's value at every node.
    Nodal,
}

impl Default for CentralPhantom {
    fn default() -> Self {
        CentralPhantom::Spline {
            degree: 3,
            control_points: 4,
        }
    }
}

/// Settings of [`solve_centralized`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Centralized {
    /// The phantom's parameterization.
    pub phantom: CentralPhantom,
    /// The decentralized solve of the warm start (and every solve's options).
    pub decentralized: Decentralized,
    /// The joint solve's options, if not those of `decentralized`.
    /// Default `None`.
    #[serde(default)]
    pub joint: Option<SolveOptions>,
}

/// The centralized phantom track and the decentralized one it started from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CentralizedPhantom {
    /// How the joint solve ended (the SQP's status, or
    /// [`Status::ViolatedBetweenNodes`] from a dense check). A solve that
    /// does not converge keeps its status but returns the best feasible
    /// point it evaluated (at worst the warm start), and says so in
    /// `message`: the centralized cost is never above the decentralized.
    pub status: Status,
    /// The solver's message, or the failed check.
    pub message: String,
    /// The phantom (a [`Solution`] of the aircraft through the prey's
    /// nodes) and the ECAVs, in the track's order.
    pub phantom: Solution,
    /// Each ECAV's solution.
    pub ecavs: Vec<Solution>,
    /// `J = Σ_i ∫ T_i² dt`.
    pub cost: f64,
    /// Wall time of the joint solve alone (s).
    pub wall_time: f64,
    /// The decentralized solve of the warm start.
    pub decentralized: PhantomSolution,
}

/// Solves `track` by centralized VMC on `nodes` LGL points, from the best
/// decentralized candidate of `settings.decentralized` (module docs).
///
/// # Errors
///
/// As [`solve_decentralized`]; [`TranscribeError::Unsupported`] naming
/// `candidates` when no candidate converged (there is no warm start), or
/// `phantom.degree` / `phantom.control_points` for a spline that cannot
/// hold the candidates.
pub fn solve_centralized(
    track: &PhantomTrack,
    nodes: usize,
    settings: &Centralized,
) -> Result<CentralizedPhantom, TranscribeError> {
    let shape = match settings.phantom {
        CentralPhantom::Nodal => PreyShape::Nodal,
        CentralPhantom::Spline {
            degree,
            control_points,
        } => {
            let top = settings
                .decentralized
                .candidates
                .iter()
                .flatten()
                .copied()
                .max()
                .unwrap_or(1);
            if degree < top {
                return Err(TranscribeError::Unsupported {
                    field: "phantom.degree".into(),
                    reason: format!(
                        "{degree} cannot hold the candidates' degree {top}: the warm start would move"
                    ),
                });
            }
            PreyShape::Spline(
                BSplineBasis::uniform(degree, control_points, 0.0, 1.0).map_err(|e| {
                    TranscribeError::Unsupported {
                        field: "phantom.control_points".into(),
                        reason: e.to_string(),
                    }
                })?,
            )
        }
    };
    let settings_dec = &settings.decentralized;
    let decentralized = solve_decentralized(track, nodes, settings_dec)?;
    let Some(best) = decentralized.best() else {
        return Err(TranscribeError::Unsupported {
            field: "candidates".into(),
            reason: format!(
                "no decentralized candidate converged to start from: {}",
                decentralized.message
            ),
        });
    };
    let phantom_problem = track.phantom_problem();
    let ecav_problems: Vec<_> = (0..track.ecavs().len())
        .map(|i| track.ecav_problem(i))
        .collect();
    let first_radar = track.ecavs()[0].radar.to_vec();
    let frame = Frame::new(
        &phantom_problem,
        nodes,
        &ReferencePoint::Fixed(first_radar.clone()),
        "the phantom track",
    )?;
    let tau = frame.grid.tau.clone();
    let np = frame.np();
    // the best candidate's phantom at the nodes
    let prey_points: Vec<Vec<f64>> = tau
        .iter()
        .map(|&s| {
            best.coefficients
                .iter()
                .map(|k| k.iter().rev().fold(0.0, |acc, x| acc * s + x))
                .collect()
        })
        .collect();
    let map = FleetMap::new(shape.clone(), &frame, 1.0)?.prey_itself();
    let prey = map.fit(&prey_points);
    let mut blocks = Vec::with_capacity(1 + ecav_problems.len());
    let mut phantom = FlatNlp::assemble(&phantom_problem, frame, map, &Guess::StraightLine)?;
    let x0 = phantom.point_of(&vec![1.0; np], &prey, track.tf(), &first_radar);
    phantom.set_initial_point(x0);
    blocks.push(phantom);
    for (i, problem) in ecav_problems.iter().enumerate() {
        let radar = track.ecavs()[i].radar.to_vec();
        let frame = Frame::new(
            problem,
            nodes,
            &ReferencePoint::Fixed(radar.clone()),
            "the phantom track",
        )?;
        let scale = frame.mean_distance(|k| prey_points[k].clone());
        let map = FleetMap::new(shape.clone(), &frame, scale)?;
        let mut nlp = FlatNlp::assemble(problem, frame, map, &Guess::StraightLine)?;
        let v = match &best.ecavs[i].extras {
            MethodData::Vmc { pcps, .. } => pcps.clone(),
            _ => unreachable!("decentralized ECAVs are solved by polynomial VMC"),
        };
        let x0 = nlp.point_of(&v, &prey, track.tf(), &radar);
        nlp.set_initial_point(x0);
        blocks.push(nlp);
    }
    let problems: Vec<_> = std::iter::once(&phantom_problem)
        .chain(ecav_problems.iter())
        .collect();
    let method = match settings.phantom {
        CentralPhantom::Nodal => "vmc",
        CentralPhantom::Spline { .. } => "bvmc",
    };
    // started feasible: a solve that does not converge returns the best
    // feasible point it evaluated, at worst the warm start
    let options = settings.joint.as_ref().unwrap_or(&settings_dec.options);
    let sol: FleetSolution = solve_stacked(blocks, &problems, &[], method, options, true)?;
    let mut vehicles = sol.vehicles.into_iter();
    let phantom = vehicles.next().expect("the phantom's block");
    let ecavs: Vec<Solution> = vehicles.collect();
    Ok(CentralizedPhantom {
        status: sol.status,
        message: sol.message,
        cost: ecavs.iter().map(|e| e.cost).sum(),
        wall_time: phantom.stats.wall_time,
        phantom,
        ecavs,
        decentralized,
    })
}

/// The first loop for one candidate, then (if it passes) the second,
/// given up once the candidate is lost (module docs) against the least
/// complete `J` so far, `bound`.
fn candidate(
    track: &PhantomTrack,
    nodes: usize,
    degrees: [usize; 3],
    options: &SolveOptions,
    bound: f64,
) -> Result<PhantomCandidate, TranscribeError> {
    let shape = PhantomShape::new(track, degrees);
    let tau = Frame::new(
        &track.phantom_problem(),
        nodes,
        &ReferencePoint::Fixed(track.ecavs()[0].radar.to_vec()),
        "the phantom track",
    )?
    .grid
    .tau;
    let fit = shape.fit(track, &tau);
    let coefficients = shape.coefficients(&fit.free);
    let mut out = PhantomCandidate {
        degrees,
        coefficients,
        end_speeds: fit.end_speeds,
        rejected: fit.rejected,
        lost: None,
        ecavs: Vec::new(),
        cost: f64::INFINITY,
        ecav_times: Vec::new(),
    };
    if out.rejected.is_some() {
        return Ok(out);
    }
    let prey: Vec<[f64; 3]> = tau.iter().map(|&s| shape.position(&fit.free, s)).collect();
    let lost = Interrupt::new();
    // (J of the converged ECAVs so far, why the candidate is lost)
    let race = std::sync::Mutex::new((0.0, None::<String>));
    let mut ecav_options = options.clone();
    ecav_options.sqp.interrupt = options.sqp.interrupt.or_poll({
        let lost = lost.clone();
        move || lost.is_raised()
    });
    let solved = (0..track.ecavs().len())
        .into_par_iter()
        .map(|i| {
            if lost.is_raised() {
                return Ok(None);
            }
            let sol = solve_ecav(track, i, nodes, &prey, &ecav_options)?;
            let mut race = race.lock().unwrap_or_else(|e| e.into_inner());
            let why = if sol.converged_at_nodes() {
                race.0 += sol.cost;
                (race.0 > bound).then(|| {
                    format!(
                        "its ECAVs solved so far have J = {:.6e}, above the best candidate's {bound:.6e}",
                        race.0
                    )
                })
            } else {
                Some(format!("ECAV {} ended {:?}", i + 1, sol.stats.sqp_status))
            };
            if let Some(why) = why {
                race.1.get_or_insert(why);
                lost.cancel();
            }
            Ok(Some(sol))
        })
        .collect::<Result<Vec<_>, TranscribeError>>()?;
    let solved: Vec<Solution> = solved.into_iter().flatten().collect();
    out.ecav_times = solved.iter().map(|s| s.stats.wall_time).collect();
    out.lost = race.into_inner().unwrap_or_else(|e| e.into_inner()).1;
    out.cost = match out.lost {
        None => solved.iter().map(|s| s.cost).sum(),
        Some(_) => f64::INFINITY,
    };
    out.ecavs = solved;
    Ok(out)
}

/// ECAV `i` against the phantom at the nodes `prey`: polynomial VMC in its
/// PCPs alone, started from `ν` linear between its end values.
fn solve_ecav(
    track: &PhantomTrack,
    i: usize,
    nodes: usize,
    prey: &[[f64; 3]],
    options: &SolveOptions,
) -> Result<Solution, TranscribeError> {
    let start = std::time::Instant::now();
    let ecav = track.ecavs()[i];
    let problem = track.ecav_problem(i);
    let radar = ecav.radar.to_vec();
    let frame = Frame::new(
        &problem,
        nodes,
        &ReferencePoint::Fixed(radar.clone()),
        "the phantom track",
    )?;
    let np = frame.np();
    let scale = frame.mean_distance(|k| prey[k].to_vec());
    let tau = frame.grid.tau.clone();
    let map = FleetMap::new(PreyShape::Nodal, &frame, scale)?;
    let params = map.fit(&prey.iter().map(|p| p.to_vec()).collect::<Vec<_>>());
    let map = map.with_fixed_prey(params.clone());
    let mut nlp = FlatNlp::assemble(&problem, frame, map, &Guess::StraightLine)?;
    let [nu0, nuf] = ecav.pcp;
    let v: Vec<f64> = (0..np).map(|k| nu0 + (nuf - nu0) * tau[k]).collect();
    let x0 = nlp.point_of(&v, &params, track.tf(), &radar);
    nlp.set_initial_point(x0.clone());
    let mut solver = SqpSolver::new(options.sqp.clone());
    let result = solver.solve(&mut nlp, &x0);
    let mut sol = nlp.solution(&result, options.dense_samples)?;
    sol.judge(&problem, &options.check_tolerance);
    sol.method = "vmc".into();
    sol.stats.wall_time = start.elapsed().as_secs_f64();
    Ok(sol)
}

/// A candidate phantom's polynomial form (module docs).
struct PhantomShape {
    degrees: [usize; 3],
    ends: [[f64; 3]; 2],
    tf: f64,
    aircraft: Aircraft,
}

/// The first loop's outcome.
struct Fit {
    free: Vec<f64>,
    end_speeds: [f64; 2],
    rejected: Option<String>,
}

impl PhantomShape {
    fn new(track: &PhantomTrack, degrees: [usize; 3]) -> Self {
        Self {
            degrees,
            ends: track.phantom_ends(),
            tf: track.tf(),
            aircraft: *track.aircraft(),
        }
    }

    fn n_free(&self) -> usize {
        self.degrees.iter().map(|d| d - 1).sum()
    }

    /// `(p, dp/dt, d²p/dt²)` at `τ` for the free coefficients `a`.
    fn kinematics<T: Scalar>(&self, a: &[T], tau: f64) -> [[T; 3]; 3] {
        let [s, e] = self.ends;
        let mut out = [[T::from(0.0); 3]; 3];
        let mut j = 0;
        for c in 0..3 {
            out[0][c] = T::from(s[c] + (e[c] - s[c]) * tau);
            out[1][c] = T::from((e[c] - s[c]) / self.tf);
            for m in 2..=self.degrees[c] {
                let mf = m as f64;
                let b = tau.powi(m as i32) - tau;
                let db = (mf * tau.powi(m as i32 - 1) - 1.0) / self.tf;
                let ddb = mf * (mf - 1.0) * tau.powi(m as i32 - 2) / (self.tf * self.tf);
                out[0][c] += a[j] * b;
                out[1][c] += a[j] * db;
                out[2][c] += a[j] * ddb;
                j += 1;
            }
        }
        out
    }

    fn position(&self, a: &[f64], tau: f64) -> [f64; 3] {
        self.kinematics(a, tau)[0]
    }

    /// Ascending coefficients in `τ` per component.
    fn coefficients(&self, a: &[f64]) -> Vec<Vec<f64>> {
        let [s, e] = self.ends;
        let mut j = 0;
        (0..3)
            .map(|c| {
                let mut k = vec![0.0; self.degrees[c] + 1];
                k[0] = s[c];
                k[1] = e[c] - s[c];
                for m in 2..=self.degrees[c] {
                    k[m] += a[j];
                    k[1] -= a[j];
                    j += 1;
                }
                k
            })
            .collect()
    }

    /// The phantom's speed and thrust at `τ`.
    fn speed_thrust<T: Scalar>(&self, a: &[T], tau: f64) -> (T, T) {
        let [r, rd, rdd] = self.kinematics(a, tau);
        let mut x = [T::from(0.0); MAX_STATES];
        let mut u = [T::from(0.0); MAX_CONTROLS];
        self.aircraft.flat_map(
            &r,
            &rd,
            &rdd,
            T::from(tau * self.tf),
            &mut x[..6],
            &mut u[..3],
        );
        (x[3], u[0])
    }

    /// The first loop's rows `≤ 0` at the nodes `tau`, each scaled to order
    /// one: speed and thrust bounds, then Lemma 6.3 per radar.
    fn rows<T: Scalar>(&self, track: &PhantomTrack, a: &[T], tau: &[f64], out: &mut [T]) {
        let env = track.envelope();
        let (vmax, tmax) = (env.speed.upper, env.thrust.upper);
        let mut i = 0;
        for &s in tau {
            let (v, thrust) = self.speed_thrust(a, s);
            out[i] = v / vmax - 1.0;
            out[i + 1] = -thrust / tmax;
            out[i + 2] = thrust / tmax - 1.0;
            i += 3;
            let [r, rd, _] = self.kinematics(a, s);
            for e in track.ecavs() {
                let q: [T; 3] = std::array::from_fn(|c| r[c] - e.radar[c]);
                let qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
                let qv = q[0] * rd[0] + q[1] * rd[1] + q[2] * rd[2];
                let vv = rd[0] * rd[0] + rd[1] * rd[1] + rd[2] * rd[2];
                let nu_b = e.pcp[0].min(e.pcp[1]);
                let limit = vmax / nu_b;
                out[i] = (vv - qv * qv / qq) / (limit * limit) - 1.0;
                i += 1;
            }
        }
    }

    fn n_rows(&self, track: &PhantomTrack, nodes: usize) -> usize {
        nodes * (3 + track.ecavs().len())
    }

    /// Chooses the free coefficients (module docs); rejects the candidate
    /// when no choice passes the rows.
    fn fit(&self, track: &PhantomTrack, tau: &[f64]) -> Fit {
        let n = self.n_free();
        let m = self.n_rows(track, tau.len());
        let targets = track.end_speeds();
        let mut free = vec![0.0; n];
        if n > 0 {
            let objective = |a: &[f64]| -> Result<f64, EvalError> {
                let v0 = self.speed_thrust(a, 0.0).0;
                let vf = self.speed_thrust(a, 1.0).0;
                Ok(((v0 - targets[0]) / 100.0).powi(2) + ((vf - targets[1]) / 100.0).powi(2))
            };
            let mut p = DenseProblem::new(n, objective).with_ineq(m, |a: &[f64], c: &mut [f64]| {
                self.rows(track, a, tau, c);
                Ok(())
            });
            let mut solver = SqpSolver::new(SqpSettings::default());
            let r = solver.solve(&mut p, &free);
            if r.x.iter().all(|v| v.is_finite()) {
                free = r.x;
            }
        }
        let mut rows = vec![0.0; m];
        self.rows(track, &free, tau, &mut rows);
        let worst = (0..m).max_by(|&i, &j| rows[i].total_cmp(&rows[j]));
        let rejected = match worst {
            Some(i) if rows[i].is_nan() || rows[i] > 1e-6 => {
                let per = 3 + track.ecavs().len();
                let (k, r) = (i / per, i % per);
                let what = match r {
                    0 => "its speed exceeds the bound".to_string(),
                    1 | 2 => "its thrust leaves the bounds".to_string(),
                    e => format!("ECAV {} fails Lemma 6.3's early-termination test", e - 2),
                };
                Some(format!("at node {k} {what} (row {:.3e})", rows[i]))
            }
            _ => None,
        };
        Fit {
            end_speeds: [
                self.speed_thrust(&free, 0.0).0,
                self.speed_thrust(&free, 1.0).0,
            ],
            free,
            rejected,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenarios::phantom;

    #[test]
    fn the_straight_phantom_flies_the_chord_at_constant_speed() {
        let track = phantom(&[1]).unwrap();
        let shape = PhantomShape::new(&track, [1, 1, 1]);
        let [s, e] = track.phantom_ends();
        let chord = (0..3).map(|c| (e[c] - s[c]).powi(2)).sum::<f64>().sqrt();
        assert!((chord - 3815.459).abs() < 1e-3);
        let (v, _) = shape.speed_thrust::<f64>(&[], 0.3);
        assert!((v - chord / track.tf()).abs() < 1e-9);
    }

    #[test]
    fn coefficients_reproduce_the_shape() {
        let track = phantom(&[1, 2]).unwrap();
        let shape = PhantomShape::new(&track, [3, 2, 1]);
        let a = [120.0, -40.0, 75.0];
        let k = shape.coefficients(&a);
        for s in [0.0, 0.25, 0.6, 1.0] {
            let p = shape.position(&a, s);
            for c in 0..3 {
                let poly: f64 = k[c]
                    .iter()
                    .enumerate()
                    .map(|(m, x)| x * s.powi(m as i32))
                    .sum();
                assert!((poly - p[c]).abs() < 1e-9);
            }
        }
        // the ends stay put
        assert_eq!(shape.position(&a, 0.0), track.phantom_ends()[0]);
    }
}
