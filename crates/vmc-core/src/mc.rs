//! The motion-camouflage rule and its time derivatives (dissertation Eqs. 2.1,
//! 3.1–3.4).
//!
//! VMC places the aggressor on the line from a reference point r_ref to a
//! virtual prey r_p, at a fraction given by the path control parameter (PCP)
//! v (Eq. 2.1):
//!
//! ```text
//! r_a = r_ref + v (r_p − r_ref).
//! ```
//!
//! Differentiating twice in time (Eqs. 3.1–3.2):
//!
//! ```text
//! r_a'  = r_ref'  + v' (r_p − r_ref) + v (r_p' − r_ref'),
//! r_a'' = r_ref'' + v'' (r_p − r_ref) + 2 v' (r_p' − r_ref') + v (r_p'' − r_ref''),
//! ```
//!
//! which for a fixed reference point reduce to Eqs. 3.3–3.4,
//! r_a' = v' (r_p − r_ref) + v r_p' and r_a'' = v'' (r_p − r_ref) + 2 v' r_p' + v r_p''.
//! Through differential inclusion (Sec. 2.3) these give the vehicle's states
//! and controls, so the functions here are generic over the scalar type: with
//! dual numbers the derivatives with respect to the PCPs, prey parameters and
//! reference point come out exactly.
//!
//! The inverse, v from r_a, r_p and r_ref, is what the boundary-condition
//! lemmas of Secs. 3.2 and 5.3 need. It is taken from one component i,
//! v = (r_a,i − r_ref,i) / (r_p,i − r_ref,i) ([`pcp`], and [`pcp_motion`]
//! for v' and v''), which requires r_p,i ≠ r_ref,i (Remark 3.3); a
//! [`ComponentPolicy`] names how i is chosen, by default the component where
//! the prey is farthest from the reference point. A point off the ray, such
//! as an initial guess, has no exact PCP; [`pcp_projection`] is the
//! least-squares inverse over all components.
//!
//! Positions are `[T; NA]` with NA = n_a, the dimension of the "position"
//! state (1, 2 or 3 in the dissertation).
//!
//! ```
//! use vmc_core::mc::{aggressor_fixed_reference, pcp, ComponentPolicy, Motion, Pcp};
//!
//! let r_ref = [0.0, 0.0];
//! let prey = Motion { r: [2.0, 4.0], r_dot: [1.0, 0.0], r_ddot: [0.0, 0.0] };
//! let v = Pcp { v: 0.5, v_dot: 0.1, v_ddot: 0.0 };
//! let a = aggressor_fixed_reference(&r_ref, &v, &prey);
//! assert_eq!(a.r, [1.0, 2.0]);
//! assert_eq!(a.r_dot, [0.1 * 2.0 + 0.5 * 1.0, 0.1 * 4.0]);
//! // Back from the aggressor's position to the PCP, on the best component.
//! assert_eq!(pcp(&r_ref, &a.r, &prey.r, ComponentPolicy::LargestSeparation)?, (1, 0.5));
//! # Ok::<(), vmc_core::mc::McError>(())
//! ```

use num_dual::DualNum;
use std::array::from_fn;

/// Errors from inverting the motion-camouflage rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum McError {
    /// The component index is not below n_a.
    #[error("component {index} does not exist in a {na}-dimensional position")]
    ComponentOutOfRange {
        /// The requested component.
        index: usize,
        /// The dimension n_a.
        na: usize,
    },
    /// The prey and the reference point coincide (to round-off) in the chosen
    /// component, so it cannot determine the PCP (Remark 3.3).
    #[error(
        "component {index} of the prey ({r_p}) and the reference point ({r_ref}) coincide, \
         so it cannot determine the PCP (Remark 3.3)"
    )]
    Degenerate {
        /// The component.
        index: usize,
        /// The prey's coordinate.
        r_p: f64,
        /// The reference point's coordinate.
        r_ref: f64,
    },
}

/// A point's position and first two time derivatives in n_a dimensions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<T, const NA: usize> {
    /// Position r.
    pub r: [T; NA],
    /// Velocity dr/dt.
    pub r_dot: [T; NA],
    /// Acceleration d²r/dt².
    pub r_ddot: [T; NA],
}

impl<T: DualNum<Primitive = f64> + Copy, const NA: usize> Motion<T, NA> {
    /// A point at rest at `r` (a fixed reference point).
    pub fn fixed(r: [T; NA]) -> Self {
        let zero = [T::from(0.0); NA];
        Self {
            r,
            r_dot: zero,
            r_ddot: zero,
        }
    }
}

/// The path control parameter v and its first two time derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pcp<T> {
    /// v.
    pub v: T,
    /// dv/dt.
    pub v_dot: T,
    /// d²v/dt².
    pub v_ddot: T,
}

