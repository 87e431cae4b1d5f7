//! Poses and small plane-geometry helpers shared by the stages.

use serde::{Deserialize, Serialize};

/// A planar pose: position (cm) and heading `theta` (rad, from the `x` axis).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// `x` (cm).
    pub x: f64,
    /// `y` (cm).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
}

impl Pose {
    /// A pose.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// The position.
    pub fn position(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// Distance between the positions of two poses.
    pub fn distance(&self, other: &Pose) -> f64 {
        distance(self.position(), other.position())
    }
}

/// `angle` wrapped into `(−π, π]`.
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let a = angle.rem_euclid(TAU);
    if a > PI { a - TAU } else { a }
}

/// Euclidean distance.
pub fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Smallest distance between the point `p` and the segment `a`–`b`.
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let s = if l2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    distance(p, [a[0] + s * ab[0], a[1] + s * ab[1]])
}

/// A plane projective map `p ↦ H p` (homogeneous coordinates), e.g. from
/// image pixels to arena centimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Homography {
    /// Row-major 3 × 3 matrix, scaled so that `h[2][2] = 1` where possible.
    pub h: [[f64; 3]; 3],
}

/// Why a homography could not be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HomographyError {
    /// Fewer than four correspondences, or unequal lengths.
    #[error("a homography needs at least 4 point pairs (got {from} and {to})")]
    TooFewPoints {
        /// Source points.
        from: usize,
        /// Target points.
        to: usize,
    },
    /// The points are degenerate (three collinear, repeated) or not finite.
    #[error("the calibration points are degenerate (collinear, repeated or not finite)")]
    Degenerate,
}

