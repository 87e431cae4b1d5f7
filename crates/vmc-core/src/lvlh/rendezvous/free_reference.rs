//! The MC rendezvous with the reference point as a variable: VMC's or
//! BVMC's PCP coefficients `c`, or the baseline's node states and controls,
//! and the reference `r` (within a box) together.
//!
//! The shadower starts at the reference (`ν(t0) = 0`), so choosing `r`
//! chooses where it starts, and with it the line of sight it must hold. The
//! compact form `a = A(r) [ν̈, ν̇, ν]ᵀ − b(r)` is affine in `r` (`q = r_p − r`,
//! the `r_ref` terms of `A` and `b`), so at each quadrature node
//! `a_k = G_k(r) c − β_k(r)` with `G_k(r) = G_k⁰ + Σ_m r_m G_kᵐ` and
//! `β_k(r) = Σ_m r_m β_kᵐ`, read off the compact form at `r = 0` and the unit
//! vectors. The cost `Σ w_k ‖a_k‖²` is then a quartic whose exact Hessian is
//! `2 JᵀWJ` plus the bilinear cross block `2 Gᵐᵀ W a` between `c` and `r_m`.
//! The end rows on `ν`, `ν̇` stay linear in `c`.
//!
//! The baseline keeps its quadratic cost and collocated dynamics; its end
//! rows `r_0 = r`, `ṙ_0 = ν̇_0 (r_p(t0) − r)` and
//! `ṙ_N = ṙ_p(t_f) + ν̇_f (r_p(t_f) − r)` are linear in `r`. Its
//! line-of-sight rows cannot keep the fixed reference's form
//! `e_{k,m}(r)ᵀ (r_k − r) = 0`: no pair of normals `e_{k,m}(q)` is smooth
//! over every direction `q` (the hairy-ball theorem), and a frame frozen at
//! the starting `q` degenerates once the line of sight has turned by 90°,
//! which it does on the way to the interior optimum. Each interior node
//! carries its PCP value `ν_k` instead, with the three rows
//! `r_k − r − ν_k (r_p(t_k) − r) = 0`: bilinear in `(ν_k, r)`, with the
//! identity in `r_k`, so their Jacobian has full row rank everywhere, and
//! equivalent to the two normal rows wherever the line of sight is not zero.
//! The Lagrangian's Hessian is the cost's diagonal plus the multiplier of
//! each row in its `(ν_k, r_m)` entry.

use nalgebra::{DMatrix, DVector};

use super::{
    BaselineMesh, BaselineNlp, McRendezvous, RendezvousMethod, RendezvousPlan, at_least, natural,
    node_var,
};
use crate::mc::Motion;
use crate::model::{Bound, ClohessyWiltshire};
use crate::nlp::{Dims, EvalError, NlpProblem, Pattern, SqpSettings, SqpSolver};

use super::super::LvlhError;
use super::super::motion_camouflage::compact_form;

impl McRendezvous {
    /// Solves VMC, BVMC or the baseline with the reference point optimized
    /// within `reference_bounds` (km, per axis), started from this problem's
    /// reference. The plan's [`problem`](RendezvousPlan::problem) and `r_ref`
    /// are the optimized ones; its cost is at most the fixed-reference plan's
    /// at any reference in the box (a local minimum over the box, from this
    /// start).
    ///
    /// # Errors
    ///
    /// As [`McRendezvous::solve`], [`LvlhError::BadBound`] for a bound that
    /// does not hold this problem's reference,
    /// [`LvlhError::ReferenceOnShadowee`] when the optimum lands on the
    /// shadowee's start and, for the baseline,
    /// [`LvlhError::SingularGeometry`] when the shadowee passes through it.
    pub fn solve_free_reference(
        &self,
        method: RendezvousMethod,
        reference_bounds: &[Bound; 3],
        settings: &SqpSettings,
    ) -> Result<RendezvousPlan, LvlhError> {
        for (m, b) in reference_bounds.iter().enumerate() {
            if !b.contains(self.r_ref[m]) {
                return Err(LvlhError::BadBound {
                    field: format!("reference_bounds[{m}]"),
                    reason: format!(
                        "[{}, {}] does not hold the starting reference {}",
                        b.lower, b.upper, self.r_ref[m]
                    ),
                });
            }
        }
        match method {
            RendezvousMethod::Vmc { nodes } => at_least("nodes", nodes, 5)?,
            RendezvousMethod::Baseline { nodes } => {
                at_least("nodes", nodes, 3)?;
                return self.solve_free_baseline(nodes, reference_bounds, settings);
            }
            RendezvousMethod::Bvmc { .. } => {}
        }
        let basis = self.pcp_basis(method)?;
        let mut nlp = FreeReferenceNlp::new(
            self,
            &basis.times,
            &basis.weights,
            &basis.b,
            reference_bounds,
        )?;
        let mut x0 = self.pcp_guess(&basis.times, &basis.b[0]);
        x0.extend(self.r_ref.map(|x| x / nlp.length));
        let sqp = SqpSolver::new(settings.clone()).solve(&mut nlp, &x0);
        let nc = basis.b[0].ncols();
        let r_ref: [f64; 3] = std::array::from_fn(|m| sqp.x[nc + m] * nlp.length);
        let solved = self.with_reference(r_ref)?;
        let c = sqp.x[..nc].to_vec();
        Ok(solved.pcp_plan(method, basis.times, basis.weights, basis.curve.with(c), sqp))
    }

