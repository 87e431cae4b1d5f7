//! Kernels shared by the SQP and its QP solvers: norms and sums, the
//! constraint Jacobians' triplet and row-major products, and the rows of a
//! QP's constraints. Nothing here depends on a solver, so every file of
//! `nlp/` may import it without a cycle.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::qp::QpData;

/// Above this many variables the dense factorizations stop paying off
/// against Clarabel's sparse ones, unless the QP's Hessian is dense anyway
/// (BFGS, or the convexifier's whole triangle): then they are the cheaper
/// up to [`DENSE_LIMIT`](super::hessian::DENSE_LIMIT) variables. Clarabel factors a dense `P` with its
/// sparse LDLᵀ, and one of its interior-point iterations then costs more
/// than a whole range-space QP below (`benches/RESULTS.md`, "Figures behind
/// design choices").
pub(crate) const DENSE_MAX: usize = 400;

/// One Jacobian's nonzeros in row order: row `r`'s columns are
/// `cols[start[r]..start[r + 1]]`, and its values the same range of the NLP's
/// value array if its triplets already come row by row (`perm` is `None`,
/// as for the trajectory NLPs), else of `vals`, gathered by
/// [`Jacobians::load`]. Rows are then two contiguous slices: no index
/// indirection in the QP's inner loops.
struct RowMajor {
    start: Vec<usize>,
    cols: Vec<usize>,
    perm: Option<Vec<usize>>,
    vals: Vec<f64>,
    /// For a dense enough Jacobian ([`DENSE_PRODUCT_FILL`]) whose products
    /// with every row are wanted ([`RowMajor::times`]), the row-major `m x n`
    /// matrix they use.
    dense: Option<Vec<f64>>,
}

/// A Jacobian with at least this fraction of nonzeros is also kept dense for
/// its products with every row: there faer's vectorized matrix–vector
/// product beats the row-by-row sparse dots (BVMC's inequality Jacobian is
/// about half filled; `benches/RESULTS.md`, "Figures behind design choices").
const DENSE_PRODUCT_FILL: f64 = 0.25;

impl RowMajor {
    fn new(rows: &[usize], cols: &[usize], m: usize, n: usize, products: bool) -> Self {
        let mut start = vec![0usize; m + 1];
        for &r in rows {
            start[r + 1] += 1;
        }
        for r in 0..m {
            start[r + 1] += start[r];
        }
        let mut next = start.clone();
        let mut perm = vec![0usize; rows.len()];
        for (k, &r) in rows.iter().enumerate() {
            perm[next[r]] = k;
            next[r] += 1;
        }
        let ordered = perm.iter().enumerate().all(|(p, &k)| p == k);
        let fill = rows.len() as f64 / (m * n).max(1) as f64;
        Self {
            start,
            cols: perm.iter().map(|&k| cols[k]).collect(),
            vals: if ordered {
                vec![]
            } else {
                vec![0.0; rows.len()]
            },
            perm: (!ordered).then_some(perm),
            dense: (products && n <= DENSE_MAX && fill >= DENSE_PRODUCT_FILL)
                .then(|| vec![0.0; m * n]),
        }
    }

    fn load(&mut self, values: &[f64]) {
        if let Some(perm) = &self.perm {
            for (v, &k) in self.vals.iter_mut().zip(perm) {
                *v = values[k];
            }
        }
        if let Some(dense) = self.dense.as_mut() {
            let vals = if self.perm.is_some() {
                &self.vals
            } else {
                values
            };
            let n = dense.len() / (self.start.len() - 1).max(1);
            // the pattern is fixed: the entries outside it stay zero
            for (r, w) in self.start.windows(2).enumerate() {
                let row = &mut dense[r * n..(r + 1) * n];
                for (&c, &v) in self.cols[w[0]..w[1]].iter().zip(&vals[w[0]..w[1]]) {
                    row[c] = v;
                }
            }
        }
    }

    /// `out[r] = a_r · v` for every row `r`.
    fn times(&self, values: &[f64], v: &[f64], out: &mut [f64]) {
        let m = self.start.len() - 1;
        if let Some(dense) = &self.dense {
            let n = v.len();
            matmul(
                MatMut::from_column_major_slice_mut(&mut out[..m], m, 1),
                Accum::Replace,
                MatRef::from_row_major_slice(dense, m, n),
                MatRef::from_column_major_slice(v, n, 1),
                1.0,
                Par::Seq,
            );
        } else {
            for (r, o) in out[..m].iter_mut().enumerate() {
                let (cols, vals) = self.row(values, r);
                *o = sparse_dot(cols, vals, v);
            }
        }
    }

