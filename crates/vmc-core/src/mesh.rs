//! Meshes of LGL intervals, and the piecewise interpolant of a solution on one.
//!
//! A [`Mesh`] splits the normalized time `s = (t − t_0)/(t_f − t_0) ∈ [0, 1]`
//! into intervals `[s_i, s_{i+1}]`, each with its own LGL rule of degree `N_i`
//! (`N_i + 1` nodes, both ends included). This is the hp idea of Patterson,
//! Hager and Rao (GPOPS-II, 2014): where the trajectory is smooth a higher
//! degree converges spectrally, where it is not (a control switch, the entry
//! onto an obstacle's boundary) shorter intervals confine the non-smoothness.
//! The one-interval mesh of degree `N` is the global LGL rule of Sec. 2.2.
//!
//! Consecutive intervals each have a node at their common boundary, so the
//! boundary time appears twice in a solution's node times: the state is
//! continuous there (a constraint of the transcription), the control may jump.
//! Between the nodes a solution is then the Lagrange polynomial of its own
//! interval ([`Piecewise`]).
//!
//! # Reference
//!
//! M. A. Patterson, W. W. Hager, A. V. Rao, "A ph mesh refinement method for
//! optimal control", Optimal Control Applications and Methods 36 (2015);
//! M. A. Patterson, A. V. Rao, "GPOPS-II", ACM TOMS 41 (2014).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::collocation::{Barycentric, CollocationError, Lgl};

/// Errors of an invalid [`Mesh`].
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum MeshError {
    /// No interval.
    #[error("mesh.degrees: at least one interval is needed")]
    Empty,
    /// `boundaries` does not have one entry more than `degrees`.
    #[error("mesh.boundaries: {intervals} intervals need {} boundaries (got {got})", intervals + 1)]
    BoundaryCount {
        /// The number of intervals (degrees given).
        intervals: usize,
        /// The number of boundaries given.
        got: usize,
    },
    /// The boundaries do not run strictly upward from 0 to 1.
    #[error(
        "mesh.boundaries[{index}]: boundaries must increase strictly from 0 to 1 (got {value})"
    )]
    Boundary {
        /// Which boundary.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An interval's degree is outside the LGL range.
    #[error("mesh.degrees[{index}]: degree {degree} is outside {min}..={max}")]
    Degree {
        /// Which interval.
        index: usize,
        /// The degree given.
        degree: usize,
        /// The smallest degree.
        min: usize,
        /// The largest degree.
        max: usize,
    },
}

/// Intervals of normalized time `[0, 1]` with an LGL degree each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    boundaries: Vec<f64>,
    degrees: Vec<usize>,
}

impl Mesh {
    /// The smallest degree of an interval (two nodes: its ends).
    pub const MIN_DEGREE: usize = Lgl::MIN_N;

