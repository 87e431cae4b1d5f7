//! The QP from nothing, by the dual active-set method of Goldfarb and Idnani.
//!
//! The primal–dual iterations of [`super::active_set`] find a QP's solution
//! from a nearby working set; far from it (the first QP of a solve, a QP
//! after a large step) they give up. This method needs no starting set: from
//! the unconstrained minimizer `d = -P⁻¹g` it adds one violated constraint at
//! a time, dropping the members whose multipliers would turn negative, so
//! that every iterate is the minimizer over its active set with nonnegative
//! multipliers (dual feasible) and the objective rises at every step. It ends
//! after finitely many steps at the solution, or with a violated constraint
//! that no step can reach: a proof that the QP is infeasible.
//!
//! With `P = LLᵀ` the method keeps `J = L⁻ᵀQ` and the upper-triangular `R`
//! with `L⁻¹N = Q [R; 0]` for the active normals `N`, updated by Givens
//! rotations when a constraint joins or leaves: `O(n²)` per change, after one
//! `O(n³/3)` inverse of `L`. The step towards constraint `p` (normal `n_p`) is
//! `z = J₂J₂ᵀn_p` in the primal space and `r = R⁻¹J₁ᵀn_p` in the dual space.
//! Equalities join first, with the orientation that makes them violated, and
//! never leave. They join together: one blocked Householder QR of `L⁻¹N_E`
//! gives `Q` and `R`, `J = L⁻ᵀQ`, and the minimizer on the equalities is
//! `d = -J₂J₂ᵀg + J₁R⁻ᵀb_E`, in `O(n² m_E)` matrix products, where one
//! equality at a time costs `O(n²)` in rotations each. The LGL baseline's
//! defects are most of its rows (603 for 1 006 variables at 200 nodes),
//! and at 400 nodes the dual method took 60 % of robot Case 3's solve;
//! at 200 nodes the solve went from 4.2–5.4 s to 3.4 s. Equalities that depend
//! on those before them (a diagonal of `R` below [`DEPENDENT`]) join one at
//! a time as before, where the dependent ones are recognized.
//!
//! ## Reference
//! D. Goldfarb, A. Idnani, "A numerically stable dual method for solving
//! strictly convex quadratic programs", Math. Program. 27 (1983) 1–33.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::householder::{
    apply_block_householder_sequence_on_the_right_in_place_scratch,
    apply_block_householder_sequence_on_the_right_in_place_with_conj,
};
use faer::linalg::qr::no_pivoting::factor::{
    qr_in_place, qr_in_place_scratch, recommended_block_size,
};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Conj, MatMut, MatRef, Par, Spec};

use super::kernels::{Jacobians, Row, row_tol, sum4};
use super::qp::QpData;

/// A constraint's normal in the span of the active ones (relative to its
/// length in the metric of `P⁻¹`, squared) cannot be stepped towards.
const DEPENDENT: f64 = 1e-12;

/// How the method ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum DualOutcome {
    /// `d` solves the QP; [`DualActiveSet::active`] is its active set.
    Solved,
    /// A violated constraint that no step reaches: the QP has no feasible point.
    Infeasible,
    /// Dependent equalities that disagree, or the step limit.
    Failed,
}

/// Workspace of the dual method for QPs of one size.
pub(crate) struct DualActiveSet {
    n: usize,
    m_eq: usize,
    m_ineq: usize,
    /// `J` (column-major `n x n`).
    j: Vec<f64>,
    /// `R` (column-major `n x n`, upper triangle of the leading `q x q`).
    r: Vec<f64>,
    /// The active constraints (see [`DualActiveSet::row`]), in `R`'s order,
    /// and the signs of their normals (`-1` for `c + a·d ≤ 0` and upper
    /// bounds, `±1` for an equality as it joined).
    members: Vec<usize>,
    signs: Vec<f64>,
    /// Multipliers of the members.
    u: Vec<f64>,
    in_set: Vec<bool>,
    /// The normal `n_p` of the constraint joining (`(column, value)`),
    /// `Jᵀn_p`, the primal step `z`, the dual step `R⁻¹(Jᵀn_p)₁`.
    normal: Vec<(usize, f64)>,
    jn: Vec<f64>,
    z: Vec<f64>,
    rz: Vec<f64>,
    /// Row norms of the inequalities (violations are compared as distances),
    /// and `J_I d`.
    norm: Vec<f64>,
    jd: Vec<f64>,
    steps: usize,
    /// `L⁻¹N_E` and then its QR factors (column-major `n x m_eq`), the
    /// Householder block factors, and the scratch of both.
    qr: Vec<f64>,
    qr_coeff: Vec<f64>,
    qr_block: usize,
    qr_stack: MemBuffer,
    /// Whether the equalities join together (else one at a time).
    pub(crate) block_equalities: bool,
    /// The solution.
    pub d: Vec<f64>,
}