    /// This problem with the reference `r_ref`.
    fn with_reference(&self, r_ref: [f64; 3]) -> Result<Self, LvlhError> {
        Self::new(
            self.cw,
            self.shadowee0,
            self.t0,
            self.t_f,
            r_ref,
            self.nu_dot[0],
            self.nu_dot[1],
        )
    }

    /// The baseline with the reference as a variable (see the
    /// [module docs](self)), started from the fixed-reference baseline's
    /// optimum at this problem's reference: a feasible point, from which the
    /// SQP only has to trade cost along the constraints (from the straight
    /// MC guess `ν = τ` it stalls, locally infeasible, on the test problem).
    fn solve_free_baseline(
        &self,
        nodes: usize,
        bounds: &[Bound; 3],
        settings: &SqpSettings,
    ) -> Result<RendezvousPlan, LvlhError> {
        let (mut mesh, mut nlp, layout) = self.free_baseline_nlp(nodes, bounds)?;
        let l = self.length();
        let fixed = self.solve_baseline(nodes, settings)?;
        let mut x0 = vec![0.0; nlp.n];
        x0[..node_var(nodes, 0)].copy_from_slice(&fixed.sqp.x);
        for (k, &nu) in fixed.nu.iter().enumerate() {
            if let Some(j) = layout.nu(k) {
                x0[j] = nu;
            }
        }
        for m in 0..3 {
            x0[layout.r(m)] = self.r_ref[m] / l;
        }
        let sqp = SqpSolver::new(settings.clone()).solve(&mut nlp, &x0);
        let solved = self.with_reference(std::array::from_fn(|m| sqp.x[layout.r(m)] * l))?;
        mesh.motions = solved.lines(&mesh.times)?;
        solved.baseline_plan(mesh, sqp, l)
    }

    /// The free-reference baseline's NLP (natural units of this problem's
    /// reference) and where its variables are.
    fn free_baseline_nlp(
        &self,
        nodes: usize,
        bounds: &[Bound; 3],
    ) -> Result<(BaselineMesh, BaselineNlp, FreeBaselineLayout), LvlhError> {
        let (n, l) = (self.cw.mean_motion, self.length());
        let (mesh, mut nlp) = self.baseline_nlp(nodes, nodes - 2 + 3)?;
        let layout = FreeBaselineLayout { nodes };
        // the shadowee's state at the nodes
        let p: Vec<[f64; 6]> = mesh
            .motions
            .iter()
            .map(|m| {
                let s = [m.r[0], m.r[1], m.r[2], m.r_dot[0], m.r_dot[1], m.r_dot[2]];
                natural(&s, n, l)
            })
            .collect();
        let (rate0, rate_f, last) = (self.nu_dot[0] / n, self.nu_dot[1] / n, nodes - 1);
        // the start on the reference, r_0 = r, ṙ_0 = ν̇_0 (r_p(t0) − r)
        for m in 0..3 {
            nlp.push(node_var(0, m), 1.0);
            nlp.push(layout.r(m), -1.0);
            nlp.close_row(0.0);
        }
        for (m, &p0) in p[0][..3].iter().enumerate() {
            nlp.push(node_var(0, 3 + m), 1.0);
            nlp.push(layout.r(m), rate0);
            nlp.close_row(rate0 * p0);
        }
        // the end on the shadowee, ṙ_N = ṙ_p(t_f) + ν̇_f (r_p(t_f) − r)
        for (m, &pf) in p[last][..3].iter().enumerate() {
            nlp.push(node_var(last, m), 1.0);
            nlp.close_row(pf);
        }
        for m in 0..3 {
            nlp.push(node_var(last, 3 + m), 1.0);
            nlp.push(layout.r(m), rate_f);
            nlp.close_row(p[last][3 + m] + rate_f * p[last][m]);
        }
        // on the line of sight, r_k − r − ν_k (r_p(t_k) − r) = 0
        for (k, pk) in p.iter().enumerate().take(last).skip(1) {
            let nu = layout.nu(k).expect("an interior node");
            for (m, &pkm) in pk[..3].iter().enumerate() {
                nlp.push(node_var(k, m), 1.0);
                nlp.push(layout.r(m), -1.0);
                nlp.push(nu, -pkm);
                nlp.push_bilinear(nu, layout.r(m));
                nlp.close_row(0.0);
            }
        }
        for (m, b) in bounds.iter().enumerate() {
            nlp.lb[layout.r(m)] = b.lower / l;
            nlp.ub[layout.r(m)] = b.upper / l;
        }
        Ok((mesh, nlp, layout))
    }
}

