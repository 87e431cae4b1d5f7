//! A fleet vehicle's view of the motion-camouflage subspace: every PCP and
//! every prey parameter is an NLP variable, and the end conditions are rows
//! (the prey is shared, so no lemma can build one vehicle's ends into it).
//! With a fixed prey ([`FleetMap::with_fixed_prey`]) only the PCPs are
//! variables: one vehicle against a given prey, its ends anywhere on the
//! lines of sight (the decentralized phantom track of Ch. 6).

use nalgebra::DMatrix;

use crate::bspline::BSplineBasis;
use crate::nlp::HessianMode;
use crate::solution::{MethodData, Solution};
use crate::transcribe::TranscribeError;
use crate::transcribe::flat_nlp::{Evaluated, Parameterization};
use crate::transcribe::frame::{Frame, node_major};
use crate::transcribe::vmc_lemmas::LemmaError;

use crate::model::Scalar;

/// The prey of a fleet: its nodal values (polynomial VMC) or a B-spline's
/// control points (BVMC).
#[derive(Debug, Clone)]
pub enum PreyShape {
    /// The prey's value at every node.
    Nodal,
    /// A clamped uniform B-spline on `τ ∈ [0, 1]`.
    Spline(BSplineBasis),
}

/// [`Parameterization`] of one vehicle of a fleet (module docs).
#[derive(Debug, Clone)]
pub struct FleetMap {
    shape: PreyShape,
    na: usize,
    /// Parameters per prey component.
    m: usize,
    /// `B`, `B'`, `B''` at the nodes, row-major `(N + 1) × m`.
    basis: [Vec<f64>; 3],
    /// Every node: all PCPs are variables.
    nodes: Vec<usize>,
    pcp_scale: f64,
    /// The prey's parameters when they are not variables.
    fixed: Option<Vec<f64>>,
}

impl FleetMap {
    /// The map on `frame`'s grid for a prey of `shape`, with PCP variables
    /// of `pcp_scale` length units (the vehicle's distance from its
    /// reference point).
    ///
    /// # Errors
    ///
    /// [`TranscribeError::Unsupported`] naming `degree` when the spline's
    /// basis cannot be evaluated.
    pub fn new(shape: PreyShape, frame: &Frame, pcp_scale: f64) -> Result<Self, TranscribeError> {
        let np = frame.np();
        let (m, basis) = match &shape {
            PreyShape::Nodal => (np, frame.grid.nodal.clone()),
            PreyShape::Spline(unit) => (unit.n_control(), frame.spline_maps(unit)?),
        };
        Ok(Self {
            shape,
            na: frame.na,
            m,
            basis,
            nodes: (0..np).collect(),
            pcp_scale,
            fixed: None,
        })
    }

    /// The same map for the prey itself (`v ≡ 1`, no PCP variables): a
    /// block whose rows are the prey's own (the phantom's speed and thrust).
    pub fn prey_itself(mut self) -> Self {
        self.nodes.clear();
        self
    }

    /// The same map with the prey fixed at `prey` (its parameters,
    /// component-major, as [`Self::fit`] returns them): only the PCPs are
    /// variables.
    pub fn with_fixed_prey(mut self, prey: Vec<f64>) -> Self {
        debug_assert_eq!(prey.len(), self.na * self.m, "prey parameters");
        self.fixed = Some(prey);
        self
    }

    /// Prey parameters (component-major) whose prey is closest, in least
    /// squares at the nodes, to `points` (one per node).
    pub fn fit(&self, points: &[Vec<f64>]) -> Vec<f64> {
        let np = points.len();
        let mut out = vec![0.0; self.na * self.m];
        match &self.shape {
            PreyShape::Nodal => {
                for (k, p) in points.iter().enumerate() {
                    for c in 0..self.na {
                        out[c * np + k] = p[c];
                    }
                }
            }
            PreyShape::Spline(_) => {
                let b = DMatrix::from_row_slice(np, self.m, &self.basis[0]);
                let svd = b.svd(true, true);
                for c in 0..self.na {
                    let rhs = DMatrix::from_iterator(np, 1, points.iter().map(|p| p[c]));
                    if let Ok(x) = svd.solve(&rhs, 1e-12) {
                        out[c * self.m..(c + 1) * self.m].copy_from_slice(x.as_slice());
                    }
                }
            }
        }
        out
    }

