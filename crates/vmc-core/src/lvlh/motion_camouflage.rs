//! The thrust of a motion-camouflage path in the LVLH frame (Eqs. 7.2–7.4)
//! and the one free-flying closed form (Lemma 7.1 part (1)).
//!
//! With a fixed reference `r_ref`, the shadowee's motion `(r_p, ṙ_p, r̈_p)` and
//! `r_pr = r_p − r_ref`, the shadower `r_a = r_ref + ν r_pr` needs the thrust
//! acceleration
//!
//! ```text
//! a_a = A(t) [ν̈, ν̇, ν]ᵀ − b + ν a_p,
//!
//! A(t) = [ x_pr  2(ẋ_p − n y_pr)  3n² x_ref ]      b = [ 3n² x_ref ]
//!        [ y_pr  2(ẏ_p + n x_pr)  0         ]          [ 0         ]
//!        [ z_pr  2 ż_p            −n² z_ref ]          [ −n² z_ref ]
//! ```
//!
//! where `a_p` is the shadowee's own thrust (zero for a free shadowee). A
//! shadowee fixed at the origin (Case 1, Eq. 7.3) is `r_p ≡ 0`. The printed
//! Eq. 7.10 carries spurious `ν̇` factors in column 2 and lacks a 2 in entry
//! (2, 2); Eq. 7.2 prints `−ν̈ x_ref` for `−ν̈ r_ref`. The forms here are the
//! corrected ones, tested against the MC rule fed through the CW flat map.
//!
//! Column 3 of `A` equals `b`, so `ν ≡ 1` (the shadower on the shadowee) is
//! always free; a non-trivial free path needs `det A(t) ≡ 0`.

use std::array::from_fn;

use crate::mc::{Motion, Pcp};
use crate::model::{ClohessyWiltshire, Scalar};

use super::{LvlhError, finite};

/// `(A(t), b)` of the compact form for the reference `r_ref` and the
/// shadowee's motion (`r`, `r_dot` are used; `r_ddot` enters only through
/// `a_p` in [`required_thrust`]).
pub fn compact_form<T: Scalar>(
    cw: &ClohessyWiltshire,
    r_ref: &[T; 3],
    shadowee: &Motion<T, 3>,
) -> ([[T; 3]; 3], [T; 3]) {
    let n = cw.mean_motion;
    let n2 = n * n;
    let q: [T; 3] = from_fn(|i| shadowee.r[i] - r_ref[i]);
    let v = &shadowee.r_dot;
    let a = [
        [q[0], (v[0] - q[1] * n) * 2.0, r_ref[0] * (3.0 * n2)],
        [q[1], (v[1] + q[0] * n) * 2.0, T::from(0.0)],
        [q[2], v[2] * 2.0, r_ref[2] * (-n2)],
    ];
    let b = [r_ref[0] * (3.0 * n2), T::from(0.0), r_ref[2] * (-n2)];
    (a, b)
}

/// The shadower's thrust acceleration `a_a = A [ν̈, ν̇, ν]ᵀ − b + ν a_p` on the
/// MC path of the PCP `pcp` (Eqs. 7.3–7.4 in compact form).
pub fn required_thrust<T: Scalar>(
    cw: &ClohessyWiltshire,
    r_ref: &[T; 3],
    pcp: &Pcp<T>,
    shadowee: &Motion<T, 3>,
) -> [T; 3] {
    let (a, b) = compact_form(cw, r_ref, shadowee);
    let drift = cw.drift(&shadowee.r, &shadowee.r_dot);
    from_fn(|i| {
        let a_p = shadowee.r_ddot[i] - drift[i];
        a[i][0] * pcp.v_ddot + a[i][1] * pcp.v_dot + a[i][2] * pcp.v - b[i] + pcp.v * a_p
    })
}