/// The free-reference baseline's variables: the node variables, then `ν_k`
/// of the interior nodes, then `r`.
#[derive(Debug, Clone, Copy)]
struct FreeBaselineLayout {
    nodes: usize,
}

impl FreeBaselineLayout {
    /// `ν_k`'s index, for an interior node `k`.
    fn nu(&self, k: usize) -> Option<usize> {
        (1..self.nodes - 1)
            .contains(&k)
            .then(|| node_var(self.nodes, 0) + k - 1)
    }

    /// `r_m`'s index.
    fn r(&self, m: usize) -> usize {
        node_var(self.nodes, 0) + self.nodes - 2 + m
    }
}

/// `min Σ_i w_i R_i(c, r)²`, `R = G(r) c − β(r)`, s.t. the four end rows on
/// `c`; variables `[c, r]` in natural units (length `ℓ` of the starting
/// reference, time `1/n`).
struct FreeReferenceNlp {
    /// `G⁰` and `Gᵐ` (`3 n_q × n_c`).
    g: [DMatrix<f64>; 4],
    /// `βᵐ` (`β⁰ = 0`: `b` has no constant term).
    beta: [DVector<f64>; 3],
    w: DVector<f64>,
    rows: DMatrix<f64>,
    rhs: [f64; 4],
    /// The box on `r`, scaled.
    lower: [f64; 3],
    upper: [f64; 3],
    length: f64,
    /// `G(r)` and `R` at the last point evaluated.
    g_at: DMatrix<f64>,
    residual: DVector<f64>,
    at: Vec<f64>,
}

impl FreeReferenceNlp {
    fn new(
        p: &McRendezvous,
        times: &[f64],
        weights: &[f64],
        b: &[DMatrix<f64>; 3],
        bounds: &[Bound; 3],
    ) -> Result<Self, LvlhError> {
        let (n, l) = (p.cw.mean_motion, p.length());
        let unit = ClohessyWiltshire { mean_motion: 1.0 };
        let nc = b[0].ncols();
        let nq = times.len();
        let motions = p.lines(times)?;
        // G(r) and β(r) of the compact form at r = e_m (m < 3) and r = 0 (m = 3)
        let affine = |r: [f64; 3]| {
            let mut g = DMatrix::<f64>::zeros(3 * nq, nc);
            let mut beta = DVector::<f64>::zeros(3 * nq);
            for (k, m) in motions.iter().enumerate() {
                let ms = Motion {
                    r: m.r.map(|x| x / l),
                    r_dot: m.r_dot.map(|x| x / (n * l)),
                    r_ddot: [0.0; 3],
                };
                let (a, bk) = compact_form(&unit, &r, &ms);
                for i in 0..3 {
                    for j in 0..nc {
                        g[(3 * k + i, j)] = a[i][0] * b[2][(k, j)] / (n * n)
                            + a[i][1] * b[1][(k, j)] / n
                            + a[i][2] * b[0][(k, j)];
                    }
                    beta[3 * k + i] = bk[i];
                }
            }
            (g, beta)
        };
        let (g0, _) = affine([0.0; 3]);
        let unit_at = |m: usize| affine(std::array::from_fn(|i| f64::from(u8::from(i == m))));
        let ((g1, b1), (g2, b2), (g3, b3)) = (unit_at(0), unit_at(1), unit_at(2));
        let g = [g0.clone(), g1 - &g0, g2 - &g0, g3 - &g0];
        let w = DVector::from_iterator(
            3 * nq,
            weights.iter().flat_map(|wk| [wk * n, wk * n, wk * n]),
        );
        let last = nq - 1;
        let rows = DMatrix::from_fn(4, nc + 3, |r, j| {
            if j >= nc {
                return 0.0;
            }
            match r {
                0 => b[0][(0, j)],
                1 => b[1][(0, j)] / n,
                2 => b[0][(last, j)],
                _ => b[1][(last, j)] / n,
            }
        });
        Ok(Self {
            g,
            beta: [b1, b2, b3],
            w,
            rows,
            rhs: [0.0, p.nu_dot[0] / n, 1.0, p.nu_dot[1] / n],
            lower: std::array::from_fn(|m| bounds[m].lower / l),
            upper: std::array::from_fn(|m| bounds[m].upper / l),
            length: l,
            g_at: DMatrix::zeros(3 * nq, nc),
            residual: DVector::zeros(3 * nq),
            at: Vec::new(),
        })
    }