impl DualActiveSet {
    pub(crate) fn new(n: usize, m_eq: usize, m_ineq: usize) -> Self {
        // the block path needs independent equalities: at most n of them
        let m_block = if m_eq <= n && n > 0 { m_eq } else { 0 };
        let qr_block = recommended_block_size::<f64>(n.max(1), m_block.max(1));
        let scratch = StackReq::any_of(&[
            qr_in_place_scratch::<f64>(n, m_block, qr_block, Par::Seq, Spec::default()),
            apply_block_householder_sequence_on_the_right_in_place_scratch::<f64>(n, qr_block, n),
        ]);
        Self {
            n,
            m_eq,
            m_ineq,
            j: vec![0.0; n * n],
            r: vec![0.0; n * n],
            members: Vec::with_capacity(n),
            signs: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            in_set: vec![false; m_eq + m_ineq + 2 * n],
            normal: Vec::with_capacity(n),
            jn: vec![0.0; n],
            z: vec![0.0; n],
            rz: vec![0.0; n],
            norm: vec![0.0; m_ineq],
            jd: vec![0.0; m_ineq],
            steps: 0,
            qr: vec![0.0; n * m_block],
            qr_coeff: vec![0.0; qr_block * m_block],
            qr_block,
            qr_stack: MemBuffer::new(scratch),
            block_equalities: m_block > 0,
            d: vec![0.0; n],
        }
    }

    /// Constraint `k`: the equalities, then the inequalities, then the lower
    /// and upper bound of each variable.
    fn row(&self, k: usize) -> Row {
        if k < self.m_eq {
            Row::Eq(k)
        } else if k < self.m_eq + self.m_ineq {
            Row::Ineq(k - self.m_eq)
        } else {
            let b = k - self.m_eq - self.m_ineq;
            if b.is_multiple_of(2) {
                Row::Lower(b / 2)
            } else {
                Row::Upper(b / 2)
            }
        }
    }

    /// `a·d - rhs` of constraint `k` held as `a·d = rhs` (bounds: `d_j = rhs`),
    /// so that `sign · residual ≥ 0` is the constraint.
    fn residual(&self, jac: &Jacobians, inp: &QpData<'_>, k: usize) -> f64 {
        match self.row(k) {
            Row::Eq(i) => row_dot(jac, inp, Row::Eq(i), &self.d) + inp.c_eq[i],
            Row::Ineq(i) => row_dot(jac, inp, Row::Ineq(i), &self.d) + inp.c_ineq[i],
            Row::Lower(j) => self.d[j] - (inp.lb[j] - inp.x[j]),
            Row::Upper(j) => self.d[j] - (inp.ub[j] - inp.x[j]),
        }
    }

