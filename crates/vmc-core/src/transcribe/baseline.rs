//! The full-space baseline: LGL collocation of states and controls (Sec. 3.4).
//!
//! With `N + 1` LGL nodes `τ_k` on `[−1, 1]`, times `t_k = t_0 + (t_f − t_0)(τ_k + 1)/2`
//! and `h = (t_f − t_0)/2`, the NLP is
//!
//! ```text
//! variables  X = [x_0, u_0, x_1, u_1, …, x_N, u_N, t_f]        (t_f only if free)
//! min        Φ(x_N, t_f) + h Σ_k w_k L(x_k, u_k, t_k)
//! s.t.       Σ_j D_kj x_j − h f(x_k, u_k, t_k) = 0     k = 0..N    (defects)
//!            boundary conditions                                    (equalities)
//!            g_j(r_k) ≤ 0                              every node and obstacle
//!            g_j(r_k, t_k) ≤ 0                         every node and moving disc
//!            state, control and t_f bounds                          (variable bounds)
//! ```
//!
//! Variables are node-major so that each defect row touches one state column of
//! every node (the constant entries of `D`) plus the dense local block of its own
//! node and `t_f`: the Jacobian is block-sparse, and the Lagrangian Hessian is
//! block-diagonal with one `(n + m + 1)²` block per node (coupled only through
//! `t_f`).
//!
//! Boundary conditions are equality constraints (counted in Table 3.1's `l`):
//! positions `x_a(t_0) = r_0` and `x_a(t_f) = p + w t_f`, velocities
//! `f_a(x, u, t) = ṙ₀` (the dynamics at the end node), and headings — for a
//! model with a `theta` state `θ(t_0) = θ₀`, otherwise `ṙ ∥ (cos θ₀, sin θ₀)` as
//! an equality plus "pointing forward" as an inequality.
//!
//! # Derivatives
//!
//! Everything nonlinear is local to a node: the defect's `−h f(x_k, u_k, t_k)`, the
//! running cost, the obstacle constraints and the end-point conditions are
//! functions of `(x_k, u_k, t_f)` only. Their first derivatives come from one
//! forward-mode [`Dual64`] pass per local direction, their second derivatives
//! (for the exact Lagrangian Hessian) from one [`HyperDual64`] pass per pair of
//! local directions of the node's Lagrangian part; the `D` entries are constant.
//! All scratch space is allocated when the NLP is built.
//!
//! # Meshes
//!
//! On a [`Mesh`] of `K` intervals `[s_i, s_{i+1}]` of normalized time, each
//! interval has its own LGL rule: its nodes map to
//! `t = t_0 + (t_f − t_0)(s_i + Δs_i (τ + 1)/2)`, its defects use its own `D`
//! and `h Δs_i`, its quadrature is `h Δs_i Σ_k w_k L_k`. Every interval has a
//! node at each of its ends, so an inner boundary carries two nodes with
//! their own variables: the continuity rows `x_last(i) − x_first(i+1) = 0`
//! (after the defects) tie the states, the controls may jump. The obstacle
//! and moving-disc rows skip the second node of a boundary (the same point,
//! by continuity: a repeated row would only make the active constraints
//! linearly dependent). The one-interval mesh is the global rule above,
//! evaluated in the same order to the bit.

use num_dual::{Dual64, HyperDual64};

use super::rates::RateRows;
use super::{
    Dimensions, Guess, TranscribeError, TranscribedNlp, Transcription, guess_at, guess_final_time,
};
use crate::collocation::Lgl;
use crate::geometry::{ConstraintForm, moving_disc_constraints};
use crate::mesh::Mesh;
use crate::model::{Model, Scalar};
use crate::nlp::{Dims, EvalError, HessianMode, NlpProblem, Pattern, SqpResult};
use crate::problem::Problem;
use crate::solution::{MethodData, Multipliers, Solution, SolveStats};

/// The full-space LGL baseline transcription (Sec. 3.4, Table 3.1).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Baseline {}

impl Baseline {
    /// The baseline transcription.
    pub fn new() -> Self {
        Self {}
    }
}

impl<M: Model + Clone> Transcription<M> for Baseline {
    type Nlp = BaselineNlp<M>;

    fn name(&self) -> &'static str {
        "baseline"
    }

    fn transcribe_with(
        &self,
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<BaselineNlp<M>, TranscribeError> {
        BaselineNlp::new(problem, nodes, guess, form)
    }
}

/// An equality boundary condition after the defects.
#[derive(Debug, Clone, Copy)]
enum Bc {
    /// `X[var] − value = 0`.
    Fix { var: usize, value: f64 },
    /// `X[var] − value − drift · t_f = 0` (moving target).
    Target { var: usize, value: f64, drift: f64 },
    /// `f_comp(x_k, u_k, t_k) − value = 0` at end node `node`.
    Velocity {
        node: usize,
        comp: usize,
        value: f64,
    },
    /// `f_1 cos θ − f_0 sin θ = 0` at end node `node`.
    HeadingDir { node: usize, theta: f64 },
}

impl Bc {
    fn local_node(&self) -> Option<usize> {
        match *self {
            Bc::Velocity { node, .. } | Bc::HeadingDir { node, .. } => Some(node),
            _ => None,
        }
    }

    fn local<T: Scalar>(&self, f: &[T]) -> T {
        match *self {
            Bc::Velocity { comp, value, .. } => f[comp] - value,
            Bc::HeadingDir { theta, .. } => {
                let (s, c) = theta.sin_cos();
                f[1] * c - f[0] * s
            }
            Bc::Fix { .. } | Bc::Target { .. } => T::from(0.0),
        }
    }
}

/// `−(f_0 cos θ + f_1 sin θ) ≤ 0` at end node `node` (the heading points forward).
#[derive(Debug, Clone, Copy)]
struct Forward {
    node: usize,
    theta: f64,
}

impl Forward {
    fn local<T: Scalar>(&self, f: &[T]) -> T {
        let (s, c) = self.theta.sin_cos();
        -(f[0] * c + f[1] * s)
    }
}

