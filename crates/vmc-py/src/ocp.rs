//! Bindings of the optimal-control layer: problems, scenarios, `solve`, solutions.
//!
//! Problems arrive as a JSON spec built by `python/vmc/problem.py`; the core's
//! serde types and the problem builder validate it, so every error names the
//! field exactly as the Rust API does. The problem keeps its concrete model
//! type so the transcription's hot loops stay monomorphized.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use serde::Deserialize;
use vmc_core::geometry::{Obstacle, ObstacleSpec, Obstacles};
use vmc_core::model::{AnyModel, Boat, Bound as ValueBound, DoubleIntegrator, Model, Unicycle};
use vmc_core::nlp::{Interrupt, Status};
use vmc_core::problem::{Cost, FinalTime, Problem, ProblemBuilder};
use vmc_core::scenarios::{self, RobotCase, SnellTarget};
use vmc_core::solution::Solution;
use vmc_core::transcribe::{
    self, Baseline, Bvmc, Candidate, CertifySettings, Guess, Sequential, SolveOptions,
    TranscribeError, Transcription, Vmc, route_candidates, route_guesses, solve_candidates,
};

use crate::error::{
    Rejected, Value, geometry_within, invalid_at, py_err, solve_failed, solver_error,
};
use crate::interrupt::detach_interruptible;

/// A problem with its concrete model type.
#[derive(Clone)]
pub enum AnyProblem {
    /// Double integrator in 1–3 dimensions.
    DoubleIntegrator(Problem<DoubleIntegrator>),
    /// Two-wheel unicycle robot.
    Unicycle(Problem<Unicycle>),
    /// Boat in a current.
    Boat(Problem<Boat>),
}

macro_rules! with_problem {
    ($p:expr, $x:ident => $body:expr) => {
        match $p {
            AnyProblem::DoubleIntegrator($x) => $body,
            AnyProblem::Unicycle($x) => $body,
            AnyProblem::Boat($x) => $body,
        }
    };
}

/// The JSON spec of a problem (mirrors [`ProblemBuilder`]).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProblemSpec {
    model: AnyModel,
    #[serde(default)]
    t0: Option<f64>,
    #[serde(default)]
    final_time: Option<FinalTimeSpec>,
    #[serde(default)]
    cost: Option<Cost>,
    #[serde(default)]
    initial_position: Option<Vec<f64>>,
    #[serde(default)]
    initial_velocity: Option<Vec<f64>>,
    #[serde(default)]
    initial_heading: Option<f64>,
    #[serde(default)]
    final_position: Option<Vec<f64>>,
    #[serde(default)]
    final_drift: Option<Vec<f64>>,
    #[serde(default)]
    final_velocity: Option<Vec<f64>>,
    #[serde(default)]
    final_heading: Option<f64>,
    #[serde(default)]
    state_bounds: Option<Vec<(Option<f64>, Option<f64>)>>,
    #[serde(default)]
    control_bounds: Option<Vec<(Option<f64>, Option<f64>)>>,
    #[serde(default)]
    obstacles: Vec<serde_json::Value>,
    #[serde(default)]
    vehicle_radius: f64,
}

/// The final time: `fixed`, or free from `guess` within `[lower, upper]`
/// (JSON has no infinity: a missing bound is unbounded).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FinalTimeSpec {
    fixed: Option<f64>,
    guess: Option<f64>,
    lower: Option<f64>,
    upper: Option<f64>,
}

impl FinalTimeSpec {
    fn to_core(&self) -> FinalTime {
        match self.fixed {
            Some(tf) => FinalTime::Fixed(tf),
            None => FinalTime::Free {
                guess: self.guess.unwrap_or(1.0),
                lower: self.lower.unwrap_or(f64::NEG_INFINITY),
                upper: self.upper.unwrap_or(f64::INFINITY),
            },
        }
    }
}

fn bounds(field: &str, pairs: &[(Option<f64>, Option<f64>)]) -> PyResult<Vec<ValueBound>> {
    pairs
        .iter()
        .enumerate()
        .map(|(i, &(lo, hi))| {
            let (lo, hi) = (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY));
            py_err(ValueBound::new(&format!("{field}[{i}]"), lo, hi))
        })
        .collect()
}

