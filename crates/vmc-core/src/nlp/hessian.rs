//! Hessian approximations for the QP: damped BFGS and the convexified exact Hessian.
//!
//! **Damped BFGS** (Powell 1978; Nocedal & Wright 2006, Procedure 18.2). With
//! `s = x+ - x` and `y = ∇L(x+, y+) - ∇L(x, y+)`, the update uses
//! `r = theta y + (1 - theta) B s` where `theta = 1` if `sᵀy >= 0.2 sᵀBs` and
//! `theta = 0.8 sᵀBs / (sᵀBs - sᵀy)` otherwise, so `sᵀr >= 0.2 sᵀBs > 0` and
//! `B+ = B - B s sᵀ B / sᵀBs + r rᵀ / sᵀr` stays positive definite. The initial
//! matrix is the identity, rescaled once by `yᵀy / sᵀy` (Shanno–Phua) before the
//! first update, clamped to `[1e-4, 1e4]`.
//!
//! The damping lets the model's curvature along `s` fall by at most a factor
//! of five per update. Where the initial scaling overstated the curvature of a
//! nearly flat direction, the steps along it then grow fivefold per
//! iteration: robot Case 3's BVMC took seven iterations along one direction
//! while the model's curvature there fell from 194 to the measured 0.0022. A
//! positive curvature `sᵀy / sᵀs` measured again, within a factor of two, along
//! the direction of the last damped update (cosine above 0.99) is taken as
//! the function's: that update's floor is `sᵀr ≥ 0.01 sᵀBs`, a hundredfold
//! fall at most, so a curvature measured on short steps does not at once
//! license a step thousands of times longer (with no floor at all, robot
//! Case 3 at 15 nodes took 15 iterations instead of 10, its line search
//! cutting the first long step by 64). Over the robot and Snell BVMC tables
//! the rule takes 188 iterations where the plain damping takes 203.
//!
//! **Exact Hessian.** The QP must be convex for Clarabel. A shift `delta I` of an
//! indefinite `∇²L` would make every step a damped one (linear convergence),
//! because `∇²L` is typically indefinite even at a strict minimizer: only its
//! reduction to the null space of the active constraint gradients is positive
//! definite. So the first remedy is the augmented-Lagrangian term
//! `½ rho ||c_A + J_A d||^2` over the constraints the last QP found active: the
//! equalities, the inequalities and the *bounds* whose multipliers exceed
//! `1e-6 max(1, ||(mu, z)||_inf)` (interior-point multipliers of inactive
//! constraints are small but not zero), i.e. `P = ∇²L + rho J_AᵀJ_A`, `q = ∇f + rho J_Aᵀc_A`: it vanishes
//! wherever those linearized constraints hold, so it leaves the QP solution (the
//! Newton step) unchanged, and by Finsler's lemma it makes `P` positive definite
//! for `rho` large enough when the reduced Hessian is. The bounds matter: on
//! the minimum-time robot (controls at their bounds on bang-bang arcs) the
//! Hessian reduced to the null space of the equalities and active inequalities
//! alone has eigenvalues near `-4`, while with the active bounds added it is
//! positive definite; without them no `rho` worked and the fallback shift
//! `delta ~ 1e3` made every step a tiny gradient step (no convergence in 200
//! iterations). The constraints the step leaves inactive are dropped from the
//! term and the QP is solved again (at most three times). `rho` is tried in
//! `rho_last, 10 rho_last, ...` (five values, starting at 1). If that fails, the
//! classical shift `∇²L + delta I` is used with the smallest working `delta`
//! to within a factor 1.3: bracketed on the grid `delta_last 8^k` (searching
//! down or up from the last successful shift), then bisected geometrically
//! three times. IPOPT's inertia correction instead starts from a third of the
//! last shift and multiplies by 8, which suits a method whose factorization
//! is its main cost; here a Cholesky of `P` is cheap next to the QP, while a
//! shift larger than needed shortens the step (robot Case 3's polynomial VMC
//! spent six iterations bringing an overshot shift of 393 down by thirds).
//! "Positive definite" is tested by a
//! Cholesky factorization (faer) of `P - 1e-10 max(1, max|diag|) I`, with
//! `J_AᵀJ_A` formed once per convexification whatever the number of trials.
//! Beyond 200 variables the pattern stays sparse, unless the products fill
//! a quarter of the triangle or more (up to 2 100 variables): that of
//! `∇²L ∪ diag ∪ J_EᵀJ_E ∪ J_IᵀJ_I`, factorized by a sparse Cholesky whose
//! symbolic analysis is done once. The LGL baseline's defect rows each hold
//! a row of the dense differentiation matrix, so its products fill the
//! triangle many times over (3.4 million products for 128 000 slots at 100
//! nodes) and its pattern stays dense at every size. Up to 200 it is the whole upper
//! triangle, which the trajectory NLPs' dense collocation and obstacle rows
//! nearly fill anyway, which needs no sorted list of the products, and
//! whose factorization is dense: on robot Case 3's baseline (126 variables,
//! exact Hessian) the time outside evaluations and QPs, mostly this
//! convexification, is less than half of what the sparse factorization
//! took, which spent a third of its time permuting the matrix
//! (`benches/RESULTS.md`, "Figures behind design choices").
//!
//! ## References
//! - M. J. D. Powell, "A fast algorithm for nonlinearly constrained optimization
//!   calculations", Numerical Analysis Dundee 1977, LNM 630, 1978.
//! - J. Nocedal, S. J. Wright, *Numerical Optimization*, 2nd ed., Springer 2006, ch. 18.
//! - A. Wächter, L. T. Biegler, "On the implementation of an interior-point filter
//!   line-search algorithm", Math. Program. 106, 2006 (Sec. 3.1, inertia correction).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::sparse::linalg::cholesky::{SymbolicCholesky, factorize_symbolic_cholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{MatMut, Par, Side};