#[derive(Debug, Default)]
struct Scratch {
    /// Unscaled variables.
    x: Vec<f64>,
    f: Vec<f64>,
    z_d: Vec<Dual64>,
    f_d: Vec<Dual64>,
    z_h: Vec<HyperDual64>,
    f_h: Vec<HyperDual64>,
    g_h: Vec<HyperDual64>,
    points: Vec<[f64; 2]>,
    g: Vec<f64>,
    grad: Vec<[f64; 2]>,
    /// Local Jacobian of `−h f` at one node: `n_x × d`, row-major.
    jq: Vec<f64>,
    /// Local gradients of the end-point conditions at one node: `rows × d`.
    jb: Vec<f64>,
    /// Moving-disc constraints of one node (f64, dual, hyper-dual).
    mv: Vec<f64>,
    mv_d: Vec<Dual64>,
    mv_h: Vec<HyperDual64>,
}

/// The NLP of the [`Baseline`] transcription.
#[derive(Debug)]
pub struct BaselineNlp<M: Model> {
    problem: Problem<M>,
    /// How the obstacle rows are written.
    form: ConstraintForm,
    nodes: usize,
    n_x: usize,
    n_z: usize,
    n_a: usize,
    n_obs: usize,
    /// Moving discs (rows after the heading rows: `k * n_mov + j`).
    n_mov: usize,
    /// Local directions per node: `n_z` (+1 for a free t_f).
    d: usize,
    free_tf: bool,
    tf_fixed: f64,
    t0: f64,
    n_var: usize,
    mesh: Mesh,
    /// First node of each interval, then the node count.
    offsets: Vec<usize>,
    /// Per node: its interval.
    interval: Vec<usize>,
    /// Per node: `t_k = h c_k + t_0` with `h = (t_f − t_0)/2`.
    c: Vec<f64>,
    /// Per node: its interval's `Δs_i` (the defect's `h Δs_i f`).
    ds: Vec<f64>,
    /// Per node: its rule's quadrature weight `w_k` (times `h Δs_i` in the cost).
    w: Vec<f64>,
    /// Each interval's differentiation matrix, row-major.
    dm: Vec<Vec<f64>>,
    /// The nodes that carry obstacle and moving-disc rows, in order.
    path_nodes: Vec<usize>,
    /// Per node: its index in `path_nodes`.
    path_row: Vec<Option<usize>>,
    /// Continuity rows (after the defects): `(K − 1) n_x`.
    m_cont: usize,
    bcs: Vec<Bc>,
    forward: Vec<Forward>,
    /// The control-rate rows, after the moving discs' rows.
    rates: RateRows,
    /// Each interval's `D_τ = 2 D_i / Δs_i` (row-major): the rates'
    /// differentiation matrix in `τ ∈ [0, 1]` of the whole horizon.
    ///
    /// Every node carries its own interval's rows, so an inner boundary
    /// bounds the rate from both sides: the left interval's derivative at
    /// its last node and the right one's at its first. Both one-sided
    /// derivatives of a rate-bounded control are bounded, and a row from one
    /// side only would leave the other interval's end free to steepen.
    d_tau: Vec<Vec<f64>>,
    m_def: usize,
    m_eq: usize,
    m_ineq: usize,
    jac_eq: Pattern,
    jac_ineq: Pattern,
    hess: Pattern,
    lb: Vec<f64>,
    ub: Vec<f64>,
    /// Variable scales, `X = scale ∘ Y`.
    scale: Vec<f64>,
    x0: Vec<f64>,
    has_lagrange: bool,
    s: Scratch,
}

