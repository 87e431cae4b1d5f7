//! Bindings of the phantom track (Ch. 6): the Sec. 8.3 scenario solved by
//! decentralized or centralized VMC, returned as JSON for the Python layer.

use pyo3::prelude::*;
use vmc_core::nlp::Interrupt;
use vmc_core::scenarios;
use vmc_core::transcribe::{
    CentralPhantom, Centralized, Decentralized, solve_centralized, solve_decentralized,
};

use crate::error::{invalid_at, py_err, solver_error};
use crate::interrupt::detach_interruptible;
use crate::ocp::parse_options;

/// Solves the phantom track of Sec. 8.3 with the ECAVs `ecavs` (numbered
/// 1–4) by `approach` (`decentralized` or `centralized`) on `nodes` LGL
/// points; `candidates` the phantom's degrees `(E, N, U)` (default the six
/// of Sec. 8.3), `phantom` the centralized phantom's parameterization as
/// the core's `CentralPhantom` JSON (default a cubic with 4 control points).
/// Returns the core's result as JSON. The GIL is released while solving.
#[pyfunction]
#[pyo3(signature = (ecavs, approach, nodes, *, candidates = None, phantom = None, options = None))]
pub fn solve_phantom(
    py: Python<'_>,
    ecavs: Vec<usize>,
    approach: &str,
    nodes: usize,
    candidates: Option<Vec<[usize; 3]>>,
    phantom: Option<&str>,
    options: Option<&str>,
) -> PyResult<String> {
    let central: CentralPhantom = match phantom {
        Some(p) => serde_json::from_str(p).map_err(|e| invalid_at("phantom", e))?,
        None => CentralPhantom::default(),
    };
    let track = py_err(scenarios::phantom(&ecavs))?;
    let interrupt = Interrupt::new();
    let mut settings = Decentralized {
        options: parse_options(options)?,
        ..Decentralized::default()
    };
    settings.options.sqp.interrupt = interrupt.clone();
    if let Some(c) = candidates {
        settings.candidates = c;
    }
    let json = match approach {
        "decentralized" => {
            let sol = py_err(detach_interruptible(py, &interrupt, || {
                solve_decentralized(&track, nodes, &settings)
            })?)?;
            serde_json::to_string(&sol)
        }
        "centralized" => {
            let settings = Centralized {
                phantom: central,
                decentralized: settings,
                joint: None,
            };
            let sol = py_err(detach_interruptible(py, &interrupt, || {
                solve_centralized(&track, nodes, &settings)
            })?)?;
            serde_json::to_string(&sol)
        }
        other => {
            return Err(invalid_at(
                "approach",
                format!("approach = {other:?}: expected 'decentralized' or 'centralized'"),
            ));
        }
    };
    json.map_err(solver_error)
}

/// Registers the functions on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_phantom, m)?)?;
    Ok(())
}
