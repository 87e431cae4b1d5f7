//! The full-space optimality check of a trajectory (Lemma 3.7, Eq. 3.31).
//!
//! A VMC solution is optimal in the subspace its prey and reference point span;
//! Lemma 3.7 asks whether it is also a KKT point of the full-space problem P1.
//! [`certify`] builds the [`Baseline`] NLP (LGL collocation of states and
//! controls) at the solution's node count, evaluates it at the solution's states,
//! controls and `t_f`, and looks for multipliers that make the Lagrangian
//! stationary:
//!
//! ```text
//! [ ∇g_Aᵀ  ∇hᵀ ] [λ_A]      [∇J]
//! [            ] [ ζ ]  = − [  ]        (Eq. 3.31 on the active set A)
//! ```
//!
//! Eq. 3.31's second block row, `gᵀλ = 0`, is complementarity: multipliers of
//! inactive constraints are zero, so the system is written on the *active set*
//! `A` (inequalities and variable bounds within [`CertifySettings::active_tol`]
//! of their boundary). Two estimates, as the dissertation describes:
//!
//! 1. least squares through the pseudo-inverse (faer's thin SVD, singular values
//!    below `rcond σ_max` dropped), whose most negative `λ` is reported — in
//!    exact arithmetic a full-space optimum has none (Lemma 3.7), in practice a
//!    slightly negative value is common;
//! 2. non-negative least squares with `λ_A ≥ 0` (`ζ` free, split as
//!    `ζ⁺ − ζ⁻`), the dissertation's "constrained minimum search" (on Clarabel,
//!    [`crate::nlp::nnls`]).
//!
//! The stationarity residual of each is `‖∇J + ∇g_Aᵀλ_A + ∇hᵀζ‖_∞ / ‖∇J‖_∞` in the
//! baseline's scaled variables (each state, control and `t_f` divided by its
//! bound or magnitude, so that all entries are comparable). The verdict is
//! [`Verdict::Optimal`] when the NNLS residual is at most
//! [`CertifySettings::stationarity_tol`] and the point satisfies the full-space
//! constraints to [`CertifySettings::feasibility_tol`].
//!
//! Any method's [`Solution`] works as long as it has states and controls at
//! its nodes: they are interpolated onto the LGL points of the same count (exact
//! for LGL-based methods) and clamped into the variable bounds.
//!
//! # Feasibility of a VMC point
//!
//! VMC's positions are products `r_ref + v (r_p − r_ref)` of node polynomials and
//! its velocities come from the product rule (Eq. 3.3), whereas the baseline's
//! defects differentiate the nodal positions with `D`. The two agree only up to
//! the discretization error, so a VMC point violates the baseline's defects by a
//! small amount; [`Certificate::defect_violation`] reports it as a rate (defect
//! divided by `(t_f − t_0)/2`, in the states' units per time unit).

use faer::Mat;
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::{Baseline, Guess, TranscribeError, TranscribedNlp, Transcription};
use crate::model::Model;
use crate::nlp::{NlpProblem, nnls};
use crate::problem::Problem;
use crate::solution::Solution;

/// Settings of [`certify`]; tolerances are stated in the [`Certificate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CertifySettings {
    /// An inequality is active when its linearized distance to the boundary,
    /// `−g_i / ‖∇g_i‖_2` in the scaled variables, is at most this; a variable
    /// bound when the scaled variable is within this of it. Default `1e-4`.
    pub active_tol: f64,
    /// Largest relative NNLS stationarity residual of a full-space optimum.
    /// Default `1e-3`.
    pub stationarity_tol: f64,
    /// Largest full-space constraint violation of a feasible point: defects as
    /// rates (see the module docs), boundary conditions and inequalities in
    /// their own units. Default `1e-3`.
    pub feasibility_tol: f64,
    /// Relative singular-value cutoff of the pseudo-inverse. Default `1e-10`.
    pub rcond: f64,
}

impl Default for CertifySettings {
    fn default() -> Self {
        Self {
            active_tol: 1e-4,
            stationarity_tol: 1e-3,
            feasibility_tol: 1e-3,
            rcond: 1e-10,
        }
    }
}

