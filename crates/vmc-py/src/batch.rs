//! Binding of the core's batch (`vmc_core::batch`): many solves on every core
//! with the GIL released, one result or one exception per item, in input order.
//!
//! The batch runs on its own thread while the calling thread waits for the
//! items as they finish; between items it takes the GIL for the caller's
//! `on_item` (a progress bar) and to check for Ctrl-C, which cancels the items
//! that have not started and raises `KeyboardInterrupt`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;
use vmc_core::batch::{self, BatchError, BatchSettings};
use vmc_core::nlp::Interrupt;
use vmc_core::solution::Solution;
use vmc_core::transcribe::{Guess, TranscribeError};

use crate::error::{IntoPyErr, Rejected, Value, solver_error};
use crate::ocp::{
    AnyProblem, MethodSpec, PyProblem, PySolution, parse_guess, parse_method, parse_options,
    run_method,
};

/// One item: indices into the (broadcast) lists.
struct Item {
    problem: usize,
    method: usize,
    nodes: usize,
    guess: usize,
}

type Outcome = Result<(Solution, Option<String>), BatchError>;

/// `name` has one entry, or one per problem.
fn broadcast(name: &str, len: usize, n: usize) -> PyResult<()> {
    if len == 1 || len == n {
        Ok(())
    } else {
        Err(Rejected::at(
            name,
            format!("{len} entries for {n} problems (give one, or one per problem)"),
        )
        .expected(Value::Text(format!("1 or {n}")))
        .got(Value::count(len))
        .into())
    }
}

/// The Python object of one item: its solution or its exception.
fn to_py(py: Python<'_>, outcome: Outcome) -> PyResult<Py<PyAny>> {
    match outcome {
        Ok((inner, attempts)) => Ok(Py::new(py, PySolution { inner, attempts })?.into_any()),
        Err(e) => Ok(e.into_py_err().into_value(py).into_any()),
    }
}

/// Solves every problem with its method and node count on `workers` threads.
#[pyfunction]
#[pyo3(signature = (problems, methods, nodes, *, guesses = None, options = None, multistart = 0, workers = 0, on_item = None))]
#[allow(clippy::too_many_arguments)]
pub fn solve_many(
    py: Python<'_>,
    problems: Vec<PyRef<'_, PyProblem>>,
    methods: Vec<String>,
    nodes: Vec<usize>,
    guesses: Option<Vec<Option<String>>>,
    options: Option<&str>,
    multistart: usize,
    workers: usize,
    on_item: Option<Py<PyAny>>,
) -> PyResult<Vec<Py<PyAny>>> {
    let n = problems.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    broadcast("methods", methods.len(), n)?;
    broadcast("nodes", nodes.len(), n)?;
    let guesses = guesses.unwrap_or_else(|| vec![None]);
    broadcast("guesses", guesses.len(), n)?;
    let methods: Vec<MethodSpec> = methods
        .iter()
        .enumerate()
        .map(|(i, m)| parse_method(&format!("methods[{i}]"), m))
        .collect::<PyResult<_>>()?;
    let guesses: Vec<Guess> = guesses
        .iter()
        .enumerate()
        .map(|(i, g)| parse_guess(&format!("guesses[{i}]"), g.as_deref()))
        .collect::<PyResult<_>>()?;
    let mut options = parse_options(options)?;
    // Ctrl-C stops the running items too, at their next SQP iteration.
    let interrupt = Interrupt::new();
    options.sqp.interrupt = interrupt.clone();
    let owned: Vec<AnyProblem> = problems.iter().map(|p| p.inner.clone()).collect();
    drop(problems);
    let pick = |len: usize, i: usize| if len == 1 { 0 } else { i };
    let items: Vec<Item> = (0..n)
        .map(|i| Item {
            problem: i,
            method: pick(methods.len(), i),
            nodes: nodes[pick(nodes.len(), i)],
            guess: pick(guesses.len(), i),
        })
        .collect();
    let settings = BatchSettings { workers };
    let cancel = AtomicBool::new(false);
    let want_items = on_item.is_some();

    let (results, raised) = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<(usize, Option<Outcome>)>();
            let cancel = &cancel;
            let (owned, methods, guesses, options, items) =
                (&owned, &methods, &guesses, &options, &items);
            let driver = scope.spawn(move || {
                batch::map(
                    items,
                    &settings,
                    |_, item: &Item| -> Result<_, TranscribeError> {
                        run_method(
                            &methods[item.method],
                            &owned[item.problem],
                            item.nodes,
                            &guesses[item.guess],
                            options,
                            multistart,
                        )
                    },
                    |p| {
                        // The caller's callback sees a copy; the batch keeps the original.
                        let copy = want_items.then(|| p.result.clone());
                        let _ = tx.send((p.index, copy));
                    },
                    Some(cancel),
                )
            });
            let mut raised: Option<PyErr> = None;
            loop {
                let message = rx.recv_timeout(Duration::from_millis(100));
                if matches!(message, Err(mpsc::RecvTimeoutError::Disconnected)) {
                    break;
                }
                if raised.is_some() {
                    continue; // drain until the running items finish
                }
                let status = Python::attach(|py| -> PyResult<()> {
                    if let (Ok((index, Some(outcome))), Some(f)) = (message, &on_item) {
                        f.call1(py, (index, to_py(py, outcome)?))?;
                    }
                    py.check_signals()
                });
                if let Err(e) = status {
                    cancel.store(true, Ordering::Relaxed);
                    interrupt.cancel();
                    raised = Some(e);
                }
            }
            let results = driver
                .join()
                .map_err(|_| "the batch thread panicked".to_owned());
            (results, raised)
        })
    });
    if let Some(e) = raised {
        return Err(e);
    }
    let results = results
        .map_err(solver_error)?
        .map_err(IntoPyErr::into_py_err)?;
    results.into_iter().map(|r| to_py(py, r)).collect()
}

/// Registers the function on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_many, m)?)?;
    Ok(())
}
