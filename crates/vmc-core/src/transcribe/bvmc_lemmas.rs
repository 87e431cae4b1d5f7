//! Boundary conditions of B-spline augmented VMC as computed control points
//! and PCPs (Sec. 5.3: Lemmas 5.1–5.3, Remarks 5.1–5.4, Algorithms 5.1–5.3).
//!
//! The prey is a clamped uniform B-spline on the normalized time
//! `τ = (t − t_0)/(t_f − t_0) ∈ [0, 1]`, one curve per position component,
//! `r_p,c(τ) = Σ_j B_j(τ) P_c,j` (Eq. 5.1). With the motion-camouflage rule at
//! the LGL nodes, `r_a,k = r_ref + v_k d_k`, `d_k = r_p,k − r_ref`, the velocity
//! at node `k` is, with `Δt = t_f − t_0` and `D_τ = 2 D` the differentiation
//! matrix on `[0, 1]`,
//!
//! ```text
//! Δt ṙ_a,k = (D_τ v)_k d_k + v_k Σ_j B'_j(τ_k) P_j        (Eq. 3.3 with Eq. 5.1)
//! ```
//!
//! - BC1 (Algorithm 5.1, Lemma 5.1, Remark 5.1): `v_0 = v_N = 1`; the clamped
//!   knots make `B_0(0) = B_last(1) = 1` and every other basis function vanish
//!   there, so `P_c,0 = r_a,c,0` and `P_c,last = r_a,c,N`.
//! - BC2 (Algorithm 5.2, Lemma 5.2): a prescribed `ṙ_a,0` fixes `v_1` from
//!   component `i` (Eq. 3.11, with the prey velocity of Eq. 5.10); the other
//!   components `j` then prescribe the prey's initial velocity
//!   `ṙ_p,j,0 = ṙ_a,j,0 − v̇_0 d_0,j` (Eq. 3.14, solved with `v_0 = 1`), which fixes
//!   the second control point `P_j,1` (Eq. 5.11).
//! - BC3 (Algorithm 5.3, Lemma 5.3): prescribed `ṙ_a,0` and `ṙ_a,N` fix
//!   `v_1, v_{N−1}` by the 2 × 2 system of Eq. 3.19 and `P_j,1, P_j,last−1` by
//!   Eq. 5.15 (the DESIGN.md erratum: the unknowns are the second and the
//!   second-to-last control points, not `P_j,n_cp`).
//! - A prescribed final velocity alone is the mirror image of BC2.
//!
//! As in [`super::vmc_lemmas`], Lemma 3.4's product form is used in the direct
//! form that does not divide by `ṙ_p,i,0`. Component `i` is chosen by a
//! [`ComponentPolicy`]; BVMC's is the best-conditioned one (largest
//! `min_e |d_e,i|`), so a reference point level with the start in `x` selects
//! `y` (Remark 3.3).
//!
//! The control-point system of Eq. 5.15 is `[B'_1(0) B'_{L−1}(0); B'_1(1) B'_{L−1}(1)]`
//! with `L = n_control − 1`; for `n_control ≥ 4` only its diagonal is nonzero
//! (`B'_1(0) = −B'_0(0) = d/Δτ_1`), so it is invertible whenever the spline has
//! degree `≥ 1` and enough control points: `3` for one prescribed velocity, `4`
//! for two ([`SplineLemmaError::TooFewControlPoints`]).
//!
//! Everything is generic over the scalar, so dual numbers differentiate the
//! computed parameters with respect to the free PCPs, control points, `t_f` and
//! the reference point. For a fixed reference point they are affine in all of
//! them (the velocities enter multiplied by `Δt`).

use nalgebra::DMatrix;
use thiserror::Error;

use super::vmc_lemmas::{LemmaError, LemmaPlan, solve};
use crate::bspline::BSplineBasis;
use crate::mc::ComponentPolicy;
use crate::model::Scalar;

/// Why the boundary-condition lemmas of BVMC cannot be applied.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SplineLemmaError {
    /// The PCP part (Lemmas 3.3 / 3.5): too few nodes, no usable component, a
    /// singular system.
    #[error(transparent)]
    Pcp(#[from] LemmaError),
    /// Too few control points for the prescribed velocities: each end with a
    /// velocity computes its own interior control point of every component
    /// `j ≠ i`.
    #[error(
        "control_points: {n_control} control points cannot carry the prescribed velocities \
         (need at least {min})"
    )]
    TooFewControlPoints {
        /// The number given (`n_cp + 1`).
        n_control: usize,
        /// The number needed.
        min: usize,
    },
}