    /// The prey parameters that node `k`'s prey depends on, per component
    /// (offsets into the prey's parameters of one component).
    pub fn support(&self, k: usize) -> Vec<usize> {
        (0..self.m)
            .filter(|&j| self.basis[0][k * self.m + j] != 0.0)
            .collect()
    }

    /// `B` row-major, and the number of parameters per component.
    pub fn values(&self) -> (&[f64], usize) {
        (&self.basis[0], self.m)
    }

    /// The PCP variables' length scale.
    pub fn pcp_scale(&self) -> f64 {
        self.pcp_scale
    }
}

impl Parameterization for FleetMap {
    const METHOD: &'static str = "vmc";

    fn free_pcps(&self) -> (&[usize], f64) {
        (&self.nodes, self.pcp_scale)
    }

    fn variables(&self) -> (usize, usize) {
        match self.fixed {
            Some(_) => (0, 0),
            None => (self.na * self.m, 0),
        }
    }

    fn prey_len(&self) -> usize {
        self.m
    }

    fn prey_basis(&self) -> &[Vec<f64>; 3] {
        &self.basis
    }

    fn prep<T: Scalar>(
        &self,
        _frame: &Frame,
        z: &[T],
        _dt: T,
        _r_ref: &[T],
        v: &mut [T],
        prey: &mut [T],
    ) -> Result<(), LemmaError> {
        if self.nodes.is_empty() {
            v.fill(T::from(1.0));
        }
        match &self.fixed {
            Some(fixed) => prey
                .iter_mut()
                .zip(fixed)
                .for_each(|(p, &f)| *p = T::from(f)),
            None => {
                let off = self.nodes.len();
                prey.copy_from_slice(&z[off..off + self.na * self.m]);
            }
        }
        Ok(())
    }

    fn place(&self, prey: &[f64], leading: &mut [f64], _trailing: &mut [f64]) {
        if self.fixed.is_none() {
            leading.copy_from_slice(prey);
        }
    }

    fn affine(&self) -> bool {
        true
    }

    fn boundary_rows(&self) -> bool {
        true
    }

    fn line_prey(&self, frame: &Frame, tf: f64) -> Vec<f64> {
        self.fit(&frame.line(&frame.goal_at(tf)))
    }

    fn fit_prey(&self, _frame: &Frame, positions: &[Vec<f64>], _tf: f64) -> Vec<f64> {
        self.fit(positions)
    }

    fn method_data(&self, frame: &Frame, at: &Evaluated<'_>) -> MethodData {
        let (np, na) = (frame.np(), self.na);
        let prey = node_major(at.prey_nodes, na);
        match &self.shape {
            PreyShape::Nodal => MethodData::Vmc {
                pcps: at.pcps.to_vec(),
                prey,
                reference: at.reference.to_vec(),
                free_pcps: np,
                computed_pcps: 0,
                computed_prey_values: 0,
                component: None,
            },
            PreyShape::Spline(unit) => MethodData::Bvmc {
                pcps: at.pcps.to_vec(),
                prey,
                reference: at.reference.to_vec(),
                degree: unit.degree(),
                knots: unit
                    .knots()
                    .iter()
                    .map(|s| frame.t0 + s * (at.tf - frame.t0))
                    .collect(),
                control_points: node_major(at.prey, na),
                free_pcps: np,
                computed_pcps: 0,
                free_control_values: na * self.m,
                computed_control_values: 0,
                gauge_rows: 0,
                component: None,
            },
        }
    }

    fn warm_start(
        &self,
        _frame: &Frame,
        _solution: &Solution,
    ) -> Result<Option<(Vec<f64>, Vec<f64>, Vec<f64>)>, TranscribeError> {
        Ok(None)
    }

    /// Newton steps: the two-vehicle fleets of `tests/fleet.rs` converge in
    /// 4 SQP iterations with the exact Hessian and stop at the iteration
    /// limit (200) with damped BFGS, whose updates do not capture the
    /// coupling of the PCPs and the shared prey.
    fn preferred_hessian(&self, _frame: &Frame, _tf_fixed: bool) -> HessianMode {
        HessianMode::Exact
    }
}