fn build<M: Model>(mut b: ProblemBuilder<M>, spec: &ProblemSpec) -> PyResult<Problem<M>> {
    if let Some(t0) = spec.t0 {
        b = b.t0(t0);
    }
    if let Some(tf) = &spec.final_time {
        b = b.final_time(tf.to_core());
    }
    if let Some(cost) = &spec.cost {
        b = b.cost(cost.clone());
    }
    if let Some(p) = &spec.initial_position {
        b = b.initial_position(p.clone());
    }
    if let Some(v) = &spec.initial_velocity {
        b = b.initial_velocity(v.clone());
    }
    if let Some(theta) = spec.initial_heading {
        b = b.initial_heading(theta);
    }
    match (&spec.final_position, &spec.final_drift) {
        (Some(p), Some(w)) => b = b.final_moving_target(p.clone(), w.clone()),
        (Some(p), None) => b = b.final_position(p.clone()),
        (None, Some(_)) => return Err(invalid_at("final_target", "a drift needs a position")),
        (None, None) => {}
    }
    if let Some(v) = &spec.final_velocity {
        b = b.final_velocity(v.clone());
    }
    if let Some(theta) = spec.final_heading {
        b = b.final_heading(theta);
    }
    if let Some(sb) = &spec.state_bounds {
        b = b.state_bounds(bounds("state_bounds", sb)?);
    }
    if let Some(cb) = &spec.control_bounds {
        b = b.control_bounds(bounds("control_bounds", cb)?);
    }
    let mut obstacles = Vec::with_capacity(spec.obstacles.len());
    for (i, value) in spec.obstacles.iter().enumerate() {
        let field = format!("obstacles[{i}]");
        let o: ObstacleSpec =
            serde_json::from_value(value.clone()).map_err(|e| invalid_at(&field, e))?;
        obstacles.push(Obstacle::new(o).map_err(|e| geometry_within(&field, &e))?);
    }
    b = b.obstacles(py_err(Obstacles::new(obstacles, spec.vehicle_radius))?);
    py_err(b.build())
}

/// A validated optimal-control problem (P1, Sec. 2.4).
#[pyclass(name = "Problem", module = "vmc._vmc", frozen)]
pub struct PyProblem {
    pub inner: AnyProblem,
}

#[pymethods]
impl PyProblem {
    /// Builds a problem from its JSON spec (see `vmc.Problem`).
    #[new]
    fn new(spec: &str) -> PyResult<Self> {
        let spec: ProblemSpec = serde_json::from_str(spec).map_err(|e| invalid_at("problem", e))?;
        let inner = match spec.model.clone() {
            AnyModel::DoubleIntegrator(m) => {
                AnyProblem::DoubleIntegrator(build(Problem::builder(m), &spec)?)
            }
            AnyModel::Unicycle(m) => AnyProblem::Unicycle(build(Problem::builder(m), &spec)?),
            AnyModel::Boat(m) => AnyProblem::Boat(build(Problem::builder(m), &spec)?),
        };
        Ok(Self { inner })
    }

    /// The validated problem as JSON (model, times, cost, conditions, bounds,
    /// obstacles) in the schema `problem_from_dict` reads back.
    fn to_json(&self) -> PyResult<String> {
        crate::spec::problem_to_dict_json(&self.inner)
    }

    /// Pickles through the JSON form (every number round-trips exactly).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let rebuild = py.import("vmc._vmc")?.getattr("problem_from_dict")?;
        Ok((rebuild, (self.to_json()?,)))
    }

    fn __repr__(&self) -> String {
        with_problem!(&self.inner, p => {
            let d = p.dims();
            format!(
                "Problem(model={}, n_x={}, n_u={}, final_time={:?}, obstacles={})",
                model_name(&self.inner), d.n_x, d.n_u, p.final_time(), p.obstacles().len()
            )
        })
    }
}

fn model_name(p: &AnyProblem) -> &'static str {
    match p {
        AnyProblem::DoubleIntegrator(_) => "double_integrator",
        AnyProblem::Unicycle(_) => "unicycle",
        AnyProblem::Boat(_) => "boat",
    }
}

/// Breakwell's problem with state constraint x ≤ l (SCENARIOS.md).
#[pyfunction]
pub fn scenario_breakwell(l: f64) -> PyResult<PyProblem> {
    Ok(PyProblem {
        inner: AnyProblem::DoubleIntegrator(py_err(scenarios::breakwell(l))?),
    })
}