/// Which PCPs and control points the lemmas compute, for which component.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineLemmaPlan {
    pcp: LemmaPlan,
    n: usize,
    na: usize,
    n_control: usize,
    /// `(node, side)` of each end with a prescribed velocity: `(0, 0)` and/or `(N, 1)`.
    ends: Vec<(usize, usize)>,
    /// The node whose PCP each end computes (`1`, `N − 1`).
    pcp_unknowns: Vec<usize>,
    /// The control point each end computes in components `j ≠ i` (`1`, `L − 1`).
    cp_unknowns: Vec<usize>,
    /// `dB_j/dτ` at `τ = 0` and `τ = 1`.
    b1: [Vec<f64>; 2],
}

impl SplineLemmaPlan {
    /// Plans the computation for `n + 1` LGL nodes, the B-spline `basis` on
    /// `τ ∈ [0, 1]` and `na = d0.len()` position components, with a prescribed
    /// initial and/or final velocity. `d0`, `dn` are `r_a − r_ref` at the two
    /// ends; `policy` chooses the component from them (see [`LemmaPlan::new`]).
    ///
    /// # Errors
    ///
    /// [`SplineLemmaError::Pcp`] with [`LemmaError::TooFewNodes`] or
    /// [`LemmaError::Degenerate`]; [`SplineLemmaError::TooFewControlPoints`].
    pub fn new(
        n: usize,
        basis: &BSplineBasis,
        initial_velocity: bool,
        final_velocity: bool,
        d0: &[f64],
        dn: &[f64],
        policy: ComponentPolicy,
    ) -> Result<Self, SplineLemmaError> {
        let pcp = LemmaPlan::new(n, initial_velocity, final_velocity, d0, dn, policy)?;
        let na = d0.len();
        let n_control = basis.n_control();
        let last = n_control - 1;
        let mut ends = Vec::new();
        let mut cp_unknowns = Vec::new();
        if initial_velocity {
            ends.push((0, 0));
            cp_unknowns.push(1);
        }
        if final_velocity {
            ends.push((n, 1));
            cp_unknowns.push(last.saturating_sub(1));
        }
        let min = 2 + ends.len();
        if na > 1 && !ends.is_empty() && n_control < min {
            return Err(SplineLemmaError::TooFewControlPoints { n_control, min });
        }
        let row = |t: f64| {
            basis
                .basis(t, 1)
                .expect("0 and 1 lie in the basis interval [0, 1]")
        };
        Ok(Self {
            pcp_unknowns: pcp.computed_pcps().to_vec(),
            pcp,
            n,
            na,
            n_control,
            ends,
            cp_unknowns,
            b1: [row(0.0), row(1.0)],
        })
    }

    /// The component `i` whose control points stay free (Lemmas 5.2 / 5.3).
    pub fn component(&self) -> usize {
        self.pcp.component()
    }

    /// Whether any velocity is prescribed (BC2, BC3 or the mirror of BC2).
    pub fn has_velocities(&self) -> bool {
        !self.ends.is_empty()
    }

    /// Nodes whose PCP is computed besides `0` and `N` (`1` and/or `N − 1`).
    pub fn computed_pcps(&self) -> &[usize] {
        &self.pcp_unknowns
    }

    /// Whether node `k`'s PCP is computed (including `0` and `N`).
    pub fn is_computed_pcp(&self, k: usize) -> bool {
        self.pcp.is_computed(k)
    }

    /// Whether control point `j` of component `c` is computed: the end points
    /// (Lemma 5.1) and, for `c ≠ i`, the ones fixed by the velocities
    /// (Eqs. 5.11, 5.15).
    pub fn is_computed_control(&self, c: usize, j: usize) -> bool {
        j == 0
            || j + 1 == self.n_control
            || (c != self.component() && self.cp_unknowns.contains(&j))
    }

    /// Number of computed control-point coordinates (Remarks 5.2–5.4).
    pub fn computed_control_values(&self) -> usize {
        (0..self.na)
            .map(|c| {
                (0..self.n_control)
                    .filter(|&j| self.is_computed_control(c, j))
                    .count()
            })
            .sum()
    }

