//! A Python object as a platoon follower's control law (the library's `Controller`).
//!
//! The object has `data_needs()` (which data it reads) and `desired_acceleration(inputs)`
//! (a float), optionally `equilibrium_gap(speed)` (the gap it holds at a constant speed;
//! default: the built-in law's it replaces) and `letter` (broadcast in its beacons;
//! default `?`). An exception inside it is kept, the law answers NaN so that the kernel
//! stops the run at that tick, and the step API raises the exception itself, traceback
//! and all.

use std::sync::{Arc, Mutex};

use mixplat::net_models::Beacon as LibBeacon;
use mixplat::vehicles::{
    BuiltinController, Configuration, ControlInputs as LibInputs, Controller, DataNeeds,
    EquilibriumGap,
};
use mixplat::PlatoonSetup;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::errors;

/// The first Python exception raised inside a run's laws.
pub type ErrorSlot = Arc<Mutex<Option<PyErr>>>;

/// Takes the exception kept in `slot`, if any.
pub fn take_error(slot: &ErrorSlot) -> Option<PyErr> {
    slot.lock().ok().and_then(|mut e| e.take())
}

/// The vehicle's own state at the start of the step.
#[pyclass(module = "mixplat", frozen, get_all)]
pub struct EgoState {
    /// Front-bumper position [m].
    pub position: f64,
    /// Speed [m/s].
    pub speed: f64,
    /// Realised acceleration of the previous step [m/s²].
    pub acceleration: f64,
    /// Own bounded command of the previous step [m/s²].
    pub command: f64,
    /// Own length [m].
    pub length: f64,
}

/// The radar's reading of the vehicle ahead.
#[pyclass(module = "mixplat", frozen, get_all)]
pub struct RadarTarget {
    /// Bumper-to-bumper gap [m].
    pub gap: f64,
    /// Speed of the vehicle ahead [m/s].
    pub speed: f64,
}

/// The latest beacon received from a neighbour (sample and hold).
#[pyclass(module = "mixplat", frozen, get_all)]
pub struct Beacon {
    /// Sender's index in the platoon (V0 = 0).
    pub sender: usize,
    /// Send time [s].
    pub sent_at_s: f64,
    /// Its age now, `time_s − sent_at_s` [s].
    pub age_s: f64,
    /// Sender's position [m].
    pub position: f64,
    /// Sender's speed [m/s].
    pub speed: f64,
    /// Sender's realised acceleration [m/s²].
    pub acceleration: f64,
    /// Sender's bounded command [m/s²].
    pub command: f64,
    /// Sender's controller letter.
    pub controller: char,
    /// Sender's length [m].
    pub length: f64,
    /// Sender's beacon sequence number.
    pub sequence: u64,
}

/// Everything a law may read in one control tick.
#[pyclass(module = "mixplat", frozen, get_all)]
pub struct ControlInputs {
    /// Current instant (start of the step) [s].
    pub time_s: f64,
    /// Control step [s].
    pub dt_s: f64,
    /// Own state.
    pub ego: Py<EgoState>,
    /// Radar reading, None without a target in range.
    pub radar: Option<Py<RadarTarget>>,
    /// Latest predecessor beacon (if asked for and received).
    pub predecessor: Option<Py<Beacon>>,
    /// Latest egoLeader beacon (if asked for and received).
    pub leader: Option<Py<Beacon>>,
    /// Latest follower beacon (if asked for and received).
    pub follower: Option<Py<Beacon>>,
}

/// Adds the input classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ControlInputs>()?;
    m.add_class::<EgoState>()?;
    m.add_class::<RadarTarget>()?;
    m.add_class::<Beacon>()?;
    Ok(())
}

fn beacon(py: Python<'_>, b: Option<&LibBeacon>, now: f64) -> PyResult<Option<Py<Beacon>>> {
    b.map(|b| {
        let sent_at_s = b.sent_at.as_secs_f64();
        Py::new(
            py,
            Beacon {
                sender: b.sender.index(),
                sent_at_s,
                age_s: now - sent_at_s,
                position: b.position,
                speed: b.speed,
                acceleration: b.acceleration,
                command: b.command,
                controller: b.controller,
                length: b.length,
                sequence: b.sequence,
            },
        )
    })
    .transpose()
}

fn inputs(py: Python<'_>, i: &LibInputs<'_>) -> PyResult<ControlInputs> {
    Ok(ControlInputs {
        time_s: i.time_s,
        dt_s: i.dt_s,
        ego: Py::new(
            py,
            EgoState {
                position: i.ego.position,
                speed: i.ego.speed,
                acceleration: i.ego.acceleration,
                command: i.ego.command,
                length: i.ego.length,
            },
        )?,
        radar: i
            .radar
            .map(|r| {
                Py::new(
                    py,
                    RadarTarget {
                        gap: r.gap,
                        speed: r.speed,
                    },
                )
            })
            .transpose()?,
        predecessor: beacon(py, i.predecessor, i.time_s)?,
        leader: beacon(py, i.leader, i.time_s)?,
        follower: beacon(py, i.follower, i.time_s)?,
    })
}