/// The aggressor's position r_a = r_ref + v (r_p − r_ref) (Eq. 2.1).
pub fn aggressor_position<T, const NA: usize>(r_ref: &[T; NA], v: T, r_p: &[T; NA]) -> [T; NA]
where
    T: DualNum<Primitive = f64> + Copy,
{
    from_fn(|k| r_ref[k] + v * (r_p[k] - r_ref[k]))
}

/// The aggressor's position, velocity and acceleration for a moving
/// reference point (Eqs. 2.1, 3.1, 3.2).
pub fn aggressor<T, const NA: usize>(
    reference: &Motion<T, NA>,
    pcp: &Pcp<T>,
    prey: &Motion<T, NA>,
) -> Motion<T, NA>
where
    T: DualNum<Primitive = f64> + Copy,
{
    let Pcp { v, v_dot, v_ddot } = *pcp;
    let (p, q) = (prey, reference);
    let d: [T; NA] = from_fn(|k| p.r[k] - q.r[k]);
    let d_dot: [T; NA] = from_fn(|k| p.r_dot[k] - q.r_dot[k]);
    Motion {
        r: from_fn(|k| q.r[k] + v * d[k]),
        r_dot: from_fn(|k| q.r_dot[k] + v_dot * d[k] + v * d_dot[k]),
        r_ddot: from_fn(|k| {
            q.r_ddot[k]
                + v_ddot * d[k]
                + (v_dot + v_dot) * d_dot[k]
                + v * (p.r_ddot[k] - q.r_ddot[k])
        }),
    }
}

/// The aggressor's position, velocity and acceleration for a fixed reference
/// point (Eqs. 2.1, 3.3, 3.4): the same as [`aggressor`] with
/// [`Motion::fixed`], in fewer operations.
pub fn aggressor_fixed_reference<T, const NA: usize>(
    r_ref: &[T; NA],
    pcp: &Pcp<T>,
    prey: &Motion<T, NA>,
) -> Motion<T, NA>
where
    T: DualNum<Primitive = f64> + Copy,
{
    let Pcp { v, v_dot, v_ddot } = *pcp;
    let p = prey;
    let d: [T; NA] = from_fn(|k| p.r[k] - r_ref[k]);
    Motion {
        r: from_fn(|k| r_ref[k] + v * d[k]),
        r_dot: from_fn(|k| v_dot * d[k] + v * p.r_dot[k]),
        r_ddot: from_fn(|k| v_ddot * d[k] + (v_dot + v_dot) * p.r_dot[k] + v * p.r_ddot[k]),
    }
}

/// One component of [`aggressor_fixed_reference`] on a normalized time `τ`
/// with `d/dt = sigma d/dτ` (`sigma = 2 / (t_f − t_0)` on LGL's `[−1, 1]`,
/// `1 / (t_f − t_0)` on `[0, 1]`): `(r, ṙ, r̈)` from the PCP's `v = [v, v_τ,
/// v_ττ]`, the prey's `p = [p, p_τ, p_ττ]` and the reference coordinate. The
/// kernel of every VMC transcription, component by component, so that `n_a`
/// is a run-time size.
#[inline]
pub fn component_scaled<T>(r_ref: T, sigma: T, v: [T; 3], p: [T; 3]) -> [T; 3]
where
    T: DualNum<Primitive = f64> + Copy,
{
    let d = p[0] - r_ref;
    [
        r_ref + v[0] * d,
        sigma * (v[1] * d + v[0] * p[1]),
        sigma * sigma * (v[2] * d + (v[1] + v[1]) * p[1] + v[0] * p[2]),
    ]
}