/// `det A(t)` in closed form:
///
/// ```text
/// det A = −2n³ z_ref (x_pr² + y_pr²) − 6n³ x_ref x_pr z_pr
///         + 2n² z_ref (ẋ_p y_pr − x_pr ẏ_p) + 6n² x_ref (y_pr ż_p − ẏ_p z_pr).
/// ```
///
/// At a shadowee fixed at the origin it is `−2n³ z_ref (4x_ref² + y_ref²)`
/// (Eq. 7.6 up to the sign of `A₁ = −A`).
pub fn determinant(cw: &ClohessyWiltshire, r_ref: &[f64; 3], shadowee: &Motion<f64, 3>) -> f64 {
    let n = cw.mean_motion;
    let (n2, n3) = (n * n, n * n * n);
    let q: [f64; 3] = from_fn(|i| shadowee.r[i] - r_ref[i]);
    let v = &shadowee.r_dot;
    -2.0 * n3 * r_ref[2] * (q[0] * q[0] + q[1] * q[1]) - 6.0 * n3 * r_ref[0] * q[0] * q[2]
        + 2.0 * n2 * r_ref[2] * (v[0] * q[1] - q[0] * v[1])
        + 6.0 * n2 * r_ref[0] * (q[1] * v[2] - v[1] * q[2])
}

/// Lemma 7.1 part (1): a shadowee fixed at the origin and a reference on the
/// cross-track axis, `r_ref = (0, 0, z_ref)`. The path `z_a = (1 − ν) z_ref`
/// is free exactly when `ν̈ = n²(1 − ν)`, i.e. it is free cross-track CW
/// motion; from `ν(0) = 0`,
///
/// ```text
/// ν(t) = 1 − cos nt + (ν̇₀/n) sin nt,
/// ```
///
/// and the shadower first reaches the shadowee (`ν = 1`) at
/// `t* = atan2(n, ν̇₀)/n` with `ν̇(t*) = √(n² + ν̇₀²)`: it cannot arrive at rest.
///
/// Part (2) of the lemma (free in-plane MC with `z_ref = 0`) is false and has
/// no counterpart here: such a path needs the thrust of [`required_thrust`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrossTrackFree {
    /// Mean motion `n` (rad/s).
    pub mean_motion: f64,
    /// The reference's cross-track offset `z_ref` (nonzero).
    pub z_ref: f64,
    /// The PCP rate at `t = 0`, `ν̇₀` (1/s).
    pub nu_dot0: f64,
}

impl CrossTrackFree {
    /// The free path of part (1).
    ///
    /// # Errors
    ///
    /// [`LvlhError::ReferenceOnShadowee`] if `z_ref = 0`, [`LvlhError::NonFinite`]
    /// naming `z_ref` or `nu_dot0`.
    pub fn new(cw: &ClohessyWiltshire, z_ref: f64, nu_dot0: f64) -> Result<Self, LvlhError> {
        finite("z_ref", z_ref)?;
        finite("nu_dot0", nu_dot0)?;
        if z_ref == 0.0 {
            return Err(LvlhError::ReferenceOnShadowee { distance: 0.0 });
        }
        Ok(Self {
            mean_motion: cw.mean_motion,
            z_ref,
            nu_dot0,
        })
    }

    /// `(ν, ν̇, ν̈)` at time `t`.
    pub fn pcp(&self, t: f64) -> Pcp<f64> {
        let n = self.mean_motion;
        let (s, c) = (n * t).sin_cos();
        let v = 1.0 - c + self.nu_dot0 / n * s;
        Pcp {
            v,
            v_dot: n * s + self.nu_dot0 * c,
            v_ddot: n * n * (1.0 - v),
        }
    }

    /// The first arrival time `t* = atan2(n, ν̇₀)/n` at the shadowee.
    pub fn first_arrival(&self) -> f64 {
        self.mean_motion.atan2(self.nu_dot0) / self.mean_motion
    }

    /// The PCP rate at arrival, `ν̇(t*) = √(n² + ν̇₀²)`.
    pub fn arrival_rate(&self) -> f64 {
        self.mean_motion.hypot(self.nu_dot0)
    }