    fn row<'a>(&'a self, values: &'a [f64], r: usize) -> (&'a [usize], &'a [f64]) {
        let range = self.start[r]..self.start[r + 1];
        let vals = if self.perm.is_some() {
            &self.vals
        } else {
            values
        };
        (&self.cols[range.clone()], &vals[range])
    }
}

/// The Jacobians' sparsity, row by row.
pub(crate) struct Jacobians {
    eq: RowMajor,
    ineq: RowMajor,
    /// `0..n`: the column of bound `j`'s unit row is `units[j]`.
    units: Vec<usize>,
}

const ONE: [f64; 1] = [1.0];

impl Jacobians {
    /// From the triplet patterns `(rows, cols)` of `J_E` (`m_eq` rows) and
    /// `J_I` (`m_ineq` rows) over `n` variables.
    pub(crate) fn new(
        n: usize,
        jac_eq: (&[usize], &[usize]),
        jac_ineq: (&[usize], &[usize]),
        m_eq: usize,
        m_ineq: usize,
    ) -> Self {
        Self {
            // (only the inequalities are scanned whole)
            eq: RowMajor::new(jac_eq.0, jac_eq.1, m_eq, n, false),
            ineq: RowMajor::new(jac_ineq.0, jac_ineq.1, m_ineq, n, true),
            units: (0..n).collect(),
        }
    }

    /// Takes `inp`'s Jacobian values (in row order, where the triplets are
    /// not, and into the dense copy): before the first [`Jacobians::row`]
    /// or [`Jacobians::ineq_times`] of a new QP.
    pub(crate) fn load(&mut self, inp: &QpData<'_>) {
        self.eq.load(inp.jac_eq);
        self.ineq.load(inp.jac_ineq);
    }

    /// The columns and values of the nonzeros of `row` (a bound's row is a
    /// unit vector), from the values [`Jacobians::load`] took from `inp`.
    pub(crate) fn row<'a>(&'a self, inp: &QpData<'a>, row: Row) -> (&'a [usize], &'a [f64]) {
        match row {
            Row::Eq(i) => self.eq.row(inp.jac_eq, i),
            Row::Ineq(i) => self.ineq.row(inp.jac_ineq, i),
            Row::Lower(j) | Row::Upper(j) => (&self.units[j..=j], &ONE),
        }
    }

    /// `(column, value)` of the nonzeros of `row`.
    pub(crate) fn entries<'a>(
        &'a self,
        inp: &QpData<'a>,
        row: Row,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (cols, vals) = self.row(inp, row);
        cols.iter().copied().zip(vals.iter().copied())
    }

    /// `a_row · v`.
    pub(crate) fn dot(&self, inp: &QpData<'_>, row: Row, v: &[f64]) -> f64 {
        let (cols, vals) = self.row(inp, row);
        sparse_dot(cols, vals, v)
    }

    /// Whether the inequality Jacobian is also kept dense for
    /// [`Jacobians::ineq_times`].
    #[cfg(test)]
    pub(crate) fn ineq_is_dense(&self) -> bool {
        self.ineq.dense.is_some()
    }

    /// `out = J_I v` (one entry per inequality), from the values
    /// [`Jacobians::load`] took from `inp`.
    pub(crate) fn ineq_times(&self, inp: &QpData<'_>, v: &[f64], out: &mut [f64]) {
        self.ineq.times(inp.jac_ineq, v, out);
    }
}

/// `Σ_k term(k)` over `0..n` with four partial sums: a single running sum
/// waits on each addition's latency, and the row dots built on it (every
/// inequality row, every QP iteration) are the QPs' most frequent operation.
pub(crate) fn sum4(n: usize, term: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0f64; 4];
    let whole = n - n % 4;
    for k in (0..whole).step_by(4) {
        for (l, a) in acc.iter_mut().enumerate() {
            *a += term(k + l);
        }
    }
    let rest: f64 = (whole..n).map(&term).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + rest
}