/// The analytic optimum J*(l) of Breakwell's problem.
#[pyfunction]
pub fn breakwell_optimum(l: f64) -> f64 {
    scenarios::breakwell_optimum(l)
}

/// The minimum-time robot of Sec. 8.2, Case 1, 2 or 3.
#[pyfunction]
pub fn scenario_robot(case: usize) -> PyResult<PyProblem> {
    let case = RobotCase::from_number(case).ok_or_else(|| {
        PyErr::from(
            Rejected::message(format!("case = {case}: expected 1, 2 or 3"))
                .field("case")
                .expected(Value::Range(Some(1), Some(3)))
                .got(Value::count(case)),
        )
    })?;
    Ok(PyProblem {
        inner: AnyProblem::Unicycle(py_err(scenarios::robot(case))?),
    })
}

/// Snell's river of Sec. 8.1 (Boat model, moving target, one obstacle); the
/// target's sign corrected as SCENARIOS.md describes unless `printed_sign`.
#[pyfunction]
#[pyo3(signature = (printed_sign = false))]
pub fn scenario_snell(printed_sign: bool) -> PyResult<PyProblem> {
    let target = if printed_sign {
        SnellTarget::Printed
    } else {
        SnellTarget::Corrected
    };
    Ok(PyProblem {
        inner: AnyProblem::Boat(py_err(scenarios::snell(target))?),
    })
}

/// The method spec (JSON) chosen in Python.
#[derive(Clone, Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub(crate) enum MethodSpec {
    Baseline,
    Vmc(Vmc),
    Sequential(Sequential),
    Bvmc(Bvmc),
}

fn run<M: Model + Clone + Send + Sync, T: Transcription<M> + Sync>(
    method: &T,
    problem: &Problem<M>,
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
    multistart: usize,
) -> Result<(Solution, Option<String>), TranscribeError> {
    if multistart > 0 {
        // The `multistart` best routes, in parallel; a guess of the user's
        // first, where it is not the default (the best route) itself.
        let mut candidates = Vec::new();
        if *guess != Guess::Route {
            candidates.push(Candidate {
                guess: guess.clone(),
                lower_bound: None,
            });
        }
        candidates.extend(route_candidates(problem, multistart));
        let ms = solve_candidates(method, problem, nodes, &candidates, options)?;
        // Serializing plain numbers and strings cannot fail (serde_json writes
        // non-finite numbers as null).
        let attempts = serde_json::to_string(&ms.attempts).ok();
        // The best attempt is refined, not every one.
        let best = match &options.refine {
            Some(r) => transcribe::refine_solution(problem, ms.best, options, r)?,
            None => ms.best,
        };
        Ok((best, attempts))
    } else {
        transcribe::solve(method, problem, nodes, guess, options).map(|s| (s, None))
    }
}

/// Sequential VMC: the first run over the guess (and the best routes, with
/// `multistart`), then the improving iterations.
fn run_sequential<M: Model + Clone>(
    method: &Sequential,
    problem: &Problem<M>,
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
    multistart: usize,
) -> Result<(Solution, Option<String>), TranscribeError> {
    let mut guesses = Vec::new();
    if *guess != Guess::Route || multistart == 0 {
        guesses.push(guess.clone());
    }
    if multistart > 0 {
        guesses.extend(route_guesses(problem, multistart));
    }
    method
        .solve(problem, nodes, &guesses, options)
        .map(|s| (s, None))
}

/// Solves one problem with one method: the single path of `solve` and of
/// every item of `solve_many`, so that the two agree to the bit.
pub(crate) fn run_method(
    method: &MethodSpec,
    problem: &AnyProblem,
    nodes: usize,
    guess: &Guess,
    options: &SolveOptions,
    multistart: usize,
) -> Result<(Solution, Option<String>), TranscribeError> {
    match method {
        MethodSpec::Baseline => {
            with_problem!(problem, p => run(&Baseline::default(), p, nodes, guess, options, multistart))
        }
        MethodSpec::Vmc(vmc) => {
            with_problem!(problem, p => run(vmc, p, nodes, guess, options, multistart))
        }
        MethodSpec::Sequential(seq) => {
            with_problem!(problem, p => run_sequential(seq, p, nodes, guess, options, multistart))
        }
        MethodSpec::Bvmc(bvmc) => {
            with_problem!(problem, p => run(bvmc, p, nodes, guess, options, multistart))
        }
    }
}