    /// A mesh from its boundaries `0 = s_0 < s_1 < … < s_K = 1` and the degree
    /// `N_i` of each of the `K` intervals.
    ///
    /// # Errors
    ///
    /// A [`MeshError`] naming the field.
    pub fn new(boundaries: Vec<f64>, degrees: Vec<usize>) -> Result<Self, MeshError> {
        let mesh = Self {
            boundaries,
            degrees,
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// One interval of `nodes` points (degree `nodes − 1`): the global rule.
    ///
    /// # Errors
    ///
    /// [`MeshError::Degree`] for fewer than two or too many nodes.
    pub fn single(nodes: usize) -> Result<Self, MeshError> {
        Self::new(vec![0.0, 1.0], vec![nodes.saturating_sub(1)])
    }

    /// `intervals` equal intervals of degree `degree` each.
    ///
    /// # Errors
    ///
    /// As [`Mesh::new`].
    pub fn uniform(intervals: usize, degree: usize) -> Result<Self, MeshError> {
        let k = intervals.max(1) as f64;
        let mut b: Vec<f64> = (0..=intervals).map(|i| i as f64 / k).collect();
        if let Some(last) = b.last_mut() {
            *last = 1.0;
        }
        Self::new(b, vec![degree; intervals])
    }

    /// Checks the boundaries and degrees (for a mesh read from JSON).
    ///
    /// # Errors
    ///
    /// A [`MeshError`] naming the field.
    pub fn validate(&self) -> Result<(), MeshError> {
        let k = self.degrees.len();
        if k == 0 {
            return Err(MeshError::Empty);
        }
        if self.boundaries.len() != k + 1 {
            return Err(MeshError::BoundaryCount {
                intervals: k,
                got: self.boundaries.len(),
            });
        }
        for (index, &value) in self.boundaries.iter().enumerate() {
            let ok = match index {
                0 => value == 0.0,
                i if i == k => value == 1.0 && value > self.boundaries[i - 1],
                i => value.is_finite() && value > self.boundaries[i - 1] && value < 1.0,
            };
            if !ok {
                return Err(MeshError::Boundary { index, value });
            }
        }
        for (index, &degree) in self.degrees.iter().enumerate() {
            if !(Self::MIN_DEGREE..=Lgl::MAX_N).contains(&degree) {
                return Err(MeshError::Degree {
                    index,
                    degree,
                    min: Self::MIN_DEGREE,
                    max: Lgl::MAX_N,
                });
            }
        }
        Ok(())
    }

    /// The boundaries `s_0 = 0 < … < s_K = 1`.
    pub fn boundaries(&self) -> &[f64] {
        &self.boundaries
    }

    /// The degree of each interval.
    pub fn degrees(&self) -> &[usize] {
        &self.degrees
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.degrees.len()
    }

    /// Nodes per interval (`N_i + 1`).
    pub fn interval_nodes(&self) -> Vec<usize> {
        self.degrees.iter().map(|n| n + 1).collect()
    }

    /// Total number of nodes, the boundary nodes counted once per interval.
    pub fn nodes(&self) -> usize {
        self.degrees.iter().map(|n| n + 1).sum()
    }

    /// Number of distinct node times (each inner boundary once).
    pub fn distinct_nodes(&self) -> usize {
        self.nodes() + 1 - self.intervals()
    }

    /// The interval containing normalized time `s` (an inner boundary belongs
    /// to the interval it starts; `s` outside `[0, 1]` to the nearest end).
    pub fn locate(&self, s: f64) -> usize {
        let inner = &self.boundaries[1..self.boundaries.len() - 1];
        inner.partition_point(|&b| b <= s)
    }

    /// The mesh with interval `i` split at the normalized times `at` (strictly
    /// inside it, ascending), each piece of degree `degree`.
    ///
    /// # Errors
    ///
    /// As [`Mesh::new`] (a split point outside the interval or out of order).
    pub fn split(&self, i: usize, at: &[f64], degree: usize) -> Result<Self, MeshError> {
        let mut b = self.boundaries[..=i].to_vec();
        b.extend_from_slice(at);
        b.extend_from_slice(&self.boundaries[i + 1..]);
        let mut d = self.degrees[..i].to_vec();
        d.extend(std::iter::repeat_n(degree, at.len() + 1));
        d.extend_from_slice(&self.degrees[i + 1..]);
        Self::new(b, d)
    }

    /// The mesh with interval `i` of degree `degree`.
    ///
    /// # Errors
    ///
    /// [`MeshError::Degree`] outside the LGL range.
    pub fn with_degree(&self, i: usize, degree: usize) -> Result<Self, MeshError> {
        let mut m = self.clone();
        m.degrees[i] = degree;
        m.validate()?;
        Ok(m)
    }
}

/// The interpolant of a solution on a mesh: on each interval the Lagrange
/// polynomial through that interval's nodes (barycentric form).
#[derive(Debug, Clone, PartialEq)]
pub struct Piecewise {
    /// First node of each interval, and the total node count at the end.
    offsets: Vec<usize>,
    /// Each interval's interpolant.
    pieces: Vec<Barycentric>,
}

impl Piecewise {
    /// The interpolant through `times` split into consecutive intervals of
    /// `counts` nodes each (an empty `counts`: one interval through all of them).
    ///
    /// # Errors
    ///
    /// [`CollocationError::LengthMismatch`] (`what = "intervals"`) when the
    /// counts do not add up to the times; as [`Barycentric::new`] for an
    /// interval's times (repeated or non-finite).
    pub fn new(times: &[f64], counts: &[usize]) -> Result<Self, CollocationError> {
        if counts.is_empty() {
            return Ok(Self {
                offsets: vec![0, times.len()],
                pieces: vec![Barycentric::new(times)?],
            });
        }
        let total: usize = counts.iter().sum();
        if total != times.len() || counts.contains(&0) {
            return Err(CollocationError::LengthMismatch {
                what: "intervals",
                expected: times.len(),
                actual: total,
            });
        }
        let mut offsets = vec![0];
        let mut pieces = Vec::with_capacity(counts.len());
        for &c in counts {
            let a = *offsets.last().unwrap_or(&0);
            pieces.push(Barycentric::new(&times[a..a + c])?);
            offsets.push(a + c);
        }
        Ok(Self { offsets, pieces })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        *self.offsets.last().unwrap_or(&0)
    }

    /// Whether there are no nodes (never, for a built interpolant).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.pieces.len()
    }

    /// The nodes of interval `i`, as a range of node indices.
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.offsets[i + 1]
    }