/// The derivatives of [`component_scaled`]'s inputs along `nz` directions
/// (the NLP's variables): one slice of length `nz` per input.
#[derive(Debug, Clone, Copy)]
pub struct ComponentTangents<'a> {
    /// ∂r_ref/∂z.
    pub r_ref: &'a [f64],
    /// ∂sigma/∂z.
    pub sigma: &'a [f64],
    /// ∂v/∂z, ∂v_τ/∂z, ∂v_ττ/∂z.
    pub v: [&'a [f64]; 3],
    /// ∂p/∂z, ∂p_τ/∂z, ∂p_ττ/∂z.
    pub p: [&'a [f64]; 3],
}

/// The Jacobian of [`component_scaled`] at `(r_ref, sigma, v, p)` along the
/// directions of `dz`, by the product rule (Eqs. 2.1, 3.3, 3.4 differentiated
/// once more): writes `∂r/∂z`, `∂ṙ/∂z`, `∂r̈/∂z` into `out` (each of length
/// `nz`).
///
/// # Panics
///
/// If a slice of `dz` or `out` is shorter than `out[0]`.
#[track_caller]
pub fn component_scaled_jacobian(
    r_ref: f64,
    sigma: f64,
    v: [f64; 3],
    p: [f64; 3],
    dz: &ComponentTangents<'_>,
    out: [&mut [f64]; 3],
) {
    let [q0, q1, q2] = out;
    let nz = q0.len();
    assert!(
        q1.len() == nz
            && q2.len() == nz
            && dz.r_ref.len() >= nz
            && dz.sigma.len() >= nz
            && dz.v.iter().chain(&dz.p).all(|t| t.len() >= nz),
        "component_scaled_jacobian: slices shorter than {nz}"
    );
    let d = p[0] - r_ref;
    let a = v[1] * d + v[0] * p[1];
    let b = v[2] * d + 2.0 * v[1] * p[1] + v[0] * p[2];
    let (vz, v1z, v2z) = (dz.v[0], dz.v[1], dz.v[2]);
    let (pz, p1z, p2z) = (dz.p[0], dz.p[1], dz.p[2]);
    for m in 0..nz {
        let ddz = pz[m] - dz.r_ref[m];
        q0[m] = dz.r_ref[m] + d * vz[m] + v[0] * ddz;
        q1[m] = dz.sigma[m] * a + sigma * (d * v1z[m] + v[1] * ddz + p[1] * vz[m] + v[0] * p1z[m]);
        q2[m] = 2.0 * sigma * dz.sigma[m] * b
            + sigma
                * sigma
                * (d * v2z[m]
                    + v[2] * ddz
                    + 2.0 * p[1] * v1z[m]
                    + 2.0 * v[1] * p1z[m]
                    + p[2] * vz[m]
                    + v[0] * p2z[m]);
    }
}

/// The inputs of [`component_scaled`] in the order of
/// [`component_scaled_gradient`] and [`component_scaled_curvature`]:
/// `v, v_τ, v_ττ, p, p_τ, p_ττ, r_ref, sigma`.
pub const COMPONENT_INPUTS: usize = 8;

/// The gradient of `g · component_scaled(r_ref, sigma, v, p)` in its inputs
/// ([`COMPONENT_INPUTS`] order), for weights `g` on `(r, ṙ, r̈)`: the
/// transpose of the rule's Jacobian applied to `g`.
pub fn component_scaled_gradient(
    r_ref: f64,
    sigma: f64,
    v: [f64; 3],
    p: [f64; 3],
    g: [f64; 3],
) -> [f64; COMPONENT_INPUTS] {
    let d = p[0] - r_ref;
    let (s, s2) = (sigma, sigma * sigma);
    let a = v[1] * d + v[0] * p[1];
    let b = v[2] * d + 2.0 * v[1] * p[1] + v[0] * p[2];
    let fp = g[0] * v[0] + g[1] * s * v[1] + g[2] * s2 * v[2];
    [
        g[0] * d + g[1] * s * p[1] + g[2] * s2 * p[2],
        g[1] * s * d + 2.0 * g[2] * s2 * p[1],
        g[2] * s2 * d,
        fp,
        g[1] * s * v[0] + 2.0 * g[2] * s2 * v[1],
        g[2] * s2 * v[0],
        g[0] - fp,
        g[1] * a + 2.0 * g[2] * s * b,
    ]
}

/// The nonzero second derivatives of `g · component_scaled(r_ref, sigma, v,
/// p)` in its inputs ([`COMPONENT_INPUTS`] order): `(a, b, value)` with
/// `a < b`, and last the diagonal entry `(7, 7)` of `sigma` (the rule is
/// linear in each other input).
pub fn component_scaled_curvature(
    r_ref: f64,
    sigma: f64,
    v: [f64; 3],
    p: [f64; 3],
    g: [f64; 3],
) -> [(usize, usize, f64); 17] {
    let d = p[0] - r_ref;
    let (s, s2) = (sigma, sigma * sigma);
    let (g0, g1, g2) = (g[0], g[1], g[2]);
    let b = v[2] * d + 2.0 * v[1] * p[1] + v[0] * p[2];
    let (v0, v1, v2, p0, p1, p2, r, t) = (0, 1, 2, 3, 4, 5, 6, 7);
    let ps = g1 * v[1] + 2.0 * g2 * s * v[2];
    [
        (v0, p0, g0),
        (v0, r, -g0),
        (v0, p1, g1 * s),
        (v0, p2, g2 * s2),
        (v0, t, g1 * p[1] + 2.0 * g2 * s * p[2]),
        (v1, p0, g1 * s),
        (v1, r, -g1 * s),
        (v1, p1, 2.0 * g2 * s2),
        (v1, t, g1 * d + 4.0 * g2 * s * p[1]),
        (v2, p0, g2 * s2),
        (v2, r, -g2 * s2),
        (v2, t, 2.0 * g2 * s * d),
        (p0, t, ps),
        (r, t, -ps),
        (p1, t, g1 * v[0] + 4.0 * g2 * s * v[1]),
        (p2, t, 2.0 * g2 * s * v[0]),
        (t, t, 2.0 * g2 * b),
    ]
}

/// r_p,i − r_ref,i, or the reason it cannot serve as a divisor.
fn separation<T, const NA: usize>(
    r_ref: &[T; NA],
    r_p: &[T; NA],
    index: usize,
) -> Result<T, McError>
where
    T: DualNum<Primitive = f64> + Copy,
{
    if index >= NA {
        return Err(McError::ComponentOutOfRange { index, na: NA });
    }
    let (p, q) = (r_p[index].re(), r_ref[index].re());
    // Relative test: a separation at round-off level of the coordinates
    // themselves carries no information about v.
    if (p - q).abs() > 16.0 * f64::EPSILON * p.abs().max(q.abs()) {
        Ok(r_p[index] - r_ref[index])
    } else {
        Err(McError::Degenerate {
            index,
            r_p: p,
            r_ref: q,
        })
    }
}

/// How the inverse of Eq. 2.1 chooses the component i it divides by.
///
/// v = (r_a,i − r_ref,i) / (r_p,i − r_ref,i) needs r_p,i ≠ r_ref,i
/// (Remark 3.3), and its round-off grows as the prey nears the reference
/// point's coordinate, so the component is chosen by its separation
/// d_i = r_p,i − r_ref,i at the points where the rule is inverted (one point
/// for [`pcp`], the ends with a prescribed velocity for the lemmas of
/// Secs. 3.2 and 5.3).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum ComponentPolicy {
    /// The component whose smallest |d_i| over the points is largest (at one
    /// point: the component where the prey is farthest from the reference
    /// point), the best-conditioned choice. Ties go to the lowest index, so
    /// the choice is predictable; with no points it is component 0.
    #[default]
    LargestSeparation,
    /// This component, whatever its conditioning.
    Fixed(usize),
}

