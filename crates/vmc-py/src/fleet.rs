//! Bindings of fleets: several problems of one model solved together, with
//! one final time (and, in the VMC family, one prey) and separations.

use pyo3::prelude::*;
use vmc_core::fleet::{Fleet, Vehicle};
use vmc_core::model::Model;
use vmc_core::nlp::Interrupt;
use vmc_core::problem::Problem;
use vmc_core::transcribe::{
    FleetMethod, FleetSolution, SolveOptions, TranscribeError, solve_fleet as core_solve,
};

use crate::error::{invalid_at, py_err, solver_error};
use crate::interrupt::detach_interruptible;
use crate::ocp::{AnyProblem, PyProblem, PySolution, parse_options, status_name};

/// A solved (or not) fleet: the status, the sum of the costs, each vehicle's
/// solution and each separation's check.
#[pyclass(name = "FleetSolution", module = "vmc._vmc", frozen)]
pub struct PyFleetSolution {
    inner: FleetSolution,
}

#[pymethods]
impl PyFleetSolution {
    /// `baseline`, `vmc` or `bvmc`.
    #[getter]
    fn method(&self) -> &str {
        &self.inner.method
    }
    /// Status name (see `vmc.Status`).
    #[getter]
    fn status(&self) -> String {
        status_name(self.inner.status)
    }
    /// The SQP converged and every check passed.
    #[getter]
    fn success(&self) -> bool {
        self.inner.is_success()
    }
    /// The solver's message, or the failed check.
    #[getter]
    fn message(&self) -> &str {
        &self.inner.message
    }
    /// The fleet's cost: the sum of the vehicles'.
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }
    /// The shared final time.
    #[getter]
    fn tf(&self) -> f64 {
        self.inner.tf
    }
    /// Each vehicle's solution, in order.
    #[getter]
    fn vehicles(&self) -> Vec<PySolution> {
        self.inner
            .vehicles
            .iter()
            .map(|s| PySolution {
                inner: s.clone(),
                attempts: None,
            })
            .collect()
    }
    /// The separations' checks as JSON (a list of objects).
    fn separations_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.separations).map_err(solver_error)
    }
    fn __repr__(&self) -> String {
        format!(
            "FleetSolution(method={}, status={}, vehicles={}, cost={}, tf={})",
            self.inner.method,
            status_name(self.inner.status),
            self.inner.vehicles.len(),
            self.inner.cost,
            self.inner.tf
        )
    }
}

/// The fleet of `problems` (one model) with `references` and `separations`.
fn fleet_of<M: Model + Clone>(
    problems: Vec<Problem<M>>,
    references: Vec<Vec<f64>>,
    separations: &[(usize, usize, f64)],
) -> PyResult<Fleet<M>> {
    let vehicles = problems
        .into_iter()
        .zip(references)
        .map(|(problem, reference)| Vehicle { problem, reference })
        .collect();
    let mut fleet = py_err(Fleet::new(vehicles))?;
    for &(a, b, d) in separations {
        fleet = py_err(fleet.separation(a, b, d))?;
    }
    Ok(fleet)
}

/// All problems of the model of the first, or an error naming the first that
/// is not.
macro_rules! same_model {
    ($problems:expr, $variant:ident) => {
        $problems
            .iter()
            .enumerate()
            .map(|(i, p)| match p {
                AnyProblem::$variant(p) => Ok(p.clone()),
                _ => Err(invalid_at(
                    format!("vehicles[{i}].problem.model"),
                    "every vehicle of a fleet has the model of vehicles[0]",
                )),
            })
            .collect::<PyResult<Vec<_>>>()?
    };
}

fn run<M: Model + Clone>(
    py: Python<'_>,
    method: FleetMethod,
    fleet: Fleet<M>,
    nodes: usize,
    mut options: SolveOptions,
) -> PyResult<FleetSolution> {
    let interrupt = Interrupt::new();
    options.sqp.interrupt = interrupt.clone();
    py_err::<_, TranscribeError>(detach_interruptible(py, &interrupt, move || {
        core_solve(&method, &fleet, nodes, &options)
    })?)
}

/// Solves a fleet: `problems[i]` with reference point `references[i]`,
/// `method` the core's `FleetMethod` as JSON, `separations` triples
/// `(a, b, distance)`. The GIL is released while solving.
#[pyfunction]
#[pyo3(signature = (problems, references, method, nodes, *, separations = Vec::new(), options = None))]
pub fn solve_fleet(
    py: Python<'_>,
    problems: Vec<PyRef<'_, PyProblem>>,
    references: Vec<Vec<f64>>,
    method: &str,
    nodes: usize,
    separations: Vec<(usize, usize, f64)>,
    options: Option<&str>,
) -> PyResult<PyFleetSolution> {
    let method: FleetMethod = serde_json::from_str(method).map_err(|e| invalid_at("method", e))?;
    let options = parse_options(options)?;
    if references.len() != problems.len() {
        return Err(invalid_at(
            "references",
            format!(
                "needs one reference per vehicle ({}, got {})",
                problems.len(),
                references.len()
            ),
        ));
    }
    let problems: Vec<AnyProblem> = problems.iter().map(|p| p.inner.clone()).collect();
    let inner = match problems.first() {
        None => {
            return Err(invalid_at(
                "vehicles",
                "a fleet needs at least two vehicles (got 0)",
            ));
        }
        Some(AnyProblem::DoubleIntegrator(_)) => {
            let fleet = fleet_of(
                same_model!(problems, DoubleIntegrator),
                references,
                &separations,
            )?;
            run(py, method, fleet, nodes, options)?
        }
        Some(AnyProblem::Unicycle(_)) => {
            let fleet = fleet_of(same_model!(problems, Unicycle), references, &separations)?;
            run(py, method, fleet, nodes, options)?
        }
        Some(AnyProblem::Boat(_)) => {
            let fleet = fleet_of(same_model!(problems, Boat), references, &separations)?;
            run(py, method, fleet, nodes, options)?
        }
    };
    Ok(PyFleetSolution { inner })
}

/// Registers the classes and functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyFleetSolution>()?;
    m.add_function(wrap_pyfunction!(solve_fleet, m)?)?;
    Ok(())
}
