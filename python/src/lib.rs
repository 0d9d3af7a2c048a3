//! The native part of the Python package `mixplat`: whole experiments through the
//! library's TOML loader and file runners, the step API over `PlatoonSimulation` and
//! `RingSimulation`, and Python objects as platoon control laws. The Python layer
//! (`python/mixplat/__init__.py`) turns the column tables into pandas / numpy.
//!
//! Nothing here simulates: every number comes from the `mixplat` library.
#![forbid(unsafe_code)]

mod convert;
mod errors;
mod experiment;
mod law;
mod platoon;
mod ring;
mod stepping;

use pyo3::prelude::*;

/// The extension module `mixplat._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(experiment::run, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::resolve, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::study_with_laws, m)?)?;
    m.add_class::<platoon::Platoon>()?;
    m.add_class::<ring::Ring>()?;
    law::register(m)?;
    Ok(())
}
