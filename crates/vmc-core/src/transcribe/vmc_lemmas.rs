//! Boundary conditions of polynomial VMC as computed parameters (Sec. 3.2,
//! Lemmas 3.1–3.6, Algorithms 3.1–3.3).
//!
//! With the motion-camouflage rule at the LGL nodes, `r_a,k = r_ref + v_k d_k`,
//! `d_k = r_p,k − r_ref`, and a fixed reference point, the velocity at a node is
//! (Eq. 3.3, `D' = s D`, `s = 2/(t_f − t_0)`)
//!
//! ```text
//! ṙ_a,k = (D' v)_k d_k + v_k (D' r_p)_k
//! ```
//!
//! - BC1 (Algorithm 3.1, Remark 3.1): `v_0 = v_N = 1`, `r_p,0 = r_a,0`,
//!   `r_p,N = r_a,N`. The prey passes through the end points; the caller builds it
//!   that way.
//! - BC2 (Algorithm 3.2): a prescribed `ṙ_a,0` fixes `v_1` from component `i`
//!   (Lemma 3.3, Eq. 3.11). The other components `j` of `ṙ_a,0` then prescribe the
//!   prey's initial velocity `ṙ_p,j,0 = ṙ_a,j,0 − v̇_0 d_0,j` (Lemma 3.4, Eq. 3.14,
//!   solved with `v_0 = 1`), which fixes the prey's node-1 value `r_p,j,1`
//!   (Remark 3.5, Eq. 3.18).
//! - BC3 (Algorithm 3.3): prescribed `ṙ_a,0` and `ṙ_a,N` fix `v_1, v_{N−1}` by the
//!   2 × 2 system of Lemma 3.5 (Eq. 3.19) and `r_p,j,1, r_p,j,N−1` by Eq. 3.28
//!   (Lemma 3.6, Remarks 3.7–3.8).
//! - A prescribed final velocity alone is the mirror image of BC2 (`v_{N−1}` and
//!   `r_p,j,N−1` from the final node); the dissertation does not list it, the same
//!   algebra covers it.
//!
//! Lemma 3.4 is written in the dissertation as a product form
//! `ṙ_p,i,0 [ṙ_a,j,0 − v̇_0 d_0,j] = ṙ_p,j,0 [ṙ_a,i,0 − v̇_0 d_0,i]`; with `v_0 = 1`
//! and Lemma 3.3 the bracket on the right equals `ṙ_p,i,0`, so it is equivalent to
//! the direct form used here, which does not divide by `ṙ_p,i,0`.
//!
//! The system matrix of Lemma 3.5 is `d_0,i d_N,i [D'_01 D'_N(N−1) − D'_0(N−1) D'_N1]`:
//! invertible iff the prey is off the reference point in component `i` at both
//! ends (Remark 3.3) and `N ≥ 3`. [`LemmaPlan::new`] takes the component from a
//! [`ComponentPolicy`] (VMC and BVMC use the best-conditioned one, largest
//! `min_e |d_e,i|`) and reports a degenerate one by name.
//!
//! Everything here is generic over the scalar, so dual numbers differentiate the
//! computed parameters with respect to the free PCPs, `t_f` and the reference point.
//! For fixed `t_f` and `r_ref` the computed parameters are affine in the free PCPs.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::mc::{ComponentPolicy, McError};
use crate::model::Scalar;