/// Parses a method spec (JSON), naming `field` in the error.
pub(crate) fn parse_method(field: &str, json: &str) -> PyResult<MethodSpec> {
    serde_json::from_str(json).map_err(|e| invalid_at(field, e))
}

/// Parses a guess spec (JSON); `None` is the default, the best route.
pub(crate) fn parse_guess(field: &str, json: Option<&str>) -> PyResult<Guess> {
    match json {
        Some(g) => serde_json::from_str(g).map_err(|e| invalid_at(field, e)),
        None => Ok(Guess::Route),
    }
}

/// Parses the solve options (JSON); `None` is the default.
pub(crate) fn parse_options(json: Option<&str>) -> PyResult<SolveOptions> {
    match json {
        Some(o) => serde_json::from_str(o).map_err(|e| invalid_at("options", e)),
        None => Ok(SolveOptions::default()),
    }
}

/// The core's default `SolveOptions` as JSON (infinite limits as `null`), so
/// that Python's typed options read their defaults from the core.
#[pyfunction]
pub fn default_solve_options() -> PyResult<String> {
    serde_json::to_string(&SolveOptions::default())
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("default options: {e}")))
}

/// Transcribes and solves a problem; the GIL is released while solving. With
/// `raise_on_failure`, a solution that is not a success raises `SolverError`
/// carrying it.
#[pyfunction]
#[pyo3(signature = (problem, method, nodes, *, guess = None, options = None, multistart = 0, raise_on_failure = false))]
#[allow(clippy::too_many_arguments)]
pub fn solve(
    py: Python<'_>,
    problem: &PyProblem,
    method: &str,
    nodes: usize,
    guess: Option<&str>,
    options: Option<&str>,
    multistart: usize,
    raise_on_failure: bool,
) -> PyResult<PySolution> {
    let method = parse_method("method", method)?;
    let guess = parse_guess("guess", guess)?;
    let mut options = parse_options(options)?;
    let interrupt = Interrupt::new();
    options.sqp.interrupt = interrupt.clone();
    let inner = problem.inner.clone();
    let (solution, attempts) = py_err(detach_interruptible(py, &interrupt, move || {
        run_method(&method, &inner, nodes, &guess, &options, multistart)
    })?)?;
    if raise_on_failure && !solution.is_success() {
        let status = status_name(solution.status);
        let message = format!("{status}: {}", solution.message);
        let solution = Py::new(
            py,
            PySolution {
                inner: solution,
                attempts,
            },
        )?;
        return Err(solve_failed(py, message, status, solution.into_any()));
    }
    Ok(PySolution {
        inner: solution,
        attempts,
    })
}

/// The full-space optimality check of Lemma 3.7 of `solution` against
/// `problem`; `settings` is the core's `CertifySettings` as JSON. Returns the
/// certificate as JSON.
#[pyfunction]
#[pyo3(signature = (problem, solution, *, settings = None))]
pub fn certify(
    py: Python<'_>,
    problem: &PyProblem,
    solution: &PySolution,
    settings: Option<&str>,
) -> PyResult<String> {
    let settings: CertifySettings = match settings {
        Some(s) => serde_json::from_str(s).map_err(|e| invalid_at("settings", e))?,
        None => CertifySettings::default(),
    };
    let inner = problem.inner.clone();
    let sol = solution.inner.clone();
    let certificate = py_err(
        py.detach(move || with_problem!(&inner, p => transcribe::certify(p, &sol, &settings))),
    )?;
    serde_json::to_string(&certificate).map_err(solver_error)
}

/// A solved (or not converged) trajectory: arrays at the nodes, status, statistics.
#[pyclass(name = "Solution", module = "vmc._vmc", frozen)]
pub struct PySolution {
    pub inner: Solution,
    pub(crate) attempts: Option<String>,
}

fn rows_to_numpy<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> Bound<'py, PyArray2<f64>> {
    let ncols = rows.first().map_or(0, Vec::len);
    Array2::from_shape_fn((rows.len(), ncols), |(i, j)| rows[i][j]).into_pyarray(py)
}

