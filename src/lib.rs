//! Facade over [`vmc_core`]: the root package exists so that the end-to-end
//! scenario tests in `tests/` and the benchmarks in `benches/` run from the
//! repository root. Use `vmc-core` directly in applications.

pub use vmc_core::*;