impl CertifySettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming the first field that is not a
    /// positive finite number (`rcond` must also be below 1).
    pub fn validate(&self) -> Result<(), TranscribeError> {
        for (field, v) in [
            ("certify.active_tol", self.active_tol),
            ("certify.stationarity_tol", self.stationarity_tol),
            ("certify.feasibility_tol", self.feasibility_tol),
            ("certify.rcond", self.rcond),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TranscribeError::Unsupported {
                    field: field.into(),
                    reason: format!("must be a positive finite number, got {v}"),
                });
            }
        }
        if self.rcond >= 1.0 {
            return Err(TranscribeError::Unsupported {
                field: "certify.rcond".into(),
                reason: format!("must be below 1, got {}", self.rcond),
            });
        }
        Ok(())
    }
}

/// What an active constraint of the full-space NLP is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum ActiveKind {
    /// Obstacle `index` at node `node`.
    Obstacle,
    /// The "heading points forward" inequality of a heading condition at an end node.
    Heading,
    /// Lower bound of state `index`.
    StateLower,
    /// Upper bound of state `index`.
    StateUpper,
    /// Lower bound of control `index`.
    ControlLower,
    /// Upper bound of control `index`.
    ControlUpper,
    /// Lower bound of a free final time.
    FinalTimeLower,
    /// Upper bound of a free final time.
    FinalTimeUpper,
}

/// One constraint of the active set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActiveConstraint {
    /// What it is.
    pub kind: ActiveKind,
    /// The node (`None` for the final time).
    pub node: Option<usize>,
    /// The obstacle, state or control index (0 otherwise).
    pub index: usize,
    /// Its linearized distance to the boundary (scaled variables; `≤ active_tol`,
    /// negative when violated).
    pub distance: f64,
    /// The least-squares multiplier estimate.
    pub multiplier_ls: f64,
    /// The NNLS multiplier estimate (`≥ 0`).
    pub multiplier_nnls: f64,
}

/// The outcome of [`certify`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Stationary with non-negative multipliers and feasible, to the stated
    /// tolerances: a KKT point of the full-space NLP.
    Optimal,
    /// Feasible, but no non-negative multipliers make the Lagrangian stationary:
    /// the full space has a better trajectory nearby.
    NotStationary,
    /// The point violates the full-space constraints beyond `feasibility_tol`.
    Infeasible,
}

/// The full-space optimality check of one solution (Lemma 3.7); see the module docs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Certificate {
    /// The method of the checked solution.
    pub method: String,
    /// Its node count (the baseline NLP's too).
    pub nodes: usize,
    /// The tolerances used.
    pub settings: CertifySettings,
    /// `‖∇J‖_∞` in the scaled variables (the residuals are relative to it).
    pub gradient_norm: f64,
    /// Relative stationarity residual of the least-squares multipliers.
    pub residual_ls: f64,
    /// Relative stationarity residual of the NNLS multipliers (`λ_A ≥ 0`).
    pub residual_nnls: f64,
    /// The most negative least-squares multiplier of an active inequality or
    /// bound (`None` when nothing is active).
    pub min_multiplier_ls: Option<f64>,
    /// Numerical rank of `[∇g_Aᵀ ∇hᵀ]` (after the `rcond` cutoff).
    pub rank: usize,
    /// Number of equality constraints (defects and boundary conditions) used.
    pub equalities: usize,
    /// The active inequalities and bounds with their multiplier estimates.
    pub active: Vec<ActiveConstraint>,
    /// Largest defect, as a rate (defect over `(t_f − t_0)/2`).
    pub defect_violation: f64,
    /// Largest violation of the boundary conditions.
    pub boundary_violation: f64,
    /// Largest inequality violation (`max(0, g_i)`).
    pub inequality_violation: f64,
    /// The verdict at the stated tolerances.
    pub verdict: Verdict,
}

impl Certificate {
    /// `true` for [`Verdict::Optimal`].
    pub fn is_optimal(&self) -> bool {
        self.verdict == Verdict::Optimal
    }
}

