//! What the two step APIs (`mixplat.Platoon`, `mixplat.Ring`) share: running a
//! simulation to an instant in slices, with Ctrl-C looked at between them and the GIL
//! released unless a Python law needs it, and the errors of a finished or failed run;
//! and how a whole run (`mixplat.run`, `mixplat.study`) looks at Ctrl-C while it runs.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use mixplat::ring::kernel::RingOutcome;
use mixplat::ring::RingSimulation;
use mixplat::stop::StopCheck;
use mixplat::{PlatoonSimulation, RunOutcome};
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
    /// What the run ends with.
    type Outcome: Send;
    /// Reduces the run to its outcome.
    fn finish(self) -> Self::Outcome;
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
    type Outcome = RunOutcome;
    fn finish(self) -> RunOutcome {
        PlatoonSimulation::finish(self)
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
    type Outcome = RingOutcome;
    fn finish(self) -> RingOutcome {
        RingSimulation::finish(self)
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

/// Runs the simulation held in `slot` to its end with [`run_in_slices`] and takes its
/// outcome out of the slot. Ctrl-C (or a Python law's exception) while it runs leaves
/// the simulation in the slot where it stopped, as after `run_until`; a finished slot
/// is [`finished_error`].
pub fn finish_in_slices<S: Stepped + Send>(
    py: Python<'_>,
    slot: &mut Option<S>,
    python_laws: bool,
    errors: &ErrorSlot,
) -> PyResult<S::Outcome> {
    let sim = slot.as_mut().ok_or_else(finished_error)?;
    run_in_slices(py, sim, f64::INFINITY, python_laws, errors)?;
    let sim = slot.take().ok_or_else(finished_error)?;
    let outcome = if python_laws {
        sim.finish()
    } else {
        py.detach(|| sim.finish())
    };
    match take_error(errors) {
        Some(e) => Err(e),
        None => Ok(outcome),
    }
}

/// How often a whole run looks at Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a thread of its own, handing it a [`StopCheck`], while this thread,
/// without the GIL, looks at Ctrl-C (and other signals) every [`SIGNAL_POLL`]. On
/// Ctrl-C the check says stop, the work is waited for (the library stops it at its next
/// job or slice, writing no half file) and the signal's exception (KeyboardInterrupt) is
/// raised.
pub fn run_interruptibly<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&StopCheck) -> T + Send,
) -> PyResult<T> {
    let flag = Arc::new(AtomicBool::new(false));
    let stop = StopCheck::from_flag(flag.clone());
    py.detach(|| {
        std::thread::scope(|scope| {
            let (done, result) = mpsc::channel();
            scope.spawn(move || {
                // the receiver waits for it unless the scope is being left
                let _ = done.send(work(&stop));
            });
            let mut interrupted: Option<PyErr> = None;
            loop {
                match result.recv_timeout(SIGNAL_POLL) {
                    Ok(value) => return interrupted.map_or(Ok(value), Err),
                    Err(mpsc::RecvTimeoutError::Timeout) if interrupted.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            flag.store(true, Ordering::Relaxed);
                            interrupted = Some(e);
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(interrupted.unwrap_or_else(|| {
                            errors::RunError::new_err("the run ended without a result")
                        }))
                    }
                }
            }
        })
    })
}

/// The error of a call on a run that `finish()` has ended.
pub fn finished_error() -> PyErr {
    errors::RunError::new_err("the run is finished (finish() was called)")
}

/// The error of a call on a run whose lock a failed call left poisoned.
pub fn failed_earlier_error() -> PyErr {
    errors::RunError::new_err("the run failed earlier")
}