#[pymethods]
impl PySolution {
    /// The method that produced it.
    #[getter]
    fn method(&self) -> &str {
        &self.inner.method
    }
    /// Status name (see `vmc.Status`).
    #[getter]
    fn status(&self) -> String {
        status_name(self.inner.status)
    }
    /// Solved or solved to acceptable tolerance, and within the dense
    /// check's tolerance between the nodes.
    #[getter]
    fn success(&self) -> bool {
        self.inner.is_success()
    }
    /// The SQP converged at the nodes (a success, or `ViolatedBetweenNodes`).
    #[getter]
    fn converged_at_nodes(&self) -> bool {
        self.inner.converged_at_nodes()
    }
    /// Detail of the status.
    #[getter]
    fn message(&self) -> &str {
        &self.inner.message
    }
    /// Cost J.
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }
    /// Final time.
    #[getter]
    fn tf(&self) -> f64 {
        self.inner.tf
    }
    /// Node times, shape (nodes,).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.times)
    }
    /// States at the nodes, shape (nodes, n_x).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.states)
    }
    /// Controls at the nodes, shape (nodes, n_u).
    #[getter]
    fn controls<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.controls)
    }
    /// Positions at the nodes, shape (nodes, n_a).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.positions)
    }
    /// Velocities (position rates) at the nodes, shape (nodes, n_a).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows_to_numpy(py, &self.inner.velocities)
    }
    /// State names.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.inner.state_names.clone()
    }
    /// Control names.
    #[getter]
    fn control_names(&self) -> Vec<String> {
        self.inner.control_names.clone()
    }
    /// The multistart attempts as JSON, if several guesses were tried.
    #[getter]
    fn attempts_json(&self) -> Option<String> {
        self.attempts.clone()
    }
    /// States and controls interpolated at `times` (the nodes' Lagrange polynomial).
    #[allow(clippy::type_complexity)]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        times: Vec<f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let samples = py_err(self.inner.sample(&times))?;
        let states: Vec<Vec<f64>> = samples.iter().map(|s| s.state.clone()).collect();
        let controls: Vec<Vec<f64>> = samples.iter().map(|s| s.control.clone()).collect();
        Ok((rows_to_numpy(py, &states), rows_to_numpy(py, &controls)))
    }
    /// The whole solution as JSON.
    fn to_json(&self) -> PyResult<String> {
        self.inner.to_json().map_err(solver_error)
    }
    /// Pickles through the JSON form (every number round-trips exactly).
    #[allow(clippy::type_complexity)]
    fn __reduce__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (String, Option<String>))> {
        let rebuild = py.import("vmc._vmc")?.getattr("solution_from_json")?;
        Ok((rebuild, (self.to_json()?, self.attempts.clone())))
    }
    fn __repr__(&self) -> String {
        format!(
            "Solution(method={:?}, status={:?}, cost={}, tf={}, nodes={})",
            self.inner.method,
            self.inner.status,
            self.inner.cost,
            self.inner.tf,
            self.inner.times.len()
        )
    }
}

/// A problem from its `Problem.to_dict()` form as JSON (see `vmc.Problem.from_dict`).
#[pyfunction]
pub fn problem_from_dict(json: &str) -> PyResult<PyProblem> {
    Ok(PyProblem {
        inner: crate::spec::problem_from_dict_json(json)?,
    })
}

/// A solution from its JSON form (`Solution.to_json`) and the multistart attempts.
#[pyfunction]
#[pyo3(signature = (json, attempts = None))]
pub fn solution_from_json(json: &str, attempts: Option<String>) -> PyResult<PySolution> {
    let inner = Solution::from_json(json).map_err(|e| invalid_at("solution", e))?;
    check_node_arrays(&inner)?;
    Ok(PySolution { inner, attempts })
}