/// Why the boundary-condition lemmas cannot be applied.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LemmaError {
    /// Too few nodes for the prescribed velocities (`N ≥ 2` for one, `N ≥ 3` for two).
    #[error("nodes: {nodes} nodes cannot carry the prescribed velocities (need at least {min})")]
    TooFewNodes {
        /// Nodes given (`N + 1`).
        nodes: usize,
        /// Nodes needed.
        min: usize,
    },
    /// In the chosen component the prey coincides with the reference point at
    /// an end with a prescribed velocity (Remark 3.3); for the best-conditioned
    /// choice it then does in every component, so none determines the PCPs.
    #[error(
        "reference_point: component {component} of the prey at the {end} node coincides with \
         the reference point (Remark 3.3); no component can determine the PCPs"
    )]
    Degenerate {
        /// The best component found.
        component: usize,
        /// `initial` or `final`.
        end: &'static str,
    },
    /// The component policy names no component of the position.
    #[error("reference_point: {0}")]
    Component(#[from] McError),
    /// The system of Lemma 3.5 (or Eq. 3.28) is singular for component `component`.
    #[error("component {component}: the boundary-condition system of Lemma 3.5 is singular")]
    Singular {
        /// The component used.
        component: usize,
    },
}

/// Which PCPs and prey values the lemmas compute, for which component.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LemmaPlan {
    n: usize,
    na: usize,
    /// End nodes with a prescribed velocity (`0`, `N`, or both).
    ends: Vec<usize>,
    /// The node whose PCP (and prey value, components `j ≠ i`) each end fixes:
    /// `1` for the initial end, `N − 1` for the final one.
    unknowns: Vec<usize>,
    component: usize,
}

impl LemmaPlan {
    /// Plans the computation for polynomial degree `n` (`n + 1` nodes) and `na`
    /// position components, with a prescribed initial and/or final velocity.
    /// `d0`, `dn` are `r_p − r_ref` at the initial and final node; `policy`
    /// chooses the component from them at the ends with a velocity
    /// ([`ComponentPolicy::LargestSeparation`]: the largest `min_e |d_e,i|`).
    ///
    /// # Errors
    ///
    /// [`LemmaError::TooFewNodes`]; [`LemmaError::Degenerate`] if the prey lies
    /// on the reference point's coordinate (to `1e-12` of the largest offset)
    /// in the chosen component at such an end; [`LemmaError::Component`] for a
    /// fixed component out of range.
    pub fn new(
        n: usize,
        initial_velocity: bool,
        final_velocity: bool,
        d0: &[f64],
        dn: &[f64],
        policy: ComponentPolicy,
    ) -> Result<Self, LemmaError> {
        let na = d0.len();
        let mut ends = Vec::new();
        let mut unknowns = Vec::new();
        if initial_velocity {
            ends.push(0);
            unknowns.push(1);
        }
        if final_velocity {
            ends.push(n);
            unknowns.push(n.saturating_sub(1));
        }
        let min = 2 + ends.len();
        // The computed nodes must be interior and distinct.
        if n + 1 < min || unknowns.iter().any(|&u| u == 0 || u >= n) {
            return Err(LemmaError::TooFewNodes { nodes: n + 1, min });
        }
        let at: Vec<&[f64]> = ends.iter().map(|&e| if e == 0 { d0 } else { dn }).collect();
        let (component, worst) = policy.choose(na, &at)?;
        if let Some(w) = worst {
            let end = if ends[w] == 0 { "initial" } else { "final" };
            let scale = d0
                .iter()
                .chain(dn)
                .fold(0.0f64, |m, x| m.max(x.abs()))
                .max(f64::MIN_POSITIVE);
            let g = at[w][component].abs();
            if g.partial_cmp(&(1e-12 * scale)) != Some(std::cmp::Ordering::Greater) {
                return Err(LemmaError::Degenerate { component, end });
            }
        }
        Ok(Self {
            n,
            na,
            ends,
            unknowns,
            component,
        })
    }

    /// The component `i` used by Lemmas 3.3 / 3.5.
    pub fn component(&self) -> usize {
        self.component
    }

    /// Nodes whose PCP is computed, besides `0` and `N` (`1` and/or `N − 1`).
    pub fn computed_pcps(&self) -> &[usize] {
        &self.unknowns
    }

    /// Number of prey node values the lemmas compute (`(n_a − 1)` per prescribed velocity).
    pub fn computed_prey_values(&self) -> usize {
        self.unknowns.len() * (self.na - 1)
    }