impl<M: Model + Clone> BaselineNlp<M> {
    /// Builds the NLP of `problem` on `nodes` LGL points started from `guess`,
    /// with the obstacle rows in `form`.
    ///
    /// # Errors
    ///
    /// As [`Transcription::transcribe`].
    pub fn new(
        problem: &Problem<M>,
        nodes: usize,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<Self, TranscribeError> {
        let min = problem.min_nodes();
        if nodes < min {
            return Err(TranscribeError::TooFewNodes {
                nodes,
                min,
                reason: " for the boundary conditions",
            });
        }
        // The degree is checked by the LGL rule, with its own error.
        Lgl::new(nodes.saturating_sub(1))?;
        let mesh = Mesh::single(nodes)?;
        Self::on_mesh(problem, &mesh, guess, form)
    }

    /// Builds the NLP of `problem` on `mesh` (see the module docs) started
    /// from `guess`, with the obstacle rows in `form`.
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Mesh`] for an invalid mesh,
    /// [`TranscribeError::TooFewNodes`] when its distinct nodes are fewer than
    /// [`Problem::min_nodes`], else as [`Transcription::transcribe`].
    pub fn on_mesh(
        problem: &Problem<M>,
        mesh: &Mesh,
        guess: &Guess,
        form: ConstraintForm,
    ) -> Result<Self, TranscribeError> {
        mesh.validate()?;
        for (name, end) in [
            ("initial", problem.initial()),
            ("final", problem.terminal()),
        ] {
            if end.speed.is_some() {
                return Err(TranscribeError::Unsupported {
                    field: format!("{name}.speed"),
                    reason: "the baseline imposes no speed window; solve with a VMC method".into(),
                });
            }
        }
        let min = problem.min_nodes();
        if mesh.distinct_nodes() < min {
            return Err(TranscribeError::TooFewNodes {
                nodes: mesh.distinct_nodes(),
                min,
                reason: " for the boundary conditions",
            });
        }
        let nodes = mesh.nodes();
        let k_int = mesh.intervals();
        let mut rules: Vec<(usize, Lgl)> = Vec::new();
        let mut offsets = vec![0];
        let (mut interval, mut c, mut ds, mut w) = (vec![], vec![], vec![], vec![]);
        let mut dm: Vec<Vec<f64>> = Vec::with_capacity(k_int);
        for (i, &deg) in mesh.degrees().iter().enumerate() {
            let lgl = match rules.iter().position(|(d, _)| *d == deg) {
                Some(p) => &rules[p].1,
                None => {
                    rules.push((deg, Lgl::new(deg)?));
                    &rules[rules.len() - 1].1
                }
            };
            let (s_i, s_j) = (mesh.boundaries()[i], mesh.boundaries()[i + 1]);
            let span = s_j - s_i;
            for (k, (&tau, &wk)) in lgl.nodes().iter().zip(lgl.weights()).enumerate() {
                interval.push(i);
                // the ends exactly at the boundaries, so that a boundary's
                // two nodes have the same time
                c.push(if k == deg {
                    2.0 * s_j
                } else {
                    span * (tau + 1.0) + 2.0 * s_i
                });
                ds.push(span);
                // `h Δs_i` (from `time`) times `w_k`: the interval's quadrature
                w.push(wk);
            }
            let d = lgl.differentiation_matrix();
            let n = deg + 1;
            dm.push(
                (0..n)
                    .flat_map(|a| (0..n).map(move |b| d[(a, b)]))
                    .collect(),
            );
            offsets.push(offsets[i] + n);
        }
        // The second node of an inner boundary repeats the first's position.
        let path_nodes: Vec<usize> = (0..nodes)
            .filter(|&k| k == 0 || interval[k] == interval[k - 1])
            .collect();
        let mut path_row = vec![None; nodes];
        for (p, &k) in path_nodes.iter().enumerate() {
            path_row[k] = Some(p);
        }
        let n_path = path_nodes.len();
        let dims = problem.dims();
        let (n_x, n_u, n_a) = (dims.n_x, dims.n_u, dims.n_a);
        let n_z = n_x + n_u;
        let n_obs = problem.obstacles().len();
        let n_mov = problem.moving_obstacles().len();
        let free_tf = problem.final_time().is_free();
        let d = n_z + usize::from(free_tf);
        let n_var = nodes * n_z + usize::from(free_tf);
        let tf_var = n_var.wrapping_sub(1);
        let last = nodes - 1;

        // Boundary conditions, in a fixed documented order: initial position,
        // velocity, heading; final position, velocity, heading.
        let mut bcs = Vec::new();
        let mut forward = Vec::new();
        for (node, end) in [(0, problem.initial()), (last, problem.terminal())] {
            if let Some(p) = &end.position {
                for (i, &v) in p.iter().enumerate() {
                    let var = node * n_z + i;
                    match (&end.drift, free_tf) {
                        (Some(w), true) => bcs.push(Bc::Target {
                            var,
                            value: v,
                            drift: w[i],
                        }),
                        (Some(w), false) => bcs.push(Bc::Fix {
                            var,
                            value: v + w[i] * problem.final_time().guess(),
                        }),
                        (None, _) => bcs.push(Bc::Fix { var, value: v }),
                    }
                }
            }
            if let Some(v) = &end.velocity {
                for (comp, &value) in v.iter().enumerate() {
                    bcs.push(Bc::Velocity { node, comp, value });
                }
            }
            if let Some(theta) = end.heading {
                match problem.heading_state() {
                    Some(h) => bcs.push(Bc::Fix {
                        var: node * n_z + h,
                        value: theta,
                    }),
                    None => {
                        bcs.push(Bc::HeadingDir { node, theta });
                        forward.push(Forward { node, theta });
                    }
                }
            }
        }
        let m_def = nodes * n_x;
        let rates = RateRows::new(problem.control_rate_bounds(), nodes);
        // A bounded rate makes the control continuous: without these rows
        // an interval boundary would let it jump, a rate no row sees.
        let n_cu = rates.controls.len();
        let m_cont = (k_int - 1) * (n_x + n_cu);
        let m_eq = m_def + m_cont + bcs.len();
        let m_ineq = n_path * n_obs + forward.len() + n_path * n_mov + rates.len();

        // Global index of local direction `a` at node `k`.
        let g = |k: usize, a: usize| if a < n_z { k * n_z + a } else { tf_var };
        let (mut re, mut ce) = (Vec::new(), Vec::new());
        for k in 0..nodes {
            let iv = offsets[interval[k]]..offsets[interval[k] + 1];
            for i in 0..n_x {
                let row = k * n_x + i;
                for j in iv.clone() {
                    re.push(row);
                    ce.push(j * n_z + i);
                }
                for a in 0..d {
                    re.push(row);
                    ce.push(g(k, a));
                }
            }
        }
        let cont_vars: Vec<usize> = (0..n_x)
            .chain(rates.controls.iter().map(|&j| n_x + j))
            .collect();
        for (b, &first) in offsets[1..k_int].iter().enumerate() {
            for (i, &a) in cont_vars.iter().enumerate() {
                re.extend([m_def + b * cont_vars.len() + i; 2]);
                ce.extend([(first - 1) * n_z + a, first * n_z + a]);
            }
        }
        for (r, bc) in bcs.iter().enumerate() {
            let row = m_def + m_cont + r;
            match *bc {
                Bc::Fix { var, .. } => {
                    re.push(row);
                    ce.push(var);
                }
                Bc::Target { var, .. } => {
                    re.extend([row, row]);
                    ce.extend([var, tf_var]);
                }
                Bc::Velocity { node, .. } | Bc::HeadingDir { node, .. } => {
                    for a in 0..d {
                        re.push(row);
                        ce.push(g(node, a));
                    }
                }
            }
        }
        let (mut ri, mut ci) = (Vec::new(), Vec::new());
        for (p, &k) in path_nodes.iter().enumerate() {
            for j in 0..n_obs {
                ri.extend([p * n_obs + j; 2]);
                ci.extend([k * n_z, k * n_z + 1]);
            }
        }
        for (r, fw) in forward.iter().enumerate() {
            for a in 0..d {
                ri.push(n_path * n_obs + r);
                ci.push(g(fw.node, a));
            }
        }
        // A moving disc's row at node k depends on r_k and, through t_k, on t_f.
        let mov0 = n_path * n_obs + forward.len();
        for (p, &k) in path_nodes.iter().enumerate() {
            for j in 0..n_mov {
                ri.extend([mov0 + p * n_mov + j; 2]);
                ci.extend([k * n_z, k * n_z + 1]);
                if free_tf {
                    ri.push(mov0 + p * n_mov + j);
                    ci.push(tf_var);
                }
            }
        }
        // A rate row depends on its control at every node of its interval
        // (and on t_f).
        let rate0 = mov0 + n_path * n_mov;
        for (r, row) in rates.rows.iter().enumerate() {
            let j = rates.controls[row.control];
            for l in offsets[interval[row.node]]..offsets[interval[row.node] + 1] {
                ri.push(rate0 + r);
                ci.push(l * n_z + n_x + j);
            }
            if free_tf {
                ri.push(rate0 + r);
                ci.push(tf_var);
            }
        }
        let (mut rh, mut ch) = (Vec::new(), Vec::new());
        for k in 0..nodes {
            for a in 0..d {
                for b in 0..=a {
                    rh.push(g(k, a));
                    ch.push(g(k, b));
                }
            }
        }

        let mut lb = vec![f64::NEG_INFINITY; n_var];
        let mut ub = vec![f64::INFINITY; n_var];
        for k in 0..nodes {
            let bounds = problem
                .state_bounds()
                .iter()
                .chain(problem.control_bounds());
            for (a, b) in bounds.enumerate() {
                lb[k * n_z + a] = b.lower;
                ub[k * n_z + a] = b.upper;
            }
        }
        let t0 = problem.t0();
        let tf_guess = problem.final_time().guess();
        if free_tf {
            let (lo, hi) = problem.final_time().bounds();
            lb[tf_var] = lo;
            ub[tf_var] = hi;
        }

        // Starting point.
        let guess_tf = guess_final_time(problem, guess, f64::EPSILON * t0.abs().max(1.0));
        // Each interval's times from its rule, as the one-interval rule gives them.
        let mut times = Vec::with_capacity(nodes);
        let at = |i: usize| match i {
            0 => t0,
            i if i == k_int => guess_tf,
            i => t0 + (guess_tf - t0) * mesh.boundaries()[i],
        };
        for (i, &deg) in mesh.degrees().iter().enumerate() {
            let rule = &rules[rules.iter().position(|(d, _)| *d == deg).unwrap_or(0)].1;
            times.extend(rule.times(at(i), at(i + 1))?);
        }
        let (xs, us) = guess_at(problem, guess, &times)?;
        let mut x0 = vec![0.0; n_var];
        for k in 0..nodes {
            x0[k * n_z..k * n_z + n_x].copy_from_slice(&xs[k]);
            x0[k * n_z + n_x..(k + 1) * n_z].copy_from_slice(&us[k]);
        }
        if free_tf {
            x0[tf_var] = guess_tf;
        }

        // Scale of each local variable: its bound's magnitude if both ends are
        // finite, else the guess's largest magnitude (at least 1); t_f by its guess.
        let mut scale = vec![1.0; n_var];
        let bounds: Vec<_> = problem
            .state_bounds()
            .iter()
            .chain(problem.control_bounds())
            .collect();
        for (a, b) in bounds.iter().enumerate() {
            let sa = if b.lower.is_finite() && b.upper.is_finite() && b.upper > b.lower {
                b.lower.abs().max(b.upper.abs())
            } else {
                (0..nodes)
                    .map(|k| x0[k * n_z + a].abs())
                    .fold(1.0, f64::max)
            };
            for k in 0..nodes {
                scale[k * n_z + a] = sa;
            }
        }
        if free_tf {
            scale[tf_var] = (guess_tf - t0).abs().max(1.0);
        }
        let x0: Vec<f64> = x0.iter().zip(&scale).map(|(x, s)| x / s).collect();
        // du/dt = (2 / Δs_i) Σ_l D_i[k, l] u_l / (t_f − t_0) on interval i.
        let d_tau = dm
            .iter()
            .zip(mesh.boundaries().windows(2))
            .map(|(d, s)| d.iter().map(|v| 2.0 * v / (s[1] - s[0])).collect())
            .collect();
        let zero_d = Dual64::from(0.0);
        let zero_h = HyperDual64::from(0.0);
        let n_end_rows = bcs.len() + forward.len();
        Ok(Self {
            has_lagrange: !problem.cost().lagrange.is_empty(),
            problem: problem.clone(),
            form,
            nodes,
            n_x,
            n_z,
            n_a,
            n_obs,
            n_mov,
            d,
            free_tf,
            tf_fixed: tf_guess,
            t0,
            n_var,
            mesh: mesh.clone(),
            offsets,
            interval,
            c,
            ds,
            w,
            dm,
            path_nodes,
            path_row,
            m_cont,
            bcs,
            forward,
            rates,
            d_tau,
            m_def,
            m_eq,
            m_ineq,
            jac_eq: Pattern::new(re, ce),
            jac_ineq: Pattern::new(ri, ci),
            hess: Pattern::new(rh, ch),
            lb,
            ub,
            scale,
            x0,
            s: Scratch {
                x: vec![0.0; n_var],
                f: vec![0.0; n_x],
                z_d: vec![zero_d; n_z],
                f_d: vec![zero_d; n_x],
                z_h: vec![zero_h; n_z],
                f_h: vec![zero_h; n_x],
                g_h: vec![zero_h; n_obs],
                points: vec![[0.0; 2]; if n_obs > 0 { n_path } else { 0 }],
                g: vec![0.0; n_path * n_obs],
                grad: vec![[0.0; 2]; n_path * n_obs],
                jq: vec![0.0; n_x * d],
                jb: vec![0.0; n_end_rows * d],
                mv: vec![0.0; n_mov],
                mv_d: vec![zero_d; n_mov],
                mv_h: vec![zero_h; n_mov],
            },
        })
    }
}

impl<M: Model> BaselineNlp<M> {
    /// The problem this NLP transcribes.
    pub fn problem(&self) -> &Problem<M> {
        &self.problem
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The mesh it is built on.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Where the positions are: the variables per node (node `k`'s position
    /// is `k n_z .. k n_z + n_a`), the final time's index when it is free,
    /// and the variables' scales (`X = scale ∘ Y`).
    pub(super) fn position_layout(&self) -> (usize, Option<usize>, &[f64]) {
        let tf = self.free_tf.then(|| self.n_var - 1);
        (self.n_z, tf, &self.scale)
    }

    fn tf(&self, x: &[f64]) -> f64 {
        if self.free_tf {
            x[self.n_var - 1]
        } else {
            self.tf_fixed
        }
    }

    /// `h Δs_i` (the half-length of node `k`'s interval, `h = (t_f − t_0)/2`)
    /// and `t_k`, generic.
    fn time<T: Scalar>(&self, k: usize, tf: T) -> (T, T) {
        let h = (tf - self.t0) * 0.5;
        (h * self.ds[k], h * self.c[k] + self.t0)
    }

    /// The local objective part at node `k`: `h w_k L_k` (+ Mayer at the last node).
    fn local_objective<T: Scalar>(&self, k: usize, z: &[T], tf: T) -> T {
        let (h, t) = self.time(k, tf);
        let cost = self.problem.cost();
        let (x, u) = z.split_at(self.n_x);
        let mut v = if self.has_lagrange {
            h * self.w[k] * cost.lagrange_value(x, u, t)
        } else {
            T::from(0.0)
        };
        if k + 1 == self.nodes {
            v += cost.mayer_value(x, tf, self.t0);
        }
        v
    }

    fn seed_dual(&self, k: usize, x: &[f64], a: usize, z: &mut [Dual64]) -> Dual64 {
        let zk = &x[k * self.n_z..(k + 1) * self.n_z];
        for (i, (zi, &v)) in z.iter_mut().zip(zk).enumerate() {
            *zi = Dual64::new(v, if i == a { 1.0 } else { 0.0 });
        }
        Dual64::new(self.tf(x), if a == self.n_z { 1.0 } else { 0.0 })
    }

    fn seed_hyper(
        &self,
        k: usize,
        x: &[f64],
        a: usize,
        b: usize,
        z: &mut [HyperDual64],
    ) -> HyperDual64 {
        let zk = &x[k * self.n_z..(k + 1) * self.n_z];
        let e = |i: usize, j: usize| if i == j { 1.0 } else { 0.0 };
        for (i, (zi, &v)) in z.iter_mut().zip(zk).enumerate() {
            *zi = HyperDual64::new(v, e(i, a), e(i, b), 0.0);
        }
        let n = self.n_z;
        HyperDual64::new(self.tf(x), e(n, a), e(n, b), 0.0)
    }

    /// The moving-disc rows of a point `r` at node time `t`.
    fn moving_rows<T: Scalar>(&self, r: [T; 2], t: T, out: &mut [T]) {
        moving_disc_constraints(
            self.problem.moving_obstacles(),
            r,
            t,
            self.problem.obstacles().vehicle_radius(),
            self.form,
            out,
        );
    }

    /// Fills `s.points` with the positions of the path nodes.
    fn positions(&self, x: &[f64], points: &mut [[f64; 2]]) {
        for (p, &k) in points.iter_mut().zip(&self.path_nodes) {
            *p = [x[k * self.n_z], x[k * self.n_z + 1]];
        }
    }

    fn end_rows(&self, node: usize) -> impl Iterator<Item = usize> + '_ {
        let nb = self.bcs.len();
        (0..nb)
            .filter(move |&r| self.bcs[r].local_node() == Some(node))
            .chain(
                (0..self.forward.len())
                    .filter(move |&r| self.forward[r].node == node)
                    .map(move |r| nb + r),
            )
    }

    fn end_value<T: Scalar>(&self, row: usize, f: &[T]) -> T {
        let nb = self.bcs.len();
        if row < nb {
            self.bcs[row].local(f)
        } else {
            self.forward[row - nb].local(f)
        }
    }

    /// Assembles the [`Solution`] at `x` with the SQP's `result`, with the
    /// dense check on `samples` samples where they are given.
    fn build_solution(
        &mut self,
        result: &SqpResult,
        samples: Option<usize>,
    ) -> Result<Solution, TranscribeError> {
        let x: Vec<f64> = result
            .x
            .iter()
            .zip(&self.scale)
            .map(|(y, s)| y * s)
            .collect();
        let x = &x[..];
        let tf = self.tf(x);
        let cost = self.objective_p(x).unwrap_or(result.f);
        let model = self.problem.model();
        let t0 = self.t0;
        let times = mesh_times(&self.c, t0, tf);
        let (mut states, mut controls, mut positions, mut velocities) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut f = vec![0.0; self.n_x];
        for (k, &t) in times.iter().enumerate() {
            let z = &x[k * self.n_z..(k + 1) * self.n_z];
            let (xk, uk) = z.split_at(self.n_x);
            model.dynamics(xk, uk, t, &mut f);
            states.push(xk.to_vec());
            controls.push(uk.to_vec());
            positions.push(xk[..self.n_a].to_vec());
            velocities.push(f[..self.n_a].to_vec());
        }
        let split = |v: &[f64], per: usize, count: usize| -> Vec<Vec<f64>> {
            if per == 0 || v.len() < per * count {
                return vec![Vec::new(); count];
            }
            v[..per * count].chunks(per).map(<[f64]>::to_vec).collect()
        };
        // The second node of a boundary has no obstacle rows: zero multipliers.
        let path_rows = split(&result.mu_ineq, self.n_obs, self.path_nodes.len());
        let multipliers = Multipliers {
            dynamics: split(&result.lambda_eq, self.n_x, self.nodes),
            path: self
                .path_row
                .iter()
                .map(|p| p.map_or_else(|| vec![0.0; self.n_obs], |p| path_rows[p].clone()))
                .collect(),
            boundary: result
                .lambda_eq
                .get(self.m_def + self.m_cont..)
                .map_or_else(Vec::new, <[f64]>::to_vec),
        };
        let mut sol = Solution {
            method: "baseline".into(),
            status: result.status,
            message: result.message.clone(),
            cost,
            t0,
            tf,
            times,
            state_names: model.state_names(),
            control_names: model.control_names(),
            states,
            controls,
            positions,
            velocities,
            multipliers,
            stats: SolveStats::from_sqp(result),
            dimensions: self.dimensions(),
            check: Default::default(),
            extras: MethodData::None,
            intervals: if self.mesh.intervals() > 1 {
                self.mesh.interval_nodes()
            } else {
                Vec::new()
            },
            refinement: Vec::new(),
        };
        if let Some(samples) = samples
            && x.iter().all(|v| v.is_finite())
            && tf > t0
        {
            sol.run_check(&self.problem, samples)?;
        }
        Ok(sol)
    }
}

impl<M: Model> BaselineNlp<M> {
    /// Unscaled `X = scale ∘ Y`, in the reused scratch buffer.
    fn unscale(&mut self, y: &[f64]) -> Vec<f64> {
        let mut x = std::mem::take(&mut self.s.x);
        for ((x, y), s) in x.iter_mut().zip(y).zip(&self.scale) {
            *x = y * s;
        }
        x
    }

    fn objective_p(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let tf = self.tf(x);
        let mut v = 0.0;
        for k in 0..self.nodes {
            if self.has_lagrange || k + 1 == self.nodes {
                v += self.local_objective(k, &x[k * self.n_z..(k + 1) * self.n_z], tf);
            }
        }
        Ok(v)
    }

    fn gradient_p(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        grad.fill(0.0);
        let mut z = std::mem::take(&mut self.s.z_d);
        for k in 0..self.nodes {
            if !(self.has_lagrange || k + 1 == self.nodes) {
                continue;
            }
            for a in 0..self.d {
                let tf = self.seed_dual(k, x, a, &mut z);
                let v = self.local_objective(k, &z, tf);
                let col = if a < self.n_z {
                    k * self.n_z + a
                } else {
                    self.n_var - 1
                };
                grad[col] += v.eps;
            }
        }
        self.s.z_d = z;
        Ok(())
    }

    fn constraints_p(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let tf = self.tf(x);
        let (n_x, n_z, nodes) = (self.n_x, self.n_z, self.nodes);
        let (n_path, bc0) = (self.path_nodes.len(), self.m_def + self.m_cont);
        let mut f = std::mem::take(&mut self.s.f);
        for k in 0..nodes {
            let (h, t) = self.time(k, tf);
            let z = &x[k * n_z..(k + 1) * n_z];
            self.problem
                .model()
                .dynamics(&z[..n_x], &z[n_x..], t, &mut f);
            let (iv, off) = (self.interval[k], self.offsets[self.interval[k]]);
            let n = self.offsets[iv + 1] - off;
            let row_k = k - off;
            for i in 0..n_x {
                let row = &self.dm[iv][row_k * n..(row_k + 1) * n];
                let dx: f64 = row
                    .iter()
                    .enumerate()
                    .map(|(j, d)| d * x[(off + j) * n_z + i])
                    .sum();
                c_eq[k * n_x + i] = dx - h * f[i];
            }
            for r in self.end_rows(k) {
                let v = self.end_value(r, &f);
                if r < self.bcs.len() {
                    c_eq[bc0 + r] = v;
                } else {
                    c_ineq[n_path * self.n_obs + r - self.bcs.len()] = v;
                }
            }
        }
        let n_c = n_x + self.rates.controls.len();
        for (b, &first) in self.offsets[1..self.mesh.intervals()].iter().enumerate() {
            let vars = (0..n_x).chain(self.rates.controls.iter().map(|&j| n_x + j));
            for (i, a) in vars.enumerate() {
                c_eq[self.m_def + b * n_c + i] = x[(first - 1) * n_z + a] - x[first * n_z + a];
            }
        }
        for (r, bc) in self.bcs.iter().enumerate() {
            match *bc {
                Bc::Fix { var, value } => c_eq[bc0 + r] = x[var] - value,
                Bc::Target { var, value, drift } => c_eq[bc0 + r] = x[var] - value - drift * tf,
                _ => {}
            }
        }
        self.s.f = f;
        if self.n_obs > 0 {
            let mut pts = std::mem::take(&mut self.s.points);
            self.positions(x, &mut pts);
            let m = n_path * self.n_obs;
            self.problem
                .obstacles()
                .constraints(&pts, self.form, &mut c_ineq[..m], None);
            self.s.points = pts;
        }
        if self.n_mov > 0 {
            let mov0 = n_path * self.n_obs + self.forward.len();
            let mut mv = std::mem::take(&mut self.s.mv);
            for (p, &k) in self.path_nodes.iter().enumerate() {
                let (_, t) = self.time(k, tf);
                let r = [x[k * n_z], x[k * n_z + 1]];
                self.moving_rows(r, t, &mut mv);
                c_ineq[mov0 + p * self.n_mov..mov0 + (p + 1) * self.n_mov].copy_from_slice(&mv);
            }
            self.s.mv = mv;
        }
        if self.rates.len() > 0 {
            let rate0 = self.m_ineq - self.rates.len();
            let dt = tf - self.t0;
            for (o, row) in c_ineq[rate0..].iter_mut().zip(&self.rates.rows) {
                let rate = self.rate_sum(x, row.node, self.rates.controls[row.control]) / dt;
                *o = row.sign * (rate - row.bound);
            }
        }
        Ok(())
    }

    /// Node `k`'s row of its interval's `D_τ` and the interval's first node.
    fn d_tau_row(&self, k: usize) -> (&[f64], usize) {
        let (iv, off) = (self.interval[k], self.offsets[self.interval[k]]);
        let n = self.offsets[iv + 1] - off;
        (&self.d_tau[iv][(k - off) * n..(k - off + 1) * n], off)
    }

    /// `Σ_l D_τ[k, l] u_j,l`: the `τ`-derivative of control `j` at node `k`.
    fn rate_sum(&self, x: &[f64], k: usize, j: usize) -> f64 {
        let n_z = self.n_z;
        let (row, off) = self.d_tau_row(k);
        row.iter()
            .enumerate()
            .map(|(l, d)| d * x[(off + l) * n_z + self.n_x + j])
            .sum()
    }

    fn jacobian_values_p(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let (n_x, nodes, d) = (self.n_x, self.nodes, self.d);
        let mut s = std::mem::take(&mut self.s);
        let mut pos = 0;
        // Local gradients of end rows, indexed by row (bcs then forward).
        for k in 0..nodes {
            for a in 0..d {
                let tf = self.seed_dual(k, x, a, &mut s.z_d);
                let (h, t) = self.time(k, tf);
                self.problem
                    .model()
                    .dynamics(&s.z_d[..n_x], &s.z_d[n_x..], t, &mut s.f_d);
                for i in 0..n_x {
                    s.jq[i * d + a] = (-(h * s.f_d[i])).eps;
                }
                if k == 0 || k + 1 == nodes {
                    for r in self.end_rows(k) {
                        s.jb[r * d + a] = self.end_value(r, &s.f_d).eps;
                    }
                }
            }
            let (iv, off) = (self.interval[k], self.offsets[self.interval[k]]);
            let n = self.offsets[iv + 1] - off;
            let row_k = k - off;
            for i in 0..n_x {
                let row = &self.dm[iv][row_k * n..(row_k + 1) * n];
                jac_eq[pos..pos + n].copy_from_slice(row);
                pos += n;
                jac_eq[pos..pos + d].copy_from_slice(&s.jq[i * d..(i + 1) * d]);
                pos += d;
            }
        }
        for _ in 0..self.m_cont {
            jac_eq[pos] = 1.0;
            jac_eq[pos + 1] = -1.0;
            pos += 2;
        }
        for (r, bc) in self.bcs.iter().enumerate() {
            match *bc {
                Bc::Fix { .. } => {
                    jac_eq[pos] = 1.0;
                    pos += 1;
                }
                Bc::Target { drift, .. } => {
                    jac_eq[pos] = 1.0;
                    jac_eq[pos + 1] = -drift;
                    pos += 2;
                }
                Bc::Velocity { .. } | Bc::HeadingDir { .. } => {
                    jac_eq[pos..pos + d].copy_from_slice(&s.jb[r * d..(r + 1) * d]);
                    pos += d;
                }
            }
        }
        let mut pi = 0;
        if self.n_obs > 0 {
            self.positions(x, &mut s.points);
            self.problem
                .obstacles()
                .constraints(&s.points, self.form, &mut s.g, Some(&mut s.grad));
            for gr in &s.grad {
                jac_ineq[pi] = gr[0];
                jac_ineq[pi + 1] = gr[1];
                pi += 2;
            }
        }
        let nb = self.bcs.len();
        for r in 0..self.forward.len() {
            jac_ineq[pi..pi + d].copy_from_slice(&s.jb[(nb + r) * d..(nb + r + 1) * d]);
            pi += d;
        }
        if self.n_mov > 0 {
            let (n_z, n_mov) = (self.n_z, self.n_mov);
            let tf = self.tf(x);
            // Directions x_k, y_k and (if free) t_f; entries in pattern order.
            let dirs = if self.free_tf { 3 } else { 2 };
            for &k in &self.path_nodes {
                for a in 0..dirs {
                    let e = |i: usize| if i == a { 1.0 } else { 0.0 };
                    let r = [
                        Dual64::new(x[k * n_z], e(0)),
                        Dual64::new(x[k * n_z + 1], e(1)),
                    ];
                    let (_, t) = self.time(k, Dual64::new(tf, e(2)));
                    self.moving_rows(r, t, &mut s.mv_d);
                    for j in 0..n_mov {
                        jac_ineq[pi + j * dirs + a] = s.mv_d[j].eps;
                    }
                }
                pi += n_mov * dirs;
            }
        }
        if self.rates.len() > 0 {
            let dt = self.tf(x) - self.t0;
            for row in &self.rates.rows {
                let k = row.node;
                for d in self.d_tau_row(k).0 {
                    jac_ineq[pi] = row.sign * d / dt;
                    pi += 1;
                }
                if self.free_tf {
                    let j = self.rates.controls[row.control];
                    jac_ineq[pi] = -row.sign * self.rate_sum(x, k, j) / (dt * dt);
                    pi += 1;
                }
            }
        }
        debug_assert_eq!(pos, jac_eq.len());
        debug_assert_eq!(pi, jac_ineq.len());
        self.s = s;
        Ok(())
    }

    fn hessian_values_p(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let (n_x, nodes, d, n_obs) = (self.n_x, self.nodes, self.d, self.n_obs);
        let mut s = std::mem::take(&mut self.s);
        let form = self.form;
        let nb = self.bcs.len();
        let (n_path, bc0) = (self.path_nodes.len(), self.m_def + self.m_cont);
        let mut pos = 0;
        for k in 0..nodes {
            let obj = self.has_lagrange || k + 1 == nodes;
            let end = k == 0 || k + 1 == nodes;
            let path = self.path_row[k];
            for a in 0..d {
                for b in 0..=a {
                    let tf = self.seed_hyper(k, x, a, b, &mut s.z_h);
                    let (h, t) = self.time(k, tf);
                    let mut phi = HyperDual64::from(0.0);
                    if obj && obj_factor != 0.0 {
                        phi += self.local_objective(k, &s.z_h, tf) * obj_factor;
                    }
                    self.problem
                        .model()
                        .dynamics(&s.z_h[..n_x], &s.z_h[n_x..], t, &mut s.f_h);
                    for i in 0..n_x {
                        phi -= h * s.f_h[i] * lambda_eq[k * n_x + i];
                    }
                    if let (true, true, Some(p)) = (n_obs > 0, a < 2, path) {
                        self.problem.obstacles().constraints_generic(
                            [s.z_h[0], s.z_h[1]],
                            form,
                            &mut s.g_h,
                        );
                        for (j, g) in s.g_h.iter().enumerate() {
                            phi += *g * lambda_ineq[p * n_obs + j];
                        }
                    }
                    if end {
                        for r in self.end_rows(k) {
                            let m = if r < nb {
                                lambda_eq[bc0 + r]
                            } else {
                                lambda_ineq[n_path * n_obs + r - nb]
                            };
                            phi += self.end_value(r, &s.f_h) * m;
                        }
                    }
                    // Moving discs depend on x_k, y_k and t_f only.
                    let local = |i: usize| i < 2 || i == self.n_z;
                    if let (true, true, Some(p)) = (self.n_mov > 0, local(a) && local(b), path) {
                        self.moving_rows([s.z_h[0], s.z_h[1]], t, &mut s.mv_h);
                        let mov0 = n_path * n_obs + self.forward.len() + p * self.n_mov;
                        for (j, g) in s.mv_h.iter().enumerate() {
                            phi += *g * lambda_ineq[mov0 + j];
                        }
                    }
                    out[pos] = phi.eps1eps2;
                    pos += 1;
                }
            }
        }
        self.s = s;
        if self.free_tf && self.rates.len() > 0 {
            self.add_rate_curvature(x, lambda_ineq, out);
        }
        Ok(())
    }

    /// The rate rows' share of the Lagrangian Hessian with a free `t_f`: a
    /// row `sign (Σ_l D_τ[k, l] u_l / Δt − bound)` is linear in the controls,
    /// so only its `(u_l, t_f)` and `(t_f, t_f)` entries are nonzero; they
    /// lie in node `l`'s block (and node 0's for `(t_f, t_f)`).
    fn add_rate_curvature(&self, x: &[f64], lambda_ineq: &[f64], out: &mut [f64]) {
        let (d, n_x) = (self.d, self.n_x);
        let block = d * (d + 1) / 2;
        // entry (a, b), b ≤ a, of node l's block; t_f is direction d − 1
        let at = |l: usize, a: usize, b: usize| l * block + a * (a + 1) / 2 + b;
        let tf = d - 1;
        let dt = self.tf(x) - self.t0;
        let rate0 = self.m_ineq - self.rates.len();
        for (row, &lam) in self.rates.rows.iter().zip(&lambda_ineq[rate0..]) {
            if lam == 0.0 {
                continue;
            }
            let (k, j) = (row.node, self.rates.controls[row.control]);
            let c = lam * row.sign;
            let (drow, off) = self.d_tau_row(k);
            for (l, dv) in drow.iter().enumerate() {
                out[at(off + l, tf, n_x + j)] -= c * dv / (dt * dt);
            }
            out[at(0, tf, tf)] += 2.0 * c * self.rate_sum(x, k, j) / (dt * dt * dt);
        }
    }
}

/// Variables are scaled internally (`X = scale ∘ Y`, the NLP sees `Y`) so that
/// every variable is of order one: states and controls by their bounds or the
/// guess's magnitude, `t_f` by its guess. This keeps the SQP's BFGS start (a
/// scaled identity) and its QPs well conditioned when, as for the robot, `t_f ≈
/// 120` while `v ≤ 0.1`.
impl<M: Model> NlpProblem for BaselineNlp<M> {
    fn dims(&self) -> Dims {
        Dims::new(self.n_var, self.m_eq, self.m_ineq)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        for j in 0..self.n_var {
            lb[j] = self.lb[j] / self.scale[j];
            ub[j] = self.ub[j] / self.scale[j];
        }
    }

    fn objective(&mut self, y: &[f64]) -> Result<f64, EvalError> {
        let x = self.unscale(y);
        let r = self.objective_p(&x);
        self.s.x = x;
        r
    }

    fn gradient(&mut self, y: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let x = self.unscale(y);
        let r = self.gradient_p(&x, g);
        self.s.x = x;
        for (g, s) in g.iter_mut().zip(&self.scale) {
            *g *= s;
        }
        r
    }

    fn constraints(
        &mut self,
        y: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let x = self.unscale(y);
        let r = self.constraints_p(&x, c_eq, c_ineq);
        self.s.x = x;
        r
    }

    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        (self.jac_eq.clone(), self.jac_ineq.clone())
    }

    fn jacobian_values(
        &mut self,
        y: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let x = self.unscale(y);
        let r = self.jacobian_values_p(&x, jac_eq, jac_ineq);
        self.s.x = x;
        for (v, &c) in jac_eq.iter_mut().zip(self.jac_eq.cols()) {
            *v *= self.scale[c];
        }
        for (v, &c) in jac_ineq.iter_mut().zip(self.jac_ineq.cols()) {
            *v *= self.scale[c];
        }
        r
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(self.hess.clone())
    }

    /// BFGS reaches the neighbourhood of a solution in a few full steps, and
    /// then crawls: on robot Case 3 at 25 nodes 43 iterations, of which the
    /// last 37 move the index by 3e-4 relative. The exact Hessian from the
    /// start takes 7 iterations there, but dozens elsewhere in the robot
    /// table (up to 152), where far from a solution it needs large shifts.
    /// Hybrid: BFGS first, Newton steps once the active set settles.
    fn preferred_hessian(&self) -> HessianMode {
        HessianMode::Hybrid
    }

    fn hessian_values(
        &mut self,
        y: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let x = self.unscale(y);
        let r = self.hessian_values_p(&x, obj_factor, lambda_eq, lambda_ineq, out);
        self.s.x = x;
        for ((v, &i), &j) in out.iter_mut().zip(self.hess.rows()).zip(self.hess.cols()) {
            *v *= self.scale[i] * self.scale[j];
        }
        r
    }
}

impl<M: Model> TranscribedNlp for BaselineNlp<M> {
    fn dimensions(&self) -> Dimensions {
        Dimensions {
            nodes: self.nodes,
            parameters: self.n_var,
            equalities: self.m_eq,
            inequalities: self.m_ineq,
            bounded_parameters: self
                .lb
                .iter()
                .zip(&self.ub)
                .filter(|(l, u)| l.is_finite() || u.is_finite())
                .count(),
        }
    }

