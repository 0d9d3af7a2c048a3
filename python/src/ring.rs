//! The step API of one ring-road run (`mixplat.Ring`), over `RingSimulation::run_until`
//! / `finish`.

use std::sync::{Mutex, MutexGuard};

use mixplat::config_file::ScenarioFile;
use mixplat::ring::kernel::RingOutcome;
use mixplat::ring::RingSimulation;
use mixplat::sim_core::VehicleId;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert;
use crate::errors;
use crate::platoon::SLICE_S;

/// One ring run, stepped from Python.
#[pyclass(module = "mixplat._native")]
pub struct Ring {
    /// `None` once finished.
    sim: Mutex<Option<RingSimulation>>,
}

fn finished_error() -> PyErr {
    errors::RunError::new_err("the run is finished (finish() was called)")
}

impl Ring {
    fn lock(&self) -> PyResult<MutexGuard<'_, Option<RingSimulation>>> {
        self.sim
            .lock()
            .map_err(|_| errors::RunError::new_err("the run failed earlier"))
    }
}

#[pymethods]
impl Ring {
    /// `scenario`: a `kind = "ring"` file in the TOML schema, as a dict.
    #[new]
    fn new(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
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
        let sim = RingSimulation::new(&setup).map_err(|e| errors::setup_error(&e))?;
        Ok(Self {
            sim: Mutex::new(Some(sim)),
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
        while !sim.is_finished() && sim.time_s() < t {
            let next = (sim.time_s() + SLICE_S).min(t);
            py.detach(|| sim.run_until(next));
            py.check_signals()?;
            if next >= t {
                break;
            }
        }
        Ok(())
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

    /// Runs what is left and returns the run's outcome.
    fn finish<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sim = self.lock()?.take().ok_or_else(finished_error)?;
        let outcome = py.detach(|| {
            let mut sim = sim;
            sim.run_until(f64::INFINITY);
            sim.finish()
        });
        if let Some(failure) = &outcome.failure {
            return Err(errors::RunError::new_err(failure.to_string()));
        }
        outcome_dict(py, &outcome)
    }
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
