//! Bounds on the controls' rates (the aircraft's `Ṫ`, `ṅ`, `μ̇` of Sec. 8.3)
//! as rows at the nodes.
//!
//! A control's rate at node `k` is the derivative of its interpolant through
//! the nodal values (Eq. 2.4 applied to the controls):
//!
//! ```text
//! du_j/dt (t_k) = Σ_l D_τ[k, l] u_j(t_l) / (t_f − t_0)
//! ```
//!
//! with `D_τ` the LGL differentiation matrix on `τ ∈ [0, 1]`. Each bound end
//! is a row `sign · (rate − bound) ≤ 0` (`sign = −1` for a lower end). A row
//! couples every node, but it is linear in the nodes' scaled controls
//! `s_j,l = u_j(t_l) / (t_f − t_0)`: the transcriptions evaluate `s` (and its
//! derivatives) node by node and [`RateRows`] combines them.

use num_dual::{Dual64, HyperDual64};

use crate::model::{Bound, MAX_CONTROLS, MAX_STATES, Model, Scalar};
use crate::problem::Problem;

/// One row: `sign · (rate of controls[control] at node − bound) ≤ 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RateRow {
    pub node: usize,
    /// Index into [`RateRows::controls`].
    pub control: usize,
    pub sign: f64,
    pub bound: f64,
}

/// The rate rows of a problem on `np` nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct RateRows {
    /// The controls with a bounded rate, in order.
    pub controls: Vec<usize>,
    pub rows: Vec<RateRow>,
    np: usize,
}

impl RateRows {
    /// The rows of `bounds` (one per control) at `np` nodes: node-major,
    /// then by control, lower end before upper.
    pub fn new(bounds: &[Bound], np: usize) -> Self {
        let controls: Vec<usize> = (0..bounds.len())
            .filter(|&j| bounds[j].lower.is_finite() || bounds[j].upper.is_finite())
            .collect();
        let mut rows = Vec::new();
        for node in 0..np {
            for (control, &j) in controls.iter().enumerate() {
                let b = bounds[j];
                for (sign, bound) in [(-1.0, b.lower), (1.0, b.upper)] {
                    if bound.is_finite() {
                        rows.push(RateRow {
                            node,
                            control,
                            sign,
                            bound,
                        });
                    }
                }
            }
        }
        Self { controls, rows, np }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Scaled controls per node (`np × controls.len()`).
    pub fn inputs(&self) -> usize {
        self.np * self.controls.len()
    }

    /// The rows' values into `out` from the scaled controls `s`
    /// (node-major, `np × controls.len()`) and `D_τ` (row-major `np × np`).
    pub fn values(&self, d: &[f64], s: &[f64], out: &mut [f64]) {
        let (np, r) = (self.np, self.controls.len());
        for (o, row) in out.iter_mut().zip(&self.rows) {
            let rate: f64 = (0..np)
                .map(|l| d[row.node * np + l] * s[l * r + row.control])
                .sum();
            *o = row.sign * (rate - row.bound);
        }
    }

    /// The rows' Jacobians into `out` (row-major, `nz` columns) from those
    /// of the scaled controls `sz` (`np × controls.len()` rows of `nz`).
    pub fn jacobian(&self, d: &[f64], sz: &[f64], nz: usize, out: &mut [f64]) {
        let (np, r) = (self.np, self.controls.len());
        for (o, row) in out.chunks_exact_mut(nz).zip(&self.rows) {
            o.fill(0.0);
            for l in 0..np {
                let c = row.sign * d[row.node * np + l];
                if c != 0.0 {
                    let src = &sz[(l * r + row.control) * nz..(l * r + row.control + 1) * nz];
                    for (x, y) in o.iter_mut().zip(src) {
                        *x += c * y;
                    }
                }
            }
        }
    }

    /// The weights of the scaled controls in `Σ_rows λ_row · row`
    /// (`np × controls.len()`, node-major): the rows are linear in them.
    pub fn input_weights(&self, d: &[f64], lambda: &[f64], out: &mut [f64]) {
        let (np, r) = (self.np, self.controls.len());
        out.fill(0.0);
        for (row, &lam) in self.rows.iter().zip(lambda) {
            if lam != 0.0 {
                for l in 0..np {
                    out[l * r + row.control] += lam * row.sign * d[row.node * np + l];
                }
            }
        }
    }
}

/// The scaled controls `u_j / (t_f − t_0)` of the controls `which` at the
/// local inputs `q = (r, ṙ, r̈, t_f)` of a node at normalized time `tau`,
/// through the model's flat map.
pub(super) fn scaled_controls<M: Model, T: Scalar>(
    p: &Problem<M>,
    tau: f64,
    q: &[T],
    which: &[usize],
    out: &mut [T],
) {
    let dims = p.dims();
    let na = dims.n_a;
    let (r, rd, rdd, tf) = (&q[..na], &q[na..2 * na], &q[2 * na..3 * na], q[3 * na]);
    let t0 = p.t0();
    let dt = tf - t0;
    let mut x = [T::from(0.0); MAX_STATES];
    let mut u = [T::from(0.0); MAX_CONTROLS];
    let (x, u) = (&mut x[..dims.n_x], &mut u[..dims.n_u]);
    p.model().flat_map(r, rd, rdd, dt * tau + t0, x, u);
    for (o, &j) in out.iter_mut().zip(which) {
        *o = u[j] / dt;
    }
}

/// Derivatives of [`scaled_controls`] in a node's local inputs by forward
/// mode (one dual pass per input, one hyper-dual pass per pair); the
/// scratch is kept between calls.
#[derive(Debug, Clone, Default)]
pub(super) struct LocalRates {
    q1: Vec<Dual64>,
    s1: Vec<Dual64>,
    q2: Vec<HyperDual64>,
    s2: Vec<HyperDual64>,
}

impl LocalRates {
    /// `∂s/∂q` into `out` (row-major `which.len() × q.len()`).
    pub fn jacobian<M: Model>(
        &mut self,
        p: &Problem<M>,
        tau: f64,
        q: &[f64],
        which: &[usize],
        out: &mut [f64],
    ) {
        let nq = q.len();
        self.s1.resize(which.len(), Dual64::from(0.0));
        for a in 0..nq {
            self.q1.clear();
            self.q1.extend(q.iter().map(|&x| Dual64::from(x)));
            self.q1[a].eps = 1.0;
            scaled_controls(p, tau, &self.q1, which, &mut self.s1);
            for (i, s) in self.s1.iter().enumerate() {
                out[i * nq + a] = s.eps;
            }
        }
    }

