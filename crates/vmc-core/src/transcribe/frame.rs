//! The setting every motion-camouflage transcription starts from: the LGL
//! grid on the normalized time `τ = (t − t_0)/(t_f − t_0) ∈ [0, 1]`, the
//! boundary conditions the lemmas and rows read, and the reference point's
//! guess (Secs. 3.1–3.3). Polynomial VMC, BVMC, fleets of vehicles and the
//! phantom track (Ch. 6) build their NLPs on it.

use nalgebra::DMatrix;

use super::{ReferencePoint, TranscribeError};
use crate::bspline::{BSplineBasis, BSplineError};
use crate::collocation::Lgl;
use crate::geometry::ConstraintForm;
use crate::model::{MAX_POSITIONS, Model, Scalar};
use crate::problem::Problem;

/// A setting the transcription cannot use, by field.
pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> TranscribeError {
    TranscribeError::Unsupported {
        field: field.into(),
        reason: reason.into(),
    }
}

/// `field` must be a finite point with `na` coordinates.
pub(crate) fn check_point(field: &str, r: &[f64], na: usize) -> Result<(), TranscribeError> {
    if r.len() != na {
        return Err(invalid(
            field,
            format!("needs {na} entries (got {})", r.len()),
        ));
    }
    if let Some(i) = r.iter().position(|x| !x.is_finite()) {
        return Err(invalid(format!("{field}[{i}]"), "must be finite"));
    }
    Ok(())
}

/// [`ReferencePoint::Auto`]: from the midpoint of `start` and `goal`, ten path
/// lengths (at least 10) along `(1, −1, 1)/√n_a`.
pub(crate) fn auto_reference(start: &[f64], goal: &[f64]) -> Vec<f64> {
    let na = start.len();
    let len = start
        .iter()
        .zip(goal)
        .map(|(a, b)| (b - a) * (b - a))
        .sum::<f64>()
        .sqrt();
    let dist = 10.0 * len.max(1.0);
    (0..na)
        .map(|c| {
            let sign = if c % 2 == 0 { 1.0 } else { -1.0 };
            0.5 * (start[c] + goal[c]) + sign * dist / (na as f64).sqrt()
        })
        .collect()
}

/// The entries of `m` row by row.
pub(crate) fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    m.transpose().as_slice().to_vec()
}

/// The clamped uniform B-spline basis of a spline prey on `τ ∈ [0, 1]`
/// (BVMC, spline fleets), its settings checked by name.
///
/// # Errors
///
/// [`TranscribeError::Unsupported`] naming `degree` (zero, or above
/// [`BSplineBasis::MAX_DEGREE`]) or `control_points` (fewer than `degree + 1`).
pub(crate) fn prey_spline(
    degree: usize,
    control_points: usize,
) -> Result<BSplineBasis, TranscribeError> {
    if degree == 0 {
        return Err(invalid(
            "degree",
            "must be at least 1: the flat map needs the prey's velocity",
        ));
    }
    BSplineBasis::uniform(degree, control_points, 0.0, 1.0).map_err(basis_error)
}

/// A basis that cannot be built, named by the setting that caused it.
fn basis_error(e: BSplineError) -> TranscribeError {
    match e {
        BSplineError::DegreeTooHigh { .. } => invalid("degree", e.to_string()),
        BSplineError::TooFewControlPoints { .. } => invalid("control_points", e.to_string()),
        other => invalid("degree", other.to_string()),
    }
}

/// Component-major values (`values[c n + k]`, `n_a` components) node by
/// node, `[k][c]`: how a [`Solution`](crate::solution::Solution) reports
/// positions, prey and control points.
pub(crate) fn node_major(values: &[f64], na: usize) -> Vec<Vec<f64>> {
    let n = values.len() / na;
    (0..n)
        .map(|k| (0..na).map(|c| values[c * n + k]).collect())
        .collect()
}

/// The LGL nodes on the normalized time `τ ∈ [0, 1]`.
#[derive(Debug, Clone)]
pub struct Grid {
    /// `N`: the nodes are `0..=N`.
    pub n: usize,
    /// `τ_k`, exactly 0 and 1 at the ends.
    pub tau: Vec<f64>,
    /// LGL quadrature weights on `[−1, 1]`.
    pub weights: Vec<f64>,
    /// The differentiation matrix on `[−1, 1]` (the lemmas of Ch. 3 pair it
    /// with `s = 2/(t_f − t_0)`).
    pub d: DMatrix<f64>,
    /// `d/dτ = 2 D` (the lemmas of Ch. 5 pair it with `Δt`).
    pub d_tau: DMatrix<f64>,
    /// `I`, `D_τ` and `D_τ²` row-major: the nodal values of a function and
    /// of its first two `τ`-derivatives as linear maps of its nodal values.
    pub nodal: [Vec<f64>; 3],
}