/// Dense damped-BFGS matrix (column-major `n x n`).
#[derive(Debug, Clone)]
pub(crate) struct Bfgs {
    pub n: usize,
    pub b: Vec<f64>,
    bs: Vec<f64>,
    r: Vec<f64>,
    pub updates: usize,
    /// The last update's unit step and measured curvature `sᵀy / sᵀs`, if
    /// that update was damped (else the curvature is NaN).
    damped_dir: Vec<f64>,
    damped_curvature: f64,
}

/// A step within this cosine of the last damped one is along the same direction.
const SAME_DIRECTION: f64 = 0.99;

/// The damping's floor `sᵀr ≥ floor · sᵀBs` for a confirmed curvature.
const CONFIRMED_FLOOR: f64 = 0.01;

/// Two curvatures within this factor of each other agree.
const SAME_CURVATURE: f64 = 2.0;

impl Bfgs {
    pub fn new(n: usize) -> Self {
        let mut b = Self {
            n,
            b: vec![0.0; n * n],
            bs: vec![0.0; n],
            r: vec![0.0; n],
            updates: 0,
            damped_dir: vec![0.0; n],
            damped_curvature: f64::NAN,
        };
        b.reset(1.0);
        b
    }

    pub fn reset(&mut self, scale: f64) {
        self.b.fill(0.0);
        for i in 0..self.n {
            self.b[i * self.n + i] = scale;
        }
        self.updates = 0;
        self.damped_curvature = f64::NAN;
    }

    /// Damped update with step `s` and gradient-of-Lagrangian change `y`.
    /// Returns `false` (no update) if the step is negligible.
    pub fn update(&mut self, s: &[f64], y: &[f64]) -> bool {
        let n = self.n;
        let ss: f64 = s.iter().map(|v| v * v).sum();
        if ss < 1e-30 {
            return false;
        }
        let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
        if self.updates == 0 && sy > 0.0 {
            let yy: f64 = y.iter().map(|v| v * v).sum();
            let scale = (yy / sy).clamp(1e-4, 1e4);
            self.reset(scale);
        }
        // bs = B s
        for i in 0..n {
            self.bs[i] = 0.0;
        }
        for j in 0..n {
            let sj = s[j];
            if sj != 0.0 {
                let col = &self.b[j * n..(j + 1) * n];
                for i in 0..n {
                    self.bs[i] += col[i] * sj;
                }
            }
        }
        let sbs: f64 = s.iter().zip(&self.bs).map(|(a, b)| a * b).sum();
        if !(sbs > 0.0) || !sbs.is_finite() || !sy.is_finite() {
            return false;
        }
        // A positive curvature measured again along the direction of the
        // last damped update is the function's, not noise: the model's may
        // fall a hundredfold towards it in this update, where Powell's floor
        // allows fivefold (robot Case 3's BVMC spent seven iterations along
        // one direction going from 194 to its 0.0022).
        let ss_norm = ss.sqrt();
        let cos = s
            .iter()
            .zip(&self.damped_dir)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            .abs()
            / ss_norm;
        let curvature = sy / ss;
        let confirmed = sy > 0.0
            && cos >= SAME_DIRECTION
            && curvature <= SAME_CURVATURE * self.damped_curvature
            && self.damped_curvature <= SAME_CURVATURE * curvature;
        let floor = if confirmed { CONFIRMED_FLOOR } else { 0.2 };
        let damped = sy < floor * sbs;
        let theta = if damped {
            (1.0 - floor) * sbs / (sbs - sy)
        } else {
            1.0
        };
        if damped {
            for (d, v) in self.damped_dir.iter_mut().zip(s) {
                *d = v / ss_norm;
            }
            self.damped_curvature = curvature;
        } else {
            self.damped_curvature = f64::NAN;
        }
        for i in 0..n {
            self.r[i] = theta * y[i] + (1.0 - theta) * self.bs[i];
        }
        let sr: f64 = s.iter().zip(&self.r).map(|(a, b)| a * b).sum();
        if !(sr > 0.0) {
            return false;
        }
        for j in 0..n {
            let (bsj, rj) = (self.bs[j], self.r[j]);
            let col = &mut self.b[j * n..(j + 1) * n];
            for i in 0..n {
                col[i] += -self.bs[i] * bsj / sbs + self.r[i] * rj / sr;
            }
        }
        self.updates += 1;
        true
    }

