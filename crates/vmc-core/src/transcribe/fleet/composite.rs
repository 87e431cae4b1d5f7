//! One NLP of several vehicles' NLPs: each vehicle's variables are its own
//! except the shared ones (the final time, a VMC fleet's prey), the rows are
//! stacked, and the separation rows couple pairs of vehicles.
//!
//! A block's local variable `l` is `factor_l` times a global variable (a
//! shared final time may be scaled differently in each block), so gradients,
//! Jacobian columns and Hessian entries are scaled on the way out. Patterns
//! are concatenated: duplicate coordinates are summed by the solver.

use num_dual::{Dual64, HyperDual64};

use crate::fleet::Separation;
use crate::model::Scalar;
use crate::nlp::{Dims, EvalError, HessianMode, NlpProblem, Pattern};
use crate::transcribe::TranscribedNlp;

/// What the composite needs of a vehicle's NLP beyond [`TranscribedNlp`].
pub(in crate::transcribe) trait FleetBlock: TranscribedNlp {
    /// The local variables every block of the fleet shares, in one order for
    /// all blocks, with the physical value of one local unit.
    fn shared(&self) -> Vec<(usize, f64)>;

    /// The local variables node `k`'s position depends on.
    fn position_support(&self, k: usize) -> Vec<usize>;

    /// The position at node `k` at the local point `z`.
    fn position<T: Scalar>(&self, z: &[T], k: usize, out: &mut [T]);
}

pub(super) struct Block<B> {
    pub nlp: B,
    /// Global index and factor of each local variable: `local = factor · global`.
    pub map: Vec<(usize, f64)>,
    eq0: usize,
    ineq0: usize,
    m_eq: usize,
    m_ineq: usize,
    /// Local Jacobian and Hessian patterns, and their values' scratch.
    pat: [Pattern; 2],
    hess: Option<Pattern>,
    x: Vec<f64>,
    grad: Vec<f64>,
    vals: [Vec<f64>; 3],
    support: Vec<Vec<usize>>,
    zh: Vec<HyperDual64>,
    zd: Vec<Dual64>,
}

impl<B: FleetBlock> Block<B> {
    fn gather(&mut self, x: &[f64]) {
        for (l, &(g, f)) in self.map.iter().enumerate() {
            self.x[l] = f * x[g];
        }
    }
}

/// One separation row per node: `1 − ‖r_a − r_b‖²/d² ≤ 0`.
struct SeparationRows {
    vehicles: [usize; 2],
    inv_d2: f64,
}

/// The fleet's NLP (module docs).
pub(super) struct Composite<B> {
    pub blocks: Vec<Block<B>>,
    seps: Vec<SeparationRows>,
    nodes: usize,
    na: usize,
    nz: usize,
    m_eq: usize,
    m_ineq: usize,
    /// The first separation row.
    sep0: usize,
    x0: Vec<f64>,
    /// The global columns of each separation row (`s · nodes + k`): node
    /// `k`'s support in `a`, then in `b`.
    entries: Vec<Vec<usize>>,
    // scratch for the separation rows
    ra: Vec<f64>,
    rb: Vec<f64>,
    ja: Vec<f64>,
    jb: Vec<f64>,
    curv: Vec<f64>,
}