/// Checks `solution` against the full-space problem P1 at its node count
/// (Lemma 3.7); see the module docs.
///
/// P1 keeps the obstacles out at the nodes only. A solution that was solved
/// again with obstacle rows between the nodes
/// ([`super::SolveOptions::clearance_rounds`],
/// [`crate::solution::SolveStats::clearance_rows`] above zero) is a KKT point
/// of P1 with those rows, whose multipliers this check does not have: where
/// a row is active it is not stationary for P1 alone. Certify the nodal
/// minimum by solving with `clearance_rounds = 0`.
///
/// # Errors
///
/// [`TranscribeError::Unsupported`] for invalid settings;
/// [`TranscribeError::Guess`] when the solution's states or controls do not fit
/// `problem` (another problem's solution) or its times are not usable; the
/// baseline's transcription errors (too few nodes).
///
/// # Example
///
/// ```
/// use vmc_core::scenarios::breakwell;
/// use vmc_core::transcribe::{Baseline, CertifySettings, Guess, SolveOptions, certify, solve};
///
/// let problem = breakwell(1.0 / 9.0)?;
/// let sol = solve(&Baseline::default(), &problem, 15, &Guess::StraightLine, &SolveOptions::default())?;
/// let c = certify(&problem, &sol, &CertifySettings::default())?;
/// assert!(c.is_optimal(), "{c:?}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn certify<M: Model + Clone>(
    problem: &Problem<M>,
    solution: &Solution,
    settings: &CertifySettings,
) -> Result<Certificate, TranscribeError> {
    settings.validate()?;
    let nodes = solution.nodes();
    if solution.states.len() != nodes || solution.controls.len() != nodes {
        return Err(TranscribeError::Guess {
            field: "solution".into(),
            reason: "needs one state and one control row per node".into(),
        });
    }
    let mut nlp = Baseline::default().transcribe(
        problem,
        nodes,
        &Guess::Solution(Box::new(solution.clone())),
    )?;
    let y = nlp.initial_point().to_vec();
    let dims = nlp.dims();
    let (n, m_eq, m_ineq) = (dims.n, dims.m_eq, dims.m_ineq);
    let eval = |what: &str| TranscribeError::Guess {
        field: "solution".into(),
        reason: format!("the full-space {what} cannot be evaluated at it"),
    };
    let mut grad = vec![0.0; n];
    nlp.gradient(&y, &mut grad).map_err(|_| eval("gradient"))?;
    let (mut c_eq, mut c_ineq) = (vec![0.0; m_eq], vec![0.0; m_ineq]);
    nlp.constraints(&y, &mut c_eq, &mut c_ineq)
        .map_err(|_| eval("constraints"))?;
    let (pe, pi) = nlp.jacobian_pattern();
    let (mut ve, mut vi) = (vec![0.0; pe.len()], vec![0.0; pi.len()]);
    nlp.jacobian_values(&y, &mut ve, &mut vi)
        .map_err(|_| eval("Jacobian"))?;
    let (mut lb, mut ub) = (vec![0.0; n], vec![0.0; n]);
    nlp.bounds(&mut lb, &mut ub);
    if grad
        .iter()
        .chain(&c_eq)
        .chain(&c_ineq)
        .chain(&ve)
        .chain(&vi)
        .any(|v| !v.is_finite())
    {
        return Err(eval("problem"));
    }
    // Constraint gradients as columns (variables × constraints).
    let mut je = DMatrix::<f64>::zeros(n, m_eq);
    for ((&r, &c), &v) in pe.rows().iter().zip(pe.cols()).zip(&ve) {
        je[(c, r)] += v;
    }
    let mut ji = DMatrix::<f64>::zeros(n, m_ineq);
    for ((&r, &c), &v) in pi.rows().iter().zip(pi.cols()).zip(&vi) {
        ji[(c, r)] += v;
    }

    // The active set: inequalities, then bounds.
    let dims_p = problem.dims();
    let (n_x, n_z) = (dims_p.n_x, dims_p.n_x + dims_p.n_u);
    let n_obs = problem.obstacles().len();
    let free_tf = problem.final_time().is_free();
    let tol = settings.active_tol;
    let mut active: Vec<(Column, ActiveConstraint)> = Vec::new();
    let entry = |kind, node, index, distance| ActiveConstraint {
        kind,
        node,
        index,
        distance,
        multiplier_ls: 0.0,
        multiplier_nnls: 0.0,
    };
    let mut inequality_violation = 0.0f64;
    for (i, &g) in c_ineq.iter().enumerate() {
        inequality_violation = inequality_violation.max(g);
        let norm = ji.column(i).norm();
        if norm == 0.0 {
            continue;
        }
        let distance = -g / norm;
        if distance <= tol {
            // The baseline's rows: obstacles node-major, then the heading rows.
            let (kind, node, index) = if i < nodes * n_obs {
                (ActiveKind::Obstacle, Some(i / n_obs), i % n_obs)
            } else {
                (ActiveKind::Heading, None, i - nodes * n_obs)
            };
            active.push((Column::Inequality(i), entry(kind, node, index, distance)));
        }
    }
    for j in 0..n {
        let at = |d: f64| d.is_finite() && d <= tol;
        let (node, index, is_tf) = if free_tf && j == n - 1 {
            (None, 0, true)
        } else {
            (Some(j / n_z), j % n_z, false)
        };
        let kinds = if is_tf {
            (ActiveKind::FinalTimeLower, ActiveKind::FinalTimeUpper, 0)
        } else if index < n_x {
            (ActiveKind::StateLower, ActiveKind::StateUpper, index)
        } else {
            (
                ActiveKind::ControlLower,
                ActiveKind::ControlUpper,
                index - n_x,
            )
        };
        // L = J + ... − z_L (y − lb) + z_U (y − ub): the columns −e_j and +e_j.
        if at(y[j] - lb[j]) {
            let c = entry(kinds.0, node, kinds.2, y[j] - lb[j]);
            active.push((Column::Bound(j, -1.0), c));
        } else if at(ub[j] - y[j]) {
            let c = entry(kinds.1, node, kinds.2, ub[j] - y[j]);
            active.push((Column::Bound(j, 1.0), c));
        }
    }
    let n_act = active.len();
    // A = [∇h, ∇g_A, ±e_j], b = −∇J.
    let p = m_eq + n_act;
    let mut a = DMatrix::<f64>::zeros(n, p);
    a.columns_mut(0, m_eq).copy_from(&je);
    for (col, (column, _)) in active.iter().enumerate() {
        match *column {
            Column::Inequality(i) => a.column_mut(m_eq + col).copy_from(&ji.column(i)),
            Column::Bound(j, sign) => a[(j, m_eq + col)] = sign,
        }
    }
    let b: Vec<f64> = grad.iter().map(|g| -g).collect();
    let gradient_norm = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    let relative = |x: &[f64]| -> f64 {
        let r = &a * nalgebra::DVector::from_column_slice(x);
        let res = r
            .iter()
            .zip(&b)
            .fold(0.0f64, |m, (ri, bi)| m.max((ri - bi).abs()));
        res / if gradient_norm > 0.0 {
            gradient_norm
        } else {
            1.0
        }
    };

    // 1. Least squares through the pseudo-inverse.
    let (y_ls, rank) = pseudo_inverse_solve(&a, &b, settings.rcond);
    let residual_ls = relative(&y_ls);
    // 2. NNLS with λ_A ≥ 0: columns [∇h, −∇h, ∇g_A, ±e_j].
    let mut a_nn = DMatrix::<f64>::zeros(n, 2 * m_eq + n_act);
    a_nn.columns_mut(0, m_eq).copy_from(&je);
    a_nn.columns_mut(m_eq, m_eq).copy_from(&(-&je));
    a_nn.columns_mut(2 * m_eq, n_act)
        .copy_from(&a.columns(m_eq, n_act));
    let nn = nnls(&a_nn, &b);
    let mut y_nn = vec![0.0; p];
    if nn.solved {
        for (i, yi) in y_nn[..m_eq].iter_mut().enumerate() {
            *yi = nn.x[i] - nn.x[m_eq + i];
        }
        y_nn[m_eq..].copy_from_slice(&nn.x[2 * m_eq..]);
    }
    let residual_nnls = if nn.solved { relative(&y_nn) } else { f64::NAN };

    let mut list = Vec::with_capacity(n_act);
    for (col, (_, mut c)) in active.into_iter().enumerate() {
        c.multiplier_ls = y_ls[m_eq + col];
        c.multiplier_nnls = y_nn[m_eq + col];
        list.push(c);
    }
    let min_multiplier_ls = list.iter().map(|c| c.multiplier_ls).reduce(f64::min);

    // Feasibility: defects (as rates), boundary conditions, inequalities.
    let t0 = problem.t0();
    let tf = if free_tf {
        solution.tf.clamp(
            problem.final_time().bounds().0,
            problem.final_time().bounds().1,
        )
    } else {
        problem.final_time().guess()
    };
    let h = 0.5 * (tf - t0);
    let m_def = nodes * n_x;
    let defect_violation = c_eq[..m_def.min(m_eq)]
        .iter()
        .fold(0.0f64, |m, c| m.max(c.abs()))
        / if h > 0.0 { h } else { 1.0 };
    let boundary_violation = c_eq[m_def.min(m_eq)..]
        .iter()
        .fold(0.0f64, |m, c| m.max(c.abs()));
    let feasible = defect_violation
        .max(boundary_violation)
        .max(inequality_violation)
        <= settings.feasibility_tol;
    let verdict = if !feasible {
        Verdict::Infeasible
    } else if residual_nnls <= settings.stationarity_tol {
        Verdict::Optimal
    } else {
        Verdict::NotStationary
    };
    Ok(Certificate {
        method: solution.method.clone(),
        nodes,
        settings: *settings,
        gradient_norm,
        residual_ls,
        residual_nnls,
        min_multiplier_ls,
        rank,
        equalities: m_eq,
        active: list,
        defect_violation,
        boundary_violation,
        inequality_violation,
        verdict,
    })
}