    /// `out = B v`.
    pub fn mul(&self, v: &[f64], out: &mut [f64]) {
        let n = self.n;
        out.fill(0.0);
        for j in 0..n {
            let vj = v[j];
            if vj != 0.0 {
                let col = &self.b[j * n..(j + 1) * n];
                for i in 0..n {
                    out[i] += col[i] * vj;
                }
            }
        }
    }
}

/// Convexification of a sparse exact Hessian (see the module docs).
///
/// Owns the upper-triangle CSC pattern of `H ∪ diag ∪ J_Eᵀ J_E ∪ J_Iᵀ J_I` (the
/// whole upper triangle where [`dense_pattern`] says so), which is the
/// QP's `P` block in exact mode.
pub(crate) struct Convexifier {
    n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    map: Vec<usize>,  // Hessian triplet k -> slot
    diag: Vec<usize>, // var -> diagonal slot
    /// The products `Σ_r J_ra J_rb`: listed, or (dense pattern) by row.
    products: Products,
    pub vals: Vec<f64>,
    /// `J_AᵀJ_A` of the current [`Convexifier::convexify`] call's active
    /// set, by slot: formed once, whatever the number of trial `rho`.
    outer: Vec<f64>,
    factor: Factor,
    pub last_shift: f64,
    pub last_rho: f64,
}

/// The trial Cholesky factorizations, into buffers allocated once, on this
/// thread (`Par::Seq`: faer's default global parallelism would wake a thread
/// pool for every trial shift).
enum Factor {
    /// The whole upper triangle: a dense factorization of the unpacked
    /// matrix (column-major `n x n`), with no permutation and no symbolic
    /// analysis.
    Dense { l: Vec<f64>, scratch: MemBuffer },
    /// A sparse pattern, analysed once (`None` if the analysis failed).
    Sparse {
        symbolic: Option<Box<SymbolicCholesky<usize>>>,
        values: Vec<f64>,
        scratch: MemBuffer,
    },
}

/// Up to this many variables the pattern is the whole upper triangle: a slot
/// is a formula, and building the pattern needs no sort of the products
/// (tens of thousands for dense Jacobian rows, more than the solve's
/// iterations cost on BVMC's 28 variables).
pub(crate) const DENSE_PATTERN_MAX: usize = 200;

/// Beyond [`DENSE_PATTERN_MAX`] the pattern is still the whole triangle when
/// the products `J_EᵀJ_E ∪ J_IᵀJ_I`, counted with their repetitions, number
/// at least this fraction of it: the listed pattern would then hold more
/// pairs than the triangle has slots, and its factorization fills in anyway.
/// The LGL baseline's defect rows carry a whole row of the dense
/// differentiation matrix `D` each, so at 100 nodes (506 variables) its
/// products are 3.4 million against the triangle's 128 000 slots, and at
/// 400 nodes 96 million (3 GB as a list) against 2 million.
const DENSE_PATTERN_FILL: f64 = 0.25;

