//! The step API of one ring-road run (`mixplat.Ring`), over `RingSimulation::run_until`
//! / `finish`.

use std::sync::{Arc, Mutex, MutexGuard};

use mixplat::config_file::ScenarioFile;
use mixplat::ring::kernel::{AutomatedVehicle, RingOutcome};
use mixplat::ring::RingSimulation;
use mixplat::sim_core::VehicleId;
use mixplat::vehicles::{Controller, EquilibriumGap};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert;
use crate::errors;
use crate::law::{take_error, ErrorSlot, PythonLaw};
use crate::stepping::{failed_earlier_error, finish_in_slices, finished_error, run_in_slices};

/// One ring run, stepped from Python.
#[pyclass(module = "mixplat._native")]
pub struct Ring {
    /// `None` once finished.
    sim: Mutex<Option<RingSimulation>>,
    /// Some vehicle runs a Python law (the run then holds the GIL).
    python_laws: bool,
    errors: ErrorSlot,
}

impl Ring {
    fn lock(&self) -> PyResult<MutexGuard<'_, Option<RingSimulation>>> {
        self.sim.lock().map_err(|_| failed_earlier_error())
    }
}

#[pymethods]
impl Ring {
    /// `scenario`: a `kind = "ring"` file in the TOML schema, as a dict; `laws`: a
    /// callable asked once per automated vehicle (`{id, kind, platoon, index,
    /// desired_speed}`) for a Python law to run instead of its built-in one, or None.
    #[new]
    #[pyo3(signature = (scenario, laws = None))]
    fn new(py: Python<'_>, scenario: &Bound<'_, PyAny>, laws: Option<Py<PyAny>>) -> PyResult<Self> {
        let file = convert::load(scenario)?;
        let ScenarioFile::Ring(ring) = file else {
            return Err(errors::invalid(
                "kind",
                "a ring run needs `kind = \"ring\"`".to_owned(),
            ));
        };
        if !ring.is_single() {
            return Err(errors::invalid(
                "kind",
                "a ring campaign has many runs: step one `kind = \"ring\"` run, or run the \
                 campaign with mixplat.run"
                    .to_owned(),
            ));
        }
        let setup = ring.campaign.jobs[0].setup(&ring.campaign.base);
        let errors_slot: ErrorSlot = Arc::new(Mutex::new(None));
        let mut python_laws = false;
        let sim = match &laws {
            None => RingSimulation::new(&setup),
            Some(factory) => RingSimulation::with_controllers(&setup, |vehicle| {
                let law = law_for(py, factory, vehicle, &errors_slot);
                python_laws |= law.is_some();
                law
            }),
        }
        .map_err(|e| errors::setup_error(&e))?;
        if let Some(e) = take_error(&errors_slot) {
            return Err(e);
        }
        Ok(Self {
            sim: Mutex::new(Some(sim)),
            python_laws,
            errors: errors_slot,
        })
    }

    /// Current simulated time [s].
    #[getter]
    fn time(&self) -> PyResult<f64> {
        Ok(self
            .lock()?
            .as_ref()
            .map_or(f64::NAN, RingSimulation::time_s))
    }

    /// Whether the run is over (its end, or a collision).
    #[getter]
    fn finished(&self) -> PyResult<bool> {
        Ok(self
            .lock()?
            .as_ref()
            .is_none_or(RingSimulation::is_finished))
    }

    /// Runs every event up to and including `t` [s] (or to the end), releasing the GIL.
    fn run_until(&self, py: Python<'_>, t: f64) -> PyResult<()> {
        let mut guard = self.lock()?;
        let sim = guard.as_mut().ok_or_else(finished_error)?;
        run_in_slices(py, sim, t, self.python_laws, &self.errors)
    }