/// What every parameterization needs of the problem, settled before it is
/// built: the grid, the boundary conditions and the reference point's guess.
#[derive(Debug, Clone)]
pub struct Frame {
    pub grid: Grid,
    pub na: usize,
    pub t0: f64,
    pub tf_guess: f64,
    pub start: Vec<f64>,
    /// The goal at `t = 0` of a moving target (plus `drift t_f`).
    pub goal: Vec<f64>,
    pub drift: Option<Vec<f64>>,
    /// The reference point, or an optimized one's starting value.
    pub ref_guess: Vec<f64>,
    pub optimized_reference: bool,
    /// The middle of the start and the guessed goal, and the reference
    /// point's starting distance from it ([`Frame::pcp_factor`]).
    center: Vec<f64>,
    center_distance: f64,
    /// Prescribed initial and final velocities.
    pub velocity: [Option<Vec<f64>>; 2],
    /// Headings with free speed at the ends.
    pub heading: [Option<f64>; 2],
    /// How the obstacle rows are written (default [`ConstraintForm::Squared`]).
    pub obstacle_form: ConstraintForm,
}

impl Frame {
    /// Checks what every VMC method needs (start and goal positions, enough
    /// nodes, a valid reference point, planar positions for a heading) and
    /// builds the grid. `method` names the method in the errors.
    pub(crate) fn new<M: Model>(
        problem: &Problem<M>,
        nodes: usize,
        reference: &ReferencePoint,
        method: &str,
    ) -> Result<Self, TranscribeError> {
        let na = problem.dims().n_a;
        let start = problem.initial().position.clone().ok_or_else(|| {
            invalid(
                "initial.position",
                format!("{method} needs a start position"),
            )
        })?;
        let goal =
            problem.terminal().position.clone().ok_or_else(|| {
                invalid("final.position", format!("{method} needs a goal position"))
            })?;
        let min = problem.min_nodes().max(2);
        if nodes < min {
            return Err(TranscribeError::TooFewNodes {
                nodes,
                min,
                reason: " for the boundary conditions",
            });
        }
        let n = nodes - 1;
        let lgl = Lgl::new(n)?;
        let d = lgl.differentiation_matrix().clone();
        let d_tau = &d * 2.0;
        let nodal = [
            DMatrix::identity(n + 1, n + 1),
            d_tau.clone(),
            &d_tau * &d_tau,
        ];
        let nodal = nodal.map(|m| row_major(&m));
        let mut tau: Vec<f64> = lgl.nodes().iter().map(|x| 0.5 * (x + 1.0)).collect();
        // exact end points: the boundary conditions (and a clamped spline) hold there
        tau[0] = 0.0;
        tau[n] = 1.0;
        let grid = Grid {
            n,
            tau,
            weights: lgl.weights().to_vec(),
            d,
            d_tau,
            nodal,
        };
        let drift = problem.terminal().drift.clone();
        let tf_guess = problem.final_time().guess();
        let goal_guess: Vec<f64> = match &drift {
            Some(w) => goal.iter().zip(w).map(|(p, w)| p + w * tf_guess).collect(),
            None => goal.clone(),
        };
        let ref_guess = match reference {
            ReferencePoint::Auto => auto_reference(&start, &goal_guess),
            ReferencePoint::Fixed(r) | ReferencePoint::Optimized(r) => {
                check_point("reference", r, na)?;
                r.clone()
            }
        };
        let heading = [problem.initial().heading, problem.terminal().heading];
        if heading.iter().any(Option::is_some) && na != 2 {
            return Err(invalid("initial.heading", "a heading needs n_a = 2"));
        }
        let center: Vec<f64> = (0..na).map(|c| 0.5 * (start[c] + goal_guess[c])).collect();
        let center_distance = ref_guess
            .iter()
            .zip(&center)
            .map(|(r, c)| (r - c) * (r - c))
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        Ok(Self {
            grid,
            na,
            t0: problem.t0(),
            tf_guess,
            start,
            goal,
            drift,
            ref_guess,
            optimized_reference: matches!(reference, ReferencePoint::Optimized(_)),
            center,
            center_distance,
            velocity: [
                problem.initial().velocity.clone(),
                problem.terminal().velocity.clone(),
            ],
            heading,
            obstacle_form: ConstraintForm::default(),
        })
    }

