//! Fleets: several vehicles that share one final time and, in the VMC family,
//! one prey, with minimum separations between pairs of them.
//!
//! Each vehicle is a [`Problem`] of its own (model, boundary conditions,
//! bounds, obstacles, cost) with a fixed reference point. Under motion
//! camouflage vehicle `i` is at `r_i = R_i + v_i (r_p − R_i)` (Eq. 2.1) with
//! the shared prey `r_p`: the phantom track of Ch. 6 (one phantom, a radar
//! per aircraft), or a formation whose members hide behind one point. The
//! cost is the sum of the vehicles' costs. A single vehicle is an ordinary
//! [`Problem`]; a fleet has at least two.
//!
//! In the plane two vehicles' lines of sight through one prey meet wherever
//! they are not parallel, so any pair of paths has a prey (away from parallel
//! lines): the VMC fleet's optimum approaches the full-space optimum of the
//! same fleet (solved by the baseline) as the nodes grow. In three dimensions
//! the shared prey is a real restriction.

use serde::{Deserialize, Serialize};

use crate::model::Model;
use crate::problem::{FinalTime, Problem, ProblemError};

/// One vehicle of a [`Fleet`]: its problem and its fixed reference point.
#[derive(Debug, Clone)]
pub struct Vehicle<M: Model> {
    /// The vehicle's problem; every vehicle of a fleet has the same initial
    /// time and [`FinalTime`].
    pub problem: Problem<M>,
    /// The vehicle's reference point `R_i` (`n_a` entries): the radar of
    /// Ch. 6. Used by the VMC family; the baseline ignores it.
    pub reference: Vec<f64>,
}

/// A minimum distance between two vehicles at every time:
/// `‖r_a(t) − r_b(t)‖ ≥ distance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Separation {
    /// The two vehicles, by index in the fleet.
    pub vehicles: [usize; 2],
    /// The minimum distance (positive), in position units.
    pub distance: f64,
}

/// Several vehicles solved together (module docs).
#[derive(Debug, Clone)]
pub struct Fleet<M: Model> {
    vehicles: Vec<Vehicle<M>>,
    separations: Vec<Separation>,
}

impl<M: Model> Fleet<M> {
    /// A fleet of `vehicles`, without separations.
    ///
    /// # Errors
    ///
    /// [`ProblemError`] naming the field: fewer than two vehicles, vehicles
    /// with different position dimensions, initial times or final times, or a
    /// reference point of the wrong length or not finite.
    pub fn new(vehicles: Vec<Vehicle<M>>) -> Result<Self, ProblemError> {
        if vehicles.len() < 2 {
            return Err(ProblemError::Invalid {
                field: "vehicles".into(),
                reason: format!(
                    "a fleet needs at least two vehicles (got {}); solve one as a Problem",
                    vehicles.len()
                ),
            });
        }
        let first = &vehicles[0].problem;
        let na = first.dims().n_a;
        for (i, v) in vehicles.iter().enumerate() {
            let p = &v.problem;
            if p.dims().n_a != na {
                return Err(ProblemError::Dimension {
                    field: format!("vehicles[{i}].problem.model.n_a"),
                    expected: na,
                    got: p.dims().n_a,
                });
            }
            if p.t0() != first.t0() {
                return Err(ProblemError::Invalid {
                    field: format!("vehicles[{i}].problem.t0"),
                    reason: format!("must equal vehicles[0]'s ({})", first.t0()),
                });
            }
            if p.final_time() != first.final_time() {
                return Err(ProblemError::Invalid {
                    field: format!("vehicles[{i}].problem.final_time"),
                    reason: format!(
                        "the vehicles share one final time: must equal vehicles[0]'s ({:?})",
                        first.final_time()
                    ),
                });
            }
            if v.reference.len() != na {
                return Err(ProblemError::Dimension {
                    field: format!("vehicles[{i}].reference"),
                    expected: na,
                    got: v.reference.len(),
                });
            }
            if let Some(c) = v.reference.iter().position(|x| !x.is_finite()) {
                return Err(ProblemError::NonFinite {
                    field: format!("vehicles[{i}].reference[{c}]"),
                    value: v.reference[c],
                });
            }
        }
        Ok(Self {
            vehicles,
            separations: Vec::new(),
        })
    }

