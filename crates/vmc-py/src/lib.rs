//! Python bindings of `vmc-core`: conversion, validation and error mapping only.
//! The numerics are in the core; nothing here panics on user input.
#![cfg_attr(exhaustive_check, feature(non_exhaustive_omitted_patterns_lint))]

mod batch;
mod error;
mod fleet;
mod foundations;
mod ocp;
mod optimize;
mod phantom;
mod spec;

use pyo3::prelude::*;

/// The compiled core of the `vmc` Python package.
#[pymodule]
fn _vmc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    error::register(m)?;
    foundations::register(m)?;
    optimize::register(m)?;
    ocp::register(m)?;
    batch::register(m)?;
    fleet::register(m)?;
    phantom::register(m)?;
    Ok(())
}