    /// The shadower's LVLH state `(r, ṙ)` at time `t`.
    pub fn state(&self, t: f64) -> [f64; 6] {
        let p = self.pcp(t);
        [
            0.0,
            0.0,
            (1.0 - p.v) * self.z_ref,
            0.0,
            0.0,
            -p.v_dot * self.z_ref,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mc::aggressor_fixed_reference;
    use crate::model::Model;

    /// The test orbit (a project choice: μ⊕, R = 6778 km; the dissertation gives none).
    fn cw() -> ClohessyWiltshire {
        ClohessyWiltshire::from_orbit(398_600.441_8, 6778.0).unwrap()
    }

    fn free_shadowee(cw: &ClohessyWiltshire, s0: &[f64; 6], t: f64) -> Motion<f64, 3> {
        let s = cw.propagate(s0, t);
        let f = cw.drift(&s[..3], &s[3..]);
        Motion {
            r: [s[0], s[1], s[2]],
            r_dot: [s[3], s[4], s[5]],
            r_ddot: f,
        }
    }

    #[test]
    fn the_compact_form_is_the_mc_rule_through_the_cw_flat_map() {
        // any PCP and any shadowee, including a thrusting one
        let m = cw();
        let r_ref: [f64; 3] = [1.3, -0.7, 2.1];
        let shadowee = Motion {
            r: [0.4, -1.1, 0.25],
            r_dot: [5e-4, -1.1e-3, 2e-4],
            r_ddot: [3e-6, -2e-6, 4e-7],
        };
        for pcp in [
            Pcp {
                v: 0.3,
                v_dot: 2e-4,
                v_ddot: -1e-7,
            },
            Pcp {
                v: 0.0,
                v_dot: 0.0,
                v_ddot: 0.0,
            },
            Pcp {
                v: 1.2,
                v_dot: -5e-4,
                v_ddot: 3e-6,
            },
        ] {
            let a = aggressor_fixed_reference(&r_ref, &pcp, &shadowee);
            let (mut x, mut u) = ([0.0; 6], [0.0; 3]);
            m.flat_map(&a.r, &a.r_dot, &a.r_ddot, 0.0, &mut x, &mut u);
            let thrust = required_thrust(&m, &r_ref, &pcp, &shadowee);
            for i in 0..3 {
                assert!(
                    (thrust[i] - u[i]).abs() < 1e-20,
                    "{i}: {} vs {}",
                    thrust[i],
                    u[i]
                );
            }
        }
    }

    #[test]
    fn case_one_is_equation_7_3() {
        let m = cw();
        let n = m.mean_motion;
        let r = [0.9, 1.7, -0.6];
        let p = Pcp {
            v: 0.4,
            v_dot: 3e-4,
            v_ddot: -2e-7,
        };
        let a = required_thrust(&m, &r, &p, &Motion::fixed([0.0; 3]));
        let eq73 = [
            -p.v_ddot * r[0] + 2.0 * n * p.v_dot * r[1] + 3.0 * n * n * r[0] * (p.v - 1.0),
            -p.v_ddot * r[1] - 2.0 * n * p.v_dot * r[0],
            -p.v_ddot * r[2] + n * n * r[2] * (1.0 - p.v),
        ];
        for i in 0..3 {
            assert!((a[i] - eq73[i]).abs() < 1e-20);
        }
    }

    fn det3(a: &[[f64; 3]; 3]) -> f64 {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    }

    #[test]
    fn the_determinant_has_its_closed_form() {
        let m = cw();
        let n = m.mean_motion;
        let r_ref = [1.3, -0.7, 2.1];
        for t in [0.0, 900.0, 3100.0] {
            let s = free_shadowee(&m, &[0.5, -1.0, 0.3, 5e-4, -1.1e-3, 2e-4], t);
            let (a, _) = compact_form(&m, &r_ref, &s);
            let d = determinant(&m, &r_ref, &s);
            assert!((d - det3(&a)).abs() < 1e-12 * d.abs());
        }
        // shadowee at the origin: −2n³ z_ref (4x_ref² + y_ref²), Eq. 7.6 for A₁ = −A
        let d0 = determinant(&m, &r_ref, &Motion::fixed([0.0; 3]));
        let eq76 = 2.0 * n.powi(3) * r_ref[2] * (4.0 * r_ref[0].powi(2) + r_ref[1].powi(2));
        assert!((d0 + eq76).abs() < 1e-14 * eq76.abs());
    }

    #[test]
    fn remark_7_2_makes_the_initial_determinant_vanish() {
        // r_p0 = [x_ref(1 + 3k_r n²), y_ref, z_ref(1 − k_r n²)] for any k_r and
        // any shadowee velocity (Eq. 7.23)
        let m = cw();
        let n2 = m.mean_motion.powi(2);
        let r_ref = [1.3, -0.7, 2.1];
        for (k_r, v) in [(1e5, [1e-3, -2e-3, 5e-4]), (-3e5, [0.0, 4e-4, -1e-3])] {
            let r_p0 = [
                r_ref[0] * (1.0 + 3.0 * k_r * n2),
                r_ref[1],
                r_ref[2] * (1.0 - k_r * n2),
            ];
            let s = Motion {
                r: r_p0,
                r_dot: v,
                r_ddot: [0.0; 3],
            };
            let (a, _) = compact_form(&m, &r_ref, &s);
            let scale = a
                .iter()
                .flatten()
                .map(|x| x.abs())
                .fold(0.0, f64::max)
                .powi(3);
            assert!(determinant(&m, &r_ref, &s).abs() < 1e-14 * scale);
        }
    }

    #[test]
    fn lemma_7_1_part_one_is_free_cross_track_motion() {
        let m = cw();
        let (z_ref, nu_dot0) = (3.0, 2e-4);
        let path = CrossTrackFree::new(&m, z_ref, nu_dot0).unwrap();
        let s0 = path.state(0.0);
        for t in [0.0, 300.0, 1000.0, path.first_arrival()] {
            // the MC path is the free CW motion from its start ...
            let free = m.propagate(&s0, t);
            let mc = path.state(t);
            for i in 0..6 {
                assert!((free[i] - mc[i]).abs() < 4e-15, "t = {t}, state {i}");
            }
            // ... and needs no thrust
            let a = required_thrust(
                &m,
                &[0.0, 0.0, z_ref],
                &path.pcp(t),
                &Motion::fixed([0.0; 3]),
            );
            assert!(a.iter().all(|a| a.abs() < 1e-21));
        }
        let t_star = path.first_arrival();
        let at = path.pcp(t_star);
        assert!((at.v - 1.0).abs() < 1e-15);
        assert!((at.v_dot - path.arrival_rate()).abs() < 1e-18);
        // first: ν < 1 before t*
        assert!((1..100).all(|k| path.pcp(t_star * k as f64 / 100.0).v < 1.0));
        assert!(matches!(
            CrossTrackFree::new(&m, 0.0, 1e-4),
            Err(LvlhError::ReferenceOnShadowee { .. })
        ));
    }

    #[test]
    fn lemma_7_1_part_two_is_false() {
        // the lemma's path: r_ref = (1, 2, 0) km, ν₀ = 0 and
        // ν̇ = 3n x y (1 − ν)/(2(x² + y²)) (Eq. 7.8); flown free from its start,
        // it leaves the line through the shadowee by 6.7438 km in one orbit
        let m = cw();
        let n = m.mean_motion;
        let (x, y) = (1.0, 2.0);
        let c = 3.0 * n * x * y / (2.0 * (x * x + y * y));
        let s0 = [x, y, 0.0, -c * x, -c * y, 0.0];
        let r = m.propagate(&s0, m.period());
        let u = [x / 5f64.sqrt(), y / 5f64.sqrt()];
        let off_line = (r[0] * u[1] - r[1] * u[0]).abs();
        assert!((off_line - 6.7438).abs() < 5e-5, "{off_line}");
        // and following Eq. 7.8 needs thrust from the start: (−0.24, −0.48, 0) n²
        let pcp = Pcp {
            v: 0.0,
            v_dot: c,
            v_ddot: -c * c,
        };
        let a = required_thrust(&m, &[x, y, 0.0], &pcp, &Motion::fixed([0.0; 3]));
        let expected = [-0.24 * n * n, -0.48 * n * n, 0.0];
        for i in 0..3 {
            assert!((a[i] - expected[i]).abs() < 1e-20);
        }
        assert!((a[0] + 3.07e-7).abs() < 5e-10 && (a[1] + 6.14e-7).abs() < 5e-10);
    }
}