    fn nc(&self) -> usize {
        self.g[0].ncols()
    }

    /// `G(r)` and `R(c, r)` at `x`, cached.
    fn evaluate(&mut self, x: &[f64]) {
        if self.at == x {
            return;
        }
        let nc = self.nc();
        self.g_at.copy_from(&self.g[0]);
        self.residual.fill(0.0);
        for m in 0..3 {
            let r = x[nc + m];
            self.g_at += &self.g[m + 1] * r;
            self.residual -= &self.beta[m] * r;
        }
        self.residual += &self.g_at * DVector::from_column_slice(&x[..nc]);
        self.at.clear();
        self.at.extend_from_slice(x);
    }

    /// `∂R/∂r_m = Gᵐ c − βᵐ`.
    fn dr(&self, x: &[f64], m: usize) -> DVector<f64> {
        &self.g[m + 1] * DVector::from_column_slice(&x[..self.nc()]) - &self.beta[m]
    }
}

impl NlpProblem for FreeReferenceNlp {
    fn dims(&self) -> Dims {
        Dims::new(self.nc() + 3, 4, 0)
    }

    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        let nc = self.nc();
        lb[..nc].fill(f64::NEG_INFINITY);
        ub[..nc].fill(f64::INFINITY);
        lb[nc..].copy_from_slice(&self.lower);
        ub[nc..].copy_from_slice(&self.upper);
    }

    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        self.evaluate(x);
        Ok(self
            .residual
            .iter()
            .zip(self.w.iter())
            .map(|(r, w)| w * r * r)
            .sum())
    }

    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.evaluate(x);
        let nc = self.nc();
        let wr = self.residual.component_mul(&self.w) * 2.0;
        grad[..nc].copy_from_slice((self.g_at.transpose() * &wr).as_slice());
        for m in 0..3 {
            grad[nc + m] = self.dr(x, m).dot(&wr);
        }
        Ok(())
    }

    fn constraints(&mut self, x: &[f64], c_eq: &mut [f64], _: &mut [f64]) -> Result<(), EvalError> {
        for (r, c) in c_eq.iter_mut().enumerate() {
            *c = (0..x.len()).map(|j| self.rows[(r, j)] * x[j]).sum::<f64>() - self.rhs[r];
        }
        Ok(())
    }

    fn jacobian_values(
        &mut self,
        _: &[f64],
        jac: &mut [f64],
        _: &mut [f64],
    ) -> Result<(), EvalError> {
        jac.copy_from_slice(self.rows.transpose().as_slice());
        Ok(())
    }

    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(self.nc() + 3))
    }

    fn preferred_hessian(&self) -> crate::nlp::HessianMode {
        crate::nlp::HessianMode::Exact
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        _: &[f64],
        _: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.evaluate(x);
        let nc = self.nc();
        let mut jac = DMatrix::<f64>::zeros(self.residual.len(), nc + 3);
        jac.columns_mut(0, nc).copy_from(&self.g_at);
        for m in 0..3 {
            jac.set_column(nc + m, &self.dr(x, m));
        }
        let wj = DMatrix::from_fn(jac.nrows(), jac.ncols(), |i, j| self.w[i] * jac[(i, j)]);
        let mut h = jac.transpose() * wj * 2.0;
        // the bilinear part: ∂²R_i/∂c_j∂r_m = Gᵐ_ij
        let wr = self.residual.component_mul(&self.w) * 2.0;
        for m in 0..3 {
            let cross = self.g[m + 1].transpose() * &wr;
            for j in 0..nc {
                h[(nc + m, j)] += cross[j];
                h[(j, nc + m)] += cross[j];
            }
        }
        let mut k = 0;
        for a in 0..nc + 3 {
            for b in 0..=a {
                out[k] = obj_factor * h[(a, b)];
                k += 1;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{norm, sub};
    use super::*;
    use crate::mc::Pcp;
    use crate::nlp::Status;

    use crate::scenarios::rendezvous as problem;

    /// A box around the shadowee's start (0.5, −1, 0.3) km that holds the
    /// problem's reference: the optimum is inside it.
    fn wide() -> [Bound; 3] {
        [
            Bound::new("x", -2.0, 3.5).unwrap(),
            Bound::new("y", -3.5, 2.5).unwrap(),
            Bound::new("z", -2.0, 2.5).unwrap(),
        ]
    }

    /// A box away from the shadowee, whose nearest corner is (1, 0, 0.5).
    fn narrow() -> [Bound; 3] {
        [
            Bound::new("x", 1.0, 5.0).unwrap(),
            Bound::new("y", 0.0, 4.0).unwrap(),
            Bound::new("z", 0.5, 3.5).unwrap(),
        ]
    }

    const BVMC: RendezvousMethod = RendezvousMethod::Bvmc {
        n_control: 10,
        degree: 4,
        nodes_per_span: 8,
    };

    const VMC: RendezvousMethod = RendezvousMethod::Vmc { nodes: 16 };

    const BASELINE: RendezvousMethod = RendezvousMethod::Baseline { nodes: 24 };

    /// The fixed-reference optimum's cost at `r_ref`.
    fn fixed_cost(r_ref: [f64; 3], method: RendezvousMethod) -> f64 {
        let p = problem();
        McRendezvous::new(p.cw, p.shadowee0, p.t0, p.t_f, r_ref, 2e-4, 0.0)
            .unwrap()
            .solve(method, &SqpSettings::default())
            .unwrap()
            .cost
    }

    #[test]
    fn derivatives_match_central_differences() {
        let p = problem();
        let basis = p.pcp_basis(RendezvousMethod::Vmc { nodes: 9 }).unwrap();
        let mut nlp =
            FreeReferenceNlp::new(&p, &basis.times, &basis.weights, &basis.b, &wide()).unwrap();
        let nv = nlp.dims().n;
        let x: Vec<f64> = (0..nv)
            .map(|j| 0.3 + 0.1 * (j as f64).sin() + if j >= nv - 3 { 0.5 } else { 0.0 })
            .collect();
        let mut g = vec![0.0; nv];
        nlp.gradient(&x, &mut g).unwrap();
        let mut h = vec![0.0; nv * (nv + 1) / 2];
        nlp.hessian_values(&x, 1.0, &[], &[], &mut h).unwrap();
        let h_at = |a: usize, b: usize| {
            let (a, b) = if a >= b { (a, b) } else { (b, a) };
            h[a * (a + 1) / 2 + b]
        };
        let eps = 1e-6;
        for j in 0..nv {
            let mut xp = x.clone();
            let mut xm = x.clone();
            xp[j] += eps;
            xm[j] -= eps;
            let fd = (nlp.objective(&xp).unwrap() - nlp.objective(&xm).unwrap()) / (2.0 * eps);
            assert!(
                (fd - g[j]).abs() <= 1e-6 * (1.0 + g[j].abs()),
                "grad {j}: {fd} vs {}",
                g[j]
            );
            let (mut gp, mut gm) = (vec![0.0; nv], vec![0.0; nv]);
            nlp.gradient(&xp, &mut gp).unwrap();
            nlp.gradient(&xm, &mut gm).unwrap();
            for i in 0..nv {
                let fd = (gp[i] - gm[i]) / (2.0 * eps);
                assert!(
                    (fd - h_at(i, j)).abs() <= 1e-5 * (1.0 + fd.abs()),
                    "hess ({i}, {j}): {fd} vs {}",
                    h_at(i, j)
                );
            }
        }
    }

    /// Inside the wide box: two starts reach the same reference; the cost
    /// beats the fixed reference's; it is the fixed-reference optimum at the
    /// optimized reference, stationary there in each axis (the envelope
    /// theorem, by differences of fixed-reference solves). The baseline's
    /// comparisons are in
    /// `the_free_baseline_is_no_worse_than_vmc_and_bvmc_and_stationary`.
    #[test]
    fn an_interior_optimum_is_stationary_for_the_fixed_reference_cost() {
        let settings = SqpSettings::default();
        for method in [VMC, BVMC] {
            let fixed = problem().solve(method, &settings).unwrap();
            let free = problem()
                .solve_free_reference(method, &wide(), &settings)
                .unwrap();
            let other = problem()
                .with_reference([-0.5, -2.0, -0.5])
                .unwrap()
                .solve_free_reference(method, &wide(), &settings)
                .unwrap();
            eprintln!(
                "{method:?}: r_ref {:?} / {:?}, J {:.6e} (fixed {:.6e}), {} / {} iterations",
                free.r_ref,
                other.r_ref,
                free.cost,
                fixed.cost,
                free.sqp.iterations,
                other.sqp.iterations
            );
            for plan in [&free, &other] {
                assert_eq!(
                    plan.sqp.status,
                    Status::Solved,
                    "{method:?}: {}",
                    plan.sqp.message
                );
            }
            for m in 0..3 {
                assert!((free.r_ref[m] - other.r_ref[m]).abs() < 1e-6, "{method:?}");
                let b = wide()[m];
                assert!(free.r_ref[m] > b.lower + 0.1 && free.r_ref[m] < b.upper - 0.1);
            }
            assert!(free.cost < 0.5 * fixed.cost, "{method:?}");
            assert_stationary(&free);
        }
    }

    /// The fixed-reference optimum at `free`'s reference has `free`'s cost,
    /// and its relative slope there is below 1e-4 in each axis (central
    /// differences of fixed-reference solves, 1 m each side).
    #[track_caller]
    fn assert_stationary(free: &RendezvousPlan) {
        let method = free.method;
        assert!(
            (fixed_cost(free.r_ref, method) - free.cost).abs() <= 1e-6 * free.cost,
            "{method:?}"
        );
        let h = 1e-3;
        for m in 0..3 {
            let shifted = |dr: f64| {
                let mut r = free.r_ref;
                r[m] += dr;
                fixed_cost(r, method)
            };
            let slope = (shifted(h) - shifted(-h)) / (2.0 * h) / free.cost;
            assert!(
                slope.abs() < 1e-4,
                "{method:?} r[{m}]: relative slope {slope:.2e}"
            );
        }
    }

    /// The free baseline's rows vanish on an MC path from any reference
    /// meeting the end conditions (the start, end and line-of-sight rows,
    /// not the collocation rows, which the path's thrust is not fed into)
    /// and not off it; their Jacobian, the gradient and the Lagrangian's
    /// Hessian match central differences at a point off every row.
    #[test]
    fn the_free_baseline_rows_and_their_derivatives() {
        let p = problem();
        let nodes = 6;
        let (mesh, mut nlp, layout) = p.free_baseline_nlp(nodes, &wide()).unwrap();
        let Dims { n: nv, m_eq, .. } = nlp.dims();
        let (n, l, t_f) = (p.cw.mean_motion, p.length(), p.t_f);
        // the cubic PCP with ν(0) = 0, ν̇(0) = ν̇_0, ν(t_f) = 1, ν̇(t_f) = ν̇_f = 0
        let slope0 = p.nu_dot[0] * t_f;
        let pcp = |t: f64| {
            let s = t / t_f;
            Pcp {
                v: slope0 * (s * s * s - 2.0 * s * s + s) + 3.0 * s * s - 2.0 * s * s * s,
                v_dot: (slope0 * (3.0 * s * s - 4.0 * s + 1.0) + 6.0 * s - 6.0 * s * s) / t_f,
                v_ddot: 0.0,
            }
        };
        let r = [0.2, -1.5, 0.8];
        let other = p.with_reference(r).unwrap();
        let mut x = vec![0.0; nv];
        for (k, &t) in mesh.times.iter().enumerate() {
            x[node_var(k, 0)..node_var(k, 6)].copy_from_slice(&natural(
                &other.mc_state(t, &pcp(t)),
                n,
                l,
            ));
            if let Some(j) = layout.nu(k) {
                x[j] = pcp(t).v;
            }
        }
        for m in 0..3 {
            x[layout.r(m)] = r[m] / l;
        }
        let rows = |nlp: &mut BaselineNlp, x: &[f64]| {
            let mut c = vec![0.0; m_eq];
            nlp.constraints(x, &mut c, &mut []).unwrap();
            c
        };
        let c = rows(&mut nlp, &x);
        assert_eq!(m_eq, 6 * nodes + 12 + 3 * (nodes - 2));
        for (i, ci) in c.iter().enumerate().skip(6 * nodes) {
            assert!(ci.abs() < 1e-14, "row {i}: {ci:e}");
        }
        // the same path read against a shifted reference misses the start
        // and the line of sight
        let mut off = x.clone();
        off[layout.r(1)] += 1e-3;
        let c = rows(&mut nlp, &off);
        assert!(c[6 * nodes + 1].abs() > 0.5e-3);
        assert!(c[6 * nodes + 12..].iter().any(|ci| ci.abs() > 1e-5));

        let y: Vec<f64> = (0..nv)
            .map(|j| x[j] + 0.1 * (1.3 * j as f64).sin())
            .collect();
        let lambda: Vec<f64> = (0..m_eq).map(|i| (0.7 * i as f64).cos()).collect();
        let sigma = 0.8;
        let (jp, _) = nlp.jacobian_pattern();
        let mut jv = vec![0.0; jp.len()];
        nlp.jacobian_values(&y, &mut jv, &mut []).unwrap();
        let mut jac = DMatrix::<f64>::zeros(m_eq, nv);
        for (k, v) in jv.iter().enumerate() {
            jac[(jp.rows()[k], jp.cols()[k])] += v;
        }
        let hp = nlp.hessian_pattern().unwrap();
        let mut hv = vec![0.0; hp.len()];
        nlp.hessian_values(&y, sigma, &lambda, &[], &mut hv)
            .unwrap();
        let mut hess = DMatrix::<f64>::zeros(nv, nv);
        for (k, v) in hv.iter().enumerate() {
            let (a, b) = (hp.rows()[k], hp.cols()[k]);
            assert!(a >= b, "the lower triangle");
            hess[(a, b)] += v;
            if a != b {
                hess[(b, a)] += v;
            }
        }
        // ∇L = σ ∇f + Jᵀ λ from the callbacks
        let grad_lagrangian = |nlp: &mut BaselineNlp, x: &[f64]| {
            let mut g = vec![0.0; nv];
            nlp.gradient(x, &mut g).unwrap();
            let mut jv = vec![0.0; jp.len()];
            nlp.jacobian_values(x, &mut jv, &mut []).unwrap();
            let mut out: Vec<f64> = g.iter().map(|gj| sigma * gj).collect();
            for (k, v) in jv.iter().enumerate() {
                out[jp.cols()[k]] += lambda[jp.rows()[k]] * v;
            }
            out
        };
        let eps = 1e-6;
        let mut g = vec![0.0; nv];
        nlp.gradient(&y, &mut g).unwrap();
        for j in 0..nv {
            let (mut yp, mut ym) = (y.clone(), y.clone());
            yp[j] += eps;
            ym[j] -= eps;
            let fd = (nlp.objective(&yp).unwrap() - nlp.objective(&ym).unwrap()) / (2.0 * eps);
            assert!(
                (fd - g[j]).abs() <= 1e-8 * (1.0 + g[j].abs()),
                "grad {j}: {fd} vs {}",
                g[j]
            );
            let (cp, cm) = (rows(&mut nlp, &yp), rows(&mut nlp, &ym));
            for i in 0..m_eq {
                let fd = (cp[i] - cm[i]) / (2.0 * eps);
                assert!(
                    (fd - jac[(i, j)]).abs() <= 1e-8 * (1.0 + fd.abs()),
                    "jac ({i}, {j}): {fd} vs {}",
                    jac[(i, j)]
                );
            }
            let (gp, gm) = (
                grad_lagrangian(&mut nlp, &yp),
                grad_lagrangian(&mut nlp, &ym),
            );
            for i in 0..nv {
                let fd = (gp[i] - gm[i]) / (2.0 * eps);
                assert!(
                    (fd - hess[(i, j)]).abs() <= 1e-7 * (1.0 + fd.abs()),
                    "hess ({i}, {j}): {fd} vs {}",
                    hess[(i, j)]
                );
            }
        }
    }

    /// The free-reference baseline in the wide box: from two starts the same
    /// interior reference, its path starting there and on the line of sight
    /// from it. The full space holds VMC's and BVMC's subspaces, so its
    /// optimum is no worse than theirs, nor than the fixed-reference
    /// baseline at their optimized references, which is no worse than they
    /// are there; the Gramian minimum between its own end states lies below
    /// it; and it is stationary for the fixed-reference baseline's cost.
    #[test]
    fn the_free_baseline_is_no_worse_than_vmc_and_bvmc_and_stationary() {
        let settings = SqpSettings::default();
        let base = problem()
            .solve_free_reference(BASELINE, &wide(), &settings)
            .unwrap();
        let other = problem()
            .with_reference([-0.5, -2.0, -0.5])
            .unwrap()
            .solve_free_reference(BASELINE, &wide(), &settings)
            .unwrap();
        eprintln!(
            "baseline: r_ref {:?} / {:?}, J {:.6e}, {:?} / {:?}, {} / {} iterations",
            base.r_ref,
            other.r_ref,
            base.cost,
            base.sqp.status,
            other.sqp.status,
            base.sqp.iterations,
            other.sqp.iterations
        );
        for plan in [&base, &other] {
            assert_eq!(plan.sqp.status, Status::Solved, "{}", plan.sqp.message);
        }
        let l = base.problem().length();
        for m in 0..3 {
            assert!((base.r_ref[m] - other.r_ref[m]).abs() < 1e-6);
            let b = wide()[m];
            assert!(base.r_ref[m] > b.lower + 0.1 && base.r_ref[m] < b.upper - 0.1);
            assert!((base.states[0][m] - base.r_ref[m]).abs() < 1e-9 * l);
        }
        for (s, &t) in base.states.iter().zip(&base.times) {
            let q = sub(&base.problem().shadowee(t).r, &base.r_ref);
            let d = sub(&s[..3], &base.r_ref);
            let cross = [
                d[1] * q[2] - d[2] * q[1],
                d[2] * q[0] - d[0] * q[2],
                d[0] * q[1] - d[1] * q[0],
            ];
            assert!(norm(&cross) < 1e-9 * l * norm(&q), "off the line at {t} s");
        }
        for method in [VMC, BVMC] {
            let free = problem()
                .solve_free_reference(method, &wide(), &settings)
                .unwrap();
            assert_eq!(free.sqp.status, Status::Solved, "{method:?}");
            let fixed = fixed_cost(free.r_ref, BASELINE);
            eprintln!(
                "{method:?}: J {:.6e}, the baseline there {fixed:.6e}",
                free.cost
            );
            assert!(fixed <= free.cost * (1.0 + 1e-6), "{method:?}");
            assert!(base.cost <= fixed * (1.0 + 1e-6), "{method:?}");
        }
        let gram = base.problem().gramian_minimum().unwrap();
        assert!(gram.cost < base.cost, "{} vs {}", gram.cost, base.cost);
        assert_stationary(&base);
    }

    /// Away from the shadowee the cost falls toward it: the optimum of VMC
    /// and of the baseline is the box's nearest corner, and the cost rises
    /// inward from it.
    #[test]
    fn a_box_away_from_the_shadowee_gives_its_nearest_corner() {
        for method in [VMC, BASELINE] {
            let free = problem()
                .solve_free_reference(method, &narrow(), &SqpSettings::default())
                .unwrap();
            eprintln!(
                "{method:?}: r_ref {:?}, {:?} in {} iterations",
                free.r_ref, free.sqp.status, free.sqp.iterations
            );
            assert_eq!(
                free.sqp.status,
                Status::Solved,
                "{method:?}: {}",
                free.sqp.message
            );
            for (m, corner) in [1.0, 0.0, 0.5].into_iter().enumerate() {
                assert!(
                    (free.r_ref[m] - corner).abs() < 1e-8,
                    "{method:?}: {:?}",
                    free.r_ref
                );
                let mut r = free.r_ref;
                r[m] += 1e-2;
                assert!(fixed_cost(r, method) > free.cost, "{method:?}");
            }
        }
    }

    #[test]
    fn bad_input_is_named() {
        let p = problem();
        let settings = SqpSettings::default();
        let mut b = narrow();
        b[2] = Bound::new("z", 2.0, 3.0).unwrap();
        let err = p.solve_free_reference(VMC, &b, &settings).unwrap_err();
        assert!(
            matches!(&err, LvlhError::BadBound { field, .. } if field == "reference_bounds[2]"),
            "{err}"
        );
        for method in [
            RendezvousMethod::Baseline { nodes: 2 },
            RendezvousMethod::Vmc { nodes: 4 },
        ] {
            let err = p
                .solve_free_reference(method, &narrow(), &settings)
                .unwrap_err();
            assert!(
                matches!(&err, LvlhError::OutOfRange { field, .. } if field == "nodes"),
                "{method:?}: {err}"
            );
        }
    }
}