impl Homography {
    /// The identity map.
    pub const IDENTITY: Homography = Homography {
        h: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// The least-squares homography taking `from[i]` to `to[i]` (four or
    /// more pairs): the normalized direct linear transform (Hartley and
    /// Zisserman, Algorithm 4.2), the null vector of the 2n × 9 system from an
    /// SVD.
    ///
    /// # Errors
    ///
    /// [`HomographyError::TooFewPoints`], [`HomographyError::Degenerate`].
    pub fn fit(from: &[[f64; 2]], to: &[[f64; 2]]) -> Result<Self, HomographyError> {
        use nalgebra::{DMatrix, Matrix3};
        if from.len() < 4 || from.len() != to.len() {
            return Err(HomographyError::TooFewPoints {
                from: from.len(),
                to: to.len(),
            });
        }
        if from.iter().chain(to).flatten().any(|v| !v.is_finite()) {
            return Err(HomographyError::Degenerate);
        }
        // Similarity normalization: centroid to the origin, mean distance √2.
        let normalize = |p: &[[f64; 2]]| -> Option<Matrix3<f64>> {
            let n = p.len() as f64;
            let c = [
                p.iter().map(|q| q[0]).sum::<f64>() / n,
                p.iter().map(|q| q[1]).sum::<f64>() / n,
            ];
            let d = p.iter().map(|q| distance(*q, c)).sum::<f64>() / n;
            (d > 0.0).then(|| {
                let s = std::f64::consts::SQRT_2 / d;
                Matrix3::new(s, 0.0, -s * c[0], 0.0, s, -s * c[1], 0.0, 0.0, 1.0)
            })
        };
        let (ta, tb) = match (normalize(from), normalize(to)) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(HomographyError::Degenerate),
        };
        let apply = |t: &Matrix3<f64>, p: [f64; 2]| {
            [t[(0, 0)] * p[0] + t[(0, 2)], t[(1, 1)] * p[1] + t[(1, 2)]]
        };
        let n = from.len();
        // Pad to a square system so the SVD returns the full right basis.
        let rows = (2 * n).max(9);
        let mut a = DMatrix::<f64>::zeros(rows, 9);
        for (i, (p, q)) in from.iter().zip(to).enumerate() {
            let ([x, y], [u, v]) = (apply(&ta, *p), apply(&tb, *q));
            let r = 2 * i;
            a.row_mut(r)
                .copy_from_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
            a.row_mut(r + 1)
                .copy_from_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
        }
        let svd = a.svd(false, true);
        let vt = svd.v_t.ok_or(HomographyError::Degenerate)?;
        let (k, smin) = svd
            .singular_values
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, s)| (k, *s))
            .ok_or(HomographyError::Degenerate)?;
        // A second (near-)zero singular value: the solution is not unique.
        let mut sorted: Vec<f64> = svd.singular_values.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        if sorted[1] <= 1e-9 * sorted[8].max(1e-300) {
            return Err(HomographyError::Degenerate);
        }
        let _ = smin;
        let hv = vt.row(k);
        let hn = Matrix3::new(
            hv[0], hv[1], hv[2], hv[3], hv[4], hv[5], hv[6], hv[7], hv[8],
        );
        let tb_inv = tb.try_inverse().ok_or(HomographyError::Degenerate)?;
        let m = tb_inv * hn * ta;
        Self::from_matrix(m).ok_or(HomographyError::Degenerate)
    }

    fn from_matrix(m: nalgebra::Matrix3<f64>) -> Option<Self> {
        let s = if m[(2, 2)].abs() > 1e-12 {
            m[(2, 2)]
        } else {
            m.norm()
        };
        if !(s.is_finite() && s != 0.0) || m.determinant().abs() < 1e-300 {
            return None;
        }
        let m = m / s;
        let mut h = [[0.0; 3]; 3];
        for (i, row) in h.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        Some(Self { h })
    }

    fn matrix(&self) -> nalgebra::Matrix3<f64> {
        let h = &self.h;
        nalgebra::Matrix3::new(
            h[0][0], h[0][1], h[0][2], h[1][0], h[1][1], h[1][2], h[2][0], h[2][1], h[2][2],
        )
    }

    /// The image of `p`.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let h = &self.h;
        let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
        [
            (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
            (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
        ]
    }

    /// The inverse map (`None` if singular).
    pub fn inverse(&self) -> Option<Self> {
        self.matrix().try_inverse().and_then(Self::from_matrix)
    }

    /// The Jacobian determinant at `p` (the local area scale).
    pub fn area_scale(&self, p: [f64; 2]) -> f64 {
        let e = 1e-3;
        let a = self.apply([p[0] - e, p[1]]);
        let b = self.apply([p[0] + e, p[1]]);
        let c = self.apply([p[0], p[1] - e]);
        let d = self.apply([p[0], p[1] + e]);
        let j = [
            [(b[0] - a[0]) / (2.0 * e), (d[0] - c[0]) / (2.0 * e)],
            [(b[1] - a[1]) / (2.0 * e), (d[1] - c[1]) / (2.0 * e)],
        ];
        (j[0][0] * j[1][1] - j[0][1] * j[1][0]).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn homography_recovers_a_known_map() {
        let truth = Homography {
            h: [
                [1.9, 0.12, 35.0],
                [-0.05, -2.1, 420.0],
                [0.0002, -0.0004, 1.0],
            ],
        };
        let from: Vec<[f64; 2]> = [
            [0.0, 0.0],
            [280.0, 0.0],
            [280.0, 210.0],
            [0.0, 210.0],
            [140.0, 100.0],
            [60.0, 150.0],
        ]
        .to_vec();
        let to: Vec<[f64; 2]> = from.iter().map(|&p| truth.apply(p)).collect();
        for n in [4, 6] {
            let h = Homography::fit(&from[..n], &to[..n]).unwrap();
            for (i, row) in h.h.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    let w = truth.h[i][j];
                    assert!(
                        (v - w).abs() < 1e-9 * (1.0 + w.abs()),
                        "{n} points: h[{i}][{j}] {v} vs {w}"
                    );
                }
            }
            let inv = h.inverse().unwrap();
            let q = inv.apply(h.apply([123.0, 45.0]));
            assert!(distance(q, [123.0, 45.0]) < 1e-9);
        }
        // independent reference: imageproc's projective transform from the same
        // four control points (f32)
        let pts = |p: &[[f64; 2]]| -> [(f32, f32); 4] {
            std::array::from_fn(|i| (p[i][0] as f32, p[i][1] as f32))
        };
        let theirs = imageproc::geometric_transformations::Projection::from_control_points(
            pts(&from),
            pts(&to),
        )
        .unwrap();
        let ours = Homography::fit(&from[..4], &to[..4]).unwrap();
        let p = (100.0f32, 50.0f32);
        let q = theirs * p;
        let r = ours.apply([100.0, 50.0]);
        assert!((f64::from(q.0) - r[0]).abs() < 1e-2 && (f64::from(q.1) - r[1]).abs() < 1e-2);
    }

    #[test]
    fn degenerate_points_are_rejected() {
        let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
        assert_eq!(
            Homography::fit(&line, &line),
            Err(HomographyError::Degenerate)
        );
        assert!(matches!(
            Homography::fit(&line[..3], &line[..3]),
            Err(HomographyError::TooFewPoints { .. })
        ));
        let nan = [[0.0, 0.0], [1.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]];
        assert_eq!(
            Homography::fit(&nan, &nan),
            Err(HomographyError::Degenerate)
        );
    }

    #[test]
    fn wraps_angles_into_the_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn point_to_segment() {
        assert_eq!(
            point_segment_distance([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]),
            1.0
        );
        assert_eq!(
            point_segment_distance([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]),
            5.0
        );
        assert_eq!(
            point_segment_distance([5.0, 0.0], [0.0, 0.0], [2.0, 0.0]),
            3.0
        );
    }
}
