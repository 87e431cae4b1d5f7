//! Hock–Schittkowski test problems (the definitions shared by tests and benches).
//!
//! Source: W. Hock, K. Schittkowski, *Test Examples for Nonlinear Programming
//! Codes*, Lecture Notes in Economics and Mathematical Systems 187, Springer,
//! 1981. Each problem is written once, generic over the scalar type, so its
//! gradient, Jacobian and Lagrangian Hessian come from forward-mode
//! automatic differentiation (num-dual) — exact, not finite differences.
//!
//! The book states inequalities as `g(x) >= 0`; here they are `c(x) = -g(x) <= 0`.
//!
//! | problem | n | eq | ineq | x0 | f* | x* |
//! |---|---|---|---|---|---|---|
//! | HS006 | 2 | 1 | 0 | (-1.2, 1) | 0 | (1, 1) |
//! | HS007 | 2 | 1 | 0 | (2, 2) | -√3 | (0, √3) |
//! | HS014 | 2 | 1 | 1 | (2, 2) | 9 - 23√7/8 | ((√7-1)/2, (√7+1)/4) |
//! | HS021 | 2 | 0 | 1 | (-1, -1) | -99.96 | (2, 0) |
//! | HS028 | 3 | 1 | 0 | (-4, 1, 1) | 0 | (0.5, -0.5, 0.5) |
//! | HS035 | 3 | 0 | 1 | (0.5, 0.5, 0.5) | 1/9 | (4/3, 7/9, 4/9) |
//! | HS040 | 4 | 3 | 0 | (0.8, 0.8, 0.8, 0.8) | -0.25 | (2^-1/3, 2^-1/2, 2^-11/12, 2^-1/4) |
//! | HS044 | 4 | 0 | 6 | (0, 0, 0, 0) | -15 | (0, 3, 0, 4) |
//! | HS071 | 4 | 1 | 1 | (1, 5, 5, 1) | 17.0140173 | (1, 4.7429994, 3.8211503, 1.3794082) |
//! | HS076 | 4 | 0 | 3 | (0.5, 0.5, 0.5, 0.5) | -4.6818182 | (3/11, 23/11, 0, 6/11) |
//!
//! Outside [`all`] (the validation set of every Hessian mode), for the cases
//! the SQP must handle besides: the degenerate HS013 and the badly scaled
//! HS106 and HS116 (their data on the definitions).

use nalgebra::SVector;
use num_dual::{Dual2SVec64, DualNum, DualSVec64, gradient, hessian};

use super::problem::{Dims, EvalError, NlpProblem, Pattern};

/// Published data of a test problem.
#[derive(Debug, Clone, PartialEq)]
pub struct HsInfo {
    /// Name, e.g. `"HS071"`.
    pub name: &'static str,
    /// Standard starting point.
    pub x0: Vec<f64>,
    /// Optimal objective value.
    pub f_star: f64,
    /// Optimal point.
    pub x_star: Vec<f64>,
}

/// A problem definition generic over the scalar type (`f64` or a dual number).
pub trait HsDefinition<const N: usize>: Send {
    /// Numbers of equality and inequality constraints.
    const M: (usize, usize);
    /// Published data.
    fn info() -> HsInfo;
    /// Bounds `(lb, ub)`.
    fn bounds() -> ([f64; N], [f64; N]) {
        ([f64::NEG_INFINITY; N], [f64::INFINITY; N])
    }
    /// Objective; writes `c_E` into `ce` and `c_I <= 0` into `ci`.
    fn eval<D: DualNum<Primitive = f64> + Copy>(x: &[D; N], ce: &mut [D], ci: &mut [D]) -> D;
}

/// An [`NlpProblem`] from an [`HsDefinition`], with exact first and second derivatives.
#[derive(Debug, Clone, Copy, Default)]
pub struct Hs<P, const N: usize>(std::marker::PhantomData<P>);