    /// Solves the QP of `inp` whose Hessian has the Cholesky factor `l`
    /// (lower triangle, column-major). Constraints hold to `primal_tol`
    /// relative to their values at the point ([`row_tol`]).
    pub(crate) fn solve(
        &mut self,
        l: &[f64],
        jac: &Jacobians,
        inp: &QpData<'_>,
        primal_tol: f64,
    ) -> DualOutcome {
        let n = self.n;
        self.unconstrained(l, inp);
        self.members.clear();
        self.signs.clear();
        self.u.clear();
        self.in_set.fill(false);
        self.steps = 0;
        let m_all = self.m_eq + self.m_ineq + 2 * n;
        let max_steps = 5 * (n + m_all) + 50;
        for i in 0..self.m_ineq {
            let s: f64 = jac.entries(inp, Row::Ineq(i)).map(|(_, a)| a * a).sum();
            self.norm[i] = s.sqrt().max(1e-300);
        }

        // the equalities, together, or (dependent ones among them) each
        // oriented to be violated
        let joined = self.block_equalities && self.m_eq > 0 && self.join_equalities(l, jac, inp);
        let one_at_a_time = if joined { 0 } else { self.m_eq };
        for k in 0..one_at_a_time {
            let res = self.residual(jac, inp, k);
            let sign = if res > 0.0 { -1.0 } else { 1.0 };
            match self.add(jac, inp, k, sign, max_steps) {
                Added::Yes => {}
                // a consequence of the equalities before it
                Added::Dependent if res.abs() <= row_tol(primal_tol, inp.c_eq[k]) => {}
                Added::Dependent | Added::Limit => return DualOutcome::Failed,
            }
        }
        loop {
            // the most violated inequality or bound, as a distance
            let mut worst: Option<(f64, usize, f64)> = None;
            jac.ineq_times(inp, &self.d, &mut self.jd);
            for k in self.m_eq..m_all {
                if self.in_set[k] {
                    continue;
                }
                let row = self.row(k);
                let res = match row {
                    Row::Ineq(i) => self.jd[i] + inp.c_ineq[i],
                    Row::Lower(j) if inp.lb[j].is_finite() => self.d[j] - (inp.lb[j] - inp.x[j]),
                    Row::Upper(j) if inp.ub[j].is_finite() => self.d[j] - (inp.ub[j] - inp.x[j]),
                    _ => continue,
                };
                let (sign, violation, dist, c) = match row {
                    Row::Ineq(i) => (-1.0, res, res / self.norm[i], inp.c_ineq[i]),
                    Row::Lower(j) => (1.0, -res, -res, inp.x[j] - inp.lb[j]),
                    Row::Upper(j) => (-1.0, res, res, inp.x[j] - inp.ub[j]),
                    Row::Eq(_) => continue,
                };
                if violation > row_tol(primal_tol, c) && worst.is_none_or(|w| dist > w.0) {
                    worst = Some((dist, k, sign));
                }
            }
            let Some((_, k, sign)) = worst else {
                return DualOutcome::Solved;
            };
            match self.add(jac, inp, k, sign, max_steps) {
                Added::Yes => {}
                Added::Dependent => return DualOutcome::Infeasible,
                Added::Limit => return DualOutcome::Failed,
            }
        }
    }

    /// `J = L⁻ᵀ` and the unconstrained minimizer `d = -J Jᵀ g`.
    fn unconstrained(&mut self, l: &[f64], inp: &QpData<'_>) {
        let n = self.n;
        self.j.fill(0.0);
        for i in 0..n {
            self.j[i * n + i] = 1.0;
        }
        solve_upper_triangular_in_place(
            MatRef::from_column_major_slice(l, n, n).transpose(),
            MatMut::from_column_major_slice_mut(&mut self.j, n, n),
            Par::Seq,
        );
        for c in 0..n {
            let col = &self.j[c * n..(c + 1) * n];
            self.jn[c] = col.iter().zip(inp.g).map(|(a, b)| a * b).sum();
        }
        self.d.fill(0.0);
        for c in 0..n {
            let w = -self.jn[c];
            for (a, b) in self.d.iter_mut().zip(&self.j[c * n..(c + 1) * n]) {
                *a += w * b;
            }
        }
    }

