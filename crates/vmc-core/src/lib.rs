//! # vmc-core
//!
//! Rapid nonlinear constrained trajectory optimization by Virtual Motion
//! Camouflage (VMC), after the dissertation this project is built from.
//!
//! The crate is layered; each module depends only on the ones listed before it:
//!
//! 1. [`collocation`] — Legendre–Gauss–Lobatto nodes, weights, the
//!    differentiation matrix and barycentric interpolation (Sec. 2.2).
//!    [`mesh`] — intervals of LGL rules and the piecewise interpolant on them.
//! 2. [`bspline`] — clamped uniform B-spline bases and their derivatives (Sec. 5.2).
//! 3. [`mc`] — the motion-camouflage rule and its time derivatives (Eqs. 2.1, 3.1–3.4).
//! 4. [`nlp`] — the nonlinear program and the SQP solver on Clarabel (Sec. 2.4).
//! 5. [`geometry`] — obstacles as parry shapes, signed distances, dense checks.
//! 6. [`model`] — vehicle dynamics and their flat (differential-inclusion) maps (Sec. 2.3).
//! 7. [`problem`] — the optimal-control problem P1: cost, boundary conditions,
//!    bounds, obstacles, fixed or free final time (Sec. 2.4).
//!    [`fleet`] — several vehicles sharing one final time (and prey), with
//!    separations between them.
//! 8. [`solution`] — what every method returns: nodal values, multipliers, solver
//!    statistics, dimensions, dense checks and interpolation; JSON.
//! 9. [`transcribe`] — methods turning a problem into an NLP (the LGL baseline,
//!    Sec. 3.4; polynomial VMC, Ch. 3), initial guesses and multi-start solves;
//!    on top of them sequential VMC (Ch. 4) and the full-space optimality check
//!    of Lemma 3.7.
//! 10. [`scenarios`] — the dissertation's problems with their numbers (Breakwell,
//!     the minimum-time robot of Sec. 8.2) and seeded random obstacle fields.
//! 11. [`batch`] — many solves at once on every core, each isolated, in input order.
#![deny(missing_docs)]

pub mod batch;
pub mod bspline;
pub mod collocation;
pub mod fleet;
pub mod geometry;
pub mod lvlh;
pub mod mc;
pub mod mesh;
pub mod model;
pub mod nlp;
pub mod phantom;
pub mod problem;
pub mod route;
pub mod scenarios;
pub mod solution;
pub mod transcribe;