impl<P: HsDefinition<N>, const N: usize> Hs<P, N> {
    /// The problem.
    pub fn new() -> Self {
        Self(std::marker::PhantomData)
    }
    /// Published data.
    pub fn info(&self) -> HsInfo {
        P::info()
    }
}

const MAXM: usize = 16;

fn to_arr<const N: usize>(x: &[f64]) -> [f64; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(&x[..N]);
    a
}

impl<P: HsDefinition<N>, const N: usize> NlpProblem for Hs<P, N> {
    fn dims(&self) -> Dims {
        Dims::new(N, P::M.0, P::M.1)
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        let (l, u) = P::bounds();
        lb.copy_from_slice(&l);
        ub.copy_from_slice(&u);
    }
    fn objective(&mut self, x: &[f64]) -> Result<f64, EvalError> {
        let (mut ce, mut ci) = ([0.0; MAXM], [0.0; MAXM]);
        Ok(P::eval(&to_arr::<N>(x), &mut ce, &mut ci))
    }
    fn gradient(&mut self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let xv = SVector::<f64, N>::from(to_arr::<N>(x));
        let (_, gr) = gradient(
            |v: SVector<DualSVec64<N>, N>| {
                let zero = DualSVec64::<N>::from(0.0);
                let (mut ce, mut ci) = ([zero; MAXM], [zero; MAXM]);
                P::eval(&v.into(), &mut ce, &mut ci)
            },
            &xv,
        );
        g.copy_from_slice(gr.as_slice());
        Ok(())
    }
    fn constraints(
        &mut self,
        x: &[f64],
        c_eq: &mut [f64],
        c_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let (mut ce, mut ci) = ([0.0; MAXM], [0.0; MAXM]);
        P::eval(&to_arr::<N>(x), &mut ce, &mut ci);
        c_eq.copy_from_slice(&ce[..P::M.0]);
        c_ineq.copy_from_slice(&ci[..P::M.1]);
        Ok(())
    }
    fn jacobian_values(
        &mut self,
        x: &[f64],
        jac_eq: &mut [f64],
        jac_ineq: &mut [f64],
    ) -> Result<(), EvalError> {
        let xv = SVector::<f64, N>::from(to_arr::<N>(x));
        let (me, mi) = P::M;
        for r in 0..me + mi {
            let (_, gr) = gradient(
                |v: SVector<DualSVec64<N>, N>| {
                    let zero = DualSVec64::<N>::from(0.0);
                    let (mut ce, mut ci) = ([zero; MAXM], [zero; MAXM]);
                    P::eval(&v.into(), &mut ce, &mut ci);
                    if r < me { ce[r] } else { ci[r - me] }
                },
                &xv,
            );
            let out = if r < me {
                &mut jac_eq[r * N..(r + 1) * N]
            } else {
                &mut jac_ineq[(r - me) * N..(r - me + 1) * N]
            };
            out.copy_from_slice(gr.as_slice());
        }
        Ok(())
    }
    fn hessian_pattern(&self) -> Option<Pattern> {
        Some(Pattern::dense_lower(N))
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        obj_factor: f64,
        lambda_eq: &[f64],
        lambda_ineq: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let xv = SVector::<f64, N>::from(to_arr::<N>(x));
        let (me, mi) = P::M;
        let (_, _, h) = hessian(
            |v: SVector<Dual2SVec64<N>, N>| {
                let zero = Dual2SVec64::<N>::from(0.0);
                let (mut ce, mut ci) = ([zero; MAXM], [zero; MAXM]);
                let mut l = P::eval(&v.into(), &mut ce, &mut ci) * obj_factor;
                for i in 0..me {
                    l += ce[i] * lambda_eq[i];
                }
                for i in 0..mi {
                    l += ci[i] * lambda_ineq[i];
                }
                l
            },
            &xv,
        );
        let mut k = 0;
        for i in 0..N {
            for j in 0..=i {
                out[k] = h[(i, j)];
                k += 1;
            }
        }
        Ok(())
    }
}