    /// The interval that owns time `t`: the last one starting at or before it
    /// (an inner boundary belongs to the interval it starts).
    pub fn locate(&self, t: f64) -> usize {
        let starts = self.pieces[1..]
            .iter()
            .map(|p| p.nodes().first().copied().unwrap_or(f64::NAN));
        let mut i = 0;
        for (j, s) in starts.enumerate() {
            if t >= s {
                i = j + 1;
            }
        }
        i
    }

    /// The interpolant of interval `i`.
    pub fn piece(&self, i: usize) -> &Barycentric {
        &self.pieces[i]
    }

    /// The value at `t` of the interpolant through `values` (one per node).
    ///
    /// # Errors
    ///
    /// As [`Barycentric::eval`].
    pub fn eval(&self, values: &[f64], t: f64) -> Result<f64, CollocationError> {
        self.check_len(values.len())?;
        let i = self.locate(t);
        self.pieces[i].eval(&values[self.range(i)], t)
    }

    /// Value, first and second derivative at `t` (of the interval owning it).
    ///
    /// # Errors
    ///
    /// As [`Barycentric::eval_with_derivatives`].
    pub fn eval_with_derivatives(
        &self,
        values: &[f64],
        t: f64,
    ) -> Result<(f64, f64, f64), CollocationError> {
        self.check_len(values.len())?;
        let i = self.locate(t);
        self.pieces[i].eval_with_derivatives(&values[self.range(i)], t)
    }

    /// Every column at `t`, into `out` (one entry per column).
    ///
    /// # Errors
    ///
    /// As [`Barycentric::eval_columns`].
    pub fn eval_columns(
        &self,
        columns: &[&[f64]],
        t: f64,
        out: &mut [f64],
    ) -> Result<(), CollocationError> {
        for c in columns {
            self.check_len(c.len())?;
        }
        let i = self.locate(t);
        let r = self.range(i);
        let local: Vec<&[f64]> = columns.iter().map(|c| &c[r.clone()]).collect();
        self.pieces[i].eval_columns(&local, t, out)
    }

    /// The cardinal functions of every node at `t` (zero outside the interval
    /// owning `t`), into `out` (one entry per node).
    ///
    /// # Errors
    ///
    /// As [`Barycentric::basis_into`].
    pub fn basis_into(&self, t: f64, out: &mut [f64]) -> Result<(), CollocationError> {
        self.check_len(out.len())?;
        let i = self.locate(t);
        let r = self.range(i);
        out.fill(0.0);
        self.pieces[i].basis_into(t, &mut out[r])
    }