    /// The number of nodes `N + 1`.
    pub fn np(&self) -> usize {
        self.grid.n + 1
    }

    /// The goal at final time `tf` (a moving target drifts).
    pub fn goal_at(&self, tf: f64) -> Vec<f64> {
        match &self.drift {
            Some(w) => self.goal.iter().zip(w).map(|(p, w)| p + w * tf).collect(),
            None => self.goal.clone(),
        }
    }

    /// A spline prey's `B`, `B'`, `B''` at the nodes: its values and first two
    /// `τ`-derivatives as linear maps of its control points, row-major
    /// `(N + 1) × n_control`.
    ///
    /// # Errors
    ///
    /// As [`prey_spline`], when the basis cannot be evaluated.
    pub fn spline_maps(&self, unit: &BSplineBasis) -> Result<[Vec<f64>; 3], TranscribeError> {
        let mats = unit.matrices(&self.grid.tau, 2).map_err(basis_error)?;
        Ok(std::array::from_fn(|j| row_major(&mats[j])))
    }

    /// The straight line from the start to `goal` at the nodes, uniform in
    /// `τ` (`[k][c]`): the dissertation's prey and first guess.
    pub fn line(&self, goal: &[f64]) -> Vec<Vec<f64>> {
        let start = &self.start;
        self.grid
            .tau
            .iter()
            .map(|&t| {
                (0..self.na)
                    .map(|c| start[c] + t * (goal[c] - start[c]))
                    .collect()
            })
            .collect()
    }

    /// The start and the guessed goal relative to the reference point's
    /// guess: what the lemma plans choose their component from.
    pub fn end_offsets(&self) -> (Vec<f64>, Vec<f64>) {
        let goal = self.goal_at(self.tf_guess);
        let r = &self.ref_guess;
        (
            (0..self.na).map(|c| self.start[c] - r[c]).collect(),
            (0..self.na).map(|c| goal[c] - r[c]).collect(),
        )
    }

    /// The mean distance of the prey `prey(k)` from the reference point's
    /// guess over the nodes (1 if zero): a PCP variable scaled by it moves its
    /// node by about one length unit.
    pub fn mean_distance(&self, prey: impl Fn(usize) -> Vec<f64>) -> f64 {
        let np = self.np();
        let mean = (0..np)
            .map(|k| {
                prey(k)
                    .iter()
                    .zip(&self.ref_guess)
                    .map(|(p, r)| (p - r) * (p - r))
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / np as f64;
        if mean > 0.0 { mean } else { 1.0 }
    }

    /// `∂v/∂z` of a PCP variable: `1/pcp_scale` for a fixed reference point;
    /// for an optimized one scaled by `D_0/D(r_ref)`, `D` the reference
    /// point's distance from the middle of the path, so that a PCP variable is
    /// a displacement in length units whatever the reference point's
    /// distance. The path depends on the reference point through
    /// `(v − 1)(r_p − r_ref)` with `v ≈ 1`, so its distance only scales the
    /// PCPs' effect: without this scaling the distance and the PCPs form a
    /// curved valley (`(v − 1) D` constant) along which the SQP crawls.
    pub fn pcp_factor<T: Scalar>(&self, pcp_scale: f64, r_ref: &[T]) -> T {
        let base = T::from(1.0 / pcp_scale);
        if !self.optimized_reference {
            return base;
        }
        let d2 = r_ref
            .iter()
            .zip(&self.center)
            .fold(T::from(0.0), |acc, (&r, &c)| acc + (r - c) * (r - c));
        base * self.center_distance / d2.sqrt()
    }

    /// The prescribed velocities as `T`, on the stack (`n_a` entries used).
    pub fn velocities<T: Scalar>(&self) -> [Option<[T; MAX_POSITIONS]>; 2] {
        self.velocity.each_ref().map(|given| {
            given.as_ref().map(|a| {
                let mut out = [T::from(0.0); MAX_POSITIONS];
                out.iter_mut().zip(a).for_each(|(x, &y)| *x = T::from(y));
                out
            })
        })
    }
}