    /// All equalities join at once (`J = L⁻ᵀ` and the unconstrained `d` in
    /// place; see the module docs): `JᵀN_E = Q [R; 0]` by Householder QR,
    /// `J ← J Q`, and `d`, `u` the minimizer on the equalities and its
    /// multipliers (`P d + g = N_E u`). `false`, with `J` and `d` as they
    /// were, if an equality depends on those before it.
    fn join_equalities(&mut self, l: &[f64], jac: &Jacobians, inp: &QpData<'_>) -> bool {
        let (n, me) = (self.n, self.m_eq);
        // the orientation that makes each violated at the unconstrained d
        self.signs.clear();
        for k in 0..me {
            let res = self.residual(jac, inp, k);
            self.signs.push(if res > 0.0 { -1.0 } else { 1.0 });
        }
        // W = Jᵀ N_E = L⁻¹ N_E
        self.qr.fill(0.0);
        for k in 0..me {
            let sign = self.signs[k];
            let col = &mut self.qr[k * n..(k + 1) * n];
            for (i, a) in jac.entries(inp, Row::Eq(k)) {
                col[i] += sign * a;
            }
        }
        solve_lower_triangular_in_place(
            MatRef::from_column_major_slice(l, n, n),
            MatMut::from_column_major_slice_mut(&mut self.qr, n, me),
            Par::Seq,
        );
        // column norms before the factorization, for the dependence test
        for k in 0..me {
            self.rz[k] = self.qr[k * n..(k + 1) * n].iter().map(|v| v * v).sum();
        }
        let stack = MemStack::new(&mut self.qr_stack);
        qr_in_place(
            MatMut::from_column_major_slice_mut(&mut self.qr, n, me),
            MatMut::from_column_major_slice_mut(&mut self.qr_coeff, self.qr_block, me),
            Par::Seq,
            stack,
            Spec::default(),
        );
        for k in 0..me {
            let rkk = self.qr[k * n + k];
            if !(rkk * rkk > DEPENDENT * self.rz[k]) {
                self.signs.clear();
                return false;
            }
        }
        // J ← J Q
        let stack = MemStack::new(&mut self.qr_stack);
        apply_block_householder_sequence_on_the_right_in_place_with_conj(
            MatRef::from_column_major_slice(&self.qr, n, me),
            MatRef::from_column_major_slice(&self.qr_coeff, self.qr_block, me),
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.j, n, n),
            Par::Seq,
            stack,
        );
        // R, with a positive diagonal (column k of J and row k of R negated)
        for c in 0..me {
            self.r[c * n..c * n + c + 1].copy_from_slice(&self.qr[c * n..c * n + c + 1]);
        }
        for k in 0..me {
            if self.r[k * n + k] < 0.0 {
                for c in k..me {
                    self.r[c * n + k] = -self.r[c * n + k];
                }
                for v in &mut self.j[k * n..(k + 1) * n] {
                    *v = -*v;
                }
            }
        }
        // rz = R⁻ᵀ b with b_k = sign_k (-c_k), the right-hand side of n_kᵀd = b_k
        for k in 0..me {
            self.rz[k] = -self.signs[k] * inp.c_eq[k];
        }
        let r = MatRef::from_column_major_slice(&self.r[..n * me], n, me).subrows(0, me);
        solve_lower_triangular_in_place(
            r.transpose(),
            MatMut::from_column_major_slice_mut(&mut self.rz[..me], me, 1),
            Par::Seq,
        );
        // d = -J₂ J₂ᵀ g + J₁ rz
        for c in 0..n {
            let col = &self.j[c * n..(c + 1) * n];
            self.jn[c] = sum4(n, |i| col[i] * inp.g[i]);
        }
        self.d.fill(0.0);
        for c in 0..n {
            let w = if c < me { self.rz[c] } else { -self.jn[c] };
            for (a, b) in self.d.iter_mut().zip(&self.j[c * n..(c + 1) * n]) {
                *a += w * b;
            }
        }
        // u = R⁻¹ (rz + J₁ᵀ g)
        self.u.clear();
        self.u.extend((0..me).map(|k| self.rz[k] + self.jn[k]));
        let mut u = MatMut::from_column_major_slice_mut(&mut self.u[..], me, 1);
        solve_upper_triangular_in_place(r, u.as_mut(), Par::Seq);
        self.members.clear();
        self.members.extend(0..me);
        self.in_set[..me].fill(true);
        self.steps += me;
        true
    }

    /// The active inequalities and bounds of the solution, in the SQP's
    /// encoding (inequality `i`, lower / upper bound of `j` as
    /// `m_ineq + 2 j` / `m_ineq + 2 j + 1`), unsorted.
    pub(crate) fn active(&self) -> impl Iterator<Item = usize> + '_ {
        self.members
            .iter()
            .filter(|&&k| k >= self.m_eq)
            .map(|&k| k - self.m_eq)
    }

    /// Steps towards constraint `k` (normal `sign · a_k`), dropping members
    /// whose multipliers reach zero, until it holds; then it joins the set.
    fn add(
        &mut self,
        jac: &Jacobians,
        inp: &QpData<'_>,
        k: usize,
        sign: f64,
        max_steps: usize,
    ) -> Added {
        let n = self.n;
        let row = self.row(k);
        self.normal.clear();
        self.normal
            .extend(jac.entries(inp, row).map(|(i, a)| (i, sign * a)));
        let mut u_new = 0.0;
        loop {
            self.steps += 1;
            if self.steps > max_steps {
                return Added::Limit;
            }
            let q = self.members.len();
            // Jᵀ n_p
            for c in 0..n {
                self.jn[c] = normal_dot(&self.normal, &self.j[c * n..(c + 1) * n]);
            }
            // z = J₂ (Jᵀn_p)₂
            self.z.fill(0.0);
            for c in q..n {
                let w = self.jn[c];
                if w != 0.0 {
                    for (a, b) in self.z.iter_mut().zip(&self.j[c * n..(c + 1) * n]) {
                        *a += w * b;
                    }
                }
            }
            // r = R⁻¹ (Jᵀn_p)₁
            for i in (0..q).rev() {
                let mut v = self.jn[i];
                for c in i + 1..q {
                    v -= self.r[c * n + i] * self.rz[c];
                }
                self.rz[i] = v / self.r[i * n + i];
            }
            let total: f64 = self.jn.iter().map(|v| v * v).sum();
            let free: f64 = self.jn[q..].iter().map(|v| v * v).sum();
            let primal = free > DEPENDENT * total;
            // the dual step limit: the first member (not an equality) to reach zero
            let mut t_dual = f64::INFINITY;
            let mut leave = None;
            for (c, &m) in self.members.iter().enumerate() {
                if m >= self.m_eq && self.rz[c] > 0.0 {
                    let t = self.u[c] / self.rz[c];
                    if t < t_dual {
                        t_dual = t;
                        leave = Some(c);
                    }
                }
            }
            // the full step: zᵀn_p = |(Jᵀn_p)₂|²
            let slack = sign * self.residual(jac, inp, k);
            let t_full = if primal {
                (-slack / free).max(0.0)
            } else {
                f64::INFINITY
            };
            if !primal && leave.is_none() {
                return Added::Dependent;
            }
            let t = t_full.min(t_dual);
            if primal {
                for (a, b) in self.d.iter_mut().zip(&self.z) {
                    *a += t * b;
                }
            }
            for (a, b) in self.u.iter_mut().zip(&self.rz) {
                *a -= t * b;
            }
            u_new += t;
            if primal && t_full <= t_dual {
                self.join(k, sign, u_new);
                return Added::Yes;
            }
            let c = leave.expect("a dual step has a leaving member");
            self.leave(c);
        }
    }

    /// Constraint `k` joins: rotations of `J`'s free columns fold `Jᵀn_p` into
    /// its first free entry, the new column of `R`.
    fn join(&mut self, k: usize, sign: f64, u: f64) {
        let n = self.n;
        let q = self.members.len();
        for i in (q + 1..n).rev() {
            let (a, b) = (self.jn[i - 1], self.jn[i]);
            if b == 0.0 {
                continue;
            }
            let h = norm2(a, b);
            let (c, s) = (a / h, b / h);
            self.jn[i - 1] = h;
            self.jn[i] = 0.0;
            rotate_columns(&mut self.j, n, i - 1, c, s);
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&self.jn[..=q]);
        self.members.push(k);
        self.signs.push(sign);
        self.u.push(u);
        self.in_set[k] = true;
    }

    /// Member `c` leaves: its column of `R` goes, and rotations of rows
    /// (with `J`'s columns) restore the triangle.
    fn leave(&mut self, c: usize) {
        let n = self.n;
        let q = self.members.len();
        for col in c..q - 1 {
            let (dst, src) = (col * n, (col + 1) * n);
            self.r.copy_within(src..src + col + 2, dst);
        }
        for i in c..q - 1 {
            let (a, b) = (self.r[i * n + i], self.r[i * n + i + 1]);
            if b == 0.0 {
                continue;
            }
            let h = norm2(a, b);
            let (cs, sn) = (a / h, b / h);
            self.r[i * n + i] = h;
            self.r[i * n + i + 1] = 0.0;
            for col in i + 1..q - 1 {
                let (x, y) = (self.r[col * n + i], self.r[col * n + i + 1]);
                self.r[col * n + i] = cs * x + sn * y;
                self.r[col * n + i + 1] = -sn * x + cs * y;
            }
            rotate_columns(&mut self.j, n, i, cs, sn);
        }
        let k = self.members.remove(c);
        self.signs.remove(c);
        self.u.remove(c);
        self.in_set[k] = false;
    }
}