    /// The current state, by vehicle id: `{x, lane, v, gap, kind, lane_changes}` lists
    /// (`x` in [0, L), `gap` to the vehicle ahead in the lane, inf when alone,
    /// `lane_changes` so far).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let guard = self.lock()?;
        let sim = guard.as_ref().ok_or_else(finished_error)?;
        let ids: Vec<VehicleId> = (0..sim.vehicle_count())
            .map(VehicleId::from_index)
            .collect();
        let out = PyDict::new(py);
        out.set_item("x", PyList::new(py, ids.iter().map(|&v| sim.position(v)))?)?;
        out.set_item("lane", PyList::new(py, ids.iter().map(|&v| sim.lane(v)))?)?;
        out.set_item("v", PyList::new(py, ids.iter().map(|&v| sim.speed(v)))?)?;
        out.set_item(
            "gap",
            PyList::new(py, ids.iter().map(|&v| sim.gap_ahead(v)))?,
        )?;
        out.set_item(
            "kind",
            PyList::new(py, ids.iter().map(|&v| sim.kind(v).letter().to_string()))?,
        )?;
        out.set_item(
            "lane_changes",
            PyList::new(py, ids.iter().map(|&v| sim.lane_changes_of(v)))?,
        )?;
        Ok(out)
    }

    /// Lane changes of the run so far: `{left, right, evaluations}`.
    fn lane_changes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let guard = self.lock()?;
        let sim = guard.as_ref().ok_or_else(finished_error)?;
        let stats = sim.lane_change_stats();
        let out = PyDict::new(py);
        out.set_item("left", stats.left)?;
        out.set_item("right", stats.right)?;
        out.set_item("evaluations", stats.evaluations)?;
        Ok(out)
    }

    /// Runs what is left (Ctrl-C stops it and leaves the run where it is, as
    /// `run_until` does) and returns the run's outcome.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let mut guard = self.lock()?;
        let outcome = finish_in_slices(py, &mut guard, self.python_laws, &self.errors)?;
        if let Some(failure) = &outcome.failure {
            return Err(errors::RunError::new_err(failure.to_string()));
        }
        outcome_dict(py, &outcome)
    }
}

/// The factory's law for one automated vehicle (None: its built-in law); an exception
/// is kept in `slot`.
fn law_for(
    py: Python<'_>,
    factory: &Py<PyAny>,
    vehicle: &AutomatedVehicle,
    slot: &ErrorSlot,
) -> Option<Box<dyn Controller + Send>> {
    let answer = (|| -> PyResult<Option<Box<dyn Controller + Send>>> {
        let info = PyDict::new(py);
        info.set_item("id", vehicle.id.index())?;
        info.set_item("kind", vehicle.kind.letter().to_string())?;
        info.set_item("platoon", vehicle.platoon.map(|(p, _)| p))?;
        info.set_item("index", vehicle.platoon.map(|(_, i)| i))?;
        info.set_item("desired_speed", vehicle.desired_speed)?;
        let law = factory.bind(py).call1((info,))?;
        if law.is_none() {
            return Ok(None);
        }
        // the ring places vehicles itself: the gap is never asked for
        let law = PythonLaw::new(&law, EquilibriumGap::Gap(f64::NAN), slot.clone())?;
        Ok(Some(Box::new(law)))
    })();
    answer.unwrap_or_else(|e| {
        if let Ok(mut kept) = slot.lock() {
            kept.get_or_insert(e);
        }
        None
    })
}

/// A ring run's outcome: scalars, lane changes, a per-vehicle table.
fn outcome_dict<'py>(py: Python<'py>, o: &RingOutcome) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("throughput_vph", o.throughput_vph)?;
    out.set_item("free_flow_vph", o.free_flow_vph)?;
    out.set_item("mean_speed_kmh", o.mean_speed_kmh)?;
    out.set_item("median_volatility", o.median_volatility())?;
    out.set_item("steps", o.steps)?;
    out.set_item("vehicle_updates", o.vehicle_updates)?;
    out.set_item("end_time_s", o.end_time_s)?;
    out.set_item("collided", o.collision.is_some())?;
    let lc = PyDict::new(py);
    lc.set_item("left", o.lane_changes.left)?;
    lc.set_item("right", o.lane_changes.right)?;
    lc.set_item("evaluations", o.lane_changes.evaluations)?;
    out.set_item("lane_changes", lc)?;
    let v = PyDict::new(py);
    let r = &o.vehicles;
    v.set_item("vehicle", PyList::new(py, r.iter().map(|x| x.id.index()))?)?;
    v.set_item(
        "kind",
        PyList::new(py, r.iter().map(|x| x.kind.letter().to_string()))?,
    )?;
    v.set_item(
        "desired_speed",
        PyList::new(py, r.iter().map(|x| x.desired_speed))?,
    )?;
    v.set_item(
        "mean_speed",
        PyList::new(py, r.iter().map(|x| x.mean_speed))?,
    )?;
    v.set_item(
        "volatility",
        PyList::new(py, r.iter().map(|x| x.volatility.unwrap_or(f64::NAN)))?,
    )?;
    v.set_item("lane", PyList::new(py, r.iter().map(|x| x.lane))?)?;
    v.set_item(
        "lane_changes",
        PyList::new(py, r.iter().map(|x| x.lane_changes))?,
    )?;
    out.set_item("vehicles", v)?;
    Ok(out)
}
