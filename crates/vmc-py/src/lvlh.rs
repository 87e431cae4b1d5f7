//! Bindings of the LVLH simulation (Ch. 7, `vmc_core::lvlh::simulation`) and
//! of the energy-optimal MC rendezvous, returned as JSON for the Python layer
//! (`vmc.lvlh`). The scenarios are the project's own.

use pyo3::prelude::*;
use vmc_core::lvlh::{McRendezvous, RendezvousMethod, Scenario, SimulationConfig, TruthKind};
use vmc_core::model::ClohessyWiltshire;
use vmc_core::nlp::SqpSettings;

use crate::error::{invalid_at, py_err, solver_error};

fn config(json: Option<&str>) -> PyResult<SimulationConfig> {
    match json {
        Some(c) => serde_json::from_str(c).map_err(|e| invalid_at("config", e)),
        None => Ok(SimulationConfig::default()),
    }
}

fn truth(kind: &str) -> PyResult<TruthKind> {
    match kind {
        "mc" => Ok(TruthKind::Mc),
        "non_mc" => Ok(TruthKind::NonMc),
        other => Err(invalid_at(
            "truth",
            format!("truth = {other:?}: expected 'mc' or 'non_mc'"),
        )),
    }
}

fn to_json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(solver_error)
}

/// One seeded run of the truth `truth` (`mc` or `non_mc`) with the
/// simulation settings `config` (the core's `SimulationConfig` JSON; missing
/// fields take their defaults). Returns the core's `Run` as JSON.
#[pyfunction]
#[pyo3(signature = (truth, seed, *, config = None))]
pub fn lvlh_simulate(
    py: Python<'_>,
    truth: &str,
    seed: u64,
    config: Option<&str>,
) -> PyResult<String> {
    let kind = self::truth(truth)?;
    let scenario = py_err(Scenario::new(self::config(config)?))?;
    let run = py_err(py.detach(|| scenario.run(kind, seed)))?;
    to_json(&run)
}

/// The Monte Carlo over `seeds` seeds from `first_seed`, both truths, in
/// parallel with the GIL released. Returns the core's `MonteCarloSummary` as
/// JSON.
#[pyfunction]
#[pyo3(signature = (seeds, *, first_seed = 0, config = None))]
pub fn lvlh_monte_carlo(
    py: Python<'_>,
    seeds: usize,
    first_seed: u64,
    config: Option<&str>,
) -> PyResult<String> {
    let scenario = py_err(Scenario::new(self::config(config)?))?;
    let summary = py_err(py.detach(|| scenario.monte_carlo(seeds, first_seed)))?;
    to_json(&summary)
}

/// The energy-optimal MC rendezvous toward the free shadowee `shadowee0`
/// (`[x, y, z, vx, vy, vz]` at `t = 0`) with the reference `r_ref`, final
/// time `t_f`, PCP rates `nu_dot0` and `nu_dot_f`, on the orbit of mean
/// motion `mean_motion`, by `method` (`vmc`, `bvmc` or `baseline`) on
/// `nodes` points (BVMC: `n_control` control points of degree `degree`,
/// `nodes` per knot span). With `reference_bounds` (three `(lower, upper)`
/// pairs, km) every method optimizes the reference point within them,
/// started from `r_ref`. Returns JSON with the plan at its nodes, its cost
/// and the Gramian minimum between its end states.
#[pyfunction]
#[pyo3(signature = (shadowee0, r_ref, t_f, *, method = "vmc", nodes = 16, n_control = 10, degree = 4, nu_dot0 = 2e-4, nu_dot_f = 0.0, mean_motion = None, reference_bounds = None))]
#[allow(clippy::too_many_arguments)]
pub fn lvlh_rendezvous(
    py: Python<'_>,
    shadowee0: [f64; 6],
    r_ref: [f64; 3],
    t_f: f64,
    method: &str,
    nodes: usize,
    n_control: usize,
    degree: usize,
    nu_dot0: f64,
    nu_dot_f: f64,
    mean_motion: Option<f64>,
    reference_bounds: Option<Vec<(f64, f64)>>,
) -> PyResult<String> {
    let bounds = match reference_bounds {
        None => None,
        Some(pairs) if pairs.len() == 3 => {
            let mut out = [vmc_core::model::Bound::FREE; 3];
            for (i, (lo, hi)) in pairs.into_iter().enumerate() {
                out[i] = py_err(vmc_core::model::Bound::new(
                    &format!("reference_bounds[{i}]"),
                    lo,
                    hi,
                ))?;
            }
            Some(out)
        }
        Some(pairs) => {
            return Err(invalid_at(
                "reference_bounds",
                format!("expected three (lower, upper) pairs, got {}", pairs.len()),
            ));
        }
    };
    let cw = match mean_motion {
        Some(n) => py_err(ClohessyWiltshire::new(n))?,
        None => SimulationConfig::default().cw,
    };
    let method = match method {
        "vmc" => RendezvousMethod::Vmc { nodes },
        "bvmc" => RendezvousMethod::Bvmc {
            n_control,
            degree,
            nodes_per_span: nodes,
        },
        "baseline" => RendezvousMethod::Baseline { nodes },
        other => {
            return Err(invalid_at(
                "method",
                format!("method = {other:?}: expected 'vmc', 'bvmc' or 'baseline'"),
            ));
        }
    };
    let problem = py_err(McRendezvous::new(
        cw, shadowee0, 0.0, t_f, r_ref, nu_dot0, nu_dot_f,
    ))?;
    let (plan, gram) = py
        .detach(|| {
            let settings = SqpSettings::default();
            let plan = match &bounds {
                None => problem.solve(method, &settings)?,
                Some(b) => problem.solve_free_reference(method, b, &settings)?,
            };
            let gram = plan.problem().gramian_minimum()?;
            Ok::<_, vmc_core::lvlh::LvlhError>((plan, gram))
        })
        .map_err(crate::error::IntoPyErr::into_py_err)?;
    let shadowee: Vec<[f64; 3]> = plan.times.iter().map(|&t| problem.shadowee(t).r).collect();
    to_json(&serde_json::json!({
        "method": format!("{:?}", plan.method),
        "status": format!("{:?}", plan.sqp.status),
        "iterations": plan.sqp.iterations,
        "r_ref": plan.r_ref,
        "times": plan.times,
        "states": plan.states,
        "thrust": plan.thrust,
        "nu": plan.nu,
        "shadowee": shadowee,
        "cost": plan.cost,
        "gramian_cost": gram.cost,
    }))
}

/// Registers the functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(lvlh_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(lvlh_monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(lvlh_rendezvous, m)?)?;
    Ok(())
}