/// `Σ_k vals[k] v[cols[k]]`.
pub(crate) fn sparse_dot(cols: &[usize], vals: &[f64], v: &[f64]) -> f64 {
    sum4(cols.len().min(vals.len()), |k| vals[k] * v[cols[k]])
}

/// A constraint held as an equality: `Eq(i)`, `Ineq(i)` or the bound of `j`
/// (`Lower(j)`, `Upper(j)`).
#[derive(Clone, Copy)]
pub(crate) enum Row {
    Eq(usize),
    Ineq(usize),
    Lower(usize),
    Upper(usize),
}

/// The tolerance to which the QPs hold a linearized row `c + a d ≤ 0` (or
/// `= 0`), `tol (1 + |c|)`: relative to that row's own value `c` at the
/// point (a bound's `c` is `x − b`), the size of the rounding in `c + a d`
/// where the row is reached. Not relative to the largest `|c|` of all rows:
/// one row far from its bound (`c = −1e4` after scaling) would let through a
/// step that leaves a row near its bound violated by `1e-5`, and the merit
/// function's directional derivative then has no descent left once that
/// violation is the point's.
pub(crate) fn row_tol(tol: f64, c: f64) -> f64 {
    tol * (1.0 + c.abs())
}

/// `max_i |v_i|` (0 for an empty `v`).
pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, &b| a.max(b.abs()))
}

/// Whether every entry is finite.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// ℓ1 violation `Σ|c_E| + Σ max(0, c_I)`.
pub(crate) fn violation_l1(ce: &[f64], ci: &[f64]) -> f64 {
    ce.iter().map(|v| v.abs()).sum::<f64>() + ci.iter().map(|v| v.max(0.0)).sum::<f64>()
}

/// Max violation.
pub(crate) fn violation_inf(ce: &[f64], ci: &[f64]) -> f64 {
    ce.iter()
        .map(|v| v.abs())
        .chain(ci.iter().map(|v| v.max(0.0)))
        .fold(0.0, f64::max)
}

/// A triplet pattern as runs of consecutive entries in one row: `(row, range)`.
/// Trajectory NLPs list their entries row by row, so a run is a whole row and
/// the products below load each row's multiplier or result once (and skip a
/// row whose multiplier is zero: most inequalities' are).
pub(crate) struct RowRuns(pub(crate) Vec<(usize, std::ops::Range<usize>)>);

impl RowRuns {
    pub(crate) fn new(rows: &[usize]) -> Self {
        let mut runs: Vec<(usize, std::ops::Range<usize>)> = Vec::new();
        for (k, &r) in rows.iter().enumerate() {
            match runs.last_mut() {
                Some((last, range)) if *last == r => range.end = k + 1,
                _ => runs.push((r, k..k + 1)),
            }
        }
        Self(runs)
    }
}

/// `out = J v` for a triplet matrix.
pub(crate) fn jac_mul(runs: &RowRuns, cols: &[usize], vals: &[f64], v: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (r, range) in &runs.0 {
        out[*r] += sparse_dot(&cols[range.clone()], &vals[range.clone()], v);
    }
}

/// `out += Jᵀ y` for a triplet matrix.
pub(crate) fn jac_tmul_add(
    runs: &RowRuns,
    cols: &[usize],
    vals: &[f64],
    y: &[f64],
    out: &mut [f64],
) {
    for (r, range) in &runs.0 {
        let yr = y[*r];
        if yr != 0.0 {
            for (&j, &x) in cols[range.clone()].iter().zip(&vals[range.clone()]) {
                out[j] += x * yr;
            }
        }
    }
}

/// `J <- diag(s) J` for a triplet matrix.
pub(crate) fn scale_rows(runs: &RowRuns, vals: &mut [f64], s: &[f64]) {
    for (r, range) in &runs.0 {
        let sr = s[*r];
        for x in &mut vals[range.clone()] {
            *x *= sr;
        }
    }
}

/// `v <- diag(s) v`.
pub(crate) fn scale_vec(v: &mut [f64], s: &[f64]) {
    for (a, b) in v.iter_mut().zip(s) {
        *a *= b;
    }
}

/// `x` clipped into `[lb, ub]`.
pub(crate) fn clip(x: &mut [f64], lb: &[f64], ub: &[f64]) {
    for i in 0..x.len() {
        x[i] = x[i].max(lb[i]).min(ub[i]);
    }
}