/// The outcome of a step towards one constraint.
enum Added {
    Yes,
    /// Its normal lies in the span of the members' and no member can leave.
    Dependent,
    Limit,
}

/// Columns `i` and `i + 1` of the column-major `n x n` matrix `j` become
/// `c j_i + s j_{i+1}` and `-s j_i + c j_{i+1}`.
fn rotate_columns(j: &mut [f64], n: usize, i: usize, c: f64, s: f64) {
    let (left, right) = j[i * n..(i + 2) * n].split_at_mut(n);
    for (x, y) in left.iter_mut().zip(right.iter_mut()) {
        let (a, b) = (*x, *y);
        *x = c * a + s * b;
        *y = -s * a + c * b;
    }
}

/// `Σ a v[i]` over the sparse normal's `(i, a)`.
fn normal_dot(normal: &[(usize, f64)], v: &[f64]) -> f64 {
    sum4(normal.len(), |k| normal[k].1 * v[normal[k].0])
}

/// `sqrt(a² + b²)` of a Givens rotation: the plain formula where it cannot
/// overflow or underflow, `hypot` (several times slower) elsewhere.
fn norm2(a: f64, b: f64) -> f64 {
    let m = a.abs().max(b.abs());
    if m > 1e-150 && m < 1e150 {
        (a * a + b * b).sqrt()
    } else {
        a.hypot(b)
    }
}

