//! What the two step APIs (`mixplat.Platoon`, `mixplat.Ring`) share: running a
//! simulation to an instant in slices, with Ctrl-C looked at between them and the GIL
//! released unless a Python law needs it, and the errors of a finished or failed run.

use mixplat::ring::RingSimulation;
use mixplat::PlatoonSimulation;
use pyo3::prelude::*;

use crate::errors;
use crate::law::{take_error, ErrorSlot};

/// Simulated seconds run between two looks at Ctrl-C (cutting a run changes nothing).
pub const SLICE_S: f64 = 10.0;

/// A simulation that can be run to an instant and asked where it is.
pub trait Stepped {
    /// Whether the run is over.
    fn is_finished(&self) -> bool;
    /// Time of the last event run [s].
    fn time_s(&self) -> f64;
    /// Runs every event up to and including `t_s` [s].
    fn run_until(&mut self, t_s: f64);
}

impl Stepped for PlatoonSimulation {
    fn is_finished(&self) -> bool {
        PlatoonSimulation::is_finished(self)
    }
    fn time_s(&self) -> f64 {
        PlatoonSimulation::time_s(self)
    }
    fn run_until(&mut self, t_s: f64) {
        PlatoonSimulation::run_until(self, t_s);
    }
}

impl Stepped for RingSimulation {
    fn is_finished(&self) -> bool {
        RingSimulation::is_finished(self)
    }
    fn time_s(&self) -> f64 {
        RingSimulation::time_s(self)
    }
    fn run_until(&mut self, t_s: f64) {
        RingSimulation::run_until(self, t_s);
    }
}

/// Runs `sim` to `t_s` [s] in slices of [`SLICE_S`], holding the GIL only if
/// `python_laws`; a Python law's exception (kept in `errors`) or Ctrl-C stops it there.
pub fn run_in_slices<S: Stepped + Send>(
    py: Python<'_>,
    sim: &mut S,
    t_s: f64,
    python_laws: bool,
    errors: &ErrorSlot,
) -> PyResult<()> {
    while !sim.is_finished() && sim.time_s() < t_s {
        let next = (sim.time_s() + SLICE_S).min(t_s);
        if python_laws {
            sim.run_until(next);
        } else {
            py.detach(|| sim.run_until(next));
        }
        if let Some(e) = take_error(errors) {
            return Err(e);
        }
        py.check_signals()?;
        if next >= t_s {
            break;
        }
    }
    Ok(())
}

/// The error of a call on a run that `finish()` has ended.
pub fn finished_error() -> PyErr {
    errors::RunError::new_err("the run is finished (finish() was called)")
}

/// The error of a call on a run whose lock a failed call left poisoned.
pub fn failed_earlier_error() -> PyErr {
    errors::RunError::new_err("the run failed earlier")
}