    /// Applies Algorithms 5.1–5.3 in place.
    ///
    /// - `d_tau`: the LGL differentiation matrix on `τ ∈ [0, 1]` (`2 D`);
    ///   `dt = t_f − t_0`.
    /// - `v`: the `N + 1` PCPs; entries `0`, `N` and [`Self::computed_pcps`]
    ///   are overwritten.
    /// - `control`: the control points, component-major
    ///   (`control[c n_control + j]`); the computed ones are overwritten.
    /// - `start`, `goal`: `r_a,0` and `r_a,N`; `r_ref`: the reference point;
    ///   `velocities`: the prescribed `ṙ_a,0` and `ṙ_a,N` (as planned).
    ///
    /// # Errors
    ///
    /// [`LemmaError::Singular`] if a system is singular at this point (a
    /// reference point optimized onto the prey's coordinate).
    ///
    /// # Panics
    ///
    /// If slice lengths do not match the plan (a programmer error).
    #[allow(clippy::too_many_arguments)]
    #[track_caller]
    pub fn apply<T: Scalar>(
        &self,
        d_tau: &DMatrix<f64>,
        dt: T,
        v: &mut [T],
        control: &mut [T],
        r_ref: &[T],
        start: &[T],
        goal: &[T],
        velocities: [Option<&[T]>; 2],
    ) -> Result<(), LemmaError> {
        let (n, np, nc, na) = (self.n, self.n + 1, self.n_control, self.na);
        assert_eq!(v.len(), np, "v must have N + 1 entries");
        assert_eq!(
            control.len(),
            na * nc,
            "control must have n_a n_control entries"
        );
        assert!(start.len() == na && goal.len() == na && r_ref.len() == na);
        // Lemma 5.1 with Remark 5.1.
        v[0] = T::from(1.0);
        v[n] = T::from(1.0);
        for c in 0..na {
            control[c * nc] = start[c];
            control[c * nc + nc - 1] = goal[c];
        }
        let m = self.ends.len();
        if m == 0 {
            return Ok(());
        }
        let vel = |side: usize| -> &[T] {
            velocities[side].expect("a planned end velocity must be given")
        };
        let i = self.component();
        let singular = LemmaError::Singular { component: i };
        let end = |c: usize, side: usize| if side == 0 { start[c] } else { goal[c] };
        // Eq. 3.11 / 3.19 in component i, the prey velocity from Eqs. 5.10 / 5.13–5.14.
        let u = &self.pcp_unknowns;
        let mut a = [[T::from(0.0); 2]; 2];
        let mut rhs = [T::from(0.0); 2];
        for (r, &(node, side)) in self.ends.iter().enumerate() {
            let de = end(i, side) - r_ref[i];
            let pdot = dot(&self.b1[side], &control[i * nc..(i + 1) * nc]);
            let mut known = T::from(0.0);
            for k in (0..np).filter(|k| !u.contains(k)) {
                known += v[k] * d_tau[(node, k)];
            }
            rhs[r] = vel(side)[i] * dt - v[node] * pdot - known * de;
            for (col, &uc) in u.iter().enumerate() {
                a[r][col] = de * d_tau[(node, uc)];
            }
        }
        let x = solve(&a, &rhs, m).ok_or(singular.clone())?;
        for (col, &uc) in u.iter().enumerate() {
            v[uc] = x[col];
        }
        // Eqs. 3.14 / 3.24–3.25 for the prey velocity of the other components,
        // then Eq. 5.11 / 5.15 for their control points.
        let w = &self.cp_unknowns;
        let mut b = [[T::from(0.0); 2]; 2];
        for (r, &(_, side)) in self.ends.iter().enumerate() {
            for (col, &wc) in w.iter().enumerate() {
                b[r][col] = T::from(self.b1[side][wc]);
            }
        }
        for j in (0..na).filter(|&j| j != i) {
            for (r, &(node, side)) in self.ends.iter().enumerate() {
                let mut vdot = T::from(0.0);
                for k in 0..np {
                    vdot += v[k] * d_tau[(node, k)];
                }
                let target = (vel(side)[j] * dt - vdot * (end(j, side) - r_ref[j])) / v[node];
                let mut known = T::from(0.0);
                for k in (0..nc).filter(|k| !w.contains(k)) {
                    known += control[j * nc + k] * self.b1[side][k];
                }
                rhs[r] = target - known;
            }
            let x = solve(&b, &rhs, m).ok_or(singular.clone())?;
            for (col, &wc) in w.iter().enumerate() {
                control[j * nc + wc] = x[col];
            }
        }
        Ok(())
    }
}