/// The core reads a solution's node arrays by index (to sample it, and here to
/// hand them to numpy), so one read from JSON must have one row per node time
/// and rows of one width, or it would panic.
fn check_node_arrays(s: &Solution) -> PyResult<()> {
    let nodes = s.times.len();
    for (name, rows) in [
        ("states", &s.states),
        ("controls", &s.controls),
        ("positions", &s.positions),
        ("velocities", &s.velocities),
    ] {
        if rows.len() != nodes {
            return Err(Rejected::at(
                format!("solution.{name}"),
                format!("{} rows for {nodes} node times", rows.len()),
            )
            .expected(Value::count(nodes))
            .got(Value::count(rows.len()))
            .into());
        }
        let width = rows.first().map_or(0, Vec::len);
        if let Some(i) = rows.iter().position(|r| r.len() != width) {
            return Err(Rejected::at(
                format!("solution.{name}[{i}]"),
                format!("{} entries, the first row has {width}", rows[i].len()),
            )
            .expected(Value::count(width))
            .got(Value::count(rows[i].len()))
            .into());
        }
    }
    Ok(())
}

/// A seeded random obstacle field for the robot of Sec. 8.2 (the core's
/// `scenarios::random_field`); `settings` is its `RandomField` as JSON.
#[pyfunction]
#[pyo3(signature = (seed, settings = None))]
pub fn scenario_random_field(
    seed: u64,
    settings: Option<&str>,
) -> PyResult<(PyProblem, Vec<Vec<f64>>)> {
    let settings: scenarios::RandomField = match settings {
        Some(s) => serde_json::from_str(s).map_err(|e| invalid_at("random_field", e))?,
        None => scenarios::RandomField::default(),
    };
    let problem = py_err(scenarios::random_field(seed, &settings))?;
    let corridor = py_err(scenarios::random_field_corridor(seed, &settings))?;
    Ok((
        PyProblem {
            inner: AnyProblem::Unicycle(problem),
        },
        corridor.iter().map(|p| p.to_vec()).collect(),
    ))
}

/// A status's name as serde writes it (`Solved`, `ViolatedBetweenNodes`):
/// the values of `vmc.Status`.
pub fn status_name(status: Status) -> String {
    match serde_json::to_value(status) {
        Ok(serde_json::Value::String(name)) => name,
        _ => format!("{status:?}"),
    }
}

/// Registers the classes and functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProblem>()?;
    let names: Vec<String> = Status::ALL.into_iter().map(status_name).collect();
    m.add("STATUS_NAMES", names)?;
    m.add_class::<PySolution>()?;
    m.add_function(wrap_pyfunction!(scenario_breakwell, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_robot, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_snell, m)?)?;
    let waypoints: Vec<Vec<f64>> = scenarios::SNELL_LOOP_WAYPOINTS
        .iter()
        .map(|p| p.to_vec())
        .collect();
    m.add("SNELL_LOOP_WAYPOINTS", waypoints)?;
    m.add("SNELL_REFERENCE", scenarios::SNELL_REFERENCE.to_vec())?;
    m.add(
        "SNELL_BVMC",
        (
            scenarios::SNELL_BVMC_DEGREE,
            scenarios::SNELL_BVMC_CONTROL_POINTS,
        ),
    )?;
    m.add(
        "ROBOT_BVMC_REFERENCE",
        scenarios::ROBOT_BVMC_REFERENCE.to_vec(),
    )?;
    m.add(
        "ROBOT_BVMC",
        (
            scenarios::ROBOT_BVMC_DEGREE,
            scenarios::ROBOT_BVMC_CONTROL_POINTS,
        ),
    )?;
    let vmc_references: Vec<(usize, Vec<f64>)> = RobotCase::ALL
        .iter()
        .map(|c| (c.number(), c.vmc_reference_point().to_vec()))
        .collect();
    m.add("ROBOT_VMC_REFERENCE", vmc_references)?;
    m.add(
        "RENDEZVOUS_SHADOWEE",
        scenarios::RENDEZVOUS_SHADOWEE.to_vec(),
    )?;
    m.add(
        "RENDEZVOUS_REFERENCE",
        scenarios::RENDEZVOUS_REFERENCE.to_vec(),
    )?;
    m.add("RENDEZVOUS_TF", scenarios::RENDEZVOUS_TF)?;
    m.add("RENDEZVOUS_NU_DOT", scenarios::RENDEZVOUS_NU_DOT.to_vec())?;
    m.add_function(wrap_pyfunction!(breakwell_optimum, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(default_solve_options, m)?)?;
    m.add_function(wrap_pyfunction!(certify, m)?)?;
    m.add_function(wrap_pyfunction!(problem_from_dict, m)?)?;
    m.add_function(wrap_pyfunction!(solution_from_json, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_random_field, m)?)?;
    Ok(())
}