    fn check_len(&self, len: usize) -> Result<(), CollocationError> {
        if len != self.len() {
            return Err(CollocationError::LengthMismatch {
                what: "values",
                expected: self.len(),
                actual: len,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_meshes_name_the_field() {
        assert_eq!(Mesh::new(vec![0.0, 1.0], vec![]), Err(MeshError::Empty));
        assert!(matches!(
            Mesh::new(vec![0.0, 1.0], vec![4, 4]),
            Err(MeshError::BoundaryCount {
                intervals: 2,
                got: 2
            })
        ));
        assert!(matches!(
            Mesh::new(vec![0.0, 0.7, 0.5, 1.0], vec![4, 4, 4]),
            Err(MeshError::Boundary { index: 2, .. })
        ));
        assert!(matches!(
            Mesh::new(vec![0.1, 1.0], vec![4]),
            Err(MeshError::Boundary { index: 0, .. })
        ));
        assert!(matches!(
            Mesh::new(vec![0.0, f64::NAN, 1.0], vec![4, 4]),
            Err(MeshError::Boundary { index: 1, .. })
        ));
        assert!(matches!(
            Mesh::single(1),
            Err(MeshError::Degree {
                index: 0,
                degree: 0,
                ..
            })
        ));
        let e = Mesh::new(vec![0.0, 0.5, 1.0], vec![4, 0]).unwrap_err();
        assert!(e.to_string().starts_with("mesh.degrees[1]"), "{e}");
    }

    #[test]
    fn split_and_raise_keep_the_other_intervals() {
        let m = Mesh::uniform(2, 4).unwrap();
        assert_eq!((m.nodes(), m.distinct_nodes()), (10, 9));
        let s = m.split(1, &[0.6, 0.8], 3).unwrap();
        assert_eq!(s.boundaries(), &[0.0, 0.5, 0.6, 0.8, 1.0]);
        assert_eq!(s.degrees(), &[4, 3, 3, 3]);
        assert_eq!(s.locate(0.6), 2);
        assert_eq!(s.locate(0.59), 1);
        assert_eq!((s.locate(-1.0), s.locate(1.0)), (0, 3));
        assert!(m.split(0, &[0.7], 3).is_err());
        assert_eq!(m.with_degree(0, 9).unwrap().degrees(), &[9, 4]);
    }

    #[test]
    fn piecewise_reproduces_piecewise_polynomials() {
        // A cubic on [0, 1] and a different cubic on [1, 3], continuous at 1:
        // each interval's interpolant (4 nodes) is exact, a global one is not.
        let left = |t: f64| t * t * t - t;
        let right = |t: f64| 2.0 * (t - 1.0).powi(3) + (t - 1.0).powi(2);
        let lgl = Lgl::new(3).unwrap();
        let mut times = lgl.times(0.0, 1.0).unwrap();
        times.extend(lgl.times(1.0, 3.0).unwrap());
        let values: Vec<f64> = times
            .iter()
            .enumerate()
            .map(|(k, &t)| if k < 4 { left(t) } else { right(t) })
            .collect();
        let p = Piecewise::new(&times, &[4, 4]).unwrap();
        for t in [0.0, 0.13, 0.5, 0.99, 1.0, 1.7, 2.6, 3.0] {
            let exact = if t < 1.0 { left(t) } else { right(t) };
            let d = if t < 1.0 {
                3.0 * t * t - 1.0
            } else {
                6.0 * (t - 1.0).powi(2) + 2.0 * (t - 1.0)
            };
            let (v, dv, _) = p.eval_with_derivatives(&values, t).unwrap();
            assert!((v - exact).abs() < 1e-13, "{t}: {v} vs {exact}");
            assert!((dv - d).abs() < 1e-12, "{t}: {dv} vs {d}");
            let mut basis = vec![0.0; 8];
            p.basis_into(t, &mut basis).unwrap();
            let b: f64 = basis.iter().zip(&values).map(|(b, v)| b * v).sum();
            assert!((b - exact).abs() < 1e-13);
        }
        assert!(Piecewise::new(&times, &[4, 3]).is_err());
        // one interval is the global interpolant
        let one = Piecewise::new(&times[..4], &[]).unwrap();
        let g = Barycentric::new(&times[..4]).unwrap();
        assert_eq!(
            one.eval(&values[..4], 0.3).unwrap(),
            g.eval(&values[..4], 0.3).unwrap()
        );
    }
}