    fn initial_point(&self) -> &[f64] {
        &self.x0
    }

    fn solution(
        &mut self,
        result: &SqpResult,
        samples: usize,
    ) -> Result<Solution, TranscribeError> {
        self.build_solution(result, Some(samples))
    }

    fn unchecked_solution(&mut self, result: &SqpResult) -> Result<Solution, TranscribeError> {
        self.build_solution(result, None)
    }

    /// Node `k`'s position is its first two (scaled) variables.
    fn node_position_support(&self) -> Option<Vec<Vec<usize>>> {
        (self.n_a == 2).then(|| {
            (0..self.nodes)
                .map(|k| vec![k * self.n_z, k * self.n_z + 1])
                .collect()
        })
    }

    fn node_positions(&mut self, y: &[f64], out: &mut [[f64; 2]]) -> Result<(), EvalError> {
        for (k, p) in out.iter_mut().enumerate() {
            let i = k * self.n_z;
            *p = [y[i] * self.scale[i], y[i + 1] * self.scale[i + 1]];
        }
        Ok(())
    }

    fn final_time(&mut self, y: &[f64]) -> Result<f64, EvalError> {
        Ok(match self.final_time_variable() {
            Some((i, scale)) => y[i] * scale,
            None => self.tf_fixed,
        })
    }

    fn final_time_variable(&self) -> Option<(usize, f64)> {
        let (_, tf, scale) = self.position_layout();
        tf.map(|i| (i, scale[i]))
    }

    fn node_position_jacobian(
        &mut self,
        _: &[f64],
        out: &mut [Vec<[f64; 2]>],
    ) -> Result<(), EvalError> {
        for (k, d) in out.iter_mut().enumerate() {
            let i = k * self.n_z;
            d[0] = [self.scale[i], 0.0];
            d[1] = [0.0, self.scale[i + 1]];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;

/// Node times `t_0 + (t_f − t_0) c_k / 2`, the last exactly `t_f`.
fn mesh_times(c: &[f64], t0: f64, tf: f64) -> Vec<f64> {
    let n = c.len();
    (0..n)
        .map(|k| {
            if k + 1 == n {
                tf
            } else {
                t0 + (tf - t0) * 0.5 * c[k]
            }
        })
        .collect()
}