    /// Whether node `k`'s PCP is computed (including `0` and `N`).
    pub fn is_computed(&self, k: usize) -> bool {
        k == 0 || k == self.n || self.unknowns.contains(&k)
    }

    /// Applies Algorithms 3.1–3.3 in place.
    ///
    /// - `d`: the LGL differentiation matrix on `[−1, 1]`; `s = 2/(t_f − t_0)`.
    /// - `v`: the `N + 1` PCPs; entries `0`, `N` and [`LemmaPlan::computed_pcps`]
    ///   are overwritten.
    /// - `prey`: node values, component-major (`prey[c (N + 1) + k]`), already
    ///   through the end points; entries `(j ≠ i, computed node)` are overwritten.
    /// - `r_ref`: the reference point; `velocities`: the prescribed initial and
    ///   final velocities (as planned).
    ///
    /// # Errors
    ///
    /// [`LemmaError::Singular`] if the system is singular at this point (a
    /// reference point optimized onto the prey's coordinate).
    ///
    /// # Panics
    ///
    /// If slice lengths do not match the plan (a programmer error).
    #[track_caller]
    pub fn apply<T: Scalar>(
        &self,
        d: &DMatrix<f64>,
        s: T,
        v: &mut [T],
        prey: &mut [T],
        r_ref: &[T],
        velocities: [Option<&[T]>; 2],
    ) -> Result<(), LemmaError> {
        let (n, np) = (self.n, self.n + 1);
        assert_eq!(v.len(), np, "v must have N + 1 entries");
        assert_eq!(
            prey.len(),
            self.na * np,
            "prey must have n_a (N + 1) entries"
        );
        v[0] = T::from(1.0);
        v[n] = T::from(1.0);
        let m = self.ends.len();
        if m == 0 {
            return Ok(());
        }
        let vel = |e: usize| -> &[T] {
            let v = if e == 0 { velocities[0] } else { velocities[1] };
            v.expect("a planned end velocity must be given")
        };
        let i = self.component;
        let u = &self.unknowns;
        // Lemma 3.3 / 3.5 in component i: A [v_u] = rhs.
        let mut a = [[T::from(0.0); 2]; 2];
        let mut rhs = [T::from(0.0); 2];
        for (r, &e) in self.ends.iter().enumerate() {
            let de = prey[i * np + e] - r_ref[i];
            let dp: T = (0..np).fold(T::from(0.0), |acc, k| acc + prey[i * np + k] * d[(e, k)]);
            let mut known = T::from(0.0);
            for k in (0..np).filter(|k| !u.contains(k)) {
                known += v[k] * d[(e, k)];
            }
            rhs[r] = vel(e)[i] - (v[e] * dp + known * de) * s;
            for (c, &uc) in u.iter().enumerate() {
                a[r][c] = de * (s * d[(e, uc)]);
            }
        }
        let sol = solve(&a, &rhs, m).ok_or(LemmaError::Singular { component: i })?;
        for (c, &uc) in u.iter().enumerate() {
            v[uc] = sol[c];
        }
        // Lemmas 3.4 / 3.6 and Remarks 3.5 / 3.8 in the other components.
        let mut b = [[T::from(0.0); 2]; 2];
        for (r, &e) in self.ends.iter().enumerate() {
            for (c, &uc) in u.iter().enumerate() {
                b[r][c] = s * d[(e, uc)];
            }
        }
        for j in (0..self.na).filter(|&j| j != i) {
            for (r, &e) in self.ends.iter().enumerate() {
                let vdot: T = (0..np).fold(T::from(0.0), |acc, k| acc + v[k] * d[(e, k)]) * s;
                let de = prey[j * np + e] - r_ref[j];
                // prescribed prey velocity at the end
                let target = (vel(e)[j] - vdot * de) / v[e];
                let mut known = T::from(0.0);
                for k in (0..np).filter(|k| !u.contains(k)) {
                    known += prey[j * np + k] * d[(e, k)];
                }
                rhs[r] = target - known * s;
            }
            let sol = solve(&b, &rhs, m).ok_or(LemmaError::Singular { component: i })?;
            for (c, &uc) in u.iter().enumerate() {
                prey[j * np + uc] = sol[c];
            }
        }
        Ok(())
    }
}