/// The gap the built-in law of `config`'s letter for `vehicle` holds at the cruising
/// speed: where a Python law without `equilibrium_gap` starts.
pub fn builtin_gap(setup: &PlatoonSetup, config: &Configuration, vehicle: usize) -> EquilibriumGap {
    let v = setup.cruise_speed();
    let role = config.roles(setup.election)[vehicle];
    BuiltinController::for_kind(config.kind(vehicle), role, &setup.controllers, v)
        .equilibrium_gap(v)
}

/// The names `data_needs()` may use, with the field each sets.
const NEEDS: [&str; 4] = [
    "radar",
    "predecessor_beacon",
    "leader_beacon",
    "follower_beacon",
];

/// Reads `data_needs()`: a dict of booleans by name, or a collection of names.
fn data_needs(law: &Bound<'_, PyAny>) -> PyResult<DataNeeds> {
    let answer = law.call_method0("data_needs")?;
    let mut needs = DataNeeds::default();
    let mut set = |name: &str, on: bool| -> PyResult<()> {
        match name {
            "radar" => needs.radar = on,
            "predecessor_beacon" => needs.predecessor_beacon = on,
            "leader_beacon" => needs.leader_beacon = on,
            "follower_beacon" => needs.follower_beacon = on,
            other => {
                return Err(errors::invalid(
                    "data_needs",
                    format!(
                        "`data_needs`: unknown need `{other}` (one of {})",
                        NEEDS.join(", ")
                    ),
                ))
            }
        }
        Ok(())
    };
    if let Ok(dict) = answer.cast::<PyDict>() {
        for (k, v) in dict.iter() {
            set(&k.extract::<String>()?, v.is_truthy()?)?;
        }
    } else if answer.is_instance_of::<PyString>() {
        set(&answer.extract::<String>()?, true)?;
    } else {
        for item in answer.try_iter()? {
            set(&item?.extract::<String>()?, true)?;
        }
    }
    Ok(needs)
}

/// A Python law in the kernel.
pub struct PythonLaw {
    law: Py<PyAny>,
    needs: DataNeeds,
    letter: char,
    /// The built-in's gap, when the object has no `equilibrium_gap`.
    fallback_gap: EquilibriumGap,
    has_gap: bool,
    errors: ErrorSlot,
}

impl PythonLaw {
    /// Wraps `law` (its `data_needs()` read now); `fallback_gap` is the gap of the
    /// built-in law it replaces.
    pub fn new(
        law: &Bound<'_, PyAny>,
        fallback_gap: EquilibriumGap,
        errors: ErrorSlot,
    ) -> PyResult<Self> {
        if !law.hasattr("desired_acceleration")? {
            return Err(errors::invalid(
                "laws",
                format!("a law needs a `desired_acceleration(inputs)` method: {law}"),
            ));
        }
        let needs = if law.hasattr("data_needs")? {
            data_needs(law)?
        } else {
            return Err(errors::invalid(
                "laws",
                format!("a law needs a `data_needs()` method: {law}"),
            ));
        };
        let letter = match law.getattr("letter") {
            Ok(l) if !l.is_none() => {
                let s: String = l.extract()?;
                let mut chars = s.chars();
                match (chars.next(), chars.next()) {
                    (Some(c), None) => c,
                    _ => {
                        return Err(errors::invalid(
                            "letter",
                            format!("`letter` must be one character, got {s:?}"),
                        ))
                    }
                }
            }
            _ => '?',
        };
        Ok(Self {
            has_gap: law.hasattr("equilibrium_gap")?,
            law: law.clone().unbind(),
            needs,
            letter,
            fallback_gap,
            errors,
        })
    }

    fn keep(&self, err: PyErr) {
        if let Ok(mut slot) = self.errors.lock() {
            if slot.is_none() {
                *slot = Some(err);
            }
        }
    }

    fn failed(&self) -> bool {
        self.errors.lock().map_or(true, |e| e.is_some())
    }
}

impl Controller for PythonLaw {
    fn desired_acceleration(&mut self, i: &LibInputs<'_>) -> f64 {
        if self.failed() {
            return f64::NAN;
        }
        let answer = Python::attach(|py| -> PyResult<f64> {
            let inputs = Py::new(py, inputs(py, i)?)?;
            self.law
                .bind(py)
                .call_method1("desired_acceleration", (inputs,))?
                .extract()
        });
        answer.unwrap_or_else(|e| {
            self.keep(e);
            f64::NAN
        })
    }

    fn data_needs(&self) -> DataNeeds {
        self.needs
    }

    fn equilibrium_gap(&self, speed: f64) -> EquilibriumGap {
        if !self.has_gap {
            return self.fallback_gap;
        }
        let answer = Python::attach(|py| -> PyResult<f64> {
            self.law
                .bind(py)
                .call_method1("equilibrium_gap", (speed,))?
                .extract()
        });
        match answer {
            Ok(gap) => EquilibriumGap::Gap(gap),
            Err(e) => {
                self.keep(e);
                self.fallback_gap
            }
        }
    }

    fn letter(&self) -> char {
        self.letter
    }
}
