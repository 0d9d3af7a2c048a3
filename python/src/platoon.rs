//! The step API of one single-platoon run (`mixplat.Platoon`), over
//! `PlatoonSimulation::run_until` / `finish`.

use std::sync::{Arc, Mutex, MutexGuard};

use mixplat::metrics::RunSummary;
use mixplat::vehicles::LeaderMode;
use mixplat::{PlatoonSimulation, RunOutcome};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert;
use crate::errors;
use crate::law::{builtin_gap, take_error, ErrorSlot, PythonLaw};
use crate::stepping::{failed_earlier_error, finish_in_slices, finished_error, run_in_slices};

/// One platoon run, stepped from Python.
#[pyclass(module = "mixplat._native")]
pub struct Platoon {
    /// `None` once finished.
    sim: Mutex<Option<PlatoonSimulation>>,
    config: String,
    /// Some follower runs a Python law (the run then holds the GIL).
    python_laws: bool,
    errors: ErrorSlot,
}

impl Platoon {
    fn lock(&self) -> PyResult<MutexGuard<'_, Option<PlatoonSimulation>>> {
        self.sim.lock().map_err(|_| failed_earlier_error())
    }

    /// Runs to `t_s` in slices, looking at Ctrl-C between them; the GIL is released
    /// unless a Python law needs it.
    fn advance(&self, py: Python<'_>, sim: &mut PlatoonSimulation, t_s: f64) -> PyResult<()> {
        run_in_slices(py, sim, t_s, self.python_laws, &self.errors)
    }
}

#[pymethods]
impl Platoon {
    /// `scenario`: an experiment in the TOML schema (as a dict) with one configuration;
    /// `laws`: `{follower index: Python law}`.
    #[new]
    #[pyo3(signature = (scenario, laws = None))]
    fn new(scenario: &Bound<'_, PyAny>, laws: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let file = convert::load(scenario)?;
        let mixplat::config_file::ScenarioFile::Experiment(exp) = file else {
            return Err(errors::invalid(
                "kind",
                "a platoon run needs `kind = \"braking\"` or `\"sinusoidal\"`".to_owned(),
            ));
        };
        let [config] = exp.configs.as_slice() else {
            return Err(errors::invalid(
                "configs",
                format!(
                    "a platoon run has one configuration, got {}",
                    exp.configs.len()
                ),
            ));
        };
        let setup = exp.setup;
        let mut sim =
            PlatoonSimulation::new(&setup, config).map_err(|e| errors::setup_error(&e))?;
        let errors_slot: ErrorSlot = Arc::new(Mutex::new(None));
        let mut python_laws = false;
        if let Some(laws) = laws {
            for (k, law) in laws.iter() {
                let vehicle: usize = k.extract().map_err(|_| {
                    errors::invalid("laws", format!("`laws`: a follower index, got {k}"))
                })?;
                if vehicle == 0 || vehicle >= config.len() {
                    let e = mixplat::SetupError::NoSuchFollower(vehicle);
                    return Err(errors::setup_error(&e));
                }
                let gap = builtin_gap(&setup, config, vehicle);
                let law = PythonLaw::new(&law, gap, errors_slot.clone())?;
                sim.replace_controller(vehicle, Box::new(law))
                    .map_err(|e| errors::setup_error(&e))?;
                if let Some(e) = take_error(&errors_slot) {
                    return Err(e);
                }
                python_laws = true;
            }
        }
        Ok(Self {
            sim: Mutex::new(Some(sim)),
            config: config.to_string(),
            python_laws,
            errors: errors_slot,
        })
    }

    /// The configuration, V0 first (e.g. `-PLG`).
    #[getter]
    fn config(&self) -> String {
        self.config.clone()
    }

    /// Time of the last event run [s] (0 before the first step).
    #[getter]
    fn time(&self) -> PyResult<f64> {
        let guard = self.lock()?;
        Ok(guard.as_ref().map_or(f64::NAN, PlatoonSimulation::time_s))
    }