impl ComponentPolicy {
    /// The component for inverting the rule at the points whose separations
    /// d = r_p − r_ref are `separations` (each of length `na`), with the
    /// point (an index into `separations`) where its separation is smallest,
    /// the first on ties; `None` without points. Whether that separation is
    /// large enough to divide by is the caller's test ([`pcp`] takes it
    /// relative to the coordinates, the lemmas relative to the problem's
    /// scale).
    ///
    /// # Errors
    ///
    /// [`McError::ComponentOutOfRange`] for `Fixed(i)` with `i >= na`, or
    /// `na == 0`.
    ///
    /// # Panics
    ///
    /// If a separation has fewer than `na` entries (a programmer error).
    #[track_caller]
    pub fn choose(
        self,
        na: usize,
        separations: &[&[f64]],
    ) -> Result<(usize, Option<usize>), McError> {
        let smallest = |i: usize| {
            separations
                .iter()
                .enumerate()
                .fold((f64::INFINITY, None), |best, (e, d)| {
                    if d[i].abs() < best.0 {
                        (d[i].abs(), Some(e))
                    } else {
                        best
                    }
                })
        };
        let index = match self {
            Self::LargestSeparation => (0..na)
                .reduce(|b, i| if smallest(i).0 > smallest(b).0 { i } else { b })
                .ok_or(McError::ComponentOutOfRange { index: 0, na })?,
            Self::Fixed(i) if i < na => i,
            Self::Fixed(index) => return Err(McError::ComponentOutOfRange { index, na }),
        };
        // A NaN or infinite separation is never below the fold's start; the
        // first point is then the one to name (the caller's test rejects it).
        let worst = smallest(index).1.or((!separations.is_empty()).then_some(0));
        Ok((index, worst))
    }
}

/// The PCP v = (r_a,i − r_ref,i) / (r_p,i − r_ref,i) (the inverse of
/// Eq. 2.1) from the component `policy` chooses, with that component's index.
///
/// # Errors
///
/// [`McError::ComponentOutOfRange`] (see [`ComponentPolicy::choose`]);
/// [`McError::Degenerate`] if r_p,i = r_ref,i to round-off (Remark 3.3).
pub fn pcp<T, const NA: usize>(
    r_ref: &[T; NA],
    r_a: &[T; NA],
    r_p: &[T; NA],
    policy: ComponentPolicy,
) -> Result<(usize, T), McError>
where
    T: DualNum<Primitive = f64> + Copy,
{
    let index = choose(r_ref, r_p, policy)?;
    let d = separation(r_ref, r_p, index)?;
    Ok((index, (r_a[index] - r_ref[index]) / d))
}