/// A column of the active set's gradient matrix.
#[derive(Debug, Clone, Copy)]
enum Column {
    /// The gradient of inequality `i`.
    Inequality(usize),
    /// `sign e_j` for a bound on variable `j`.
    Bound(usize, f64),
}

/// The minimum-norm least-squares solution of `a x = b` from faer's thin SVD,
/// singular values below `rcond σ_max` dropped; and the numerical rank.
fn pseudo_inverse_solve(a: &DMatrix<f64>, b: &[f64], rcond: f64) -> (Vec<f64>, usize) {
    let (m, p) = a.shape();
    if p == 0 {
        return (Vec::new(), 0);
    }
    let fa = Mat::<f64>::from_fn(m, p, |i, j| a[(i, j)]);
    let Ok(svd) = fa.thin_svd() else {
        return (vec![f64::NAN; p], 0);
    };
    let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
    let k = s.nrows();
    let smax = (0..k).map(|i| s[i]).fold(0.0f64, f64::max);
    let mut x = vec![0.0; p];
    let mut rank = 0;
    for i in 0..k {
        if s[i] <= rcond * smax || s[i] == 0.0 {
            continue;
        }
        rank += 1;
        let coef = (0..m).map(|r| u[(r, i)] * b[r]).sum::<f64>() / s[i];
        for (j, xj) in x.iter_mut().enumerate() {
            *xj += coef * v[(j, i)];
        }
    }
    (x, rank)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeded values in [-1, 1].
    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    #[test]
    fn pseudo_inverse_matches_nalgebra_on_full_rank_systems() {
        let mut r = rng(7);
        for (m, p) in [(6, 3), (9, 9), (12, 5)] {
            let a = DMatrix::from_fn(m, p, |_, _| r());
            let b: Vec<f64> = (0..m).map(|_| r()).collect();
            let (x, rank) = pseudo_inverse_solve(&a, &b, 1e-12);
            assert_eq!(rank, p);
            let reference = a
                .clone()
                .svd(true, true)
                .solve(&nalgebra::DVector::from_column_slice(&b), 1e-12)
                .unwrap();
            for (u, v) in x.iter().zip(reference.iter()) {
                assert!((u - v).abs() < 1e-10, "{u} vs {v}");
            }
        }
    }

    /// A repeated column: the minimum-norm solution splits its weight evenly.
    #[test]
    fn pseudo_inverse_gives_the_minimum_norm_solution_when_rank_deficient() {
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let (x, rank) = pseudo_inverse_solve(&a, &[2.0, 3.0, 5.0], 1e-10);
        assert_eq!(rank, 2);
        for (u, v) in x.iter().zip([1.0, 1.0, 3.0]) {
            assert!((u - v).abs() < 1e-12, "{x:?}");
        }
        assert_eq!(
            pseudo_inverse_solve(&DMatrix::zeros(4, 0), &[1.0; 4], 1e-10).1,
            0
        );
    }
}