/// `a_row · v`.
fn row_dot(jac: &Jacobians, inp: &QpData<'_>, row: Row, v: &[f64]) -> f64 {
    jac.dot(inp, row, v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::active_set::tests::{RandomQp, random_numbers};
    use crate::nlp::qp::{HessianRef, QpStatus};

    /// The Cholesky factor of the column-major `n x n` matrix `p` (by
    /// nalgebra, independent of the factorization the solver uses).
    fn cholesky(p: &[f64], n: usize) -> Vec<f64> {
        let m = nalgebra::DMatrix::from_column_slice(n, n, p);
        let l = m.cholesky().expect("positive definite").l();
        l.as_slice().to_vec()
    }

    /// A small QP with dense rows: `P`, `g`, equalities `J_E d = -c_E`,
    /// inequalities `c_I + J_I d ≤ 0`, bounds on `x + d` (`x = 0`).
    struct Small {
        n: usize,
        p: Vec<f64>,
        g: Vec<f64>,
        je: Vec<f64>,
        ce: Vec<f64>,
        ji: Vec<f64>,
        ci: Vec<f64>,
        lb: Vec<f64>,
        ub: Vec<f64>,
        x: Vec<f64>,
    }

    impl Small {
        fn solve(&self) -> (DualOutcome, DualActiveSet) {
            let n = self.n;
            let (me, mi) = (self.ce.len(), self.ci.len());
            let dense = |m: usize| -> (Vec<usize>, Vec<usize>) {
                (
                    (0..m * n).map(|k| k / n).collect(),
                    (0..m * n).map(|k| k % n).collect(),
                )
            };
            let (pe, pi) = (dense(me), dense(mi));
            let mut jac = Jacobians::new(n, (&pe.0, &pe.1), (&pi.0, &pi.1), me, mi);
            let inp = QpData {
                x: &self.x,
                lb: &self.lb,
                ub: &self.ub,
                g: &self.g,
                c_eq: &self.ce,
                c_ineq: &self.ci,
                jac_eq: &self.je,
                jac_ineq: &self.ji,
                hessian: HessianRef::Dense(&self.p),
            };
            let mut dual = DualActiveSet::new(n, me, mi);
            jac.load(&inp);
            let out = dual.solve(&cholesky(&self.p, n), &jac, &inp, 1e-12);
            (out, dual)
        }
    }

    /// `min ½|d - (2, 2)|²` subject to `d₁ + d₂ ≤ 1` and `d₁ ≤ 0`: the corner
    /// `(0, 1)`, where both constraints are active with multipliers 1 and 1.
    #[test]
    fn finds_the_corner_of_a_projection() {
        let qp = Small {
            n: 2,
            p: vec![1.0, 0.0, 0.0, 1.0],
            g: vec![-2.0, -2.0],
            je: vec![],
            ce: vec![],
            ji: vec![1.0, 1.0],
            ci: vec![-1.0],
            lb: vec![f64::NEG_INFINITY; 2],
            ub: vec![0.0, f64::INFINITY],
            x: vec![0.0; 2],
        };
        let (out, dual) = qp.solve();
        assert_eq!(out, DualOutcome::Solved);
        assert!(
            (dual.d[0]).abs() < 1e-14 && (dual.d[1] - 1.0).abs() < 1e-14,
            "{:?}",
            dual.d
        );
        let mut active: Vec<usize> = dual.active().collect();
        active.sort_unstable();
        // the inequality (0) and the upper bound of d₁ (1 + 2·0 + 1)
        assert_eq!(active, vec![0, 2]);
        for u in &dual.u {
            assert!((u - 1.0).abs() < 1e-14, "multipliers {:?}", dual.u);
        }
    }

    /// `d₁ + d₂ ≤ -1` with `d ≥ 0` has no solution; a repeated equality is
    /// dropped when it agrees with the first and fails the solve otherwise.
    #[test]
    fn reports_infeasible_and_dependent_constraints() {
        let base = Small {
            n: 2,
            p: vec![2.0, 0.5, 0.5, 1.0],
            g: vec![1.0, -1.0],
            je: vec![],
            ce: vec![],
            ji: vec![1.0, 1.0],
            ci: vec![1.0],
            lb: vec![0.0; 2],
            ub: vec![f64::INFINITY; 2],
            x: vec![0.0; 2],
        };
        assert_eq!(base.solve().0, DualOutcome::Infeasible);
        // d₁ - d₂ = 0.5 twice: the solution of the single equality
        let twice = Small {
            je: vec![1.0, -1.0, 2.0, -2.0],
            ce: vec![-0.5, -1.0],
            ji: vec![],
            ci: vec![],
            lb: vec![f64::NEG_INFINITY; 2],
            ..base
        };
        let (out, dual) = twice.solve();
        assert_eq!(out, DualOutcome::Solved);
        // min ½dᵀPd + gᵀd on d₁ = d₂ + 0.5: stationarity along (1, 1)
        let (d1, d2) = (dual.d[0], dual.d[1]);
        assert!((d1 - d2 - 0.5).abs() < 1e-14);
        let grad = [2.0 * d1 + 0.5 * d2 + 1.0, 0.5 * d1 + d2 - 1.0];
        assert!((grad[0] + grad[1]).abs() < 1e-13, "{grad:?}");
        let clash = Small {
            ce: vec![-0.5, 0.0],
            ..twice
        };
        assert_eq!(clash.solve().0, DualOutcome::Failed);
    }

    /// On random strictly convex QPs (one equality, a duplicated inequality,
    /// bounds on every other variable; 6 x 9 and 20 x 60), where rows 2 and
    /// 3 bound `a·d` from both sides (a slab; every other draw an empty
    /// one), the method ends `Solved` exactly where Clarabel does, with
    /// Clarabel's step, and `Infeasible` where Clarabel finds the QP
    /// infeasible; its multipliers satisfy the QP's stationarity and are
    /// nonnegative.
    #[test]
    fn agrees_with_clarabel_on_random_qps() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let (mut solved, mut infeasible) = (0, 0);
        for (n, m) in [(6, 9), (20, 60)] {
            for draw in 0..150 {
                let v = random_numbers(&mut state, 97);
                let mut qp = RandomQp::new(n, m, &v);
                // row 3 = -row 2: -c₃ ≤ a·d ≤ -c₂, empty for c₂ + c₃ > 0
                for j in 0..n {
                    qp.ji[3 * n + j] = -qp.ji[2 * n + j];
                }
                qp.ci[3] = -qp.ci[2] + if draw % 2 == 0 { -0.3 } else { 0.1 };
                let reference = qp.clarabel_status();
                let pat_e: (Vec<usize>, Vec<usize>) = (vec![0; n], (0..n).collect());
                let pat_i: (Vec<usize>, Vec<usize>) = (
                    (0..m * n).map(|k| k / n).collect(),
                    (0..m * n).map(|k| k % n).collect(),
                );
                let mut jac = Jacobians::new(n, (&pat_e.0, &pat_e.1), (&pat_i.0, &pat_i.1), 1, m);
                let inp = qp.inputs(HessianRef::Dense(&qp.p));
                let mut dual = DualActiveSet::new(n, 1, m);
                jac.load(&inp);
                let out = dual.solve(&cholesky(&qp.p, n), &jac, &inp, 1e-10);
                match reference {
                    Ok(r) => {
                        assert_eq!(out, DualOutcome::Solved, "n = {n}: Clarabel solved it");
                        for j in 0..n {
                            assert!((dual.d[j] - r.d[j]).abs() <= 1e-6, "n = {n}: d[{j}]");
                        }
                        check_kkt(&dual, &qp, &jac, &inp);
                        solved += 1;
                    }
                    Err(QpStatus::Infeasible) => {
                        assert_eq!(
                            out,
                            DualOutcome::Infeasible,
                            "n = {n}: Clarabel: infeasible"
                        );
                        infeasible += 1;
                    }
                    Err(status) => panic!("Clarabel: {status:?}"),
                }
            }
        }
        eprintln!("{solved} solved, {infeasible} infeasible");
        assert!(
            solved >= 100 && infeasible >= 100,
            "{solved} solved, {infeasible} infeasible"
        );
    }

    /// With several equalities (random rows, and in every third draw one
    /// that is the sum of two others, consistently), the equalities joined
    /// together end where joining them one at a time does: the same
    /// outcome, the same step, and multipliers that satisfy the QP's
    /// stationarity.
    #[test]
    fn equalities_joined_together_agree_with_one_at_a_time() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let (n, m, me) = (20, 12, 6);
        let mut solved = 0;
        for draw in 0..60 {
            let v = random_numbers(&mut state, 97);
            let qp = RandomQp::new(n, m, &v);
            let mut je = random_numbers(&mut state, me * n);
            let mut ce: Vec<f64> = random_numbers(&mut state, me)
                .iter()
                .map(|c| 0.05 * c)
                .collect();
            if draw % 3 == 0 {
                for j in 0..n {
                    je[5 * n + j] = je[j] + je[n + j];
                }
                ce[5] = ce[0] + ce[1];
            }
            let pat_e: (Vec<usize>, Vec<usize>) = (
                (0..me * n).map(|k| k / n).collect(),
                (0..me * n).map(|k| k % n).collect(),
            );
            let pat_i: (Vec<usize>, Vec<usize>) = (
                (0..m * n).map(|k| k / n).collect(),
                (0..m * n).map(|k| k % n).collect(),
            );
            let mut jac = Jacobians::new(n, (&pat_e.0, &pat_e.1), (&pat_i.0, &pat_i.1), me, m);
            let inp = QpData {
                c_eq: &ce,
                jac_eq: &je,
                ..qp.inputs(HessianRef::Dense(&qp.p))
            };
            jac.load(&inp);
            let l = cholesky(&qp.p, n);
            let mut together = DualActiveSet::new(n, me, m);
            let mut single = DualActiveSet::new(n, me, m);
            single.block_equalities = false;
            let out = together.solve(&l, &jac, &inp, 1e-10);
            assert_eq!(out, single.solve(&l, &jac, &inp, 1e-10), "draw {draw}");
            if out == DualOutcome::Solved {
                for j in 0..n {
                    let (a, b) = (together.d[j], single.d[j]);
                    assert!((a - b).abs() <= 1e-9, "draw {draw}: d[{j}] {a} vs {b}");
                }
                check_kkt(&together, &qp, &jac, &inp);
                solved += 1;
            }
        }
        assert!(solved >= 10, "{solved} solved");
    }

    /// `P d + g = Σ u_p n_p` over the members, `u ≥ 0` for inequalities and
    /// bounds, every member's constraint at equality.
    fn check_kkt(dual: &DualActiveSet, qp: &RandomQp, jac: &Jacobians, inp: &QpData<'_>) {
        let n = qp.n;
        let mut res: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| qp.p[j * n + i] * dual.d[j]).sum::<f64>() + qp.g[i])
            .collect();
        for ((&k, &u), &sign) in dual.members.iter().zip(&dual.u).zip(&dual.signs) {
            let row = dual.row(k);
            let r = dual.residual(jac, inp, k);
            assert!(r.abs() < 1e-9, "member {k}: residual {r}");
            if !matches!(row, Row::Eq(_)) {
                assert!(u >= -1e-12, "member {k}: multiplier {u}");
            }
            for (c, a) in jac.entries(inp, row) {
                res[c] -= sign * u * a;
            }
        }
        let scale = 1.0 + qp.g.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        for (j, r) in res.iter().enumerate() {
            assert!(r.abs() < 1e-9 * scale, "stationarity [{j}]: {r}");
        }
    }
}