/// The component `policy` chooses at one point.
fn choose<T, const NA: usize>(
    r_ref: &[T; NA],
    r_p: &[T; NA],
    policy: ComponentPolicy,
) -> Result<usize, McError>
where
    T: DualNum<Primitive = f64> + Copy,
{
    let d: [f64; NA] = from_fn(|k| r_p[k].re() - r_ref[k].re());
    Ok(policy.choose(NA, &[&d])?.0)
}

/// The PCP whose point on the ray from `r_ref` through `r_p` is closest to
/// `r_a`: `v = (r_a − r_ref)·(r_p − r_ref) / |r_p − r_ref|²`, the
/// least-squares inverse of Eq. 2.1 over all components (a path that is not
/// on the ray, such as an initial guess, has no exact PCP). `None` when the
/// prey is on the reference point. Slices of length n_a.
pub fn pcp_projection(r_ref: &[f64], r_a: &[f64], r_p: &[f64]) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for ((&q, &a), &p) in r_ref.iter().zip(r_a).zip(r_p) {
        num += (a - q) * (p - q);
        den += (p - q) * (p - q);
    }
    (den > 0.0).then(|| num / den)
}

/// The PCP and its first two derivatives from the component `policy`
/// chooses at the positions: Eqs. 2.1, 3.1 and 3.2 solved in turn for v, v'
/// and v'', with that component's index.
///
/// # Errors
///
/// As for [`pcp`].
pub fn pcp_motion<T, const NA: usize>(
    reference: &Motion<T, NA>,
    aggressor: &Motion<T, NA>,
    prey: &Motion<T, NA>,
    policy: ComponentPolicy,
) -> Result<(usize, Pcp<T>), McError>
where
    T: DualNum<Primitive = f64> + Copy,
{
    let k = choose(&reference.r, &prey.r, policy)?;
    let d = separation(&reference.r, &prey.r, k)?;
    let d_dot = prey.r_dot[k] - reference.r_dot[k];
    let d_ddot = prey.r_ddot[k] - reference.r_ddot[k];
    let v = (aggressor.r[k] - reference.r[k]) / d;
    let v_dot = (aggressor.r_dot[k] - reference.r_dot[k] - v * d_dot) / d;
    let v_ddot =
        (aggressor.r_ddot[k] - reference.r_ddot[k] - (v_dot + v_dot) * d_dot - v * d_ddot) / d;
    Ok((k, Pcp { v, v_dot, v_ddot }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use num_dual::{Dual2_64, Dual64, HyperDual64};

    /// A polynomial prey, a sinusoidal PCP and a moving reference point, written
    /// once over the scalar so time can be a dual number.
    fn prey<T: DualNum<Primitive = f64> + Copy>(t: T) -> [T; 3] {
        [
            t * t * t * 0.5 + t * 2.0 + 1.0,
            -(t * t) + 3.0,
            t * 4.0 - 2.0,
        ]
    }
    fn prey_motion(t: f64) -> Motion<f64, 3> {
        Motion {
            r: prey(t),
            r_dot: [1.5 * t * t + 2.0, -2.0 * t, 4.0],
            r_ddot: [3.0 * t, -2.0, 0.0],
        }
    }
    fn v_of<T: DualNum<Primitive = f64> + Copy>(t: T) -> T {
        (t * 2.0).sin() * 0.3 + 0.5
    }
    fn pcp_at(t: f64) -> Pcp<f64> {
        Pcp {
            v: v_of(t),
            v_dot: 0.6 * (2.0 * t).cos(),
            v_ddot: -1.2 * (2.0 * t).sin(),
        }
    }
    fn reference<T: DualNum<Primitive = f64> + Copy>(t: T) -> [T; 3] {
        [t.cos(), t * t * 0.25, T::from(-1.0)]
    }
    fn reference_motion(t: f64) -> Motion<f64, 3> {
        Motion {
            r: reference(t),
            r_dot: [-t.sin(), 0.5 * t, 0.0],
            r_ddot: [-t.cos(), 0.5, 0.0],
        }
    }
    fn r_a<T: DualNum<Primitive = f64> + Copy>(t: T) -> [T; 3] {
        aggressor_position(&reference(t), v_of(t), &prey(t))
    }

    #[test]
    fn closed_form_cases() {
        // r_ref = 0, r_p = t^2, v = t: r_a = t^3.
        let t = 1.7;
        let a = aggressor_fixed_reference(
            &[0.0],
            &Pcp {
                v: t,
                v_dot: 1.0,
                v_ddot: 0.0,
            },
            &Motion {
                r: [t * t],
                r_dot: [2.0 * t],
                r_ddot: [2.0],
            },
        );
        assert_relative_eq!(a.r[0], t * t * t, max_relative = 1e-15);
        assert_relative_eq!(a.r_dot[0], 3.0 * t * t, max_relative = 1e-15);
        assert_relative_eq!(a.r_ddot[0], 6.0 * t, max_relative = 1e-15);
        // r_ref = (1, 0), r_p = (t, t^2), v = sin t.
        let (s, c) = t.sin_cos();
        let prey = Motion {
            r: [t, t * t],
            r_dot: [1.0, 2.0 * t],
            r_ddot: [0.0, 2.0],
        };
        let pcp = Pcp {
            v: s,
            v_dot: c,
            v_ddot: -s,
        };
        let want = Motion {
            r: [1.0 + s * (t - 1.0), s * t * t],
            r_dot: [c * (t - 1.0) + s, 2.0 * t * s + t * t * c],
            r_ddot: [-s * (t - 1.0) + 2.0 * c, 2.0 * s + 4.0 * t * c - t * t * s],
        };
        for a in [
            aggressor_fixed_reference(&[1.0, 0.0], &pcp, &prey),
            aggressor(&Motion::fixed([1.0, 0.0]), &pcp, &prey),
        ] {
            for k in 0..2 {
                assert_relative_eq!(a.r[k], want.r[k], epsilon = 1e-14);
                assert_relative_eq!(a.r_dot[k], want.r_dot[k], epsilon = 1e-14);
                assert_relative_eq!(a.r_ddot[k], want.r_ddot[k], epsilon = 1e-14);
            }
        }
    }

    #[test]
    fn derivatives_match_automatic_differentiation_in_time() {
        for t in [-1.3, 0.0, 0.4, 2.2] {
            let a = aggressor(&reference_motion(t), &pcp_at(t), &prey_motion(t));
            let first = r_a(Dual64::from(t).derivative());
            let second = r_a(Dual2_64::from(t).derivative());
            let hyper = r_a(HyperDual64::from(t).derivative1().derivative2());
            for k in 0..3 {
                assert_relative_eq!(a.r[k], first[k].re, epsilon = 1e-14);
                assert_relative_eq!(a.r_dot[k], first[k].eps, epsilon = 1e-13);
                assert_relative_eq!(a.r_dot[k], second[k].v1, epsilon = 1e-13);
                assert_relative_eq!(a.r_ddot[k], second[k].v2, epsilon = 1e-12);
                assert_relative_eq!(a.r_ddot[k], hyper[k].eps1eps2, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn fixed_reference_agrees_with_the_general_rule() {
        let t = 0.9;
        let r_ref = [0.3, -2.0, 5.0];
        let general = aggressor(&Motion::fixed(r_ref), &pcp_at(t), &prey_motion(t));
        let fixed = aggressor_fixed_reference(&r_ref, &pcp_at(t), &prey_motion(t));
        for k in 0..3 {
            assert_relative_eq!(general.r[k], fixed.r[k], epsilon = 1e-14);
            assert_relative_eq!(general.r_dot[k], fixed.r_dot[k], epsilon = 1e-14);
            assert_relative_eq!(general.r_ddot[k], fixed.r_ddot[k], epsilon = 1e-14);
        }
    }

    #[test]
    fn dual_scalars_differentiate_with_respect_to_parameters() {
        // d r_a / d v = r_p - r_ref, and d r_a' / d v' likewise.
        let t = 0.6;
        let lift = |m: Motion<f64, 3>| Motion {
            r: m.r.map(Dual64::from),
            r_dot: m.r_dot.map(Dual64::from),
            r_ddot: m.r_ddot.map(Dual64::from),
        };
        let p = pcp_at(t);
        let pcp = Pcp {
            v: Dual64::from(p.v).derivative(),
            v_dot: Dual64::from(p.v_dot),
            v_ddot: Dual64::from(p.v_ddot),
        };
        let a = aggressor(&lift(reference_motion(t)), &pcp, &lift(prey_motion(t)));
        let (rp, rr) = (prey_motion(t), reference_motion(t));
        for k in 0..3 {
            assert_relative_eq!(a.r[k].eps, rp.r[k] - rr.r[k], epsilon = 1e-15);
            assert_relative_eq!(a.r_dot[k].eps, rp.r_dot[k] - rr.r_dot[k], epsilon = 1e-15);
            assert_relative_eq!(
                a.r_ddot[k].eps,
                rp.r_ddot[k] - rr.r_ddot[k],
                epsilon = 1e-15
            );
        }
    }

    #[test]
    fn inverse_recovers_the_pcp_and_its_derivatives() {
        for t in [-0.7, 0.3, 1.9] {
            let (rr, rp, p) = (reference_motion(t), prey_motion(t), pcp_at(t));
            let a = aggressor(&rr, &p, &rp);
            for i in 0..3 {
                let fixed = ComponentPolicy::Fixed(i);
                let (j, v) = pcp(&rr.r, &a.r, &rp.r, fixed).unwrap();
                assert_eq!(j, i);
                assert_relative_eq!(v, p.v, epsilon = 1e-13);
                let (_, q) = pcp_motion(&rr, &a, &rp, fixed).unwrap();
                assert_relative_eq!(q.v, p.v, epsilon = 1e-13);
                assert_relative_eq!(q.v_dot, p.v_dot, epsilon = 1e-12);
                assert_relative_eq!(q.v_ddot, p.v_ddot, epsilon = 1e-11);
            }
            let (i, v) = pcp(&rr.r, &a.r, &rp.r, ComponentPolicy::default()).unwrap();
            let gap = |k: usize| (rp.r[k] - rr.r[k]).abs();
            assert!(
                (0..3).all(|k| gap(i) >= gap(k)),
                "component {i} is not the farthest"
            );
            assert_relative_eq!(v, p.v, epsilon = 1e-14);
        }
    }

    /// The scaled kernel is the fixed-reference rule with time scaled by
    /// `sigma`, and its Jacobian is what dual numbers give along random
    /// directions of all eight inputs.
    #[test]
    fn scaled_component_and_its_jacobian() {
        use num_dual::Dual64;
        let (r_ref, sigma): (f64, f64) = (-1.3, 0.7);
        let (v, p): ([f64; 3], [f64; 3]) = ([0.4, -0.2, 0.9], [2.5, 0.3, -1.1]);
        let a = aggressor_fixed_reference(
            &[r_ref],
            &Pcp {
                v: v[0],
                v_dot: sigma * v[1],
                v_ddot: sigma * sigma * v[2],
            },
            &Motion {
                r: [p[0]],
                r_dot: [sigma * p[1]],
                r_ddot: [sigma * sigma * p[2]],
            },
        );
        let q = component_scaled(r_ref, sigma, v, p);
        assert!((q[0] - a.r[0]).abs() < 1e-15);
        assert!((q[1] - a.r_dot[0]).abs() < 1e-15);
        assert!((q[2] - a.r_ddot[0]).abs() < 1e-15);
        // tangents of the eight inputs along three directions
        let t: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let x = i as f64;
                [(0.3 * x).sin(), (1.1 * x + 0.2).cos(), 0.1 * x - 0.4]
            })
            .collect();
        let col = |i: usize| t[i].to_vec();
        let cols: Vec<Vec<f64>> = (0..8).map(col).collect();
        let dz = ComponentTangents {
            r_ref: &cols[0],
            sigma: &cols[1],
            v: [&cols[2], &cols[3], &cols[4]],
            p: [&cols[5], &cols[6], &cols[7]],
        };
        let (mut j0, mut j1, mut j2) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]);
        component_scaled_jacobian(r_ref, sigma, v, p, &dz, [&mut j0, &mut j1, &mut j2]);
        for m in 0..3 {
            let d = |x: f64, i: usize| Dual64::new(x, t[i][m]);
            let q = component_scaled(
                d(r_ref, 0),
                d(sigma, 1),
                [d(v[0], 2), d(v[1], 3), d(v[2], 4)],
                [d(p[0], 5), d(p[1], 6), d(p[2], 7)],
            );
            for (row, jac) in [&j0, &j1, &j2].into_iter().enumerate() {
                assert!(
                    (q[row].eps - jac[m]).abs() < 1e-14,
                    "row {row}, direction {m}: {} vs {}",
                    q[row].eps,
                    jac[m]
                );
            }
        }
    }

    /// The gradient and curvature of the weighted rule are what hyper-dual
    /// numbers give in every pair of inputs.
    #[test]
    fn component_gradient_and_curvature_match_hyper_dual_numbers() {
        let w = [0.7, -0.3, 1.9, 4.0, -2.5, 0.8, -1.2, 0.45];
        let g = [0.6, -1.1, 2.3];
        let f = |x: &[HyperDual64]| {
            let q = component_scaled(x[6], x[7], [x[0], x[1], x[2]], [x[3], x[4], x[5]]);
            q[0] * g[0] + q[1] * g[1] + q[2] * g[2]
        };
        let grad = component_scaled_gradient(w[6], w[7], [w[0], w[1], w[2]], [w[3], w[4], w[5]], g);
        let mut hess = [[0.0; COMPONENT_INPUTS]; COMPONENT_INPUTS];
        for (a, b, h) in
            component_scaled_curvature(w[6], w[7], [w[0], w[1], w[2]], [w[3], w[4], w[5]], g)
        {
            hess[a][b] += h;
            if a != b {
                hess[b][a] += h;
            }
        }
        for a in 0..COMPONENT_INPUTS {
            for b in 0..COMPONENT_INPUTS {
                let mut x: Vec<HyperDual64> = w.iter().map(|&v| HyperDual64::from(v)).collect();
                x[a].eps1 = 1.0;
                x[b].eps2 = 1.0;
                let y = f(&x);
                assert!((y.eps1 - grad[a]).abs() < 1e-12, "gradient {a}");
                assert!(
                    (y.eps1eps2 - hess[a][b]).abs() < 1e-12,
                    "curvature ({a}, {b}): {} vs {}",
                    y.eps1eps2,
                    hess[a][b]
                );
            }
        }
    }

    /// The forward rule composed with the inverse gives back v, on every
    /// component the policy may choose.
    #[test]
    fn inverse_of_the_forward_rule_is_the_identity() {
        let r_ref = [0.4, -1.3, 2.2];
        for (r_p, v) in [([3.0, 1.0, -0.5], 0.37), ([-2.0, 5.5, 2.3], 1.8)] {
            let r_a = aggressor_position(&r_ref, v, &r_p);
            for policy in [
                ComponentPolicy::LargestSeparation,
                ComponentPolicy::Fixed(0),
                ComponentPolicy::Fixed(1),
                ComponentPolicy::Fixed(2),
            ] {
                let (_, w) = pcp(&r_ref, &r_a, &r_p, policy).unwrap();
                assert_relative_eq!(w, v, max_relative = 1e-14);
            }
        }
    }

    /// The policy's documented choice: the largest of the smallest
    /// separations over the points, ties to the lowest index, the point of
    /// that smallest separation.
    #[test]
    fn largest_separation_takes_the_best_worst_case() {
        let p = ComponentPolicy::LargestSeparation;
        // one point: the farthest component
        assert_eq!(p.choose(3, &[&[0.0, -1.0, 3.0]]), Ok((2, Some(0))));
        // two points: component 1's worst (2) beats component 0's (0.5)
        let (a, b) = ([0.5, 4.0], [9.0, -2.0]);
        assert_eq!(p.choose(2, &[&a, &b]), Ok((1, Some(1))));
        // ties go to the lowest index; no points: component 0
        assert_eq!(p.choose(2, &[&[1.0, -1.0]]), Ok((0, Some(0))));
        assert_eq!(p.choose(3, &[]), Ok((0, None)));
        assert_eq!(
            ComponentPolicy::Fixed(1).choose(2, &[&a, &b]),
            Ok((1, Some(1)))
        );
        assert_eq!(
            ComponentPolicy::Fixed(2).choose(2, &[&a]),
            Err(McError::ComponentOutOfRange { index: 2, na: 2 })
        );
        assert_eq!(
            p.choose(0, &[]),
            Err(McError::ComponentOutOfRange { index: 0, na: 0 })
        );
    }

    #[test]
    fn inverse_avoids_remark_3_3() {
        let r_ref = [1.0, 5.0, -2.0];
        let r_p = [1.0, 4.0, 1.0];
        let best = ComponentPolicy::LargestSeparation;
        assert_eq!(
            pcp(&r_ref, &[1.0, 4.5, -0.5], &r_p, best).unwrap(),
            (2, 0.5)
        );
        assert_eq!(
            pcp(&r_ref, &[1.0, 4.5, 0.0], &r_p, ComponentPolicy::Fixed(0)).unwrap_err(),
            McError::Degenerate {
                index: 0,
                r_p: 1.0,
                r_ref: 1.0
            }
        );
        assert_eq!(
            pcp(&r_ref, &[1.0, 4.5, 0.0], &r_p, ComponentPolicy::Fixed(1)).unwrap(),
            (1, 0.5)
        );
        assert_eq!(
            pcp(&r_ref, &r_p, &r_p, ComponentPolicy::Fixed(3)).unwrap_err(),
            McError::ComponentOutOfRange { index: 3, na: 3 }
        );
        // the prey on the reference point: a named error, not NaN
        assert_eq!(
            pcp(&[2.0, 3.0], &[0.0, 0.0], &[2.0, 3.0], best).unwrap_err(),
            McError::Degenerate {
                index: 0,
                r_p: 2.0,
                r_ref: 2.0
            }
        );
        // Round-off-level separations count as coincident.
        assert!(matches!(
            pcp(&[1.0], &[1.0], &[1.0 + f64::EPSILON], best),
            Err(McError::Degenerate { index: 0, .. })
        ));
        let none: [f64; 0] = [];
        assert_eq!(
            pcp(&none, &none, &none, best).unwrap_err(),
            McError::ComponentOutOfRange { index: 0, na: 0 }
        );
        let rr = Motion::fixed([0.0, 0.0]);
        assert!(matches!(
            pcp_motion(&rr, &rr, &rr, ComponentPolicy::Fixed(1)),
            Err(McError::Degenerate { index: 1, .. })
        ));
    }
}