impl<B: FleetBlock> Composite<B> {
    /// Stacks `nlps` (from their initial points) with the rows of
    /// `separations`; `nodes` and `na` are every vehicle's.
    pub fn new(nlps: Vec<B>, separations: &[Separation], nodes: usize, na: usize) -> Self {
        let shared0 = nlps[0].shared();
        let mut nz = shared0.len();
        let (mut m_eq, mut m_ineq) = (0, 0);
        let mut x0 = vec![0.0; nz];
        let mut blocks = Vec::with_capacity(nlps.len());
        for (i, nlp) in nlps.into_iter().enumerate() {
            let d = nlp.dims();
            let shared = nlp.shared();
            let mut map = vec![(usize::MAX, 1.0); d.n];
            for (s, (&(l, unit), &(_, unit0))) in shared.iter().zip(&shared0).enumerate() {
                map[l] = (s, unit0 / unit);
            }
            for entry in map.iter_mut().filter(|e| e.0 == usize::MAX) {
                *entry = (nz, 1.0);
                nz += 1;
                x0.push(0.0);
            }
            let start = nlp.initial_point();
            for (l, &(g, f)) in map.iter().enumerate() {
                if i == 0 || f == 1.0 && g >= shared0.len() {
                    x0[g] = start[l] / f;
                }
            }
            let pat = {
                let (e, q) = nlp.jacobian_pattern();
                [e, q]
            };
            let hess = nlp.hessian_pattern();
            let nvals = [
                pat[0].len(),
                pat[1].len(),
                hess.as_ref().map_or(0, Pattern::len),
            ];
            let support = (0..nodes).map(|k| nlp.position_support(k)).collect();
            blocks.push(Block {
                map,
                eq0: m_eq,
                ineq0: m_ineq,
                m_eq: d.m_eq,
                m_ineq: d.m_ineq,
                pat,
                hess,
                x: vec![0.0; d.n],
                grad: vec![0.0; d.n],
                vals: nvals.map(|n| vec![0.0; n]),
                support,
                zh: vec![HyperDual64::from(0.0); d.n],
                zd: vec![Dual64::from(0.0); d.n],
                nlp,
            });
            m_eq += d.m_eq;
            m_ineq += d.m_ineq;
        }
        let sep0 = m_ineq;
        m_ineq += separations.len() * nodes;
        let entries = separations
            .iter()
            .flat_map(|s| {
                let [a, b] = s.vehicles;
                let blocks = &blocks;
                (0..nodes).map(move |k| {
                    let (ba, bb) = (&blocks[a], &blocks[b]);
                    ba.support[k]
                        .iter()
                        .map(|&l| ba.map[l].0)
                        .chain(bb.support[k].iter().map(|&l| bb.map[l].0))
                        .collect()
                })
            })
            .collect();
        Self {
            blocks,
            seps: separations
                .iter()
                .map(|s| SeparationRows {
                    vehicles: s.vehicles,
                    inv_d2: 1.0 / (s.distance * s.distance),
                })
                .collect(),
            nodes,
            na,
            nz,
            m_eq,
            m_ineq,
            sep0,
            x0,
            entries,
            ra: vec![0.0; na],
            rb: vec![0.0; na],
            ja: Vec::new(),
            jb: Vec::new(),
            curv: Vec::new(),
        }
    }

    /// The local point of block `i` at the global `x`.
    pub fn local_point(&self, i: usize, x: &[f64]) -> Vec<f64> {
        self.blocks[i].map.iter().map(|&(g, f)| f * x[g]).collect()
    }

    /// The rows of block `i`: its first equality and inequality rows and
    /// their counts.
    pub fn rows(&self, i: usize) -> [usize; 4] {
        let b = &self.blocks[i];
        [b.eq0, b.m_eq, b.ineq0, b.m_ineq]
    }

    /// The first row of separation `j` (one row per node).
    pub fn separation_row(&self, j: usize) -> usize {
        self.sep0 + j * self.nodes
    }

    /// Every block's local point at `x` (their scratch).
    fn gather(&mut self, x: &[f64]) {
        for b in &mut self.blocks {
            b.gather(x);
        }
    }

    /// Both vehicles' positions at node `k` (in `ra`, `rb`) and their
    /// Jacobians ([`Self::position_jacobian`]).
    fn pair_at(&mut self, a: usize, b: usize, k: usize) {
        self.blocks[a]
            .nlp
            .position(&self.blocks[a].x, k, &mut self.ra);
        self.blocks[b]
            .nlp
            .position(&self.blocks[b].x, k, &mut self.rb);
        let (mut ja, mut jb) = (std::mem::take(&mut self.ja), std::mem::take(&mut self.jb));
        self.position_jacobian(a, k, &mut ja);
        self.position_jacobian(b, k, &mut jb);
        (self.ja, self.jb) = (ja, jb);
    }

    /// `∂r_c/∂z_l` (global units) at node `k` of block `i` for its support,
    /// row-major `na × support`, at the block's gathered point.
    fn position_jacobian(&mut self, i: usize, k: usize, out: &mut Vec<f64>) {
        let na = self.na;
        let b = &mut self.blocks[i];
        let s = b.support[k].len();
        out.clear();
        out.resize(na * s, 0.0);
        for (zd, &x) in b.zd.iter_mut().zip(&b.x) {
            *zd = Dual64::from(x);
        }
        let mut r = [Dual64::from(0.0); crate::model::MAX_POSITIONS];
        for (j, &l) in b.support[k].iter().enumerate() {
            b.zd[l].eps = 1.0;
            b.nlp.position(&b.zd, k, &mut r[..na]);
            b.zd[l].eps = 0.0;
            for c in 0..na {
                out[c * s + j] = r[c].eps * b.map[l].1;
            }
        }
    }
}