fn dot<T: Scalar>(a: &[f64], b: &[T]) -> T {
    a.iter()
        .zip(b)
        .fold(T::from(0.0), |acc, (&x, &y)| acc + y * x)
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

    struct Setup {
        lgl: Lgl,
        d_tau: DMatrix<f64>,
        unit: BSplineBasis,
        t0: f64,
        tf: f64,
    }

    fn setup(nodes: usize, degree: usize, n_control: usize, t0: f64, tf: f64) -> Setup {
        let lgl = Lgl::new(nodes - 1).unwrap();
        let d_tau = lgl.differentiation_matrix() * 2.0;
        Setup {
            lgl,
            d_tau,
            unit: BSplineBasis::uniform(degree, n_control, 0.0, 1.0).unwrap(),
            t0,
            tf,
        }
    }

    /// Position and velocity of the aggressor at the end nodes, evaluated
    /// independently of the plan: the B-spline on the physical interval
    /// `[t0, tf]` by [`BSplineBasis::curve`] and `v̇` by the physical `D'`.
    fn ends(s: &Setup, v: &[f64], control: &[f64], r_ref: &[f64]) -> [(Vec<f64>, Vec<f64>); 2] {
        let na = r_ref.len();
        let nc = s.unit.n_control();
        let phys = BSplineBasis::uniform(s.unit.degree(), nc, s.t0, s.tf).unwrap();
        let dp = s.lgl.differentiation_matrix_on(s.t0, s.tf).unwrap();
        let n = v.len() - 1;
        [(0, s.t0), (n, s.tf)].map(|(k, t)| {
            let vdot: f64 = (0..=n).map(|l| dp[(k, l)] * v[l]).sum();
            let mut pos = vec![0.0; na];
            let mut vel = vec![0.0; na];
            for c in 0..na {
                let p = &control[c * nc..(c + 1) * nc];
                let rp = phys.curve(p, t, 0).unwrap();
                let rpd = phys.curve(p, t, 1).unwrap();
                pos[c] = r_ref[c] + v[k] * (rp - r_ref[c]);
                vel[c] = vdot * (rp - r_ref[c]) + v[k] * rpd;
            }
            (pos, vel)
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn case(
        na: usize,
        nodes: usize,
        degree: usize,
        n_control: usize,
        initial: bool,
        fin: bool,
        seed: u64,
    ) {
        let mut rng = Rng(seed);
        let (t0, tf) = (0.3, 2.0 + rng.next());
        let s = setup(nodes, degree, n_control, t0, tf);
        let np = nodes;
        let start: Vec<f64> = (0..na).map(|_| rng.next()).collect();
        let goal: Vec<f64> = (0..na).map(|_| 2.0 + rng.next()).collect();
        let r_ref: Vec<f64> = (0..na).map(|_| 6.0 + rng.next()).collect();
        let d0: Vec<f64> = (0..na).map(|c| start[c] - r_ref[c]).collect();
        let dn: Vec<f64> = (0..na).map(|c| goal[c] - r_ref[c]).collect();
        let plan = SplineLemmaPlan::new(np - 1, &s.unit, initial, fin, &d0, &dn, BEST).unwrap();
        let mut v: Vec<f64> = (0..np).map(|_| 1.0 + 0.1 * rng.next()).collect();
        let mut control: Vec<f64> = (0..na * n_control).map(|_| 3.0 * rng.next()).collect();
        let before = control.clone();
        let vel0: Vec<f64> = (0..na).map(|_| rng.next()).collect();
        let veln: Vec<f64> = (0..na).map(|_| rng.next()).collect();
        plan.apply(
            &s.d_tau,
            tf - t0,
            &mut v,
            &mut control,
            &r_ref,
            &start,
            &goal,
            [initial.then_some(&vel0[..]), fin.then_some(&veln[..])],
        )
        .unwrap();
        let label =
            format!("na {na} nodes {nodes} d {degree} cp {n_control} bc ({initial}, {fin})");
        assert_eq!((v[0], v[np - 1]), (1.0, 1.0), "{label}");
        let [(p0, w0), (pn, wn)] = ends(&s, &v, &control, &r_ref);
        for c in 0..na {
            // positions (Lemma 5.1): exactly the end points
            assert!((p0[c] - start[c]).abs() < 1e-14, "{label}: start {c}");
            assert!((pn[c] - goal[c]).abs() < 1e-14, "{label}: goal {c}");
            if initial {
                assert!(
                    (w0[c] - vel0[c]).abs() < 1e-10,
                    "{label}: ṙ0[{c}] {} vs {}",
                    w0[c],
                    vel0[c]
                );
            }
            if fin {
                assert!(
                    (wn[c] - veln[c]).abs() < 1e-10,
                    "{label}: ṙN[{c}] {} vs {}",
                    wn[c],
                    veln[c]
                );
            }
        }
        // headings, for the planar cases
        if na == 2 {
            let heading = |w: &[f64]| w[1].atan2(w[0]);
            if initial {
                assert!(
                    (heading(&w0) - heading(&vel0)).abs() < 1e-9,
                    "{label}: heading 0"
                );
            }
            if fin {
                assert!(
                    (heading(&wn) - heading(&veln)).abs() < 1e-9,
                    "{label}: heading N"
                );
            }
        }
        // what stays free is untouched: component i's interior points, the
        // uncomputed interior points of the others, the free PCPs
        for c in 0..na {
            for j in 0..n_control {
                if !plan.is_computed_control(c, j) {
                    assert_eq!(
                        control[c * n_control + j],
                        before[c * n_control + j],
                        "{label}"
                    );
                }
            }
        }
        let i = plan.component();
        assert!((1..n_control - 1).all(|j| !plan.is_computed_control(i, j)));
    }

    #[test]
    fn computed_parameters_reproduce_the_boundary_conditions() {
        let mut seed = 3;
        for na in 1..=3 {
            for nodes in [5, 8, 13] {
                for (degree, n_control) in [(2, 4), (3, 4), (3, 6), (4, 5), (5, 9)] {
                    for (initial, fin) in
                        [(false, false), (true, false), (false, true), (true, true)]
                    {
                        seed += 1;
                        case(na, nodes, degree, n_control, initial, fin, 1000 + seed);
                    }
                }
            }
        }
        // one velocity needs only three control points
        case(2, 8, 2, 3, true, false, 7);
        case(2, 8, 2, 3, false, true, 8);
    }

    #[test]
    fn too_few_control_points_is_an_error() {
        let unit = BSplineBasis::uniform(2, 3, 0.0, 1.0).unwrap();
        let e =
            SplineLemmaPlan::new(6, &unit, true, true, &[1.0, 2.0], &[1.0, 2.0], BEST).unwrap_err();
        assert_eq!(
            e,
            SplineLemmaError::TooFewControlPoints {
                n_control: 3,
                min: 4
            }
        );
        assert!(e.to_string().starts_with("control_points"));
        // one position component computes no control point beyond the ends
        assert!(SplineLemmaPlan::new(6, &unit, true, true, &[1.0], &[1.0], BEST).is_ok());
        // the node count is checked by the PCP part
        let unit = BSplineBasis::uniform(3, 5, 0.0, 1.0).unwrap();
        assert_eq!(
            SplineLemmaPlan::new(2, &unit, true, true, &[1.0, 1.0], &[1.0, 1.0], BEST).unwrap_err(),
            SplineLemmaError::Pcp(LemmaError::TooFewNodes { nodes: 3, min: 4 })
        );
    }

    #[test]
    fn automatic_component_avoids_a_singular_one() {
        // The reference point level with the start in x: the default component
        // (x) would divide by d_0,x = 0 in Eq. 3.11, so y is chosen.
        let s = setup(9, 3, 5, 0.0, 4.0);
        let (start, goal, r_ref) = ([2.0, 1.0], [5.0, 6.0], [2.0, -20.0]);
        let plan =
            SplineLemmaPlan::new(8, &s.unit, true, true, &[0.0, 21.0], &[3.0, 26.0], BEST).unwrap();
        assert_eq!(plan.component(), 1);
        assert!(plan.is_computed_control(0, 1) && plan.is_computed_control(0, 3));
        assert!(!plan.is_computed_control(1, 1));
        assert_eq!(plan.computed_control_values(), 2 * 2 + 2);
        let mut v = vec![1.0; 9];
        let mut control = vec![2.0, 3.0, 3.5, 4.0, 5.0, 1.0, 2.0, 4.0, 5.0, 6.0];
        let (w0, wn) = ([0.5, 0.8], [1.0, -0.3]);
        plan.apply(
            &s.d_tau,
            4.0,
            &mut v,
            &mut control,
            &r_ref,
            &start,
            &goal,
            [Some(&w0), Some(&wn)],
        )
        .unwrap();
        let [(_, got0), (_, gotn)] = ends(&s, &v, &control, &r_ref);
        for c in 0..2 {
            assert!((got0[c] - w0[c]).abs() < 1e-10 && (gotn[c] - wn[c]).abs() < 1e-10);
        }
        // in every component level with the reference point: no component works
        let e = SplineLemmaPlan::new(8, &s.unit, true, false, &[0.0, 0.0], &[1.0, 1.0], BEST)
            .unwrap_err();
        assert!(
            matches!(e, SplineLemmaError::Pcp(LemmaError::Degenerate { .. })),
            "{e:?}"
        );
    }

    #[test]
    fn bc1_sets_the_end_control_points_and_unit_end_pcps() {
        let s = setup(6, 3, 4, 0.0, 1.0);
        let plan =
            SplineLemmaPlan::new(5, &s.unit, false, false, &[1.0, 1.0], &[1.0, 1.0], BEST).unwrap();
        assert!(!plan.has_velocities() && plan.computed_pcps().is_empty());
        let mut v = vec![0.5; 6];
        let mut control = vec![9.0; 8];
        plan.apply(
            &s.d_tau,
            1.0,
            &mut v,
            &mut control,
            &[0.0, 0.0],
            &[1.0, 2.0],
            &[3.0, 4.0],
            [None, None],
        )
        .unwrap();
        assert_eq!(v, vec![1.0, 0.5, 0.5, 0.5, 0.5, 1.0]);
        assert_eq!(control, vec![1.0, 9.0, 9.0, 3.0, 2.0, 9.0, 9.0, 4.0]);
        assert_eq!(plan.computed_control_values(), 4);
    }

    /// The computed parameters are affine in the free ones for a fixed
    /// reference point (a dual number through `Δt` and a free control point
    /// against central differences, and zero second differences).
    #[test]
    fn dual_numbers_differentiate_the_computed_parameters() {
        let s = setup(8, 3, 5, 0.0, 3.0);
        let plan =
            SplineLemmaPlan::new(7, &s.unit, true, true, &[-4.0, 3.0], &[-2.0, 5.0], BEST).unwrap();
        let i = plan.component();
        let j = 1 - i;
        let run = |h: Dual64, g: Dual64| {
            let mut v: Vec<Dual64> = (0..8)
                .map(|k| Dual64::from(1.0 + 0.02 * k as f64))
                .collect();
            let mut control: Vec<Dual64> = (0..10).map(|k| Dual64::from(0.3 * k as f64)).collect();
            control[i * 5 + 2] += g;
            let c = |x: f64| Dual64::from(x);
            let (r_ref, start, goal) = ([c(5.0), c(-3.0)], [c(1.0), c(0.0)], [c(3.0), c(2.0)]);
            let (w0, wn) = ([c(0.1), c(0.2)], [c(-0.1), c(0.3)]);
            plan.apply(
                &s.d_tau,
                Dual64::from(3.0) + h,
                &mut v,
                &mut control,
                &r_ref,
                &start,
                &goal,
                [Some(&w0), Some(&wn)],
            )
            .unwrap();
            (v[1], v[6], control[j * 5 + 1], control[j * 5 + 3])
        };
        let z = Dual64::from(0.0);
        let e = Dual64::from(0.0).derivative();
        let h = 1e-3;
        for (pick, label) in [(0usize, "v_1"), (1, "v_N-1"), (2, "P_j,1"), (3, "P_j,L-1")] {
            let get = |t: (Dual64, Dual64, Dual64, Dual64)| [t.0, t.1, t.2, t.3][pick];
            for (a, b) in [(1.0, 0.0), (0.0, 1.0)] {
                let ad = get(run(e * a, e * b)).eps;
                let at = |x: f64| get(run(Dual64::from(a * x), Dual64::from(b * x))).re;
                let (p, m, c0) = (at(h), at(-h), get(run(z, z)).re);
                let fd = (p - m) / (2.0 * h);
                assert!(
                    (ad - fd).abs() < 1e-9 * (1.0 + fd.abs()),
                    "{label}: {ad} vs {fd}"
                );
                assert!((p - 2.0 * c0 + m).abs() < 1e-11, "{label}: not affine");
            }
        }
    }
}