macro_rules! hs {
    ($(#[$doc:meta])* $name:ident, $n:literal, ($me:literal, $mi:literal), $info:expr, $bounds:expr, |$x:ident, $ce:ident, $ci:ident| $body:block) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, Default)]
        pub struct $name;
        impl HsDefinition<$n> for $name {
            const M: (usize, usize) = ($me, $mi);
            fn info() -> HsInfo {
                $info
            }
            fn bounds() -> ([f64; $n], [f64; $n]) {
                $bounds
            }
            #[allow(unused_variables)]
            fn eval<D: DualNum<Primitive = f64> + Copy>($x: &[D; $n], $ce: &mut [D], $ci: &mut [D]) -> D $body
        }
    };
}

const NONE2: ([f64; 2], [f64; 2]) = ([f64::NEG_INFINITY; 2], [f64::INFINITY; 2]);
const NONE3: ([f64; 3], [f64; 3]) = ([f64::NEG_INFINITY; 3], [f64::INFINITY; 3]);
const NONE4: ([f64; 4], [f64; 4]) = ([f64::NEG_INFINITY; 4], [f64::INFINITY; 4]);

hs!(
    /// HS006: `min (1 - x1)^2  s.t.  10 (x2 - x1^2) = 0`.
    Hs006, 2, (1, 0),
    HsInfo { name: "HS006", x0: vec![-1.2, 1.0], f_star: 0.0, x_star: vec![1.0, 1.0] },
    NONE2,
    |x, ce, ci| {
        ce[0] = (x[1] - x[0] * x[0]) * 10.0;
        (-x[0] + 1.0).powi(2)
    }
);

hs!(
    /// HS007: `min ln(1 + x1^2) - x2  s.t.  (1 + x1^2)^2 + x2^2 - 4 = 0`.
    Hs007, 2, (1, 0),
    HsInfo { name: "HS007", x0: vec![2.0, 2.0], f_star: -(3f64.sqrt()), x_star: vec![0.0, 3f64.sqrt()] },
    NONE2,
    |x, ce, ci| {
        let a = x[0] * x[0] + 1.0;
        ce[0] = a * a + x[1] * x[1] - 4.0;
        a.ln() - x[1]
    }
);

hs!(
    /// HS014: `min (x1 - 2)^2 + (x2 - 1)^2  s.t.  x1 - 2 x2 + 1 = 0,  x1^2/4 + x2^2 - 1 <= 0`.
    Hs014, 2, (1, 1),
    HsInfo {
        name: "HS014",
        x0: vec![2.0, 2.0],
        f_star: 9.0 - 23.0 * 7f64.sqrt() / 8.0,
        x_star: vec![0.5 * (7f64.sqrt() - 1.0), 0.25 * (7f64.sqrt() + 1.0)],
    },
    NONE2,
    |x, ce, ci| {
        ce[0] = x[0] - x[1] * 2.0 + 1.0;
        ci[0] = x[0] * x[0] * 0.25 + x[1] * x[1] - 1.0;
        (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
    }
);

hs!(
    /// HS021: `min 0.01 x1^2 + x2^2 - 100  s.t.  10 x1 - x2 - 10 >= 0,  2 <= x1 <= 50,  -50 <= x2 <= 50`.
    Hs021, 2, (0, 1),
    HsInfo { name: "HS021", x0: vec![-1.0, -1.0], f_star: -99.96, x_star: vec![2.0, 0.0] },
    ([2.0, -50.0], [50.0, 50.0]),
    |x, ce, ci| {
        ci[0] = -(x[0] * 10.0 - x[1] - 10.0);
        x[0] * x[0] * 0.01 + x[1] * x[1] - 100.0
    }
);

hs!(
    /// HS028: `min (x1 + x2)^2 + (x2 + x3)^2  s.t.  x1 + 2 x2 + 3 x3 - 1 = 0`.
    Hs028, 3, (1, 0),
    HsInfo { name: "HS028", x0: vec![-4.0, 1.0, 1.0], f_star: 0.0, x_star: vec![0.5, -0.5, 0.5] },
    NONE3,
    |x, ce, ci| {
        ce[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 1.0;
        (x[0] + x[1]).powi(2) + (x[1] + x[2]).powi(2)
    }
);

hs!(
    /// HS035: `min 9 - 8x1 - 6x2 - 4x3 + 2x1^2 + 2x2^2 + x3^2 + 2x1x2 + 2x1x3`
    /// `s.t.  3 - x1 - x2 - 2x3 >= 0,  x >= 0`.
    Hs035, 3, (0, 1),
    HsInfo {
        name: "HS035",
        x0: vec![0.5, 0.5, 0.5],
        f_star: 1.0 / 9.0,
        x_star: vec![4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0],
    },
    ([0.0; 3], [f64::INFINITY; 3]),
    |x, ce, ci| {
        ci[0] = x[0] + x[1] + x[2] * 2.0 - 3.0;
        -(x[0] * 8.0) - x[1] * 6.0 - x[2] * 4.0 + 9.0
            + x[0] * x[0] * 2.0 + x[1] * x[1] * 2.0 + x[2] * x[2]
            + x[0] * x[1] * 2.0 + x[0] * x[2] * 2.0
    }
);

hs!(
    /// HS040: `min -x1 x2 x3 x4  s.t.  x1^3 + x2^2 - 1 = 0,  x1^2 x4 - x3 = 0,  x4^2 - x2 = 0`.
    Hs040, 4, (3, 0),
    HsInfo {
        name: "HS040",
        x0: vec![0.8; 4],
        f_star: -0.25,
        x_star: vec![2f64.powf(-1.0 / 3.0), 2f64.powf(-0.5), 2f64.powf(-11.0 / 12.0), 2f64.powf(-0.25)],
    },
    NONE4,
    |x, ce, ci| {
        ce[0] = x[0].powi(3) + x[1] * x[1] - 1.0;
        ce[1] = x[0] * x[0] * x[3] - x[2];
        ce[2] = x[3] * x[3] - x[1];
        -(x[0] * x[1] * x[2] * x[3])
    }
);

hs!(
    /// HS044: `min x1 - x2 - x3 - x1x3 + x1x4 + x2x3 - x2x4` subject to six linear
    /// inequalities (`8 - x1 - 2x2 >= 0`, `12 - 4x1 - x2 >= 0`, `12 - 3x1 - 4x2 >= 0`,
    /// `8 - 2x3 - x4 >= 0`, `8 - x3 - 2x4 >= 0`, `5 - x3 - x4 >= 0`) and `x >= 0`.
    Hs044, 4, (0, 6),
    HsInfo { name: "HS044", x0: vec![0.0; 4], f_star: -15.0, x_star: vec![0.0, 3.0, 0.0, 4.0] },
    ([0.0; 4], [f64::INFINITY; 4]),
    |x, ce, ci| {
        ci[0] = x[0] + x[1] * 2.0 - 8.0;
        ci[1] = x[0] * 4.0 + x[1] - 12.0;
        ci[2] = x[0] * 3.0 + x[1] * 4.0 - 12.0;
        ci[3] = x[2] * 2.0 + x[3] - 8.0;
        ci[4] = x[2] + x[3] * 2.0 - 8.0;
        ci[5] = x[2] + x[3] - 5.0;
        x[0] - x[1] - x[2] - x[0] * x[2] + x[0] * x[3] + x[1] * x[2] - x[1] * x[3]
    }
);

hs!(
    /// HS071: `min x1 x4 (x1 + x2 + x3) + x3  s.t.  x1x2x3x4 >= 25,  Σ x_i^2 = 40,  1 <= x <= 5`.
    Hs071, 4, (1, 1),
    HsInfo {
        name: "HS071",
        x0: vec![1.0, 5.0, 5.0, 1.0],
        f_star: 17.014_017_289_134_7,
        x_star: vec![1.0, 4.742_999_636_7, 3.821_149_982_2, 1.379_408_294_2],
    },
    ([1.0; 4], [5.0; 4]),
    |x, ce, ci| {
        ce[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] - 40.0;
        ci[0] = -(x[0] * x[1] * x[2] * x[3]) + 25.0;
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
);

hs!(
    /// HS076: `min x1^2 + 0.5x2^2 + x3^2 + 0.5x4^2 - x1x3 + x3x4 - x1 - 3x2 + x3 - x4`
    /// `s.t.  5 - x1 - 2x2 - x3 - x4 >= 0,  4 - 3x1 - x2 - 2x3 + x4 >= 0,  x2 + 4x3 - 1.5 >= 0,  x >= 0`.
    Hs076, 4, (0, 3),
    HsInfo {
        name: "HS076",
        x0: vec![0.5; 4],
        f_star: -4.681_818_181_818_182,
        x_star: vec![3.0 / 11.0, 23.0 / 11.0, 0.0, 6.0 / 11.0],
    },
    ([0.0; 4], [f64::INFINITY; 4]),
    |x, ce, ci| {
        ci[0] = x[0] + x[1] * 2.0 + x[2] + x[3] - 5.0;
        ci[1] = x[0] * 3.0 + x[1] + x[2] * 2.0 - x[3] - 4.0;
        ci[2] = -(x[1] + x[2] * 4.0) + 1.5;
        x[0] * x[0] + x[1] * x[1] * 0.5 + x[2] * x[2] + x[3] * x[3] * 0.5 - x[0] * x[2]
            + x[2] * x[3] - x[0] - x[1] * 3.0 + x[2] - x[3]
    }
);

hs!(
    /// HS013: `min (x1 - 2)^2 + x2^2  s.t.  (1 - x1)^3 - x2 >= 0,  x >= 0`. At the
    /// optimum `(1, 0)` the constraint's gradient `(0, -1)` and the bound's
    /// `(0, 1)` are dependent and no KKT multipliers exist (the constraint
    /// qualification fails): only the Fritz John conditions hold.
    Hs013, 2, (0, 1),
    HsInfo { name: "HS013", x0: vec![-2.0, -2.0], f_star: 1.0, x_star: vec![1.0, 0.0] },
    ([0.0; 2], [f64::INFINITY; 2]),
    |x, ce, ci| {
        ci[0] = x[1] - (-x[0] + 1.0).powi(3);
        (x[0] - 2.0).powi(2) + x[1] * x[1]
    }
);

hs!(
    /// HS106 (heat exchanger design): `min x1 + x2 + x3` subject to three linear
    /// and three bilinear inequalities, `100 <= x1 <= 1e4`, `1000 <= x2, x3 <= 1e4`,
    /// `10 <= x4..x8 <= 1000`: variables from 10 to 10⁴ and multipliers to 10³.
    Hs106, 8, (0, 6),
    HsInfo {
        name: "HS106",
        x0: vec![5000.0, 5000.0, 5000.0, 200.0, 350.0, 150.0, 225.0, 425.0],
        f_star: 7_049.248_020_5,
        x_star: vec![
            579.306_685, 1_359.970_68, 5_109.970_66, 182.017_700, 295.601_174, 217.982_300, 286.416_526,
            395.601_174,
        ],
    },
    ([100.0, 1000.0, 1000.0, 10.0, 10.0, 10.0, 10.0, 10.0], [1e4, 1e4, 1e4, 1e3, 1e3, 1e3, 1e3, 1e3]),
    |x, ce, ci| {
        ci[0] = (x[3] + x[5]) * 0.0025 - 1.0;
        ci[1] = (x[4] + x[6] - x[3]) * 0.0025 - 1.0;
        ci[2] = (x[7] - x[4]) * 0.01 - 1.0;
        ci[3] = -(x[0] * x[5] - x[3] * 833.332_52 - x[0] * 100.0 + 83_333.333);
        ci[4] = -(x[1] * x[6] - x[4] * 1250.0 - x[1] * x[3] + x[3] * 1250.0);
        ci[5] = -(x[2] * x[7] - 1_250_000.0 - x[2] * x[4] + x[4] * 2500.0);
        x[0] + x[1] + x[2]
    }
);

hs!(
    /// HS116 (a three-stage membrane separation): `min x11 + x12 + x13` subject to
    /// 15 inequalities (bilinear and quadratic) and bounds from `1e-4` to `1000`.
    Hs116, 13, (0, 15),
    HsInfo {
        name: "HS116",
        x0: vec![0.5, 0.8, 0.9, 0.1, 0.14, 0.5, 489.0, 80.0, 650.0, 450.0, 150.0, 150.0, 150.0],
        f_star: 97.588_409,
        x_star: vec![
            0.803_770_3, 0.899_986_0, 0.970_972_4, 0.099_999_52, 0.190_815_4, 0.460_571_7, 574.0803,
            74.080_43, 500.0162, 0.1, 20.234_13, 77.347_55, 0.006_730_683,
        ],
    },
    (
        [0.1, 0.1, 0.1, 1e-4, 0.1, 0.1, 0.1, 0.1, 500.0, 0.1, 1.0, 1e-4, 1e-4],
        [1.0, 1.0, 1.0, 0.1, 0.9, 0.9, 1000.0, 1000.0, 1000.0, 500.0, 150.0, 150.0, 150.0],
    ),
    |x, ce, ci| {
        let (a, b, c, d, e, f) = (0.002, 1.262_626, 1.231_059, 0.034_75, 0.975, 0.009_75);
        let g = [
            x[2] - x[1],
            x[1] - x[0],
            -(x[6] * a) + x[7] * a + 1.0,
            x[10] + x[11] + x[12] - 50.0,
            x[12] - x[9] * b + x[2] * x[9] * c,
            x[4] - x[1] * d - x[1] * x[4] * e + x[1] * x[1] * f,
            x[5] - x[2] * d - x[2] * x[5] * e + x[2] * x[2] * f,
            x[3] - x[0] * d - x[0] * x[3] * e + x[0] * x[0] * f,
            x[11] - x[8] * b + x[1] * x[8] * c,
            x[10] - x[7] * b + x[0] * x[7] * c,
            x[4] * x[6] - x[0] * x[7] - x[3] * x[6] + x[3] * x[7],
            -((x[1] * x[8] + x[4] * x[7] - x[0] * x[7] - x[5] * x[8]) * a) - x[4] - x[5] + 1.0,
            x[1] * x[8] - x[2] * x[9] - x[5] * x[8] - x[1] * 500.0 + x[5] * 500.0 + x[1] * x[9],
            x[1] - (x[1] * x[9] - x[2] * x[9]) * a - 0.9,
            -(x[10] + x[11] + x[12]) + 250.0,
        ];
        for (k, gk) in g.into_iter().enumerate() {
            ci[k] = -gk;
        }
        x[10] + x[11] + x[12]
    }
);

/// A type-erased test problem: the [`NlpProblem`] and its published data.
pub trait HsProblem: NlpProblem + Send {
    /// Published data.
    fn hs_info(&self) -> HsInfo;
}

impl<P: HsDefinition<N>, const N: usize> HsProblem for Hs<P, N> {
    fn hs_info(&self) -> HsInfo {
        P::info()
    }
}

/// All problems of the validation set, in order.
pub fn all() -> Vec<Box<dyn HsProblem>> {
    vec![
        Box::new(Hs::<Hs006, 2>::new()),
        Box::new(Hs::<Hs007, 2>::new()),
        Box::new(Hs::<Hs014, 2>::new()),
        Box::new(Hs::<Hs021, 2>::new()),
        Box::new(Hs::<Hs028, 3>::new()),
        Box::new(Hs::<Hs035, 3>::new()),
        Box::new(Hs::<Hs040, 4>::new()),
        Box::new(Hs::<Hs044, 4>::new()),
        Box::new(Hs::<Hs071, 4>::new()),
        Box::new(Hs::<Hs076, 4>::new()),
    ]
}