    /// Adds `‖r_a − r_b‖ ≥ distance` between vehicles `a` and `b`.
    ///
    /// # Errors
    ///
    /// [`ProblemError`] naming `separations[j]` for an index out of range, a
    /// vehicle paired with itself or a distance that is not positive and
    /// finite.
    pub fn separation(mut self, a: usize, b: usize, distance: f64) -> Result<Self, ProblemError> {
        let field = format!("separations[{}]", self.separations.len());
        let n = self.vehicles.len();
        if a >= n || b >= n || a == b {
            return Err(ProblemError::Invalid {
                field: format!("{field}.vehicles"),
                reason: format!("needs two different vehicles of 0..{n} (got [{a}, {b}])"),
            });
        }
        if !(distance.is_finite() && distance > 0.0) {
            return Err(ProblemError::Invalid {
                field: format!("{field}.distance"),
                reason: format!("must be positive and finite (got {distance})"),
            });
        }
        self.separations.push(Separation {
            vehicles: [a, b],
            distance,
        });
        Ok(self)
    }

    /// The vehicles, in order.
    pub fn vehicles(&self) -> &[Vehicle<M>] {
        &self.vehicles
    }

    /// The separations, in order.
    pub fn separations(&self) -> &[Separation] {
        &self.separations
    }

    /// The shared final time (vehicle 0's, which every vehicle has).
    pub fn final_time(&self) -> FinalTime {
        self.vehicles[0].problem.final_time()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::DoubleIntegrator;
    use crate::problem::Cost;

    fn vehicle(start: [f64; 2], goal: [f64; 2], tf: FinalTime) -> Vehicle<DoubleIntegrator> {
        let problem = Problem::builder(DoubleIntegrator::new(2).unwrap())
            .final_time(tf)
            .cost(Cost::control_effort(vec![1.0, 1.0]))
            .initial_position(start.to_vec())
            .final_position(goal.to_vec())
            .build()
            .unwrap();
        Vehicle {
            problem,
            reference: vec![0.0, -10.0],
        }
    }

    #[test]
    fn bad_fleets_are_named_errors() {
        let a = vehicle([0.0, 0.0], [1.0, 0.0], FinalTime::Fixed(1.0));
        let one = Fleet::new(vec![a.clone()]).unwrap_err();
        assert!(one.to_string().contains("vehicles"), "{one}");
        let b = vehicle([0.0, 1.0], [1.0, 1.0], FinalTime::Fixed(2.0));
        let tf = Fleet::new(vec![a.clone(), b]).unwrap_err();
        assert!(
            tf.to_string().contains("vehicles[1].problem.final_time"),
            "{tf}"
        );
        let mut c = vehicle([0.0, 1.0], [1.0, 1.0], FinalTime::Fixed(1.0));
        c.reference = vec![0.0];
        let r = Fleet::new(vec![a.clone(), c.clone()]).unwrap_err();
        assert!(r.to_string().contains("vehicles[1].reference"), "{r}");
        c.reference = vec![0.0, f64::NAN];
        let r = Fleet::new(vec![a.clone(), c.clone()]).unwrap_err();
        assert!(r.to_string().contains("vehicles[1].reference[1]"), "{r}");
        c.reference = vec![5.0, 5.0];
        let fleet = Fleet::new(vec![a, c]).unwrap();
        let same = fleet.clone().separation(1, 1, 0.5).unwrap_err();
        assert!(
            same.to_string().contains("separations[0].vehicles"),
            "{same}"
        );
        let out = fleet.clone().separation(0, 2, 0.5).unwrap_err();
        assert!(out.to_string().contains("separations[0].vehicles"), "{out}");
        let d = fleet.clone().separation(0, 1, -1.0).unwrap_err();
        assert!(d.to_string().contains("separations[0].distance"), "{d}");
        let ok = fleet.separation(0, 1, 0.5).unwrap();
        assert_eq!(ok.separations().len(), 1);
    }
}