/// Solves the 1 × 1 or 2 × 2 system `a x = b` by Cramer's rule; `None` if singular.
pub(super) fn solve<T: Scalar>(a: &[[T; 2]; 2], b: &[T; 2], m: usize) -> Option<[T; 2]> {
    if m == 1 {
        let p = a[0][0];
        let scale = p.re().abs();
        if scale == 0.0 || !scale.is_finite() {
            return None;
        }
        return Some([b[0] / p, T::from(0.0)]);
    }
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let scale =
        (a[0][0].re().abs() + a[0][1].re().abs()) * (a[1][0].re().abs() + a[1][1].re().abs());
    if !det.re().is_finite() || !scale.is_finite() || det.re().abs() <= 1e-13 * scale {
        return None;
    }
    Some([
        (b[0] * a[1][1] - b[1] * a[0][1]) / det,
        (a[0][0] * b[1] - a[1][0] * b[0]) / det,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collocation::Lgl;
    use num_dual::Dual64;

    /// The policy VMC and BVMC use.
    const BEST: ComponentPolicy = ComponentPolicy::LargestSeparation;

    /// A seeded pseudo-random sequence in [-1, 1] (xorshift).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    /// ṙ_a at node e through D' (Eq. 3.3).
    fn velocity(
        d: &DMatrix<f64>,
        s: f64,
        v: &[f64],
        prey: &[f64],
        r_ref: &[f64],
        e: usize,
    ) -> Vec<f64> {
        let np = v.len();
        let vdot: f64 = (0..np).map(|k| d[(e, k)] * v[k]).sum::<f64>() * s;
        (0..r_ref.len())
            .map(|c| {
                let pdot: f64 = (0..np).map(|k| d[(e, k)] * prey[c * np + k]).sum::<f64>() * s;
                vdot * (prey[c * np + e] - r_ref[c]) + v[e] * pdot
            })
            .collect()
    }

    fn case(na: usize, nodes: usize, initial: bool, fin: bool, seed: u64) {
        let mut rng = Rng(seed);
        let n = nodes - 1;
        let lgl = Lgl::new(n).unwrap();
        let d = lgl.differentiation_matrix();
        let (t0, tf) = (0.3, 2.0 + rng.next());
        let s = 2.0 / (tf - t0);
        let np = n + 1;
        // a cubic prey through random end points, a far reference point
        let coef: Vec<[f64; 4]> = (0..na)
            .map(|_| [rng.next(), rng.next(), rng.next(), rng.next()])
            .collect();
        let mut prey = vec![0.0; na * np];
        for c in 0..na {
            for (k, &x) in lgl.nodes().iter().enumerate() {
                let tau = 0.5 * (x + 1.0);
                let q = coef[c];
                prey[c * np + k] = q[0] + tau * (q[1] + tau * (q[2] + tau * q[3]));
            }
        }
        let r_ref: Vec<f64> = (0..na).map(|_| 5.0 + rng.next()).collect();
        let d0: Vec<f64> = (0..na).map(|c| prey[c * np] - r_ref[c]).collect();
        let dn: Vec<f64> = (0..na).map(|c| prey[c * np + n] - r_ref[c]).collect();
        let plan = LemmaPlan::new(n, initial, fin, &d0, &dn, BEST).unwrap();
        let mut v: Vec<f64> = (0..np).map(|_| 1.0 + 0.1 * rng.next()).collect();
        let vel0: Vec<f64> = (0..na).map(|_| rng.next()).collect();
        let veln: Vec<f64> = (0..na).map(|_| rng.next()).collect();
        let before = prey.clone();
        plan.apply(
            d,
            s,
            &mut v,
            &mut prey,
            &r_ref,
            [initial.then_some(&vel0[..]), fin.then_some(&veln[..])],
        )
        .unwrap();
        assert_eq!((v[0], v[n]), (1.0, 1.0));
        // end points of the prey unchanged (Remark 3.1)
        for c in 0..na {
            assert_eq!(prey[c * np], before[c * np]);
            assert_eq!(prey[c * np + n], before[c * np + n]);
        }
        let scale = 1e-11;
        if initial {
            let got = velocity(d, s, &v, &prey, &r_ref, 0);
            for c in 0..na {
                assert!(
                    (got[c] - vel0[c]).abs() < scale,
                    "na {na} initial c {c}: {} vs {}",
                    got[c],
                    vel0[c]
                );
            }
        }
        if fin {
            let got = velocity(d, s, &v, &prey, &r_ref, n);
            for c in 0..na {
                assert!(
                    (got[c] - veln[c]).abs() < scale,
                    "na {na} final c {c}: {} vs {}",
                    got[c],
                    veln[c]
                );
            }
        }
        // the component i of the prey is never modified
        let i = plan.component();
        assert_eq!(&prey[i * np..(i + 1) * np], &before[i * np..(i + 1) * np]);
    }

    #[test]
    fn computed_parameters_reproduce_the_velocities() {
        for na in 1..=3 {
            for nodes in [5, 8, 13] {
                for (k, (initial, fin)) in [(true, false), (false, true), (true, true)]
                    .into_iter()
                    .enumerate()
                {
                    case(
                        na,
                        nodes,
                        initial,
                        fin,
                        17 + 31 * na as u64 + 7 * nodes as u64 + k as u64,
                    );
                }
            }
        }
    }

    #[test]
    fn bc1_sets_unit_end_pcps() {
        let plan = LemmaPlan::new(4, false, false, &[1.0, 0.0], &[1.0, 0.0], BEST).unwrap();
        let d = Lgl::new(4).unwrap().differentiation_matrix().clone();
        let mut v = vec![0.5; 5];
        let mut prey = vec![0.0; 10];
        plan.apply(&d, 1.0, &mut v, &mut prey, &[0.0, 0.0], [None, None])
            .unwrap();
        assert_eq!(v, vec![1.0, 0.5, 0.5, 0.5, 1.0]);
        assert!(plan.computed_pcps().is_empty());
    }

    #[test]
    fn a_fixed_component_is_kept_and_checked() {
        let (d0, dn) = ([1.0, 5.0], [2.0, 0.5]);
        let fixed = |i| LemmaPlan::new(6, true, true, &d0, &dn, ComponentPolicy::Fixed(i));
        assert_eq!(fixed(0).unwrap().component(), 0);
        assert_eq!(
            fixed(2).unwrap_err(),
            LemmaError::Component(McError::ComponentOutOfRange { index: 2, na: 2 })
        );
        // component 1 is degenerate at the final end only when it is fixed
        let dn = [2.0, 0.0];
        assert_eq!(
            LemmaPlan::new(6, true, true, &d0, &dn, ComponentPolicy::Fixed(1)).unwrap_err(),
            LemmaError::Degenerate {
                component: 1,
                end: "final"
            }
        );
        assert_eq!(
            LemmaPlan::new(6, true, true, &d0, &dn, BEST)
                .unwrap()
                .component(),
            0
        );
    }

    #[test]
    fn automatic_component_avoids_a_degenerate_one() {
        // prey on the reference point's x at the start: x is degenerate
        let plan = LemmaPlan::new(6, true, true, &[0.0, -3.0], &[8.0, 2.0], BEST).unwrap();
        assert_eq!(plan.component(), 1);
        // min over both ends decides: y is small at the end
        let plan = LemmaPlan::new(6, true, true, &[1.0, 5.0], &[2.0, 0.5], BEST).unwrap();
        assert_eq!(plan.component(), 0);
        // BC2 looks only at the start
        let plan = LemmaPlan::new(6, true, false, &[1.0, 5.0], &[2.0, 0.0], BEST).unwrap();
        assert_eq!(plan.component(), 1);
        let e =
            LemmaPlan::new(6, true, true, &[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0], BEST).unwrap_err();
        assert_eq!(
            e,
            LemmaError::Degenerate {
                component: 0,
                end: "initial"
            }
        );
        assert!(e.to_string().contains("Remark 3.3"));
        // the chosen component works where the other would divide by zero
        let lgl = Lgl::new(6).unwrap();
        let plan = LemmaPlan::new(6, true, false, &[0.0, -3.0], &[8.0, 2.0], BEST).unwrap();
        let mut prey = vec![0.0; 14];
        for k in 0..7 {
            prey[k] = 0.0 + k as f64; // x through r_ref,x = 0 at the start
            prey[7 + k] = -3.0 + 0.5 * k as f64;
        }
        prey[6] = 8.0;
        prey[13] = 2.0;
        let mut v = vec![1.0; 7];
        plan.apply(
            lgl.differentiation_matrix(),
            1.0,
            &mut v,
            &mut prey,
            &[0.0, 0.0],
            [Some(&[0.3, 0.4]), None],
        )
        .unwrap();
        let got = velocity(lgl.differentiation_matrix(), 1.0, &v, &prey, &[0.0, 0.0], 0);
        assert!((got[0] - 0.3).abs() < 1e-12 && (got[1] - 0.4).abs() < 1e-12);
    }

    #[test]
    fn too_few_nodes_is_an_error() {
        assert_eq!(
            LemmaPlan::new(2, true, true, &[1.0], &[1.0], BEST).unwrap_err(),
            LemmaError::TooFewNodes { nodes: 3, min: 4 }
        );
        assert_eq!(
            LemmaPlan::new(1, true, false, &[1.0], &[1.0], BEST).unwrap_err(),
            LemmaError::TooFewNodes { nodes: 2, min: 3 }
        );
        assert!(LemmaPlan::new(3, true, true, &[1.0], &[1.0], BEST).is_ok());
    }

    #[test]
    fn dual_numbers_differentiate_the_computed_pcps() {
        // d v_1 / d v_3 by a dual number against a central difference
        let n = 6;
        let lgl = Lgl::new(n).unwrap();
        let d = lgl.differentiation_matrix();
        let plan = LemmaPlan::new(n, true, true, &[-4.0, 3.0], &[-2.0, 5.0], BEST).unwrap();
        let base: Vec<f64> = (0..2 * (n + 1))
            .map(|i| {
                if i <= n {
                    -4.0 + (i as f64) / 3.0
                } else {
                    3.0 + ((i - n - 1) as f64) / 3.0
                }
            })
            .collect();
        let run = |h: Dual64| {
            let mut v: Vec<Dual64> = (0..=n)
                .map(|k| Dual64::from(1.0 + 0.01 * k as f64))
                .collect();
            v[3] += h;
            let mut prey: Vec<Dual64> = base.iter().map(|&x| Dual64::from(x)).collect();
            let z = Dual64::from(0.0);
            let (v0, vn) = (
                [Dual64::from(0.1), Dual64::from(0.2)],
                [Dual64::from(-0.1), Dual64::from(0.3)],
            );
            plan.apply(
                d,
                Dual64::from(0.7),
                &mut v,
                &mut prey,
                &[z, z],
                [Some(&v0), Some(&vn)],
            )
            .unwrap();
            (v[1], prey[n + 2])
        };
        let (g, p) = run(Dual64::from(0.0).derivative());
        let h = 1e-6;
        let fd = (run(Dual64::from(h)).0.re - run(Dual64::from(-h)).0.re) / (2.0 * h);
        let fdp = (run(Dual64::from(h)).1.re - run(Dual64::from(-h)).1.re) / (2.0 * h);
        assert!((g.eps - fd).abs() < 1e-7, "{} vs {fd}", g.eps);
        assert!((p.eps - fdp).abs() < 1e-7, "{} vs {fdp}", p.eps);
    }
}