/// The dense pattern's memory cap: `n x n` doubles are 32 MB at 2 000
/// variables, and the convexifier and the QP keep a few of them.
pub(crate) const DENSE_LIMIT: usize = 2100;

/// Whether the convexifier of a problem with `n` variables and these
/// Jacobian rows (`je`, `ji`: each triplet's row; `m_eq`, `m_ineq` rows)
/// uses the whole upper triangle as its pattern (see [`DENSE_PATTERN_MAX`],
/// [`DENSE_PATTERN_FILL`] and [`DENSE_LIMIT`]).
pub(crate) fn dense_pattern(
    n: usize,
    je: &[usize],
    m_eq: usize,
    ji: &[usize],
    m_ineq: usize,
) -> bool {
    if n <= DENSE_PATTERN_MAX {
        return true;
    }
    if n > DENSE_LIMIT {
        return false;
    }
    let pairs = |rows: &[usize], m: usize| {
        let mut count = vec![0usize; m];
        for &r in rows {
            count[r] += 1;
        }
        count.iter().map(|&k| k * (k + 1) / 2).sum::<usize>()
    };
    let total = pairs(je, m_eq) + pairs(ji, m_ineq);
    total as f64 >= DENSE_PATTERN_FILL * (n * (n + 1) / 2) as f64
}

/// Where the terms of `J_AᵀJ_A` go.
enum Products {
    /// `(triplet a, triplet b, slot, factor)`: the equality rows' pairs
    /// first, then each inequality row's in row order;
    /// `pairs[ineq_start[r]..ineq_start[r + 1]]` belong to inequality row `r`.
    Listed {
        pairs: Vec<(usize, usize, usize, f64)>,
        ineq_start: Vec<usize>,
    },
    /// The triplets of each row and their columns; the slot of `(i, j)`,
    /// `i <= j`, is `j (j + 1) / 2 + i`.
    Dense {
        eq_rows: Vec<Vec<usize>>,
        in_rows: Vec<Vec<usize>>,
        eq_cols: Vec<usize>,
        in_cols: Vec<usize>,
    },
}

/// Slot of the upper-triangle entry `(i, j)`, `i <= j`, in the dense pattern.
fn dense_slot(i: usize, j: usize) -> usize {
    j * (j + 1) / 2 + i
}

/// Adds `a aᵀ` of the row whose triplets are `ks` (columns `cols`, values
/// `vals`) to the dense-pattern `out`.
fn add_outer_dense(out: &mut [f64], ks: &[usize], cols: &[usize], vals: &[f64]) {
    for (ia, &a) in ks.iter().enumerate() {
        let va = vals[a];
        if va == 0.0 {
            continue;
        }
        for &b in &ks[ia..] {
            let (ca, cb) = (cols[a], cols[b]);
            // a repeated column within a row is two triplets of one entry
            let factor = if a != b && ca == cb { 2.0 } else { 1.0 };
            out[dense_slot(ca.min(cb), ca.max(cb))] += factor * va * vals[b];
        }
    }
}

fn rows_of(rows: &[usize], m: usize) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new(); m];
    for (k, &r) in rows.iter().enumerate() {
        out[r].push(k);
    }
    out
}

impl Convexifier {
    /// `h` lower-triangle Hessian triplets, `je`/`ji` Jacobian triplets `(rows, cols)`.
    pub fn new(
        n: usize,
        h: (&[usize], &[usize]),
        je: (&[usize], &[usize], usize),
        ji: (&[usize], &[usize], usize),
    ) -> Self {
        if dense_pattern(n, je.0, je.2, ji.0, ji.2) {
            return Self::dense(n, h, je, ji);
        }
        // entries (col, row, tag) of the upper triangle; tag: 0 = Hessian k, 1 = diag, 2 = pair p
        let mut e: Vec<(usize, usize, u8, usize)> = Vec::new();
        for (k, (&r, &c)) in h.0.iter().zip(h.1).enumerate() {
            e.push((r, c, 0, k)); // transposed: column r, row c (c <= r)
        }
        for j in 0..n {
            e.push((j, j, 1, j));
        }
        let mut pairs = Vec::new();
        let mut ineq_start = Vec::with_capacity(ji.2 + 1);
        for (is_ineq, (rows, cols, m)) in [(false, je), (true, ji)] {
            // rows_of lists each row's triplets, so pairs come out in row order
            for ks in &rows_of(rows, m) {
                if is_ineq {
                    ineq_start.push(pairs.len());
                }
                for (ia, &a) in ks.iter().enumerate() {
                    for &b in &ks[ia..] {
                        let (ca, cb) = (cols[a], cols[b]);
                        let (lo, hi) = (ca.min(cb), ca.max(cb));
                        let factor = if a != b && ca == cb { 2.0 } else { 1.0 };
                        e.push((hi, lo, 2, pairs.len()));
                        pairs.push((a, b, 0usize, factor));
                    }
                }
            }
        }
        ineq_start.push(pairs.len());
        e.sort_unstable_by_key(|&(c, r, _, _)| (c, r));
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(e.len());
        let mut map = vec![0usize; h.0.len()];
        let mut diag = vec![0usize; n];
        let mut last = None;
        for &(c, r, tag, k) in &e {
            if last != Some((c, r)) {
                row_idx.push(r);
                col_ptr[c + 1] += 1;
                last = Some((c, r));
            }
            let slot = row_idx.len() - 1;
            match tag {
                0 => map[k] = slot,
                1 => diag[k] = slot,
                _ => pairs[k].2 = slot,
            }
        }
        for c in 0..n {
            col_ptr[c + 1] += col_ptr[c];
        }
        Self::with_pattern(
            n,
            col_ptr,
            row_idx,
            map,
            diag,
            Products::Listed { pairs, ineq_start },
        )
    }