    /// `∇²_q Σ_i w_i s_i` into `hess` (row-major `nq × nq`) and its gradient
    /// into `grad` (`nq`).
    #[allow(clippy::too_many_arguments)]
    pub fn hessian<M: Model>(
        &mut self,
        p: &Problem<M>,
        tau: f64,
        q: &[f64],
        which: &[usize],
        weights: &[f64],
        hess: &mut [f64],
        grad: &mut [f64],
    ) {
        let nq = q.len();
        self.s2.resize(which.len(), HyperDual64::from(0.0));
        for a in 0..nq {
            for c in 0..=a {
                self.q2.clear();
                self.q2.extend(q.iter().map(|&x| HyperDual64::from(x)));
                self.q2[a].eps1 = 1.0;
                self.q2[c].eps2 = 1.0;
                scaled_controls(p, tau, &self.q2, which, &mut self.s2);
                let (mut hv, mut gv) = (0.0, 0.0);
                for (w, s) in weights.iter().zip(&self.s2) {
                    hv += w * s.eps1eps2;
                    gv += w * s.eps1;
                }
                hess[a * nq + c] = hv;
                hess[c * nq + a] = hv;
                if a == c {
                    grad[a] = gv;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collocation::Lgl;
    use crate::model::Unicycle;
    use crate::problem::FinalTime;
    use crate::transcribe::flat_nlp::checks::{check_derivatives, check_hessian, wiggle};
    use crate::transcribe::{
        Baseline, Bvmc, Guess, ReferencePoint, TranscribedNlp, Transcription, Vmc,
    };

    /// The robot of Sec. 8.2 with bounded speed and turn-rate rates: the
    /// unicycle's flat map makes the rows nonlinear in the path.
    fn robot(tf: FinalTime) -> Problem<Unicycle> {
        Problem::builder(Unicycle::default())
            .final_time(tf)
            .initial_position(vec![1.0, 1.0])
            .initial_heading(0.7)
            .final_position(vec![9.0, 9.0])
            .control_bounds(Unicycle::control_bounds(0.1, 2.0).unwrap().to_vec())
            .control_rate_bounds(vec![
                Bound::new("v_dot", -0.01, 0.01).unwrap(),
                Bound::new("omega_dot", -0.5, 0.5).unwrap(),
            ])
            .build()
            .unwrap()
    }

    fn check<N: TranscribedNlp>(mut nlp: N, seed: u64, label: &str) {
        let mut x = nlp.initial_point().to_vec();
        wiggle(&mut x, 0.05);
        check_derivatives(&mut nlp, &x, 1e-5, label);
        check_hessian(&mut nlp, &x, seed, label);
    }

    #[test]
    fn rate_rows_derivatives_match_finite_differences() {
        let guess = Guess::Polyline(vec![vec![2.5, 7.5]]);
        for (tf, label) in [
            (FinalTime::Fixed(130.0), "fixed t_f"),
            (FinalTime::free(130.0), "free t_f"),
        ] {
            let p = robot(tf);
            let nlp = Baseline::new().transcribe(&p, 8, &guess).unwrap();
            // two controls, both ends bounded, at every node
            assert_eq!(nlp.dimensions().inequalities, 2 * 2 * 8, "{label}");
            check(nlp, 11, &format!("baseline, {label}"));
            let vmc = Vmc {
                reference: ReferencePoint::Fixed(vec![130.0, -120.0]),
                ..Vmc::default()
            };
            check(
                vmc.transcribe(&p, 8, &guess).unwrap(),
                12,
                &format!("vmc, {label}"),
            );
            let bvmc = Bvmc {
                reference: ReferencePoint::Optimized(vec![130.0, -120.0]),
                ..Bvmc::default()
            };
            check(
                bvmc.transcribe(&p, 8, &guess).unwrap(),
                13,
                &format!("bvmc, {label}"),
            );
        }
    }

    #[test]
    fn rows_differentiate_a_polynomial_control_exactly() {
        // u(t) = t³ on t ∈ [0, 2] at 6 LGL nodes: du/dt = 3t² exactly.
        let lgl = Lgl::new(5).unwrap();
        let np = 6;
        let dt = 2.0;
        let tau: Vec<f64> = lgl.nodes().iter().map(|x| 0.5 * (x + 1.0)).collect();
        let mut d = vec![0.0; np * np];
        for k in 0..np {
            for l in 0..np {
                d[k * np + l] = 2.0 * lgl.differentiation_matrix()[(k, l)];
            }
        }
        let bound = [Bound::new("u", -1.0, 5.0).unwrap()];
        let rows = RateRows::new(&bound, np);
        assert_eq!(rows.len(), 2 * np);
        let s: Vec<f64> = tau.iter().map(|t| (dt * t).powi(3) / dt).collect();
        let mut out = vec![0.0; rows.len()];
        rows.values(&d, &s, &mut out);
        for (k, t) in tau.iter().enumerate() {
            let rate = 3.0 * (dt * t).powi(2);
            assert!(
                (out[2 * k] - (-(rate + 1.0))).abs() < 1e-11,
                "lower row {k}"
            );
            assert!(
                (out[2 * k + 1] - (rate - 5.0)).abs() < 1e-11,
                "upper row {k}"
            );
        }
        // the weights are the rows' linear coefficients in s
        let lambda: Vec<f64> = (0..rows.len()).map(|i| 0.3 + 0.1 * i as f64).collect();
        let mut w = vec![0.0; np];
        rows.input_weights(&d, &lambda, &mut w);
        let direct: f64 = lambda.iter().zip(&out).map(|(l, o)| l * o).sum();
        let constant: f64 = rows
            .rows
            .iter()
            .zip(&lambda)
            .map(|(r, l)| -l * r.sign * r.bound)
            .sum();
        let linear: f64 = w.iter().zip(&s).map(|(w, s)| w * s).sum();
        assert!((direct - (linear + constant)).abs() < 1e-10);
    }
}