    /// Whether the run is over (its end rule, a collision, or a failed law).
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        let guard = self.lock()?;
        Ok(guard.as_ref().is_none_or(PlatoonSimulation::is_finished))
    }

    /// Runs every event up to and including `t` [s] (or to the end of the run).
    fn run_until(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        let mut guard = self.lock()?;
        let sim = guard.as_mut().ok_or_else(finished_error)?;
        self.advance(py, sim, t)
    }

    /// The current state: `{x, v, a, u, gap}` lists, V0 first (gap NaN for V0).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let guard = self.lock()?;
        let sim = guard.as_ref().ok_or_else(finished_error)?;
        let states = sim.states();
        let out = PyDict::new(py);
        out.set_item("x", PyList::new(py, states.iter().map(|s| s.position))?)?;
        out.set_item("v", PyList::new(py, states.iter().map(|s| s.speed))?)?;
        out.set_item("a", PyList::new(py, states.iter().map(|s| s.acceleration))?)?;
        out.set_item("u", PyList::new(py, states.iter().map(|s| s.command))?)?;
        out.set_item("gap", PyList::new(py, sim.gaps())?)?;
        Ok(out)
    }

    /// V0 commands a fixed acceleration [m/s²] from the next tick on (until the
    /// scenario's next instruction for V0).
    fn set_leader_acceleration(&self, acceleration: f64) -> PyResult<()> {
        if !acceleration.is_finite() {
            return Err(errors::invalid(
                "acceleration",
                format!("invalid `acceleration` = {acceleration}: expected a finite number"),
            ));
        }
        self.set_mode(LeaderMode::FixedAcceleration(acceleration))
    }

    /// V0's cruise control holds `speed` [m/s] from the next tick on (until the
    /// scenario's next instruction for V0).
    fn set_leader_speed(&self, speed: f64) -> PyResult<()> {
        if !(speed.is_finite() && speed >= 0.0) {
            return Err(errors::invalid(
                "speed",
                format!("invalid `speed` = {speed}: expected finite and >= 0"),
            ));
        }
        self.set_mode(LeaderMode::Cruise {
            desired_speed: speed,
        })
    }

    /// Runs what is left and returns the run's metrics (Ctrl-C stops it and leaves the
    /// run where it is, as `run_until` does).
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut guard = self.lock()?;
        let outcome = finish_in_slices(py, &mut guard, self.python_laws, &self.errors)?;
        if let Some(failure) = &outcome.failure {
            return Err(errors::RunError::new_err(format!(
                "configuration `{}`: {failure}",
                self.config
            )));
        }
        outcome_dict(py, &outcome)
    }
}

impl Platoon {
    fn set_mode(&self, mode: LeaderMode) -> PyResult<()> {
        let mut guard = self.lock()?;
        let sim = guard.as_mut().ok_or_else(finished_error)?;
        sim.set_leader_mode(mode);
        Ok(())
    }
}

/// A run's metrics: the summary's scalars and a per-vehicle table.
fn outcome_dict<'py>(py: Python<'py>, outcome: &RunOutcome) -> PyResult<Bound<'py, PyDict>> {
    let s: &RunSummary = &outcome.summary;
    let out = PyDict::new(py);
    out.set_item("config", s.config.to_string())?;
    out.set_item("scenario", s.scenario.to_string())?;
    out.set_item("end_time_s", s.end_time_s)?;
    out.set_item("steps", s.steps)?;
    out.set_item("max_total_gap", s.max_total_gap)?;
    let collision = match &s.collision {
        None => None,
        Some(c) => {
            let d = PyDict::new(py);
            d.set_item("time_s", c.time_s)?;
            d.set_item("rear", c.rear.index())?;
            d.set_item("front", c.front.index())?;
            d.set_item("rear_speed", c.rear_speed)?;
            d.set_item("front_speed", c.front_speed)?;
            Some(d)
        }
    };
    out.set_item("collision", collision)?;
    let v = PyDict::new(py);
    let n = s.vehicles.len();
    v.set_item("vehicle", PyList::new(py, 0..n)?)?;
    v.set_item(
        "max_abs_acc",
        PyList::new(py, s.vehicles.iter().map(|x| x.max_abs_acc))?,
    )?;
    v.set_item(
        "max_acc",
        PyList::new(py, s.vehicles.iter().map(|x| x.max_acc))?,
    )?;
    v.set_item(
        "min_gap",
        PyList::new(py, s.vehicles.iter().map(|x| x.min_gap))?,
    )?;
    v.set_item(
        "beacons_sent",
        PyList::new(py, outcome.beacons.iter().map(|b| b.sent))?,
    )?;
    v.set_item(
        "beacons_received",
        PyList::new(py, outcome.beacons.iter().map(|b| b.received))?,
    )?;
    v.set_item(
        "beacons_lost",
        PyList::new(py, outcome.beacons.iter().map(|b| b.lost))?,
    )?;
    v.set_item(
        "max_age_s",
        PyList::new(py, outcome.data_age.iter().map(|a| a.max_s))?,
    )?;
    v.set_item(
        "delta_rms",
        PyList::new(py, outcome.delta.iter().map(|d| d.rms))?,
    )?;
    v.set_item(
        "delta_max",
        PyList::new(py, outcome.delta.iter().map(|d| d.max_abs))?,
    )?;
    v.set_item("beacon_offset", PyList::new(py, &outcome.beacon_offsets)?)?;
    out.set_item("vehicles", v)?;
    Ok(out)
}