impl<B: FleetBlock> NlpProblem for Composite<B> {
    fn dims(&self) -> Dims {
        Dims::new(self.nz, self.m_eq, self.m_ineq)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(f64::NEG_INFINITY);
        ub.fill(f64::INFINITY);
        for b in &self.blocks {
            let n = b.map.len();
            let (mut l, mut u) = (vec![0.0; n], vec![0.0; n]);
            b.nlp.bounds(&mut l, &mut u);
            for (j, &(g, f)) in b.map.iter().enumerate() {
                lb[g] = lb[g].max(l[j] / f);
                ub[g] = ub[g].min(u[j] / f);
            }
        }
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.gather(x);
        let mut total = 0.0;
        for b in &mut self.blocks {
            total += b.nlp.objective(&b.x)?;
        }
        Ok(total)
    }

    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.gather(x);
        g.fill(0.0);
        for b in &mut self.blocks {
            b.nlp.gradient(&b.x, &mut b.grad)?;
            for (&gl, &(i, f)) in b.grad.iter().zip(&b.map) {
                g[i] += f * gl;
            }
        }
        Ok(())
    }

    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.gather(x);
        for b in &mut self.blocks {
            b.nlp.constraints(
                &b.x,
                &mut c_eq[b.eq0..b.eq0 + b.m_eq],
                &mut c_ineq[b.ineq0..b.ineq0 + b.m_ineq],
            )?;
        }
        let mut row = self.sep0;
        for s in &self.seps {
            let [a, b] = s.vehicles;
            for k in 0..self.nodes {
                self.blocks[a]
                    .nlp
                    .position(&self.blocks[a].x, k, &mut self.ra);
                self.blocks[b]
                    .nlp
                    .position(&self.blocks[b].x, k, &mut self.rb);
                let d2: f64 = self
                    .ra
                    .iter()
                    .zip(&self.rb)
                    .map(|(p, q)| (p - q) * (p - q))
                    .sum();
                c_ineq[row] = 1.0 - d2 * s.inv_d2;
                row += 1;
            }
        }
        Ok(())
    }

    fn jacobian_pattern(&self) -> (Pattern, Pattern) {
        let (mut er, mut ec, mut ir, mut ic) = (vec![], vec![], vec![], vec![]);
        for b in &self.blocks {
            for (r, c) in b.pat[0].rows().iter().zip(b.pat[0].cols()) {
                er.push(b.eq0 + r);
                ec.push(b.map[*c].0);
            }
            for (r, c) in b.pat[1].rows().iter().zip(b.pat[1].cols()) {
                ir.push(b.ineq0 + r);
                ic.push(b.map[*c].0);
            }
        }
        for (j, e) in self.entries.iter().enumerate() {
            for &g in e {
                ir.push(self.sep0 + j);
                ic.push(g);
            }
        }
        (Pattern::new(er, ec), Pattern::new(ir, ic))
    }

    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        self.gather(x);
        let (mut e, mut q) = (0, 0);
        for b in &mut self.blocks {
            let [ve, vq, _] = &mut b.vals;
            b.nlp.jacobian_values(&b.x, ve, vq)?;
            for (v, c) in ve.iter().zip(b.pat[0].cols()) {
                jac_eq[e] = v * b.map[*c].1;
                e += 1;
            }
            for (v, c) in vq.iter().zip(b.pat[1].cols()) {
                jac_ineq[q] = v * b.map[*c].1;
                q += 1;
            }
        }
        for j in 0..self.seps.len() {
            let ([a, b], inv_d2) = (self.seps[j].vehicles, self.seps[j].inv_d2);
            for k in 0..self.nodes {
                self.pair_at(a, b, k);
                // ∂/∂z (1 − ‖Δ‖²/d²) = −(2/d²) Σ_c Δ_c (∂r_a,c − ∂r_b,c)
                for (jac, sign) in [(&self.ja, 1.0), (&self.jb, -1.0)] {
                    let s = jac.len() / self.na;
                    for l in 0..s {
                        let mut v = 0.0;
                        for c in 0..self.na {
                            v += (self.ra[c] - self.rb[c]) * jac[c * s + l];
                        }
                        jac_ineq[q] = -2.0 * inv_d2 * sign * v;
                        q += 1;
                    }
                }
            }
        }
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        let (mut rows, mut cols) = (vec![], vec![]);
        for b in &self.blocks {
            let h = b.hess.as_ref()?;
            for (r, c) in h.rows().iter().zip(h.cols()) {
                let (gr, gc) = (b.map[*r].0, b.map[*c].0);
                rows.push(gr.max(gc));
                cols.push(gr.min(gc));
            }
        }
        for e in &self.entries {
            for i in 0..e.len() {
                for j in 0..=i {
                    rows.push(e[i].max(e[j]));
                    cols.push(e[i].min(e[j]));
                }
            }
        }
        Some(Pattern::new(rows, cols))
    }

    fn preferred_hessian(&self) -> HessianMode {
        self.blocks[0].nlp.preferred_hessian()
    }

    /// The blocks' Hessians, and of each separation row
    /// `−(2/d²) [Σ_c ∇Δ_c ∇Δ_cᵀ + Δ_c ∇²Δ_c]` with `Δ = r_a − r_b`.
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.gather(x);
        let mut o = 0;
        for b in &mut self.blocks {
            let Some(h) = &b.hess else {
                return Err(EvalError::Unsupported("a vehicle without an exact Hessian"));
            };
            b.nlp.hessian_values(
                &b.x,
                obj_factor,
                &lambda_eq[b.eq0..b.eq0 + b.m_eq],
                &lambda_ineq[b.ineq0..b.ineq0 + b.m_ineq],
                &mut b.vals[2],
            )?;
            for ((v, r), c) in b.vals[2].iter().zip(h.rows()).zip(h.cols()) {
                out[o] = v * b.map[*r].1 * b.map[*c].1;
                o += 1;
            }
        }
        let na = self.na;
        let mut curv = std::mem::take(&mut self.curv);
        for j in 0..self.seps.len() {
            let ([a, b], inv_d2) = (self.seps[j].vehicles, self.seps[j].inv_d2);
            for k in 0..self.nodes {
                let mu = lambda_ineq[self.sep0 + j * self.nodes + k];
                self.pair_at(a, b, k);
                let (ja, jb) = (&self.ja, &self.jb);
                let (sa, sb) = (ja.len() / na, jb.len() / na);
                let e = &self.entries[j * self.nodes + k];
                // ∇Δ_c over the entries: +∂r_a then −∂r_b
                let grad = |c: usize, i: usize| {
                    if i < sa {
                        ja[c * sa + i]
                    } else {
                        -jb[c * sb + i - sa]
                    }
                };
                let coef = -2.0 * inv_d2 * mu;
                curv.clear();
                curv.resize(e.len() * e.len(), 0.0);
                if mu != 0.0 {
                    // Δ_c ∇²r_a,c and −Δ_c ∇²r_b,c, each within its block
                    for (blk, off, sign) in [(a, 0, 1.0), (b, sa, -1.0)] {
                        let mut delta = [0.0; crate::model::MAX_POSITIONS];
                        for ((d, p), q) in delta.iter_mut().zip(&self.ra).zip(&self.rb) {
                            *d = p - q;
                        }
                        let Block {
                            nlp,
                            map,
                            x,
                            support,
                            zh,
                            ..
                        } = &mut self.blocks[blk];
                        for (zh, &xv) in zh.iter_mut().zip(x.iter()) {
                            *zh = HyperDual64::from(xv);
                        }
                        let sup = &support[k];
                        let mut r = [HyperDual64::from(0.0); crate::model::MAX_POSITIONS];
                        for (i1, &l1) in sup.iter().enumerate() {
                            for (i2, &l2) in sup.iter().enumerate().take(i1 + 1) {
                                zh[l1].eps1 = 1.0;
                                zh[l2].eps2 = 1.0;
                                nlp.position(zh, k, &mut r[..na]);
                                zh[l1].eps1 = 0.0;
                                zh[l2].eps2 = 0.0;
                                let f = map[l1].1 * map[l2].1;
                                let v: f64 = (0..na).map(|c| delta[c] * r[c].eps1eps2).sum();
                                curv[(off + i1) * e.len() + off + i2] += sign * v * f;
                            }
                        }
                    }
                }
                for i in 0..e.len() {
                    for jj in 0..=i {
                        let mut v = 0.0;
                        if mu != 0.0 {
                            let gn: f64 = (0..na).map(|c| grad(c, i) * grad(c, jj)).sum();
                            v = coef * (gn + curv[i * e.len() + jj]);
                            // two entries of one global variable: both (i, j) and (j, i)
                            if i != jj && e[i] == e[jj] {
                                v *= 2.0;
                            }
                        }
                        out[o] = v;
                        o += 1;
                    }
                }
            }
        }
        self.curv = curv;
        Ok(())
    }
}

impl<B: FleetBlock> Composite<B> {
    /// The starting point: every block's, shared variables from block 0.
    pub fn initial_point(&self) -> &[f64] {
        &self.x0
    }
}