    /// The whole upper triangle as the pattern (see [`dense_pattern`]).
    fn dense(
        n: usize,
        h: (&[usize], &[usize]),
        je: (&[usize], &[usize], usize),
        ji: (&[usize], &[usize], usize),
    ) -> Self {
        let col_ptr: Vec<usize> = (0..=n).map(|c| dense_slot(0, c)).collect();
        let row_idx: Vec<usize> = (0..n).flat_map(|c| 0..=c).collect();
        // lower-triangle triplet (r, c), c <= r, is the upper entry (c, r)
        let map =
            h.0.iter()
                .zip(h.1)
                .map(|(&r, &c)| dense_slot(c, r))
                .collect();
        let diag = (0..n).map(|j| dense_slot(j, j)).collect();
        let products = Products::Dense {
            eq_rows: rows_of(je.0, je.2),
            in_rows: rows_of(ji.0, ji.2),
            eq_cols: je.1.to_vec(),
            in_cols: ji.1.to_vec(),
        };
        Self::with_pattern(n, col_ptr, row_idx, map, diag, products)
    }

    fn with_pattern(
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        map: Vec<usize>,
        diag: Vec<usize>,
        products: Products,
    ) -> Self {
        let nnz = row_idx.len();
        let factor = if matches!(products, Products::Dense { .. }) {
            let req = cholesky_in_place_scratch::<f64>(n, Par::Seq, Default::default());
            Factor::Dense {
                l: vec![0.0; n * n],
                scratch: MemBuffer::new(req),
            }
        } else {
            let pattern = SymbolicSparseColMatRef::new_checked(n, n, &col_ptr, None, &row_idx);
            let symbolic = factorize_symbolic_cholesky(
                pattern,
                Side::Upper,
                Default::default(),
                Default::default(),
            )
            .ok()
            .map(Box::new);
            let (values, scratch) = match &symbolic {
                Some(sym) => (
                    vec![0.0; sym.len_val()],
                    MemBuffer::new(
                        sym.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default()),
                    ),
                ),
                None => (Vec::new(), MemBuffer::new(StackReq::EMPTY)),
            };
            Factor::Sparse {
                symbolic,
                values,
                scratch,
            }
        };
        Self {
            n,
            col_ptr,
            row_idx,
            map,
            diag,
            products,
            vals: vec![0.0; nnz],
            outer: vec![0.0; nnz],
            factor,
            last_shift: 0.0,
            last_rho: 0.0,
        }
    }

    /// `outer = J_AᵀJ_A` (A: equalities, the marked inequalities and the
    /// marked bounds, whose gradients are unit vectors).
    fn outer_products(&mut self, je: &[f64], ji: &[f64], active: &[bool], bounds: &[i8]) {
        let out = &mut self.outer;
        out.fill(0.0);
        match &self.products {
            Products::Listed { pairs, ineq_start } => {
                for &(a, b, slot, factor) in &pairs[..ineq_start[0]] {
                    out[slot] += factor * je[a] * je[b];
                }
                for (r, _) in active.iter().enumerate().filter(|(_, a)| **a) {
                    for &(a, b, slot, factor) in &pairs[ineq_start[r]..ineq_start[r + 1]] {
                        out[slot] += factor * ji[a] * ji[b];
                    }
                }
            }
            Products::Dense {
                eq_rows,
                in_rows,
                eq_cols,
                in_cols,
            } => {
                for ks in eq_rows {
                    add_outer_dense(out, ks, eq_cols, je);
                }
                for (r, _) in active.iter().enumerate().filter(|(_, a)| **a) {
                    add_outer_dense(out, &in_rows[r], in_cols, ji);
                }
            }
        }
        for (j, &side) in bounds.iter().enumerate() {
            if side != 0 {
                out[self.diag[j]] += 1.0;
            }
        }
    }

    /// `vals = H + rho J_AᵀJ_A + shift I`, with [`Convexifier::outer_products`]
    /// in place when `rho > 0`.
    fn assemble(&mut self, h: &[f64], rho: f64, shift: f64) {
        if rho > 0.0 {
            for (v, o) in self.vals.iter_mut().zip(&self.outer) {
                *v = rho * o;
            }
        } else {
            self.vals.fill(0.0);
        }
        for (k, &slot) in self.map.iter().enumerate() {
            self.vals[slot] += h[k];
        }
        for &slot in &self.diag {
            self.vals[slot] += shift;
        }
    }

    /// Adds `v` to the diagonal of the current matrix.
    pub fn add_diagonal(&mut self, v: f64) {
        for &slot in &self.diag {
            self.vals[slot] += v;
        }
    }

    /// Whether the Cholesky factorization of `vals` succeeds.
    fn factor_ok(&mut self) -> bool {
        let n = self.n;
        match &mut self.factor {
            Factor::Dense { l, scratch } => {
                // the packed upper entry (i, j), i <= j, is the lower (j, i)
                for j in 0..n {
                    let col = &self.vals[dense_slot(0, j)..=dense_slot(j, j)];
                    for (i, &v) in col.iter().enumerate() {
                        l[i * n + j] = v;
                    }
                }
                cholesky_in_place(
                    MatMut::from_column_major_slice_mut(l, n, n),
                    LltRegularization::default(),
                    Par::Seq,
                    MemStack::new(scratch),
                    Default::default(),
                )
                .is_ok()
            }
            Factor::Sparse {
                symbolic,
                values,
                scratch,
            } => {
                let Some(sym) = symbolic.as_ref() else {
                    return false;
                };
                let s =
                    SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
                let mat = SparseColMatRef::new(s, &self.vals);
                sym.factorize_numeric_llt(
                    values,
                    mat,
                    Side::Upper,
                    Default::default(),
                    Par::Seq,
                    MemStack::new(scratch),
                    Default::default(),
                )
                .is_ok()
            }
        }
    }

    /// Finds `(rho, delta)` with `H + rho J_AᵀJ_A + delta I` positive definite and
    /// leaves that matrix in `vals`. The active set `A` is the equalities, the
    /// inequalities marked in `active` and the bounds `j` with `bounds[j] != 0`
    /// (`-1` lower, `+1` upper). `allow_rho = false` forces the pure shift.
    /// Returns `None` if the Hessian has non-finite entries or no shift works.
    pub fn convexify(
        &mut self,
        h: &[f64],
        je: &[f64],
        ji: &[f64],
        active: &[bool],
        bounds: &[i8],
        allow_rho: bool,
    ) -> Option<(f64, f64)> {
        if h.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut maxdiag = 0.0f64;
        for (k, &slot) in self.map.iter().enumerate() {
            if self.diag.binary_search(&slot).is_ok() {
                maxdiag = maxdiag.max(h[k].abs());
            }
        }
        // success of the Cholesky of (M - min_pivot I) implies lambda_min(M) > min_pivot
        let min_pivot = 1e-10 * maxdiag.max(1.0);
        self.assemble(h, 0.0, -min_pivot);
        if self.factor_ok() {
            self.assemble(h, 0.0, 0.0);
            self.last_shift = 0.0;
            return Some((0.0, 0.0));
        }
        let has_rows = allow_rho
            && (!je.is_empty() || active.iter().any(|&a| a) || bounds.iter().any(|&b| b != 0));
        if has_rows {
            self.outer_products(je, ji, active, bounds);
            let mut rho = if self.last_rho > 0.0 {
                self.last_rho
            } else {
                1.0
            };
            for _ in 0..5 {
                self.assemble(h, rho, -min_pivot);
                if self.factor_ok() {
                    self.assemble(h, rho, 0.0);
                    self.last_rho = rho;
                    return Some((rho, 0.0));
                }
                rho *= 10.0;
            }
        }
        // The smallest shift that works, to within a factor 1.3: bracket it on
        // the grid `start 8^k` (searching down from a start that works, up from
        // one that fails), then bisect the bracket geometrically. A Cholesky of
        // `P` costs little next to the QP, and a shift larger than needed
        // shortens every step it is used in.
        let floor = 1e-8;
        let start = if self.last_shift > 0.0 {
            self.last_shift.max(floor)
        } else {
            1e-4 * maxdiag.max(1.0)
        };
        let ok = |delta: f64, this: &mut Self| {
            this.assemble(h, 0.0, delta - min_pivot);
            this.factor_ok()
        };
        let (mut lo, mut hi) = if ok(start, self) {
            let mut hi = start;
            loop {
                let lo = hi / 8.0;
                if lo < floor {
                    break (0.0, hi);
                }
                if !ok(lo, self) {
                    break (lo, hi);
                }
                hi = lo;
            }
        } else {
            let mut lo = start;
            let mut found = None;
            for _ in 0..60 {
                let hi = lo * 8.0;
                if ok(hi, self) {
                    found = Some((lo, hi));
                    break;
                }
                lo = hi;
            }
            found?
        };
        if lo > 0.0 {
            for _ in 0..3 {
                let mid = (lo * hi).sqrt();
                if ok(mid, self) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
        }
        self.assemble(h, 0.0, hi);
        self.last_shift = hi;
        Some((0.0, hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seeded uniform numbers in `[-1, 1)` (a 64-bit LCG).
    fn uniform(seed: u64, len: usize) -> Vec<f64> {
        let mut state = seed;
        (0..len)
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    /// The whole triangle is the pattern up to 200 variables, beyond them
    /// where the Jacobian rows' products fill a quarter of it, and never
    /// beyond the memory cap.
    #[test]
    fn dense_pattern_follows_the_products_fill() {
        // m rows of k consecutive columns each
        let rows = |m: usize, k: usize| -> Vec<usize> { (0..m * k).map(|t| t / k).collect() };
        assert!(dense_pattern(200, &rows(200, 2), 200, &[], 0));
        // 300 variables: 45 150 slots; 150 rows of 2 give 450 products
        assert!(!dense_pattern(300, &rows(150, 2), 150, &[], 0));
        // 100 rows of 100: 505 000 products
        assert!(dense_pattern(300, &rows(100, 100), 100, &[], 0));
        // the inequalities count as much as the equalities
        assert!(dense_pattern(300, &[], 0, &rows(100, 100), 100));
        // just below and at a quarter: 11 287.5 products needed
        assert!(!dense_pattern(300, &rows(1, 149), 1, &[], 0));
        assert!(dense_pattern(300, &rows(1, 150), 1, &[], 0));
        assert!(!dense_pattern(
            DENSE_LIMIT + 1,
            &rows(100, DENSE_LIMIT),
            100,
            &[],
            0
        ));
    }

    /// Beyond 200 variables with dense Jacobian rows the convexifier keeps
    /// the whole triangle: `P = H + rho J_AᵀJ_A` entry by entry against a
    /// dense product, positive definite (its smallest eigenvalue by a dense
    /// eigen-decomposition), where `H` alone is indefinite.
    #[test]
    fn dense_pattern_beyond_200_variables_convexifies_exactly() {
        let n = 230;
        let (m_eq, width) = (20, 60);
        let v = uniform(7, n * n + m_eq * width);
        // H: a diagonal with negative entries on the span of J_E's columns
        // and a few off-diagonal couplings (lower triangle triplets)
        let (mut hr, mut hc, mut hv) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..n {
            hr.push(j);
            hc.push(j);
            hv.push(if j < m_eq { -1.0 } else { 2.0 + v[j].abs() });
        }
        for j in 1..n {
            hr.push(j);
            hc.push(j - 1);
            hv.push(0.1 * v[n + j]);
        }
        // J_E: row r over columns r, r + 1, ..., r + width - 1 (mod n)
        let (mut er, mut ec, mut ev) = (Vec::new(), Vec::new(), Vec::new());
        for r in 0..m_eq {
            for t in 0..width {
                er.push(r);
                ec.push((r + t * 3) % n);
                ev.push(if t == 0 {
                    1.0 + v[2 * n + r].abs()
                } else {
                    0.2 * v[3 * n + r * width + t]
                });
            }
        }
        assert!(dense_pattern(n, &er, m_eq, &[], 0));
        let mut c = Convexifier::new(n, (&hr, &hc), (&er, &ec, m_eq), (&[], &[], 0));
        assert_eq!(c.row_idx.len(), n * (n + 1) / 2, "the whole triangle");
        let (rho, delta) = c
            .convexify(&hv, &ev, &[], &[], &vec![0; n], true)
            .expect("convexified");
        assert!(rho > 0.0 && delta == 0.0, "rho {rho}, delta {delta}");
        // the dense truth
        let mut p = nalgebra::DMatrix::<f64>::zeros(n, n);
        for k in 0..hv.len() {
            p[(hr[k], hc[k])] += hv[k];
            if hr[k] != hc[k] {
                p[(hc[k], hr[k])] += hv[k];
            }
        }
        let h_min = p.clone().symmetric_eigen().eigenvalues.min();
        assert!(h_min < -0.5, "H is indefinite: {h_min}");
        let mut jm = nalgebra::DMatrix::<f64>::zeros(m_eq, n);
        for k in 0..ev.len() {
            jm[(er[k], ec[k])] += ev[k];
        }
        p += rho * jm.transpose() * &jm;
        for col in 0..n {
            for (s, &row) in c.row_idx[c.col_ptr[col]..c.col_ptr[col + 1]]
                .iter()
                .enumerate()
            {
                let got = c.vals[c.col_ptr[col] + s];
                assert!(
                    (got - p[(row, col)]).abs() <= 1e-12 * (1.0 + p[(row, col)].abs()),
                    "P[{row}, {col}]: {got} against {}",
                    p[(row, col)]
                );
            }
        }
        let p_min = p.symmetric_eigen().eigenvalues.min();
        assert!(p_min > 0.0, "P is positive definite: {p_min}");
    }

    /// `B = 100 I` (after one update along `e₂` that consumes the initial
    /// scaling), then steps along `e₁` whose curvature `sᵀy / sᵀs` is `1e-3`.
    fn flat_along_e1() -> Bfgs {
        let mut b = Bfgs::new(2);
        assert!(b.update(&[0.0, 1.0], &[0.0, 100.0]));
        assert_eq!(b.b, vec![100.0, 0.0, 0.0, 100.0]);
        b
    }

    /// Powell's damping divides the model's curvature along a direction by
    /// five per update; measured again along the direction of a damped
    /// update (at any step length), the curvature is trusted a hundredfold
    /// per update, down to its value.
    #[test]
    fn bfgs_curvature_confirmed_along_a_damped_direction_falls_faster() {
        let mut b = flat_along_e1();
        let mut model = vec![];
        for step in [1.0, 2.0, -4.0, 8.0, 16.0] {
            assert!(b.update(&[step, 0.0], &[1e-3 * step, 0.0]));
            model.push(b.b[0]);
            assert!((b.b[3] - 100.0).abs() < 1e-9, "e₂ untouched");
        }
        let want = [20.0, 0.2, 0.002, 1e-3, 1e-3];
        for (m, w) in model.iter().zip(want) {
            assert!((m - w).abs() <= 1e-9 * w, "{model:?}");
        }
    }

    /// A curvature that does not match the damped one (by more than a
    /// factor of two), or one along another direction, is damped as usual.
    #[test]
    fn bfgs_unconfirmed_curvature_is_damped_by_five() {
        let mut b = flat_along_e1();
        assert!(b.update(&[1.0, 0.0], &[1e-3, 0.0]));
        assert!((b.b[0] - 20.0).abs() < 1e-9);
        assert!(b.update(&[1.0, 0.0], &[3e-3, 0.0]));
        assert!((b.b[0] - 4.0).abs() < 1e-9, "{}", b.b[0]);
        // the same curvature along a direction 45° away
        let mut b = flat_along_e1();
        assert!(b.update(&[1.0, 0.0], &[1e-3, 0.0]));
        let (s, y) = ([1.0, 1.0], [1e-3, 1e-3]);
        let sbs = 20.0 + 100.0;
        assert!(b.update(&s, &y));
        // damped to sᵀB₊s = 0.2 sᵀBs
        let bs = [b.b[0] + b.b[2], b.b[1] + b.b[3]];
        assert!((s[0] * bs[0] + s[1] * bs[1] - 0.2 * sbs).abs() < 1e-9);
    }
}
